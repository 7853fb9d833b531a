//! Least-squares circle fit that stays well defined for a straight line.
//!
//! A circle or line is written `A(x² + y²) + Bx + Cy + D = 0`, normalised so that
//! `B² + C² − 4AD = 1`; then the radius is `1/(2|A|)` and `A = 0` is a straight line. Points
//! are first centred on their mean and scaled by their rms distance from it (f64 throughout).
//!
//! 1. Algebraic fit: minimise `Σ (A zᵢ + B xᵢ + C yᵢ + D)²` (`z = x² + y²`) subject to
//!    `B² + C² = 1`. For fixed `(B, C)` the best `(A, D)` is linear least squares, which leaves a
//!    2 x 2 symmetric eigenproblem for `(B, C)` (smallest eigenvector) — a Kåsa-type fit that
//!    degrades gracefully to the total-least-squares line. It is then renormalised as above.
//! 2. Geometric fit: Levenberg–Marquardt on the signed distances
//!    `dᵢ = 2Pᵢ / (1 + √(1 + 4A Pᵢ))`, `Pᵢ = A zᵢ + B xᵢ + C yᵢ + D`, in the parameters
//!    `(A, D, θ)` with `B = E cos θ`, `C = E sin θ`, `E = √(1 + 4AD)` (Chernov–Lesort), which is
//!    regular through `A = 0`, so flat and strongly bent strips (arcs beyond a half circle) fit
//!    alike. The rms of `dᵢ` is the fit's residual.

/// Result of [`fit`], in the caller's (image) coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fit {
    /// Normalised `(A, B, C, D)` in image coordinates.
    pub abcd: [f64; 4],
    /// RMS geometric residual (px).
    pub rms: f64,
    pub iterations: usize,
}

impl Fit {
    /// Unsigned curvature `2|A|` (1/px).
    pub fn curvature_abs(&self) -> f64 {
        2.0 * self.abcd[0].abs()
    }
    /// Centre, or `None` for a straight line.
    pub fn centre(&self) -> Option<[f64; 2]> {
        let [a, b, c, _] = self.abcd;
        (a != 0.0).then(|| [-b / (2.0 * a), -c / (2.0 * a)])
    }
}

/// Signed distance and its derivatives with respect to (A, D, θ).
fn residual(q: [f64; 3], x: f64, y: f64, grad: bool) -> Option<(f64, [f64; 3])> {
    let [a, d, th] = q;
    let e2 = 1.0 + 4.0 * a * d;
    if e2 <= 0.0 {
        return None;
    }
    let e = e2.sqrt();
    let (ct, st) = (th.cos(), th.sin());
    let z = x * x + y * y;
    let lin = x * ct + y * st;
    let p = a * z + e * lin + d;
    let q2 = 1.0 + 4.0 * a * p;
    if q2 < 0.0 {
        return None;
    }
    let qq = q2.sqrt();
    let r = 2.0 * p / (1.0 + qq);
    if !grad {
        return Some((r, [0.0; 3]));
    }
    let one_q = 1.0 + qq;
    let qs = qq.max(1e-12);
    let d_p = 2.0 / one_q - 2.0 * p * (2.0 * a / qs) / (one_q * one_q);
    let d_a_direct = -2.0 * p / (one_q * one_q) * (2.0 * p / qs);
    let p_a = z + (2.0 * d / e) * lin;
    let p_d = 1.0 + (2.0 * a / e) * lin;
    let p_t = e * (-x * st + y * ct);
    Some((r, [d_p * p_a + d_a_direct, d_p * p_d, d_p * p_t]))
}

fn cost(q: [f64; 3], pts: &[[f64; 2]]) -> Option<f64> {
    let mut s = 0.0;
    for p in pts {
        let (r, _) = residual(q, p[0], p[1], false)?;
        s += r * r;
    }
    Some(s)
}

