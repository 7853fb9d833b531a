//! Strip segmentation: automatic threshold (Otsu) and connected bright regions.
//!
//! Otsu: the pixel values are binned into [`BINS`] bins over `[min, max]`; the threshold `T`
//! maximises the between-class variance `w₀ w₁ (μ₁ − μ₀)²` of the two classes below and above
//! it. A strip is present only if the classes separate clearly: `(μ₁ − μ₀) / σ₀ >=`
//! [`MIN_SEPARATION`] (σ₀ the spread of the background class), so that noise alone is never
//! split into a "strip". A user threshold skips that test.
//!
//! Regions: pixels `>= T` are grouped into 8-connected components by run-length labelling (runs
//! of bright pixels per row, joined with a union–find when they touch a run of the previous
//! row). Components smaller than `max(min_area, MIN_AREA_FRACTION · largest)` are dust and are
//! ignored; more than one remaining component means more than one strip.
//!
//! Thin parts: a wire or lead joined to the strip or its clamp would lead the centre line astray,
//! so the strip's region is opened (eroded, then dilated) with a square of side `2r + 1`,
//! `r = ⌊t̂ / 5⌋`, where `t̂` is the median over the region's pixels of the shorter of the
//! horizontal and vertical bright runs through the pixel (about the strip thickness, √2 times it
//! at 45°, where the square still fits across the strip). What is thinner than the square goes;
//! the largest 8-connected part that remains is the strip. Strips under 5 px thick are not
//! opened.

use crate::error::{Error, Result};
use crate::image::Image;

/// Histogram bins of the Otsu threshold.
pub(crate) const BINS: usize = 4096;
/// Least `(μ₁ − μ₀)/σ₀` of an automatic threshold for a strip to count as present.
pub(crate) const MIN_SEPARATION: f64 = 6.0;
/// Components below this fraction of the largest are ignored as dust.
pub(crate) const MIN_AREA_FRACTION: f64 = 0.2;

/// The chosen threshold and the class statistics around it (fractions of full scale).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Threshold {
    pub value: f64,
    pub background: f64,
    pub foreground: f64,
}

/// The strip's pixels: a mask over the bounding box of its component.
#[derive(Clone, Debug)]
pub(crate) struct Region {
    /// Bounding box origin (px) and size.
    pub x0: usize,
    pub y0: usize,
    pub w: usize,
    pub h: usize,
    /// `w * h` flags, row-major.
    pub mask: Vec<bool>,
    pub area: usize,
    /// Mask pixels on the image border (image coordinates).
    pub border_pixels: Vec<[usize; 2]>,
}

impl Region {
    /// The median over the region's pixels of the shorter of the horizontal and vertical runs
    /// of region pixels through it (px).
    fn run_thickness(&self) -> f64 {
        let (w, h) = (self.w, self.h);
        let mut hrun = vec![0u32; w * h];
        for y in 0..h {
            let mut x = 0;
            while x < w {
                if self.mask[y * w + x] {
                    let x0 = x;
                    while x < w && self.mask[y * w + x] {
                        x += 1;
                    }
                    hrun[y * w + x0..y * w + x].fill((x - x0) as u32);
                } else {
                    x += 1;
                }
            }
        }
        let mut counts: Vec<usize> = Vec::new();
        for x in 0..w {
            let mut y = 0;
            while y < h {
                if self.mask[y * w + x] {
                    let y0 = y;
                    while y < h && self.mask[y * w + x] {
                        y += 1;
                    }
                    let v = y - y0;
                    for yy in y0..y {
                        let m = (hrun[yy * w + x] as usize).min(v);
                        if counts.len() <= m {
                            counts.resize(m + 1, 0);
                        }
                        counts[m] += 1;
                    }
                } else {
                    y += 1;
                }
            }
        }
        let total: usize = counts.iter().sum();
        let mut acc = 0;
        for (m, c) in counts.iter().enumerate() {
            acc += c;
            if 2 * acc >= total {
                return m as f64;
            }
        }
        0.0
    }

