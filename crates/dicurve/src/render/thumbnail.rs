//! Smaller copies of RGB pictures for the report: a box filter over `f x f` blocks,
//! `f = ⌈w / max_width⌉`, each output channel the truncated mean of its block (the last
//! `w mod f` columns and `h mod f` rows are dropped); `f = 1` returns the picture as it is.

use crate::error::Result;

/// `(w, h, rgb)` shrunk to at most `max_width` px wide.
pub(crate) fn shrink_rgb(
    w: usize,
    h: usize,
    rgb: &[u8],
    max_width: usize,
) -> (usize, usize, Vec<u8>) {
    let f = w.div_ceil(max_width.max(1)).max(1);
    if f == 1 {
        return (w, h, rgb.to_vec());
    }
    let (ow, oh) = (w / f, h / f);
    let mut out = vec![0u8; ow * oh * 3];
    let area = (f * f) as u32;
    // each output row: the block sums accumulated row by row of the source (in order of
    // memory), then divided
    let mut sums = vec![0u32; ow * 3];
    for (j, out_row) in out.chunks_exact_mut(ow * 3).enumerate() {
        sums.fill(0);
        for b in 0..f {
            let row = &rgb[(j * f + b) * w * 3..][..ow * f * 3];
            for (s, block) in sums.chunks_exact_mut(3).zip(row.chunks_exact(3 * f)) {
                for px in block.chunks_exact(3) {
                    s[0] += u32::from(px[0]);
                    s[1] += u32::from(px[1]);
                    s[2] += u32::from(px[2]);
                }
            }
        }
        for (o, &s) in out_row.iter_mut().zip(&sums) {
            *o = (s / area) as u8;
        }
    }
    (ow, oh, out)
}

/// [`shrink_rgb`] encoded as an 8-bit RGB PNG; `what` names the picture in the error.
pub fn shrink_png(w: usize, h: usize, rgb: &[u8], max_width: usize, what: &str) -> Result<Vec<u8>> {
    let (ow, oh, out) = shrink_rgb(w, h, rgb, max_width);
    crate::image::encode::encode_rgb_png(ow, oh, &out, what)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_means_and_sizes() {
        // a 6 x 3 picture at most 2 wide: f = 3, so 2 x 1
        let (w, h) = (6, 3);
        let rgb: Vec<u8> = (0..w * h).flat_map(|k| [k as u8, 0, 255]).collect();
        let (ow, oh, out) = shrink_rgb(w, h, &rgb, 2);
        assert_eq!((ow, oh), (2, 1));
        // first block: columns 0..3 of rows 0..3: values k = 0,1,2,6,7,8,12,13,14 -> mean 7
        assert_eq!(&out[..3], &[7, 0, 255]);
        assert_eq!(&out[3..], &[10, 0, 255]);
        // a larger picture with a ragged edge: every output value is the truncated mean of
        // its block, as defined
        let (w, h) = (47, 23);
        let rgb: Vec<u8> = (0..w * h * 3).map(|k| (k * 37 % 251) as u8).collect();
        let (ow, oh, out) = shrink_rgb(w, h, &rgb, 10);
        let f = 5;
        assert_eq!((ow, oh), (9, 4));
        for j in 0..oh {
            for i in 0..ow {
                for c in 0..3 {
                    let mut s = 0u32;
                    for b in 0..f {
                        for a in 0..f {
                            s += u32::from(rgb[((j * f + b) * w + i * f + a) * 3 + c]);
                        }
                    }
                    assert_eq!(out[(j * ow + i) * 3 + c], (s / 25) as u8, "{i} {j} {c}");
                }
            }
        }
        let (w, h) = (6, 3);
        let rgb: Vec<u8> = (0..w * h).flat_map(|k| [k as u8, 0, 255]).collect();
        let (ow, oh, same) = shrink_rgb(w, h, &rgb, 100);
        assert_eq!((ow, oh), (w, h));
        assert_eq!(same, rgb);
    }
}
