//! `chain.bin`: a front frame's accumulated field, full precision, for the next frame of an
//! incremental or auto sequence ([`crate::correlate::tracking`]) to start from.
//!
//! Layout: the magic `DCCHAIN1`, then x0, y0, step, nx, ny (u64 LE), then per point in grid
//! order: the status code (u8), the subset side (u16 LE), then u, u_x, u_y, v, v_x, v_y, ZNCC,
//! σ_u, σ_v (f64 LE). Written only when the capture's reference mode is not `fixed`.

use crate::field::{Field, Grid, Point, Status, Warp};

const MAGIC: &[u8; 8] = b"DCCHAIN1";
const PER_POINT: usize = 1 + 2 + 9 * 8;

/// The bytes of `f`.
pub(super) fn chain_bytes(f: &Field) -> Vec<u8> {
    let g = f.grid;
    let mut b = Vec::with_capacity(48 + PER_POINT * f.points.len());
    b.extend_from_slice(MAGIC);
    for v in [g.x0, g.y0, g.step, g.nx, g.ny] {
        b.extend((v as u64).to_le_bytes());
    }
    for p in &f.points {
        b.push(p.status.code());
        b.extend(p.subset_px.to_le_bytes());
        let w = p.warp;
        for v in [
            w.u, w.ux, w.uy, w.v, w.vx, w.vy, p.zncc, p.sigma_u, p.sigma_v,
        ] {
            b.extend(v.to_le_bytes());
        }
    }
    b
}

/// The field of `chain.bin` bytes; `None` when they are not one.
pub(super) fn load_chain(b: &[u8]) -> Option<Field> {
    if b.len() < 48 || &b[..8] != MAGIC {
        return None;
    }
    let u64_at = |k: usize| -> Option<usize> {
        Some(u64::from_le_bytes(b.get(k..k + 8)?.try_into().ok()?) as usize)
    };
    let grid = Grid {
        x0: u64_at(8)?,
        y0: u64_at(16)?,
        step: u64_at(24)?,
        nx: u64_at(32)?,
        ny: u64_at(40)?,
    };
    let n = grid.nx.checked_mul(grid.ny)?;
    if b.len() != 48 + PER_POINT * n {
        return None;
    }
    let f64_at = |k: usize| f64::from_le_bytes(b[k..k + 8].try_into().unwrap_or([0; 8]));
    let mut points = Vec::with_capacity(n);
    for i in 0..n {
        let o = 48 + PER_POINT * i;
        let status = *Status::ALL.get(b[o] as usize)?;
        let subset_px = u16::from_le_bytes([b[o + 1], b[o + 2]]);
        let v: Vec<f64> = (0..9).map(|j| f64_at(o + 3 + 8 * j)).collect();
        points.push(Point {
            warp: Warp {
                u: v[0],
                ux: v[1],
                uy: v[2],
                v: v[3],
                vx: v[4],
                vy: v[5],
            },
            zncc: v[6],
            iterations: 0,
            status,
            sigma_u: v[7],
            sigma_v: v[8],
            subset_px,
        });
    }
    Some(Field { grid, points })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let grid = Grid {
            x0: 3,
            y0: 4,
            step: 5,
            nx: 3,
            ny: 2,
        };
        let mut points = vec![
            Point {
                sigma_u: 0.01,
                sigma_v: 0.02,
                subset_px: 15,
                ..Point::from_warp(Warp {
                    u: 1.25,
                    ux: 0.1,
                    uy: -0.2,
                    v: -3.5,
                    vx: 0.3,
                    vy: 0.4,
                })
            };
            6
        ];
        points[4] = Point::invalid(Status::Diverged);
        let f = Field { grid, points };
        let b = chain_bytes(&f);
        let back = load_chain(&b).unwrap();
        assert_eq!(back.grid, f.grid);
        for (a, c) in back.points.iter().zip(&f.points) {
            assert_eq!(a.status, c.status);
            assert_eq!(a.warp.u.to_bits(), c.warp.u.to_bits());
            assert_eq!(a.warp.vy.to_bits(), c.warp.vy.to_bits());
            assert_eq!(a.sigma_v.to_bits(), c.sigma_v.to_bits());
            assert_eq!(a.subset_px, c.subset_px);
        }
        assert!(load_chain(&b[..b.len() - 1]).is_none());
        assert!(load_chain(b"DCGUESS1").is_none());
    }
}