    /// The region opened with a square of side `2r + 1` (module docs), its largest remaining
    /// 8-connected part; the region itself when it is too thin to open or nothing would remain.
    /// `img_w`, `img_h`: the image size, for the border pixels.
    fn without_thin_parts(self, img_w: usize, img_h: usize) -> Region {
        let r = (self.run_thickness() / 5.0).floor() as usize;
        if r == 0 {
            return self;
        }
        let (w, h) = (self.w, self.h);
        let side = 2 * r + 1;
        // integral image of a mask: sums over [0, x) x [0, y)
        let integral = |m: &[bool]| {
            let mut s = vec![0u32; (w + 1) * (h + 1)];
            for y in 0..h {
                let mut row = 0u32;
                for x in 0..w {
                    row += u32::from(m[y * w + x]);
                    s[(y + 1) * (w + 1) + x + 1] = s[y * (w + 1) + x + 1] + row;
                }
            }
            s
        };
        let box_sum = |s: &[u32], x: usize, y: usize| {
            // the square centred on (x, y), clipped to the box
            let (xa, ya) = (x.saturating_sub(r), y.saturating_sub(r));
            let (xb, yb) = ((x + r + 1).min(w), (y + r + 1).min(h));
            s[yb * (w + 1) + xb] + s[ya * (w + 1) + xa]
                - s[ya * (w + 1) + xb]
                - s[yb * (w + 1) + xa]
        };
        // erosion: the whole square inside the region (outside the box is outside)
        let full = (side * side) as u32;
        let s = integral(&self.mask);
        let eroded: Vec<bool> = (0..w * h)
            .map(|k| self.mask[k] && box_sum(&s, k % w, k / w) == full)
            .collect();
        // dilation of the eroded mask by the same square
        let s = integral(&eroded);
        let opened: Vec<bool> = (0..w * h)
            .map(|k| self.mask[k] && box_sum(&s, k % w, k / w) > 0)
            .collect();
        // the largest 8-connected part
        let mut label = vec![0u32; w * h];
        let (mut best, mut best_area, mut next) = (0u32, 0usize, 1u32);
        let mut stack = Vec::new();
        for start in 0..w * h {
            if !opened[start] || label[start] != 0 {
                continue;
            }
            let mut n = 0;
            label[start] = next;
            stack.push(start);
            while let Some(k) = stack.pop() {
                n += 1;
                let (x, y) = (k % w, k / w);
                for ny in y.saturating_sub(1)..(y + 2).min(h) {
                    for nx in x.saturating_sub(1)..(x + 2).min(w) {
                        let q = ny * w + nx;
                        if opened[q] && label[q] == 0 {
                            label[q] = next;
                            stack.push(q);
                        }
                    }
                }
            }
            if n > best_area {
                (best, best_area) = (next, n);
            }
            next += 1;
        }
        if best_area == 0 {
            return self;
        }
        let mask: Vec<bool> = label.iter().map(|&l| l == best).collect();
        let mut border_pixels = Vec::new();
        for (k, _) in mask.iter().enumerate().filter(|(_, &m)| m) {
            let (x, y) = (self.x0 + k % w, self.y0 + k / w);
            if x == 0 || y == 0 || x + 1 == img_w || y + 1 == img_h {
                border_pixels.push([x, y]);
            }
        }
        Region {
            mask,
            area: best_area,
            border_pixels,
            ..self
        }
    }

