//! Frames and images: the [`Image`] every stage works on (`f32` fractions of full scale) and
//! what is known about a frame read from a file ([`Frame`], [`FrameInfo`], [`StoredFrame`]).
//!
//! A camera frame is stored as integer *words* (8 or 16 bits) that hold *codes* of the sensor's
//! real bit depth `b`, as-is or MSB-aligned ([`Storage`]). Every frame is normalised to
//! `pixel = code / (2^b − 1)` in `[0, 1]`; a pixel equal to `1.0` sits at the top code and is
//! *saturated*: later stages exclude it from subsets.
//!
//! Reading and bit-depth detection are in [`decode`](mod@decode), writing and quantisation in
//! [`encode`](mod@encode); [`inspect`] describes a frame, [`interp`] interpolates it, [`noise`]
//! estimates its noise and [`smooth`] pre-filters it.

pub mod decode;
pub mod encode;
pub mod inspect;
pub mod interp;
pub mod limits;
pub mod noise;
pub mod smooth;
pub mod speckle_size;

pub use decode::{codes, decode, normalise};
pub use encode::{encode, quantise, OutputFormat};

use crate::error::{Error, Result};
use serde::Serialize;

/// A grey image of `f32` pixels, row-major, `data[y * width + x]`; pixel (x, y) is centred at
/// coordinates (x, y). Values are fractions of full scale (0 = black, 1 = top code).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl Image {
    /// Wraps pixel data; fails if `data.len() != width * height` or a size is zero.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::param(format!(
                "image size {width} x {height} is empty"
            )));
        }
        if data.len() != width * height {
            return Err(Error::param(format!(
                "image of {width} x {height} needs {} pixels, got {}",
                width * height,
                data.len()
            )));
        }
        Ok(Image {
            width,
            height,
            data,
        })
    }

    /// A 0 x 0 image holding no buffer: the start of a buffer reused frame after frame
    /// ([`Image::reshape`]); every public constructor refuses an empty size.
    pub(crate) fn empty() -> Image {
        Image {
            width: 0,
            height: 0,
            data: Vec::new(),
        }
    }

    /// Makes the image `width x height` px, keeping its buffer (grown when needed); the pixels'
    /// values are then unspecified until written. For buffers reused frame after frame.
    pub(crate) fn reshape(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.data.resize(width * height, 0.0);
    }

    /// An image from a sensor's codes of `bit_depth` bits (1–16), row-major: each code divided
    /// by the top code `2^bit_depth − 1` (a camera SDK's buffer, a frame decoded elsewhere): the
    /// pixels a file of these codes decodes to.
    /// Fails on a size mismatch, a bit depth outside 1–16 or a code above the top code.
    ///
    /// ```
    /// let img = dicurve::Image::from_codes(2, 1, &[0, 16383], 14)?;
    /// assert_eq!(img.data(), &[0.0, 1.0]);
    /// # Ok::<(), dicurve::Error>(())
    /// ```
    pub fn from_codes(width: usize, height: usize, codes: &[u16], bit_depth: u8) -> Result<Self> {
        if !(1..=16).contains(&bit_depth) {
            return Err(Error::param(format!(
                "bit depth {bit_depth}: expected 1 to 16"
            )));
        }
        let top = (1u32 << bit_depth) - 1;
        if let Some((k, &c)) = codes.iter().enumerate().find(|(_, &c)| u32::from(c) > top) {
            return Err(Error::param(format!(
                "code {c} at pixel {k} is above the top code {top} of {bit_depth} bits"
            )));
        }
        // as the decoder normalises, so that the same codes give the same pixels
        let max = top as f32;
        let data = codes.iter().map(|&c| f32::from(c) / max).collect();
        Self::new(width, height, data)
    }

    /// The saturated pixels, row-major: those at full scale (`>= 1`), which the correlation
    /// leaves out of every subset.
    pub fn saturated(&self) -> Vec<bool> {
        self.data.iter().map(|&v| v >= 1.0).collect()
    }

    /// A constant image.
    pub fn filled(width: usize, height: usize, value: f32) -> Result<Self> {
        Self::new(width, height, vec![value; width * height])
    }

    /// Width (px).
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height (px).
    pub fn height(&self) -> usize {
        self.height
    }
    /// All pixels, row-major.
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    /// All pixels, row-major, to change in place (the size stays).
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }
    /// Pixel at integer position; `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<f32> {
        (x < self.width && y < self.height).then(|| self.data[y * self.width + x])
    }
    /// One row of pixels.
    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.width..(y + 1) * self.width]
    }
}

/// The file format a frame came in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Container {
    /// TIFF (classic or BigTIFF).
    Tiff,
    /// PNG.
    Png,
    /// Netpbm (PGM/PPM).
    Pnm,
    /// Windows bitmap.
    Bmp,
    /// JPEG.
    Jpeg,
    /// Words held in memory, no file ([`Frame::from_words`]).
    Memory,
}

