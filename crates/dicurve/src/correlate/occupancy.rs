//! How many pixels of a rectangle of a per-pixel map are set, in constant time.
//!
//! Summed-area table `S(x, y) = #{set pixels (i, j) : i < x, j < y}` of size (w + 1) x (h + 1);
//! the count in `[x0, x1] x [y0, y1]` (inclusive) is
//! `S(x1+1, y1+1) − S(x0, y1+1) − S(x1+1, y0) + S(x0, y0)`. Used to skip the per-pixel scans of
//! the exclusion maps for subsets that meet no excluded pixel (the common case).

use rayon::prelude::*;

/// The summed-area table of the non-zero entries of a `w` x `h` map.
#[derive(Clone, Debug)]
pub struct Occupancy {
    w: usize,
    h: usize,
    sums: Vec<u32>,
}

impl Occupancy {
    /// The table of `map` (row-major, `w x h`; an entry counts when it is not 0).
    pub fn new(map: &[u8], w: usize, h: usize) -> Occupancy {
        Occupancy::of(map, w, h, |v| v != 0)
    }

    /// The table of the entries of `map` (row-major, `w x h`) for which `set` holds.
    pub fn of(map: &[u8], w: usize, h: usize, set: impl Fn(u8) -> bool + Sync) -> Occupancy {
        let mut o = Occupancy {
            w,
            h,
            sums: Vec::new(),
        };
        o.refill_of(map, w, h, set);
        o
    }

    /// [`Occupancy::of`] in place, reusing the table's buffer (a sequence's frames).
    pub fn refill_of(&mut self, map: &[u8], w: usize, h: usize, set: impl Fn(u8) -> bool + Sync) {
        let stride = w + 1;
        // per-row prefix counts in parallel, then the column accumulation row by row
        let mut sums = std::mem::take(&mut self.sums);
        sums.clear();
        sums.resize(stride * (h + 1), 0);
        sums[stride..]
            .par_chunks_mut(stride)
            .zip(map.par_chunks(w.max(1)))
            .for_each(|(out, row)| {
                let mut acc = 0u32;
                for (o, &v) in out[1..].iter_mut().zip(row) {
                    acc += u32::from(set(v));
                    *o = acc;
                }
            });
        for y in 1..=h {
            let (above, rest) = sums.split_at_mut(y * stride);
            let prev = &above[(y - 1) * stride..];
            for (o, &p) in rest[..stride].iter_mut().zip(prev) {
                *o += p;
            }
        }
        *self = Occupancy { w, h, sums };
    }

    /// True when some pixel of `[x0, x1] x [y0, y1]` (inclusive, clipped to the map) is set.
    pub fn any(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> bool {
        self.count(x0, y0, x1, y1) > 0
    }

    /// The number of set pixels of `[x0, x1] x [y0, y1]` (inclusive, clipped to the map).
    pub fn count(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> usize {
        let cx = |x: i64| x.clamp(0, self.w as i64) as usize;
        let cy = |y: i64| y.clamp(0, self.h as i64) as usize;
        let (a, b) = (cx(x0), cx(x1 + 1));
        let (c, d) = (cy(y0), cy(y1 + 1));
        if a >= b || c >= d {
            return 0;
        }
        let s = |x: usize, y: usize| self.sums[y * (self.w + 1) + x];
        (s(b, d) + s(a, c) - s(a, d) - s(b, c)) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangles_see_exactly_their_pixels() {
        let (w, h) = (13, 9);
        let mut m = vec![0u8; w * h];
        m[4 * w + 7] = 3;
        let o = Occupancy::new(&m, w, h);
        assert!(o.any(7, 4, 7, 4));
        assert!(o.any(0, 0, 12, 8));
        assert!(o.any(-5, -5, 7, 4));
        assert!(!o.any(8, 0, 20, 20));
        assert!(!o.any(0, 5, 12, 8));
        assert!(!o.any(0, 0, 6, 8));
        assert!(!o.any(9, 9, 3, 3));
    }

    #[test]
    fn counts_match_a_scan_of_the_rectangle() {
        let (w, h) = (31, 17);
        let mut rng = crate::rng::Rng::new(5);
        let m: Vec<u8> = (0..w * h).map(|_| (rng.uniform() * 4.0) as u8).collect();
        let o = Occupancy::of(&m, w, h, |v| v >= 2);
        for (x0, y0, x1, y1) in [
            (0, 0, 30, 16),
            (-3, 2, 7, 40),
            (5, 5, 5, 5),
            (10, 3, 22, 11),
        ] {
            let want = (y0.max(0)..=y1.min(h as i64 - 1))
                .flat_map(|y| (x0.max(0)..=x1.min(w as i64 - 1)).map(move |x| (x, y)))
                .filter(|&(x, y)| m[y as usize * w + x as usize] >= 2)
                .count();
            assert_eq!(o.count(x0, y0, x1, y1), want, "({x0}, {y0}) – ({x1}, {y1})");
        }
    }
}
