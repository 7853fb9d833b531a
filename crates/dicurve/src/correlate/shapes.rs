//! ROI shapes: rectangles, polygons and circles, each added to or cut from the region of
//! interest, rasterised into a [`Mask`].
//!
//! A pixel (i, j) (its centre, image coordinates, y down) is inside a rectangle `[x0, y0, x1, y1]`
//! when `x0 ≤ i < x1` and `y0 ≤ j < y1` (the convention of `[dic] roi`), inside a circle when
//! `(i − cx)² + (j − cy)² ≤ r²`, and inside a polygon by the even–odd crossing rule (a
//! horizontal ray toward +x crosses the boundary an odd number of times; an edge counts when one
//! end is above the ray and the other at or below it, so a pixel on a boundary shared by two
//! polygons belongs to exactly one). The shapes apply in order: `add` sets their pixels inside,
//! `cut` sets them outside; the region starts empty, or full when the first shape is a cut.
//! Lengths are in px, or in mm times the scale. The result is combined with a mask image (both
//! must let a pixel in) and used like one: a grid point whose centre is outside is
//! `outside-mask`, and subsets leave the outside pixels out.

use super::options::Mask;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The kind of a shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum ShapeKind {
    /// `rect = [x0, y0, x1, y1]` (x1, y1 exclusive).
    Rectangle,
    /// `points = [[x, y], ...]`, at least 3.
    Polygon,
    /// `centre = [x, y]`, `radius = r`.
    Circle,
}

/// Add a shape's pixels to the region, or cut them out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeMode {
    /// Pixels inside the shape are measured.
    #[default]
    Add,
    /// Pixels inside the shape are not measured.
    Cut,
}

/// Unit of a shape's coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeUnit {
    /// Pixels.
    #[default]
    Px,
    /// Millimetres (needs a scale).
    Mm,
}

/// A shape as written in `capture.toml` (`[[dic.shapes]]`) or a `--roi-file` (`[[shapes]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    /// rectangle, polygon or circle.
    pub shape: ShapeKind,
    /// add (default) or cut.
    #[serde(default)]
    pub mode: ShapeMode,
    /// px (default) or mm.
    #[serde(default)]
    pub unit: ShapeUnit,
    /// Rectangle: `[x0, y0, x1, y1]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rect: Option<[f64; 4]>,
    /// Polygon: its vertices.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
    /// Circle: its centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f64; 2]>,
    /// Circle: its radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
}

/// A shape's geometry in px.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// `[x0, y0, x1, y1]`.
    Rectangle([f64; 4]),
    /// Vertices.
    Polygon(Vec<[f64; 2]>),
    /// Centre and radius.
    Circle([f64; 2], f64),
}

/// A resolved shape: geometry in px and whether it cuts.
#[derive(Clone, Debug, PartialEq)]
pub struct RoiShape {
    /// Its geometry (px).
    pub geometry: Geometry,
    /// Cut (true) or add (false).
    pub cut: bool,
}

/// A shape's error: the key it is about and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeError {
    /// `rect`, `points`, `centre`, `radius`, `unit`.
    pub key: &'static str,
    /// What is wrong.
    pub reason: String,
}

