//! The chart of a star measurement ([`crate::metrology::resolution`]): the measured amplitude
//! ratio of each centre-line point against its period (circles), the ratio of each grid column
//! over all its sampled rows, `Σ m·reference / Σ reference²` (the least-squares ratio of that
//! column, a thin line: what the fit sees), the fitted degree-12 polynomial (line), the 10 %
//! band (dashed, at 0.9 and 1.1) and ℓ10 % (a vertical line), as a standalone SVG document.

use super::svg_chart::{chart, Series};
use crate::metrology::resolution::{Bound, Quantity, Resolution, StarSample};

/// The chart as an `<svg>` element (module docs).
pub fn resolution_svg(samples: &[StarSample], res: &Resolution) -> String {
    let measured: Vec<(f64, f64)> = samples
        .iter()
        .filter(|s| s.centre)
        .map(|s| (s.period_px, s.measured / s.reference))
        .collect();
    let columns = column_ratios(samples);
    let [p0, p1] = res.period_range_px;
    let fit: Vec<(f64, f64)> = (0..=200)
        .map(|k| {
            let p = p0 + (p1 - p0) * k as f64 / 200.0;
            (p, res.ratio_at(p))
        })
        .collect();
    let low = [(p0, 0.9), (p1, 0.9)];
    let high = [(p0, 1.1), (p1, 1.1)];
    let l10 = [(res.l10_px, 0.0), (res.l10_px, 1.2)];
    let what = match res.quantity {
        Quantity::Displacement => "displacement v",
        Quantity::Strain => "strain E_yy",
    };
    let l10_name = match res.bound {
        Bound::Measured => format!("ℓ10 % = {:.1} px", res.l10_px),
        Bound::BelowRange => format!("ℓ10 % ≤ {:.1} px", res.l10_px),
        Bound::AboveRange => format!("ℓ10 % > {:.1} px", res.l10_px),
    };
    let unit = match res.quantity {
        Quantity::Displacement => "px²",
        Quantity::Strain => "px",
    };
    let title = format!(
        "Star: amplitude ratio of {what} (n = {:.3e} {}, MEI = {:.3} {unit})",
        res.noise,
        res.quantity.unit(),
        res.mei
    );
    let series = [
        Series {
            name: "centre line: measured / true",
            band: &[],
            points: &measured,
            colour: "#1f77b4",
            line: false,
            marker: true,
            dashed: false,
        },
        Series {
            name: "all rows, per column",
            band: &[],
            points: &columns,
            colour: "#ff7f0e",
            line: true,
            marker: false,
            dashed: false,
        },
        Series {
            name: "degree-12 fit",
            band: &[],
            points: &fit,
            colour: "#d62728",
            line: true,
            marker: false,
            dashed: false,
        },
        Series {
            name: "10 % loss",
            band: &[],
            points: &low,
            colour: "#555",
            line: true,
            marker: false,
            dashed: true,
        },
        Series {
            name: "",
            band: &[],
            points: &high,
            colour: "#555",
            line: true,
            marker: false,
            dashed: true,
        },
        Series {
            name: &l10_name,
            band: &[],
            points: &l10,
            colour: "#2ca02c",
            line: true,
            marker: false,
            dashed: false,
        },
    ];
    // a file of its own: the namespace makes it a standalone SVG document
    chart(&title, "period (px)", "amplitude ratio", &series).replacen(
        "<svg ",
        "<svg xmlns=\"http://www.w3.org/2000/svg\" ",
        1,
    )
}

/// Per grid column (by period), the least-squares ratio `Σ m·reference / Σ reference²` of all
/// its samples; columns whose references sum to nothing are left out.
fn column_ratios(samples: &[StarSample]) -> Vec<(f64, f64)> {
    // per column (keyed by its x in 1/1000 px): (period, Σ m·reference, Σ reference²)
    let mut sums = std::collections::BTreeMap::<i64, (f64, f64, f64)>::new();
    for s in samples {
        let c = sums
            .entry((s.x_px * 1000.0).round() as i64)
            .or_insert((s.period_px, 0.0, 0.0));
        c.1 += s.measured * s.reference;
        c.2 += s.reference * s.reference;
    }
    let mut out: Vec<(f64, f64)> = sums
        .values()
        .filter(|c| c.2 > 0.0)
        .map(|c| (c.0, c.1 / c.2))
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}
