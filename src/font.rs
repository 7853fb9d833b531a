//! A tiny built-in 5 x 7 bitmap font for labels on PNG outputs (no system fonts are needed).
//!
//! It covers exactly what the plots write: digits, `. - + % ( )`, space, `e E X Y m`. Unknown
//! characters are drawn as a hollow box so they are visible rather than silently dropped.

/// Glyph rows (7), 5 bits each, most significant of the 5 bits on the left.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        'e' => [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'm' => [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11],
        ' ' => [0; 7],
        _ => [0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F],
    }
}

/// Width in px of `text` drawn at integer `scale` (6 px advance per character at scale 1).
pub fn text_width(text: &str, scale: usize) -> usize {
    (text.chars().count() * 6).saturating_sub(1) * scale
}

/// Height in px of a line at `scale`.
pub fn text_height(scale: usize) -> usize {
    7 * scale
}

/// Draws `text` with its top-left corner at `(x, y)` into an RGB buffer of `width x height`,
/// clipped to the buffer.
pub fn draw_text(
    rgb: &mut [u8],
    width: usize,
    height: usize,
    (x, y): (usize, usize),
    text: &str,
    scale: usize,
    colour: [u8; 3],
) {
    for (n, c) in text.chars().enumerate() {
        let g = glyph(c);
        let ox = x + n * 6 * scale;
        for (r, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) == 0 {
                    continue;
                }
                for sy in 0..scale {
                    for sx in 0..scale {
                        let (px, py) = (ox + col * scale + sx, y + r * scale + sy);
                        if px < width && py < height {
                            let k = 3 * (py * width + px);
                            rgb[k..k + 3].copy_from_slice(&colour);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_are_distinct_and_drawn_where_asked() {
        let all: Vec<[u8; 7]> = "0123456789.-+%()eEXYm".chars().map(glyph).collect();
        for a in 0..all.len() {
            for b in a + 1..all.len() {
                assert_ne!(all[a], all[b]);
            }
        }
        let (w, h) = (20, 10);
        let mut rgb = vec![0u8; 3 * w * h];
        draw_text(&mut rgb, w, h, (2, 1), "1", 1, [255, 255, 255]);
        // '1' has its stem in column 2 of the glyph: pixel (4, 2) lit, (2, 2) not
        assert_eq!(rgb[3 * (2 * w + 4)], 255);
        assert_eq!(rgb[3 * (2 * w + 2)], 0);
        assert_eq!(text_width("12", 2), 22);
    }
}