impl ShapeSpec {
    /// The shape in px (`px_per_mm` for mm shapes), or what is wrong with it.
    pub fn resolve(&self, px_per_mm: Option<f64>) -> std::result::Result<RoiShape, ShapeError> {
        let err = |key, reason: String| Err(ShapeError { key, reason });
        let s = match self.unit {
            ShapeUnit::Px => 1.0,
            ShapeUnit::Mm => match px_per_mm {
                Some(s) => s,
                None => return err("unit", "a shape in mm needs a scale (px per mm)".into()),
            },
        };
        // keys that belong to another kind
        let stray = [
            ("rect", self.rect.is_some(), ShapeKind::Rectangle),
            ("points", self.points.is_some(), ShapeKind::Polygon),
            ("centre", self.centre.is_some(), ShapeKind::Circle),
            ("radius", self.radius.is_some(), ShapeKind::Circle),
        ];
        if let Some((key, _, kind)) = stray.iter().find(|(_, set, k)| *set && *k != self.shape) {
            return err(
                key,
                format!("{key} belongs to a {kind:?} shape").to_lowercase(),
            );
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let geometry = match self.shape {
            ShapeKind::Rectangle => {
                let Some(r) = self.rect else {
                    return err("rect", "a rectangle needs rect = [x0, y0, x1, y1]".into());
                };
                if !finite(&r) || r[2] <= r[0] || r[3] <= r[1] {
                    return err(
                        "rect",
                        format!("rect {r:?}: expected finite x0 < x1 and y0 < y1"),
                    );
                }
                Geometry::Rectangle(r.map(|v| v * s))
            }
            ShapeKind::Polygon => {
                let Some(p) = &self.points else {
                    return err("points", "a polygon needs points = [[x, y], ...]".into());
                };
                if p.len() < 3 || !p.iter().all(|q| finite(q)) {
                    return err(
                        "points",
                        format!(
                            "{} point(s): a polygon needs at least 3 finite ones",
                            p.len()
                        ),
                    );
                }
                Geometry::Polygon(p.iter().map(|q| [q[0] * s, q[1] * s]).collect())
            }
            ShapeKind::Circle => {
                let (Some(c), Some(r)) = (self.centre, self.radius) else {
                    let key = if self.centre.is_none() {
                        "centre"
                    } else {
                        "radius"
                    };
                    return err(key, "a circle needs centre = [x, y] and radius = r".into());
                };
                if !(finite(&c) && r > 0.0 && r.is_finite()) {
                    return err(
                        "radius",
                        format!("centre {c:?}, radius {r}: expected a finite centre and r > 0"),
                    );
                }
                Geometry::Circle([c[0] * s, c[1] * s], r * s)
            }
        };
        Ok(RoiShape {
            geometry,
            cut: self.mode == ShapeMode::Cut,
        })
    }
}

impl Geometry {
    /// Whether the pixel centre (x, y) is inside (module docs).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Geometry::Rectangle(r) => x >= r[0] && x < r[2] && y >= r[1] && y < r[3],
            Geometry::Circle(c, r) => (x - c[0]).powi(2) + (y - c[1]).powi(2) <= r * r,
            Geometry::Polygon(p) => {
                let mut inside = false;
                for k in 0..p.len() {
                    let (a, b) = (p[k], p[(k + 1) % p.len()]);
                    if (a[1] > y) != (b[1] > y) {
                        let t = (y - a[1]) / (b[1] - a[1]);
                        if x < a[0] + t * (b[0] - a[0]) {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// The outline as a closed polyline (px); a circle as 90 points.
    pub fn outline(&self) -> Vec<[f64; 2]> {
        match self {
            Geometry::Rectangle(r) => vec![
                [r[0], r[1]],
                [r[2], r[1]],
                [r[2], r[3]],
                [r[0], r[3]],
                [r[0], r[1]],
            ],
            Geometry::Polygon(p) => p.iter().copied().chain(p.first().copied()).collect(),
            Geometry::Circle(c, r) => (0..=90)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / 90.0;
                    [c[0] + r * a.cos(), c[1] + r * a.sin()]
                })
                .collect(),
        }
    }
}

/// Resolves every shape; the error names the shape (0-based index) and its key.
pub fn resolve_shapes(
    specs: &[ShapeSpec],
    px_per_mm: Option<f64>,
) -> std::result::Result<Vec<RoiShape>, (usize, ShapeError)> {
    specs
        .iter()
        .enumerate()
        .map(|(i, s)| s.resolve(px_per_mm).map_err(|e| (i, e)))
        .collect()
}

/// The region of `shapes` over a `width x height` frame, combined with `mask` (a pixel is in
/// when both let it in); `None` when there is neither.
pub fn region_mask(
    shapes: &[RoiShape],
    mask: Option<&Mask>,
    width: usize,
    height: usize,
) -> Result<Option<Mask>> {
    if let Some(m) = mask {
        if (m.width, m.height) != (width, height) {
            return Err(Error::Mismatch(format!(
                "mask {} x {} px, frames {width} x {height} px",
                m.width, m.height
            )));
        }
    }
    if shapes.is_empty() {
        return Ok(mask.cloned());
    }
    let start = shapes[0].cut;
    let mut inside = vec![start; width * height];
    for sh in shapes {
        // only the pixels of the shape's bounding box can change
        let o = sh.geometry.outline();
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for q in &o {
            x0 = x0.min(q[0]);
            y0 = y0.min(q[1]);
            x1 = x1.max(q[0]);
            y1 = y1.max(q[1]);
        }
        if let Geometry::Circle(c, r) = &sh.geometry {
            (x0, y0, x1, y1) = (c[0] - r, c[1] - r, c[0] + r, c[1] + r);
        }
        let clip = |v: f64, n: usize| v.floor().clamp(0.0, n as f64) as usize;
        let (i0, i1) = (clip(x0, width), clip(x1 + 1.0, width));
        let (j0, j1) = (clip(y0, height), clip(y1 + 1.0, height));
        for j in j0..j1 {
            for i in i0..i1 {
                if sh.geometry.contains(i as f64, j as f64) {
                    inside[j * width + i] = !sh.cut;
                }
            }
        }
    }
    if let Some(m) = mask {
        for (a, &b) in inside.iter_mut().zip(&m.inside) {
            *a &= b;
        }
    }
    Ok(Some(Mask {
        width,
        height,
        inside,
    }))
}

/// A `--roi-file`: `[[shapes]]` tables as in `capture.toml`'s `[[dic.shapes]]`, or
/// `[[dic.shapes]]` tables themselves (what the report's ROI tool copies, so that one text
/// serves both); both kinds may appear, `[[shapes]]` first.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoiFile {
    /// The shapes, in order.
    #[serde(default)]
    pub shapes: Vec<ShapeSpec>,
    /// `[[dic.shapes]]`, in order after [`RoiFile::shapes`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dic: Option<RoiDic>,
}

/// The `[dic]` table of a `--roi-file`: only its shapes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoiDic {
    /// The shapes, in order.
    #[serde(default)]
    pub shapes: Vec<ShapeSpec>,
}

impl RoiFile {
    /// Every shape of the file: `[[shapes]]`, then `[[dic.shapes]]`.
    pub fn all_shapes(&self) -> Vec<ShapeSpec> {
        let dic = self.dic.iter().flat_map(|d| d.shapes.iter());
        self.shapes.iter().chain(dic).cloned().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> ShapeSpec {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn polygon_even_odd_and_shared_edges() {
        let sq = Geometry::Polygon(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]);
        assert!(sq.contains(5.0, 5.0) && !sq.contains(15.0, 5.0));
        // two squares sharing the edge x = 10: a pixel on it belongs to exactly one
        let right = Geometry::Polygon(vec![[10.0, 0.0], [20.0, 0.0], [20.0, 10.0], [10.0, 10.0]]);
        for y in 1..10 {
            assert!(sq.contains(10.0, y as f64) ^ right.contains(10.0, y as f64));
        }
        // a self-crossing bow tie is two triangles (even-odd)
        let bow = Geometry::Polygon(vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]);
        assert!(bow.contains(2.0, 5.0) && bow.contains(8.0, 5.0) && !bow.contains(5.0, 2.0));
    }

