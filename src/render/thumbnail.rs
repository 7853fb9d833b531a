//! Smaller copies of RGB pictures for the report: a box filter over `f x f` blocks,
//! `f = ⌈w / max_width⌉`, each output channel the truncated mean of its block (the last
//! `w mod f` columns and `h mod f` rows are dropped); `f = 1` returns the picture as it is.

use crate::error::Result;

/// `(w, h, rgb)` shrunk to at most `max_width` px wide.
pub fn shrink_rgb(w: usize, h: usize, rgb: &[u8], max_width: usize) -> (usize, usize, Vec<u8>) {
    let f = w.div_ceil(max_width.max(1)).max(1);
    if f == 1 {
        return (w, h, rgb.to_vec());
    }
    let (ow, oh) = (w / f, h / f);
    let mut out = vec![0u8; ow * oh * 3];
    for j in 0..oh {
        for i in 0..ow {
            for c in 0..3 {
                let mut s = 0u32;
                for b in 0..f {
                    let row = ((j * f + b) * w + i * f) * 3 + c;
                    for a in 0..f {
                        s += u32::from(rgb[row + 3 * a]);
                    }
                }
                out[(j * ow + i) * 3 + c] = (s / (f * f) as u32) as u8;
            }
        }
    }
    (ow, oh, out)
}

/// [`shrink_rgb`] encoded as an 8-bit RGB PNG; `what` names the picture in the error.
pub fn shrink_png(w: usize, h: usize, rgb: &[u8], max_width: usize, what: &str) -> Result<Vec<u8>> {
    let (ow, oh, out) = shrink_rgb(w, h, rgb, max_width);
    crate::render::strainmap::encode_rgb_png(ow, oh, &out, what)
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
        let (ow, oh, same) = shrink_rgb(w, h, &rgb, 100);
        assert_eq!((ow, oh), (w, h));
        assert_eq!(same, rgb);
    }
}