    /// The area (px) of the largest background patch the region encloses: the pixels outside
    /// the mask that no 4-connected path of outside pixels joins to the bounding box's edge.
    /// A strip that touches itself or its clamp closes such a loop.
    pub fn largest_hole(&self) -> usize {
        let (w, h) = (self.w, self.h);
        // 0 = not yet seen, 1 = reached from the edge, 2.. = hole labels
        let mut seen = vec![0u32; w * h];
        let mut stack = Vec::new();
        let mut fill = |start: usize, label: u32, seen: &mut Vec<u32>| -> usize {
            let mut n = 0;
            stack.push(start);
            seen[start] = label;
            while let Some(k) = stack.pop() {
                n += 1;
                let (x, y) = (k % w, k / w);
                let mut visit = |q: usize| {
                    if !self.mask[q] && seen[q] == 0 {
                        seen[q] = label;
                        stack.push(q);
                    }
                };
                if x > 0 {
                    visit(k - 1);
                }
                if x + 1 < w {
                    visit(k + 1);
                }
                if y > 0 {
                    visit(k - w);
                }
                if y + 1 < h {
                    visit(k + w);
                }
            }
            n
        };
        for k in 0..w * h {
            let (x, y) = (k % w, k / w);
            let edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            if edge && !self.mask[k] && seen[k] == 0 {
                fill(k, 1, &mut seen);
            }
        }
        let mut largest = 0;
        let mut label = 2;
        for k in 0..w * h {
            if !self.mask[k] && seen[k] == 0 {
                largest = largest.max(fill(k, label, &mut seen));
                label += 1;
            }
        }
        largest
    }
}

/// Otsu threshold (or the user's), with the class means.
pub(crate) fn threshold(img: &Image, user: Option<f64>) -> Result<Threshold> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &p in img.data() {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(Error::Measurement(
            "no strip found: the image has no finite pixel values".into(),
        ));
    }
    let (lo, hi) = (f64::from(lo), f64::from(hi));
    if let Some(t) = user {
        if !t.is_finite() {
            return Err(Error::param(format!("threshold {t}: expected a number")));
        }
    }
    if hi - lo < 1e-6 {
        return Err(Error::Measurement(format!(
            "no strip found: the image is uniform (all pixels {lo:.4} of full scale)"
        )));
    }
    let scale = BINS as f64 / (hi - lo);
    let mut hist = vec![0u64; BINS];
    for &p in img.data() {
        if p.is_finite() {
            let b = ((f64::from(p) - lo) * scale) as usize;
            hist[b.min(BINS - 1)] += 1;
        }
    }
    let centre = |b: usize| lo + (b as f64 + 0.5) / scale;
    let n: f64 = hist.iter().map(|&c| c as f64).sum();
    let total: f64 = hist
        .iter()
        .enumerate()
        .map(|(b, &c)| c as f64 * centre(b))
        .sum();
    // split index k: class 0 = bins < k
    let split = match user {
        Some(t) => (((t - lo) * scale).ceil().max(0.0) as usize).min(BINS),
        None => {
            let (mut w0, mut s0, mut best, mut best_k) = (0.0, 0.0, -1.0, 1);
            for (k, &c) in hist.iter().enumerate().take(BINS - 1) {
                w0 += c as f64;
                s0 += c as f64 * centre(k);
                let w1 = n - w0;
                if w0 == 0.0 || w1 == 0.0 {
                    continue;
                }
                let d = s0 / w0 - (total - s0) / w1;
                let between = w0 * w1 * d * d;
                if between > best {
                    best = between;
                    best_k = k + 1;
                }
            }
            best_k
        }
    };
    let stats = |range: std::ops::Range<usize>| {
        let (mut w, mut s, mut s2) = (0.0, 0.0, 0.0);
        for b in range {
            let (c, x) = (hist[b] as f64, centre(b));
            w += c;
            s += c * x;
            s2 += c * x * x;
        }
        if w == 0.0 {
            return None;
        }
        let m = s / w;
        Some((m, (s2 / w - m * m).max(0.0).sqrt()))
    };
    let value = match user {
        Some(t) => t,
        None => lo + split as f64 / scale,
    };
    let (bg, fg) = match (stats(0..split), stats(split..BINS)) {
        (Some(b), Some(f)) => (b, f),
        _ => {
            return Err(Error::Measurement(format!(
                "no strip found: no pixel on one side of the threshold {value:.4}"
            )))
        }
    };
    if user.is_none() {
        let sep = (fg.0 - bg.0) / bg.1.max(1e-9);
        if sep < MIN_SEPARATION {
            return Err(Error::Measurement(format!(
                "no strip found: nothing stands out from the background (Otsu classes \
                 {:.4} and {:.4} of full scale are only {sep:.1} background σ apart, \
                 {MIN_SEPARATION} needed)",
                bg.0, fg.0
            )));
        }
    }
    Ok(Threshold {
        value,
        background: bg.0,
        foreground: fg.0,
    })
}

