//! Random points of a speckle pattern that depend only on the seed and the plane, never on the
//! domain asked for.
//!
//! The reference plane is cut into fixed square tiles of [`TILE_PX`] px, tile `(i, j)` covering
//! `[i·T, (i+1)·T) x [j·T, (j+1)·T)`. Each tile draws from its own stream
//! `Rng::stream(seed ^ salt, key(i, j))`: a Poisson number of points of mean `density · T²`
//! (counted as exponential inter-arrival times, exact for any mean), each uniform over the tile,
//! then whatever per-point values the caller draws. A domain takes every tile it touches, so two
//! domains share the points of the tiles they share: the speckle seen in an image is the same
//! whatever deformation (and so whatever margin) it was generated for. Together the tiles are a
//! Poisson process of the given density over the plane, as the pattern model assumes.

use crate::error::{Error, Result};
use crate::rng::Rng;

/// Side of a tile of the reference plane (px).
pub(crate) const TILE_PX: f64 = 64.0;

/// The most points a domain may hold (about 5e7, several GB of blobs).
const MAX_POINTS: f64 = 5e7;

/// The stream key of tile (i, j).
fn key(i: i64, j: i64) -> u64 {
    (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
}

/// A Poisson draw of mean `lambda` (exponential inter-arrival times: `O(λ)` uniforms).
fn poisson(rng: &mut Rng, lambda: f64) -> usize {
    let (mut t, mut n) = (0.0, 0usize);
    loop {
        t -= (1.0 - rng.uniform()).ln();
        if t > lambda {
            return n;
        }
        n += 1;
    }
}

/// The points of every tile that `domain = [x0, y0, x1, y1]` touches, at `density` per px²,
/// tile by tile (rows of tiles top to bottom, left to right): `make(x, y, rng)` turns a point
/// and its tile's stream (for further draws) into an item. `what` names the items in errors.
pub(crate) fn tiled_points<T>(
    seed: u64,
    salt: u64,
    density: f64,
    domain: [f64; 4],
    what: &str,
    mut make: impl FnMut(f64, f64, &mut Rng) -> T,
) -> Result<Vec<T>> {
    let [x0, y0, x1, y1] = domain;
    if !(x1 > x0 && y1 > y0 && domain.iter().all(|v| v.is_finite())) {
        return Err(Error::param("speckle domain is empty"));
    }
    if !(density >= 0.0 && density.is_finite()) {
        return Err(Error::param(format!(
            "speckle: {density} {what} per px² is not a density"
        )));
    }
    let (i0, i1) = ((x0 / TILE_PX).floor(), (x1 / TILE_PX).floor());
    let (j0, j1) = ((y0 / TILE_PX).floor(), (y1 / TILE_PX).floor());
    let tiles = (i1 - i0 + 1.0) * (j1 - j0 + 1.0);
    let expected = density * TILE_PX * TILE_PX * tiles;
    if expected > MAX_POINTS || tiles > MAX_POINTS {
        return Err(Error::param(format!(
            "speckle: {expected:.0} {what} is too many (domain or density too large)"
        )));
    }
    let lambda = density * TILE_PX * TILE_PX;
    let mut out = Vec::with_capacity(expected as usize + 16);
    for j in j0 as i64..=j1 as i64 {
        for i in i0 as i64..=i1 as i64 {
            let mut rng = Rng::stream(seed ^ salt, key(i, j));
            let n = poisson(&mut rng, lambda);
            let (ox, oy) = (i as f64 * TILE_PX, j as f64 * TILE_PX);
            for _ in 0..n {
                let x = ox + TILE_PX * rng.uniform();
                let y = oy + TILE_PX * rng.uniform();
                out.push(make(x, y, &mut rng));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two overlapping domains hold exactly the same points in the tiles they share, and the
    /// count over many tiles is the Poisson mean within 4 standard deviations.
    #[test]
    fn points_depend_on_the_plane_not_on_the_domain() {
        let pts = |d: [f64; 4]| tiled_points(5, 0, 0.02, d, "points", |x, y, _| (x, y)).unwrap();
        let small = pts([0.0, 0.0, 100.0, 100.0]);
        let large = pts([-300.0, -200.0, 400.0, 350.0]);
        let inside = |p: &&(f64, f64)| (0.0..128.0).contains(&p.0) && (0.0..128.0).contains(&p.1);
        let a: Vec<_> = small.iter().filter(inside).collect();
        let b: Vec<_> = large.iter().filter(inside).collect();
        assert!(!a.is_empty());
        assert_eq!(a, b);
        let tiles = ((400.0f64 / 64.0).floor() - (-300.0f64 / 64.0).floor() + 1.0)
            * ((350.0f64 / 64.0).floor() - (-200.0f64 / 64.0).floor() + 1.0);
        let mean = 0.02 * 64.0 * 64.0 * tiles;
        assert!(
            (large.len() as f64 - mean).abs() < 4.0 * mean.sqrt(),
            "{} points, mean {mean}",
            large.len()
        );
        // another seed, other points
        let other = tiled_points(6, 0, 0.02, [0.0, 0.0, 100.0, 100.0], "points", |x, y, _| {
            (x, y)
        })
        .unwrap();
        assert_ne!(other, small);
    }
}