impl Container {
    /// Recognises the container from the first bytes of a file.
    pub fn sniff(bytes: &[u8]) -> Option<Container> {
        match bytes {
            [b'I', b'I', 42, 0, ..] | [b'M', b'M', 0, 42, ..] => Some(Container::Tiff),
            [b'I', b'I', 43, 0, ..] | [b'M', b'M', 0, 43, ..] => Some(Container::Tiff),
            [0x89, b'P', b'N', b'G', ..] => Some(Container::Png),
            [b'B', b'M', ..] => Some(Container::Bmp),
            [0xFF, 0xD8, 0xFF, ..] => Some(Container::Jpeg),
            [b'P', b'1'..=b'7', ..] => Some(Container::Pnm),
            _ => None,
        }
    }
    /// The container's name as messages write it (`TIFF`, `PNG`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Container::Tiff => "TIFF",
            Container::Png => "PNG",
            Container::Pnm => "PNM",
            Container::Bmp => "BMP",
            Container::Jpeg => "JPEG",
            Container::Memory => "memory",
        }
    }
}

/// How codes sit in their storage words.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Storage {
    /// `word = code`.
    AsIs,
    /// `word = code << (word_bits − bit_depth)`.
    MsbAligned,
}

/// Where the bit depth came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum DepthSource {
    /// The user said so ([`DepthOverride`]).
    User,
    /// Container metadata (TIFF `MaxSampleValue`, PNG `sBIT`, PNM `maxval`).
    Metadata,
    /// The pixel values: their common trailing zero bits, a clump of saturated pixels at
    /// `2^b − 1` for b = 8, 10, 12, or none above 16383.
    Values,
    /// Nothing better: the storage word size.
    WordSize,
}

impl DepthSource {
    /// Where the bit depth came from, in words for a user (`info`).
    pub fn describe(self) -> &'static str {
        match self {
            DepthSource::User => "--bit-depth",
            DepthSource::Metadata => "file metadata",
            DepthSource::Values => "pixel values",
            DepthSource::WordSize => "word size",
        }
    }
}

/// A user's statement about the bit depth, overriding detection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthOverride {
    /// Detect (the default).
    #[default]
    Auto,
    /// `bits`-bit codes stored as-is.
    AsIs(u8),
    /// `bits`-bit codes stored MSB-aligned.
    MsbAligned(u8),
}

impl std::str::FromStr for DepthOverride {
    type Err = Error;
    /// Parses `auto`, `14` (as-is) or `14msb`.
    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim().to_ascii_lowercase();
        if s == "auto" {
            return Ok(DepthOverride::Auto);
        }
        let (num, msb) = match s.strip_suffix("msb") {
            Some(n) => (n, true),
            None => (s.as_str(), false),
        };
        let bits: u8 = num
            .parse()
            .ok()
            .filter(|b| (1..=16).contains(b))
            .ok_or_else(|| {
                Error::param(format!(
                    "bit depth '{s}': expected auto, 1..16, or e.g. 14msb"
                ))
            })?;
        Ok(if msb {
            DepthOverride::MsbAligned(bits)
        } else {
            DepthOverride::AsIs(bits)
        })
    }
}

/// What is stored in a file, before interpretation: the words as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StoredFrame {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Row-major storage words (8-bit words are held in `u16` too).
    pub words: Vec<u16>,
    /// 8 or 16.
    pub word_bits: u8,
}

/// Facts about a decoded frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameInfo {
    /// The file format.
    pub container: Container,
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Bits of a storage word: 8 or 16.
    pub word_bits: u8,
    /// Bits of the sensor's codes (detected or given).
    pub bit_depth: u8,
    /// How the codes sit in the words.
    pub storage: Storage,
    /// Where the bit depth came from.
    pub depth_source: DepthSource,
    /// Highest code of the detected bit depth, `2^bit_depth − 1`.
    pub max_code: u32,
    /// Whether a colour frame was converted to grey.
    pub colour_converted: bool,
    /// What detection noticed, for the user (e.g. how the bit depth was decided).
    pub notes: Vec<String>,
}

/// A decoded, normalised frame with its facts.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The normalised pixels.
    pub image: Image,
    /// What is known about the frame.
    pub info: FrameInfo,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Codes handed over in memory give the pixels a 14-bit TIFF of the same codes decodes to,
    /// and codes that do not fit the bit depth, or a bit depth out of range, are refused.
    #[test]
    fn codes_in_memory_equal_the_decoded_file() {
        let (w, h) = (37, 23);
        let img = Image::new(
            w,
            h,
            (0..w * h)
                .map(|k| ((k * 7919) % 1009) as f32 / 1008.0)
                .collect(),
        )
        .unwrap();
        let stored = quantise(&img, 14, false).unwrap();
        let tiff = encode(&stored, OutputFormat::Tiff, Some(16383)).unwrap();
        let file = decode("codes.tif", &tiff, DepthOverride::Auto).unwrap();
        assert_eq!(file.info.bit_depth, 14);
        let memory = Image::from_codes(w, h, &stored.words, 14).unwrap();
        assert_eq!(memory, file.image);
        assert!(Image::from_codes(w, h, &stored.words, 12)
            .unwrap_err()
            .to_string()
            .contains("above the top code 4095"));
        assert!(Image::from_codes(2, 1, &[0, 1], 0).is_err());
        assert!(Image::from_codes(2, 1, &[0, 1], 17).is_err());
        assert!(Image::from_codes(3, 1, &[0, 1], 8).is_err());
    }
}
