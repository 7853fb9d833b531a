//! Writing frames: [`quantise`] an image to integer codes, [`encode`] the words as TIFF, PNG or
//! binary PGM ([`OutputFormat`]).
//!
//! Codes are `round(pixel · (2^bits − 1))`, clipped to the code range, in words of 8 bits
//! (`bits <= 8`) or 16 bits, as-is or MSB-aligned; the container's depth metadata
//! (`MaxSampleValue`, `maxval`) is written when the caller gives it.

use super::{Image, StoredFrame};
use crate::error::{Error, Result};

/// Output containers for [`encode`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// Baseline TIFF, 8- or 16-bit grey.
    Tiff,
    /// PNG, 8- or 16-bit grey.
    Png,
    /// Binary PGM (P5).
    Pgm,
}

impl std::str::FromStr for OutputFormat {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "tif" | "tiff" => Ok(OutputFormat::Tiff),
            "png" => Ok(OutputFormat::Png),
            "pgm" => Ok(OutputFormat::Pgm),
            _ => Err(Error::param(format!(
                "output format '{s}': expected tiff, png or pgm"
            ))),
        }
    }
}

impl OutputFormat {
    /// The file extension written (`tif`, `png`, `pgm`).
    pub fn extension(self) -> &'static str {
        match self {
            OutputFormat::Tiff => "tif",
            OutputFormat::Png => "png",
            OutputFormat::Pgm => "pgm",
        }
    }
}

/// Encodes stored words. `max_sample` is written as TIFF `MaxSampleValue` / PGM `maxval` when
/// given (PGM otherwise uses the word maximum); PNG gets no depth metadata.
pub fn encode(
    stored: &StoredFrame,
    format: OutputFormat,
    max_sample: Option<u16>,
) -> Result<Vec<u8>> {
    let (w, h) = (stored.width, stored.height);
    if stored.words.len() != w * h {
        return Err(Error::param("stored frame size does not match its data"));
    }
    let enc_err = |e: String| Error::Encode {
        what: format!("{} frame", format.extension()),
        reason: e,
    };
    let mut out = Vec::new();
    match format {
        OutputFormat::Tiff => {
            use tiff::encoder::{colortype, TiffEncoder};
            let mut cur = std::io::Cursor::new(&mut out);
            let mut enc = TiffEncoder::new(&mut cur).map_err(|e| enc_err(e.to_string()))?;
            let (w, h) = (w as u32, h as u32);
            if stored.word_bits == 8 {
                let data: Vec<u8> = stored.words.iter().map(|&v| v.min(255) as u8).collect();
                write_tiff::<colortype::Gray8, _>(&mut enc, w, h, &data, max_sample)
            } else {
                write_tiff::<colortype::Gray16, _>(&mut enc, w, h, &stored.words, max_sample)
            }
            .map_err(|e| enc_err(e.to_string()))?;
        }
        OutputFormat::Png => {
            use image::ImageEncoder;
            let enc = image::codecs::png::PngEncoder::new(&mut out);
            if stored.word_bits == 8 {
                let data: Vec<u8> = stored.words.iter().map(|&v| v.min(255) as u8).collect();
                enc.write_image(&data, w as u32, h as u32, image::ExtendedColorType::L8)
            } else {
                // `write_image` takes 16-bit samples in native byte order (it converts to big endian).
                let data: Vec<u8> = stored.words.iter().flat_map(|v| v.to_ne_bytes()).collect();
                enc.write_image(&data, w as u32, h as u32, image::ExtendedColorType::L16)
            }
            .map_err(|e| enc_err(e.to_string()))?;
        }
        OutputFormat::Pgm => {
            let maxval = max_sample.unwrap_or(if stored.word_bits == 8 { 255 } else { 65535 });
            out.extend_from_slice(format!("P5\n{w} {h}\n{maxval}\n").as_bytes());
            if maxval > 255 {
                out.extend(stored.words.iter().flat_map(|v| v.to_be_bytes()));
            } else {
                out.extend(stored.words.iter().map(|&v| v.min(255) as u8));
            }
        }
    }
    Ok(out)
}

/// Writes one grey image of colour type `C` (8- or 16-bit samples) into a TIFF, with the
/// `MaxSampleValue` tag when `max_sample` is given.
fn write_tiff<C, W>(
    enc: &mut tiff::encoder::TiffEncoder<W>,
    width: u32,
    height: u32,
    data: &[C::Inner],
    max_sample: Option<u16>,
) -> tiff::TiffResult<()>
where
    C: tiff::encoder::colortype::ColorType,
    W: std::io::Write + std::io::Seek,
    [C::Inner]: tiff::encoder::TiffValue,
{
    let mut im = enc.new_image::<C>(width, height)?;
    if let Some(m) = max_sample {
        im.encoder().write_tag(tiff::tags::Tag::MaxSampleValue, m)?;
    }
    im.write_data(data)
}

/// Quantises an image to `bits`-bit codes (`round(pixel · (2^bits − 1))`, clipped to the code
/// range) in storage words of 8 bits (`bits <= 8`) or 16 bits, optionally MSB-aligned.
pub fn quantise(image: &Image, bits: u8, msb_aligned: bool) -> Result<StoredFrame> {
    if !(1..=16).contains(&bits) {
        return Err(Error::param(format!("bit depth {bits}: expected 1..16")));
    }
    let word_bits = if bits <= 8 { 8 } else { 16 };
    let max = f64::from((1u32 << bits) - 1);
    let shift = if msb_aligned { word_bits - bits } else { 0 };
    let words = image
        .data()
        .iter()
        .map(|&p| ((f64::from(p) * max).round().clamp(0.0, max) as u16) << shift)
        .collect();
    Ok(StoredFrame {
        width: image.width(),
        height: image.height(),
        words,
        word_bits,
    })
}

/// `w x h` RGB bytes encoded as an 8-bit RGB PNG; `what` names the image in the error.
pub(crate) fn encode_rgb_png(w: usize, h: usize, rgb: &[u8], what: &str) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, w as u32, h as u32, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::Encode {
            what: what.to_string(),
            reason: e.to_string(),
        })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::{decode, DepthOverride, DepthSource};

    #[test]
    fn pnm_round_trip_is_exact_at_maxval_16383() {
        let img = Image::new(3, 2, vec![0.0, 0.25, 0.5, 0.75, 1.0, 0.1]).unwrap();
        let st = quantise(&img, 14, false).unwrap();
        let bytes = encode(&st, OutputFormat::Pgm, Some(16383)).unwrap();
        let f = decode("t.pgm", &bytes, DepthOverride::Auto).unwrap();
        assert_eq!(f.info.bit_depth, 14);
        assert_eq!(f.info.depth_source, DepthSource::Metadata);
        assert_eq!(quantise(&f.image, 14, false).unwrap(), st);
    }
}