/// A horizontal run of bright pixels `[x0, x1)` in row `y`.
#[derive(Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let p = parent[parent[a as usize] as usize];
        parent[a as usize] = p;
        a = p;
    }
    a
}

/// The single strip region above `t`; errors when there is none or more than one.
pub(crate) fn strip_region(img: &Image, t: f64, min_area: usize) -> Result<Region> {
    let (w, h) = (img.width(), img.height());
    let tf = t as f32;
    let mut runs: Vec<Run> = Vec::new();
    let mut parent: Vec<u32> = Vec::new();
    let mut prev = 0..0; // runs of the previous row
    for y in 0..h {
        let row = img.row(y);
        let start = runs.len();
        let mut x = 0;
        while x < w {
            if row[x] >= tf {
                let x0 = x;
                while x < w && row[x] >= tf {
                    x += 1;
                }
                let id = runs.len() as u32;
                runs.push(Run {
                    y: y as u32,
                    x0: x0 as u32,
                    x1: x as u32,
                });
                parent.push(id);
            } else {
                x += 1;
            }
        }
        // join with touching runs of the previous row (8-connectivity)
        let cur = start..runs.len();
        let mut k = prev.start;
        for i in cur.clone() {
            let r = runs[i];
            while k < prev.end && runs[k].x1 < r.x0 {
                k += 1;
            }
            let mut m = k;
            while m < prev.end && runs[m].x0 <= r.x1 {
                let (a, b) = (find(&mut parent, i as u32), find(&mut parent, m as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
                m += 1;
            }
        }
        prev = cur;
    }
    // component areas
    let mut area = vec![0usize; runs.len()];
    for (i, run) in runs.iter().enumerate() {
        let r = find(&mut parent, i as u32) as usize;
        area[r] += (run.x1 - run.x0) as usize;
    }
    let largest = area.iter().copied().max().unwrap_or(0);
    let floor = (min_area as f64).max(MIN_AREA_FRACTION * largest as f64);
    let big: Vec<usize> = (0..runs.len())
        .filter(|&i| parent[i] as usize == i && area[i] > 0 && area[i] as f64 >= floor)
        .collect();
    match big.as_slice() {
        [] => Err(Error::Measurement(format!(
            "no strip found: no bright region above the threshold {t:.4} of full scale \
             (largest {largest} px, at least {min_area} px needed)"
        ))),
        [one] => {
            let region = region_of(&runs, &mut parent, *one as u32, area[*one], w, h);
            Ok(region.without_thin_parts(w, h))
        }
        many => {
            let sizes: Vec<String> = many.iter().map(|&i| area[i].to_string()).collect();
            Err(Error::Measurement(format!(
                "{} strips found (separate bright regions of {} px): expected one strip per image",
                many.len(),
                sizes.join(", ")
            )))
        }
    }
}

fn region_of(
    runs: &[Run],
    parent: &mut [u32],
    label: u32,
    area: usize,
    w: usize,
    h: usize,
) -> Region {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0usize, 0usize);
    let mine: Vec<Run> = (0..runs.len())
        .filter(|&i| find(parent, i as u32) == label)
        .map(|i| runs[i])
        .collect();
    for r in &mine {
        x0 = x0.min(r.x0 as usize);
        x1 = x1.max(r.x1 as usize);
        y0 = y0.min(r.y as usize);
        y1 = y1.max(r.y as usize + 1);
    }
    let (bw, bh) = (x1 - x0, y1 - y0);
    let mut mask = vec![false; bw * bh];
    let mut border_pixels = Vec::new();
    for r in &mine {
        let y = r.y as usize;
        for x in r.x0 as usize..r.x1 as usize {
            mask[(y - y0) * bw + x - x0] = true;
            if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
                border_pixels.push([x, y]);
            }
        }
    }
    Region {
        x0,
        y0,
        w: bw,
        h: bh,
        mask,
        area,
        border_pixels,
    }
}