/// Fits a circle (or line) to at least 3 points; `None` when degenerate.
pub(crate) fn fit(points: &[[f64; 2]]) -> Option<Fit> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p[0] / nf, a.1 + p[1] / nf));
    let scale = (points
        .iter()
        .map(|p| (p[0] - mx).powi(2) + (p[1] - my).powi(2))
        .sum::<f64>()
        / nf)
        .sqrt();
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let pts: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [(p[0] - mx) / scale, (p[1] - my) / scale])
        .collect();
    // algebraic fit: sums of products of (z, 1 | x, y)
    let (mut szz, mut sz, mut szx, mut szy, mut sx, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in &pts {
        let (x, y) = (p[0], p[1]);
        let z = x * x + y * y;
        szz += z * z;
        sz += z;
        szx += z * x;
        szy += z * y;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    // W = [z 1], Q = [x y]; S = QᵀQ − QᵀW (WᵀW)⁻¹ WᵀQ
    let det = szz * nf - sz * sz;
    let (a0, b0, c0, d0) = if det.abs() > 1e-12 * szz * nf {
        let inv = [[nf / det, -sz / det], [-sz / det, szz / det]];
        let wq = [[szx, szy], [sx, sy]]; // rows (z, 1), cols (x, y)
                                         // M = (WᵀW)⁻¹ WᵀQ (2x2): a = −M b
        let m = [
            [
                inv[0][0] * wq[0][0] + inv[0][1] * wq[1][0],
                inv[0][0] * wq[0][1] + inv[0][1] * wq[1][1],
            ],
            [
                inv[1][0] * wq[0][0] + inv[1][1] * wq[1][0],
                inv[1][0] * wq[0][1] + inv[1][1] * wq[1][1],
            ],
        ];
        let s00 = sxx - (wq[0][0] * m[0][0] + wq[1][0] * m[1][0]);
        let s01 = sxy - (wq[0][0] * m[0][1] + wq[1][0] * m[1][1]);
        let s11 = syy - (wq[0][1] * m[0][1] + wq[1][1] * m[1][1]);
        // smallest eigenvector of [[s00, s01], [s01, s11]]
        let tr = 0.5 * (s00 + s11);
        let disc = (0.25 * (s00 - s11).powi(2) + s01 * s01).sqrt();
        let lam = tr - disc;
        let (bx, by) = if s01.abs() > 1e-300 {
            (lam - s11, s01)
        } else if s00 <= s11 {
            (1.0, 0.0)
        } else {
            (0.0, 1.0)
        };
        let l = (bx * bx + by * by).sqrt();
        let (b, c) = (bx / l, by / l);
        let a = -(m[0][0] * b + m[0][1] * c);
        let d = -(m[1][0] * b + m[1][1] * c);
        (a, b, c, d)
    } else {
        // all points equidistant from their mean: a full circle about it
        let r2 = sz / nf;
        (1.0, 0.0, 0.0, -r2)
    };
    let norm2 = b0 * b0 + c0 * c0 - 4.0 * a0 * d0;
    if !(norm2 > 0.0 && norm2.is_finite()) {
        return None;
    }
    let k = norm2.sqrt();
    let (a1, b1, c1, d1) = (a0 / k, b0 / k, c0 / k, d0 / k);
    let mut q = [a1, d1, c1.atan2(b1)];
    let mut cur = cost(q, &pts)?;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..50 {
        iterations += 1;
        let mut jtj = [[0.0f64; 3]; 3];
        let mut jtr = [0.0f64; 3];
        for p in &pts {
            let (r, g) = residual(q, p[0], p[1], true)?;
            for i in 0..3 {
                jtr[i] += g[i] * r;
                for j in 0..3 {
                    jtj[i][j] += g[i] * g[j];
                }
            }
        }
        let mut improved = false;
        for _ in 0..20 {
            let mut m = jtj;
            for (i, row) in m.iter_mut().enumerate() {
                row[i] += lambda * jtj[i][i].max(1e-12);
            }
            let Some(step) = solve3(m, [-jtr[0], -jtr[1], -jtr[2]]) else {
                lambda *= 10.0;
                continue;
            };
            let trial = [q[0] + step[0], q[1] + step[1], q[2] + step[2]];
            match cost(trial, &pts) {
                Some(c) if c <= cur => {
                    let rel = (cur - c) / cur.max(1e-300);
                    q = trial;
                    cur = c;
                    lambda = (lambda * 0.1).max(1e-9);
                    improved = rel > 1e-12;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    // back to image coordinates: x' = (x − mx)/s
    let [a, d, th] = q;
    let e = (1.0 + 4.0 * a * d).sqrt();
    let (b, c) = (e * th.cos(), e * th.sin());
    // P'(x') scaled by s: A/s (x−m)² + B (x−m) + ... + D s
    let (ai, bi, ci) = (a / scale, b, c);
    let a_img = ai;
    let b_img = bi - 2.0 * ai * mx;
    let c_img = ci - 2.0 * ai * my;
    let d_img = ai * (mx * mx + my * my) - bi * mx - ci * my + d * scale;
    let rms = scale * (cur / nf).sqrt();
    let abcd = [a_img, b_img, c_img, d_img];
    (abcd.iter().all(|v| v.is_finite()) && rms.is_finite()).then_some(Fit {
        abcd,
        rms,
        iterations,
    })
}

/// Solves a 3 x 3 system by Cramer's rule; `None` when singular.
pub(crate) fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(&m);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *o = det3(&mk) / d;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_arcs_lines_and_big_arcs() {
        for &(r, span) in &[(400.0, 3.4), (5000.0, 0.27), (1e9, 1e-6)] {
            let pts: Vec<[f64; 2]> = (0..500)
                .map(|i| {
                    let t = -0.5 * span + span * i as f64 / 499.0;
                    [100.0 + r * t.sin(), 50.0 + r * (1.0 - t.cos())]
                })
                .collect();
            let f = fit(&pts).unwrap();
            let k = f.curvature_abs();
            assert!((k - 1.0 / r).abs() < 1e-6 / r + 1e-10, "r {r}: κ {k}");
            assert!(f.rms < 1e-6, "rms {}", f.rms);
        }
        let line: Vec<[f64; 2]> = (0..100).map(|i| [i as f64, 0.5 * i as f64]).collect();
        let f = fit(&line).unwrap();
        assert!(f.curvature_abs() < 1e-9 && f.rms < 1e-9);
    }
}