    #[test]
    fn specs_resolve_or_name_their_key() {
        let c = spec("shape = \"circle\"\ncentre = [2, 3]\nradius = 1\nunit = \"mm\"\n");
        assert_eq!(
            c.resolve(Some(10.0)).unwrap().geometry,
            Geometry::Circle([20.0, 30.0], 10.0)
        );
        assert_eq!(c.resolve(None).unwrap_err().key, "unit");
        for (text, key) in [
            ("shape = \"rectangle\"\nrect = [5, 5, 1, 9]", "rect"),
            ("shape = \"rectangle\"", "rect"),
            ("shape = \"polygon\"\npoints = [[0, 0], [1, 1]]", "points"),
            ("shape = \"circle\"\ncentre = [0, 0]\nradius = -2", "radius"),
            ("shape = \"circle\"\nradius = 2", "centre"),
            (
                "shape = \"circle\"\ncentre = [0, 0]\nradius = 2\nrect = [0, 0, 1, 1]",
                "rect",
            ),
        ] {
            assert_eq!(spec(text).resolve(None).unwrap_err().key, key, "{text}");
        }
        assert!(toml::from_str::<ShapeSpec>("shape = \"ellipse\"").is_err());
        assert!(toml::from_str::<ShapeSpec>("shape = \"circle\"\nradus = 3").is_err());
    }

    #[test]
    fn add_and_cut_in_order() {
        let shapes = resolve_shapes(
            &[
                spec("shape = \"rectangle\"\nrect = [0, 0, 10, 10]"),
                spec("shape = \"circle\"\nmode = \"cut\"\ncentre = [5, 5]\nradius = 2"),
            ],
            None,
        )
        .unwrap();
        let m = region_mask(&shapes, None, 20, 20).unwrap().unwrap();
        let at = |x: usize, y: usize| m.inside[y * 20 + x];
        assert!(at(0, 0) && at(9, 9) && !at(10, 5) && !at(5, 5) && !at(7, 5) && at(8, 5));
        // a first cut starts from the whole frame
        let cut_first = resolve_shapes(
            &[spec(
                "shape = \"rectangle\"\nmode = \"cut\"\nrect = [0, 0, 10, 20]",
            )],
            None,
        )
        .unwrap();
        let m = region_mask(&cut_first, None, 20, 20).unwrap().unwrap();
        assert_eq!(m.inside.iter().filter(|&&v| v).count(), 200);
        // combined with a mask image: both must let the pixel in
        let half = Mask {
            width: 20,
            height: 20,
            inside: (0..400).map(|k| k / 20 < 10).collect(),
        };
        let m = region_mask(&cut_first, Some(&half), 20, 20)
            .unwrap()
            .unwrap();
        assert_eq!(m.inside.iter().filter(|&&v| v).count(), 100);
        assert!(region_mask(&cut_first, Some(&half), 21, 20).is_err());
    }

    #[test]
    fn a_roi_file_reads_shapes_and_dic_shapes_in_order() {
        let f: RoiFile = toml::from_str(
            "[[shapes]]\nshape = \"circle\"\ncentre = [1.0, 2.0]\nradius = 3.0\n\n\
             [[dic.shapes]]\nshape = \"polygon\"\nmode = \"cut\"\n\
             points = [[0.0, 0.0], [4.5, 0.0], [0.0, 4.5]]\n",
        )
        .unwrap();
        let all = f.all_shapes();
        assert_eq!(all.len(), 2);
        assert_eq!(all[0].shape, ShapeKind::Circle);
        assert_eq!(
            (all[1].shape, all[1].mode),
            (ShapeKind::Polygon, ShapeMode::Cut)
        );
        // other keys of [dic] are not a ROI file's
        assert!(toml::from_str::<RoiFile>("[dic]\nsubset = 15\n").is_err());
    }
}
