//! Frame decoding, bit-depth detection and normalisation.
//!
//! 14-bit cameras write their codes either as-is (`word = code`, max 16383) or MSB-aligned
//! (`word = code << 2`). dicurve finds the bit depth `b` and the storage, and normalises every
//! frame to `f32` fractions of full scale, `pixel = code / (2^b − 1)` in `[0, 1]`, so that both
//! storages of the same data give bit-identical images.
//!
//! Bit depth, in order of precedence: a user override; container metadata (TIFF `MaxSampleValue`
//! below the word maximum or a packed `BitsPerSample`, PNG `sBIT`, PNM `maxval`); otherwise the
//! values of 16-bit words: if every word is a multiple of 4 (of 16) the data is 14-bit (12-bit)
//! MSB-aligned; else if no word exceeds 16383 it is 14-bit as-is; else 16-bit. 8-bit words are
//! 8-bit data. Colour frames are converted to grey with Rec. 709 luma weights (a note says so).
//!
//! Decoding works on bytes; opening files is the caller's business (see [`crate::io`]).

use super::limits::{check_size, max_alloc_bytes};
use super::{Container, DepthOverride, DepthSource, Frame, FrameInfo, Image, Storage, StoredFrame};
use crate::error::{Error, Result};

/// What the container said about the bit depth.
#[derive(Clone, Copy, Debug, Default)]
struct ContainerHint {
    /// Significant bits claimed by metadata.
    bits: Option<u8>,
    /// Metadata says how codes are aligned (PNM maxval: as-is).
    storage: Option<Storage>,
    /// The number of pages (images) of a TIFF, when more than one: the first is read.
    pages: Option<usize>,
}

impl Frame {
    /// Decodes a frame file's bytes held in memory (`name` only names it in errors), its bit
    /// depth detected ([`decode`] with [`DepthOverride::Auto`]).
    pub fn from_bytes(name: &str, bytes: &[u8]) -> Result<Frame> {
        decode(name, bytes, DepthOverride::Auto)
    }
}

impl Frame {
    /// A frame of storage words held in memory (a camera's buffer, an array): `word_bits` 8 or
    /// 16, row-major `width x height` words, the bit depth and storage decided as for a file's
    /// words without metadata (`depth` overriding them, as for [`decode`]) and normalised the
    /// same way, so that a file of these words without metadata gives the same frame.
    pub fn from_words(
        width: usize,
        height: usize,
        words: Vec<u16>,
        word_bits: u8,
        depth: DepthOverride,
    ) -> Result<Frame> {
        check_size("array", width as u64, height as u64)?;
        if width.checked_mul(height) != Some(words.len()) || width == 0 || height == 0 {
            return Err(Error::param(format!(
                "{} words for a {width} x {height} px frame: expected {}",
                words.len(),
                width.saturating_mul(height)
            )));
        }
        if word_bits != 8 && word_bits != 16 {
            return Err(Error::param(format!(
                "{word_bits}-bit words: expected 8 or 16"
            )));
        }
        if word_bits == 8 {
            if let Some(w) = words.iter().find(|&&w| w > 255) {
                return Err(Error::param(format!("word {w} in 8-bit words")));
            }
        }
        let stored = StoredFrame {
            width,
            height,
            words,
            word_bits,
        };
        let info = interpret(&stored, Container::Memory, ContainerHint::default(), depth)?;
        let image = normalise(&stored, &info);
        Ok(Frame { image, info })
    }
}

impl Frame {
    /// A frame of pixels already normalised to fractions of full scale (`0..=1`, row-major), as
    /// an array of floats holds them: no codes and so no bit depth (`bit_depth` and `max_code`
    /// 0, a note says so); a value outside `0..=1` or not finite is an error naming the pixel.
    pub fn from_pixels(width: usize, height: usize, data: Vec<f32>) -> Result<Frame> {
        check_size("array", width as u64, height as u64)?;
        if let Some((k, v)) = data
            .iter()
            .enumerate()
            .find(|(_, v)| !(0.0..=1.0).contains(*v))
        {
            return Err(Error::param(format!(
                "pixel {v} at x = {}, y = {}: expected a fraction of full scale in 0..1",
                k % width.max(1),
                k / width.max(1)
            )));
        }
        let image = Image::new(width, height, data)?;
        let info = FrameInfo {
            container: Container::Memory,
            width,
            height,
            word_bits: 32,
            bit_depth: 0,
            storage: Storage::AsIs,
            depth_source: DepthSource::User,
            max_code: 0,
            colour_converted: false,
            notes: vec!["pixels given as fractions of full scale (floats): no bit depth".into()],
        };
        Ok(Frame { image, info })
    }
}

/// Decodes a frame from bytes. `name` is used in error messages (usually the file path).
pub fn decode(name: &str, bytes: &[u8], depth: DepthOverride) -> Result<Frame> {
    let (stored, container, hint, colour) = decode_stored(name, bytes)?;
    let pages = hint.pages;
    let mut info = interpret(&stored, container, hint, depth)?;
    if let Some(n) = pages {
        info.notes.push(format!(
            "multipage TIFF ({n} pages): the first page is read, the others are ignored"
        ));
    }
    info.colour_converted = colour;
    if colour {
        info.notes
            .push("colour frame converted to grey (Rec. 709 luma)".to_string());
    }
    let image = normalise(&stored, &info);
    Ok(Frame { image, info })
}

/// Normalises stored words to an [`Image`] according to `info` (shift, then divide by max code).
pub fn normalise(stored: &StoredFrame, info: &FrameInfo) -> Image {
    let shift = match info.storage {
        Storage::AsIs => 0,
        Storage::MsbAligned => u32::from(info.word_bits - info.bit_depth),
    };
    let max = info.max_code as f32;
    let data: Vec<f32> = stored
        .words
        .iter()
        .map(|&w| (u32::from(w) >> shift) as f32 / max)
        .collect();
    Image {
        width: stored.width,
        height: stored.height,
        data,
    }
}

/// Codes (after removing any MSB alignment) of a stored frame.
pub fn codes(stored: &StoredFrame, info: &FrameInfo) -> Vec<u16> {
    let shift = match info.storage {
        Storage::AsIs => 0,
        Storage::MsbAligned => info.word_bits - info.bit_depth,
    };
    stored.words.iter().map(|&w| w >> shift).collect()
}

/// Decides bit depth and storage of stored words.
fn interpret(
    stored: &StoredFrame,
    container: Container,
    hint: ContainerHint,
    depth: DepthOverride,
) -> Result<FrameInfo> {
    let wb = stored.word_bits;
    let (mut or_all, mut max) = (0u16, 0u16);
    for &w in &stored.words {
        or_all |= w;
        max = max.max(w);
    }
    let mut notes = Vec::new();
    let (bits, storage, source) = match depth {
        DepthOverride::AsIs(b) | DepthOverride::MsbAligned(b) => {
            if b > wb {
                return Err(Error::param(format!(
                    "bit depth {b} exceeds the {wb}-bit storage words of this frame"
                )));
            }
            let storage = if matches!(depth, DepthOverride::AsIs(_)) {
                Storage::AsIs
            } else {
                Storage::MsbAligned
            };
            if storage == Storage::AsIs && b < 16 && u32::from(max) >= (1u32 << b) {
                return Err(Error::param(format!(
                    "bit depth {b} (as-is) given, but the frame holds the value {max}"
                )));
            }
            (b, storage, DepthSource::User)
        }
        DepthOverride::Auto => detect(wb, or_all, max, &stored.words, hint, &mut notes),
    };
    let max_code = (1u32 << bits) - 1;
    Ok(FrameInfo {
        container,
        width: stored.width,
        height: stored.height,
        word_bits: wb,
        bit_depth: bits,
        storage: if bits == wb { Storage::AsIs } else { storage },
        depth_source: source,
        max_code,
        colour_converted: false,
        notes,
    })
}

/// Smallest number of pixels at the top code of a clump ([`saturation_clump`]).
const CLUMP_MIN: usize = 16;
/// How many times the mean count of the [`CLUMP_SPAN`] codes below it the top code must hold.
const CLUMP_RATIO: usize = 8;
/// Codes below the maximum that a clump is compared with.
const CLUMP_SPAN: u16 = 16;

/// The bit depth `b` (8, 10 or 12) of a frame stored as-is whose maximum is exactly `2^b − 1`
/// with a clump of pixels there: at least [`CLUMP_MIN`] of them, and at least [`CLUMP_RATIO`]
/// times the mean count of the [`CLUMP_SPAN`] codes below. That is what a camera of that depth
/// shows where it saturates; a deeper frame whose maximum merely happens to be `2^b − 1` has
/// about as many pixels there as at the codes below it. Returns `(b, pixels at the top code)`.
fn saturation_clump(words: &[u16], max: u16) -> Option<(u8, usize)> {
    let b = [8u8, 10, 12]
        .into_iter()
        .find(|&b| u32::from(max) == (1u32 << b) - 1)?;
    let (mut at, mut below) = (0usize, 0usize);
    for &w in words {
        if w == max {
            at += 1;
        } else if w >= max - CLUMP_SPAN {
            below += 1;
        }
    }
    (at >= CLUMP_MIN && at * usize::from(CLUMP_SPAN) >= CLUMP_RATIO * below).then_some((b, at))
}

fn detect(
    wb: u8,
    or_all: u16,
    max: u16,
    words: &[u16],
    hint: ContainerHint,
    notes: &mut Vec<String>,
) -> (u8, Storage, DepthSource) {
    if let Some(b) = hint.bits.filter(|&b| b < wb && b >= 1) {
        let shift = wb - b;
        let fits_as_is = u32::from(max) < (1u32 << b);
        let aligned = or_all.trailing_zeros() >= u32::from(shift);
        match hint.storage {
            Some(Storage::AsIs) if fits_as_is => {
                return (b, Storage::AsIs, DepthSource::Metadata)
            }
            Some(Storage::MsbAligned) if aligned => {
                return (b, Storage::MsbAligned, DepthSource::Metadata)
            }
            None if fits_as_is => return (b, Storage::AsIs, DepthSource::Metadata),
            None if aligned => return (b, Storage::MsbAligned, DepthSource::Metadata),
            _ => notes.push(format!(
                "metadata claims {b}-bit data but the values do not fit; depth taken from the values"
            )),
        }
    }
    if wb == 8 {
        return (8, Storage::AsIs, DepthSource::WordSize);
    }
    if or_all == 0 {
        notes.push("all pixels are zero: bit depth cannot be detected, 16 assumed".to_string());
        return (16, Storage::AsIs, DepthSource::WordSize);
    }
    let tz = or_all.trailing_zeros();
    if tz >= 2 {
        // Round the alignment down to an even bit depth (14, 12, 10, 8).
        let shift = (tz.min(8) & !1) as u8;
        let bits = 16 - shift;
        notes.push(format!(
            "every value is a multiple of {}: {bits}-bit data, MSB-aligned",
            1u32 << shift
        ));
        return (bits, Storage::MsbAligned, DepthSource::Values);
    }
    if let Some((b, at)) = saturation_clump(words, max) {
        notes.push(format!(
            "maximum {max} = 2^{b} - 1 held by {at} pixels ({:.2} %), far more than the codes just \
             below it: {b}-bit data stored as-is, saturated at {max}; pass --bit-depth to override",
            100.0 * at as f64 / words.len().max(1) as f64
        ));
        return (b, Storage::AsIs, DepthSource::Values);
    }
    if max <= 16383 {
        notes.push(format!(
            "no value above 16383 (max {max}): 14-bit data stored as-is; pass --bit-depth 16 if this camera is 16-bit"
        ));
        return (14, Storage::AsIs, DepthSource::Values);
    }
    (16, Storage::AsIs, DepthSource::WordSize)
}

/// Decodes the container into stored words, plus metadata hints and whether it was colour.
fn decode_stored(
    name: &str,
    bytes: &[u8],
) -> Result<(StoredFrame, Container, ContainerHint, bool)> {
    if bytes.is_empty() {
        return Err(Error::decode(name, "the file is empty (0 bytes)"));
    }
    let container = Container::sniff(bytes).ok_or_else(|| {
        Error::decode(
            name,
            "unrecognised file signature (expected TIFF, PNG, PGM/PPM, BMP or JPEG)",
        )
    })?;
    match container {
        Container::Tiff => decode_tiff(name, bytes),
        Container::Pnm => decode_pnm(name, bytes),
        Container::Png => {
            let hint = ContainerHint {
                bits: png_sbit(bytes),
                storage: None,
                pages: None,
            };
            let (s, colour) = decode_with_image_crate(name, bytes, image::ImageFormat::Png)?;
            Ok((s, container, hint, colour))
        }
        Container::Memory => Err(Error::unsupported(name, "not a file format")),
        Container::Bmp | Container::Jpeg => {
            let fmt = if container == Container::Bmp {
                image::ImageFormat::Bmp
            } else {
                image::ImageFormat::Jpeg
            };
            let (s, colour) = decode_with_image_crate(name, bytes, fmt)?;
            Ok((s, container, ContainerHint::default(), colour))
        }
    }
}

/// Rec. 709 luma of an RGB triple (any word size), rounded to the nearest word.
fn luma(r: u16, g: u16, b: u16) -> u16 {
    (0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b)).round() as u16
}

fn decode_with_image_crate(
    name: &str,
    bytes: &[u8],
    fmt: image::ImageFormat,
) -> Result<(StoredFrame, bool)> {
    use image::DynamicImage as D;
    // the size from the header, before any pixel is decoded
    let (hw, hh) = image::ImageReader::with_format(std::io::Cursor::new(bytes), fmt)
        .into_dimensions()
        .map_err(|e| Error::decode(name, image_error_reason(&e)))?;
    check_size(name, u64::from(hw), u64::from(hh))?;
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), fmt);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(max_alloc_bytes());
    reader.limits(limits);
    let img = reader
        .decode()
        .map_err(|e| Error::decode(name, image_error_reason(&e)))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (words, word_bits, colour): (Vec<u16>, u8, bool) = match img {
        D::ImageLuma8(b) => (b.into_raw().into_iter().map(u16::from).collect(), 8, false),
        D::ImageLumaA8(b) => (b.pixels().map(|p| u16::from(p.0[0])).collect(), 8, false),
        D::ImageLuma16(b) => (b.into_raw(), 16, false),
        D::ImageLumaA16(b) => (b.pixels().map(|p| p.0[0]).collect(), 16, false),
        D::ImageRgb8(b) => (
            b.pixels()
                .map(|p| luma(p.0[0].into(), p.0[1].into(), p.0[2].into()))
                .collect(),
            8,
            true,
        ),
        D::ImageRgba8(b) => (
            b.pixels()
                .map(|p| luma(p.0[0].into(), p.0[1].into(), p.0[2].into()))
                .collect(),
            8,
            true,
        ),
        D::ImageRgb16(b) => (
            b.pixels().map(|p| luma(p.0[0], p.0[1], p.0[2])).collect(),
            16,
            true,
        ),
        D::ImageRgba16(b) => (
            b.pixels().map(|p| luma(p.0[0], p.0[1], p.0[2])).collect(),
            16,
            true,
        ),
        _ => {
            return Err(Error::unsupported(
                name,
                "floating-point samples (dicurve reads 8- and 16-bit integer frames)",
            ))
        }
    };
    Ok((
        StoredFrame {
            width: w,
            height: h,
            words,
            word_bits,
        },
        colour,
    ))
}

fn image_error_reason(e: &image::ImageError) -> String {
    use image::ImageError as E;
    match e {
        E::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            "the file is truncated".to_string()
        }
        E::Decoding(d) => format!("corrupt or truncated data ({d})"),
        other => other.to_string(),
    }
}

/// PNG `sBIT` chunk for a grey image: the number of significant bits.
fn png_sbit(bytes: &[u8]) -> Option<u8> {
    let mut pos = 8;
    while pos + 8 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[pos..pos + 4].try_into().ok()?) as usize;
        let kind = &bytes[pos + 4..pos + 8];
        if kind == b"IDAT" || kind == b"IEND" {
            return None;
        }
        if kind == b"sBIT" && len >= 1 && pos + 9 <= bytes.len() {
            return Some(bytes[pos + 8]);
        }
        pos = pos.checked_add(12)?.checked_add(len)?;
    }
    None
}

fn tiff_err(name: &str, e: tiff::TiffError) -> Error {
    use tiff::TiffError as T;
    match e {
        T::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::decode(name, "the file is truncated")
        }
        T::UnsupportedError(u) => Error::unsupported(name, u.to_string()),
        T::FormatError(f) => Error::decode(name, format!("corrupt TIFF ({f})")),
        other => Error::decode(name, other.to_string()),
    }
}

fn decode_tiff(name: &str, bytes: &[u8]) -> Result<(StoredFrame, Container, ContainerHint, bool)> {
    use tiff::decoder::{Decoder, DecodingResult};
    use tiff::tags::Tag;
    use tiff::ColorType;
    let mut limits = tiff::decoder::Limits::default();
    limits.decoding_buffer_size = usize::try_from(max_alloc_bytes()).unwrap_or(usize::MAX);
    let mut dec = Decoder::new(std::io::Cursor::new(bytes))
        .map_err(|e| tiff_err(name, e))?
        .with_limits(limits);
    let (w, h) = dec.dimensions().map_err(|e| tiff_err(name, e))?;
    check_size(name, u64::from(w), u64::from(h))?;
    let (w, h) = (w as usize, h as usize);
    let ct = dec.colortype().map_err(|e| tiff_err(name, e))?;
    // One value per sample (e.g. three for RGB); read them all and use the first.
    let sample_format = dec
        .find_tag_unsigned_vec::<u16>(Tag::SampleFormat)
        .ok()
        .flatten()
        .and_then(|v| v.first().copied())
        .unwrap_or(1);
    if sample_format == 3 {
        return Err(Error::unsupported(
            name,
            "32/64-bit floating-point samples (dicurve reads 8- and 16-bit integer frames)",
        ));
    }
    if sample_format == 2 {
        return Err(Error::unsupported(name, "signed integer samples"));
    }
    let max_sample = dec
        .find_tag_unsigned::<u32>(Tag::MaxSampleValue)
        .ok()
        .flatten();
    let (channels, bps) = match ct {
        ColorType::Gray(b) => (1usize, b),
        ColorType::GrayA(b) => (2, b),
        ColorType::RGB(b) => (3, b),
        ColorType::RGBA(b) => (4, b),
        other => {
            return Err(Error::unsupported(
                name,
                format!("colour type {other:?} (grey or RGB expected)"),
            ))
        }
    };
    if bps != 8 && bps != 16 {
        return Err(Error::unsupported(
            name,
            format!("{bps} bits per sample (8 or 16 expected; packed {bps}-bit TIFF cannot be read, save the frame as 16-bit words)"),
        ));
    }
    let data = dec.read_image().map_err(|e| tiff_err(name, e))?;
    let raw: Vec<u16> = match data {
        DecodingResult::U8(v) => v.into_iter().map(u16::from).collect(),
        DecodingResult::U16(v) => v,
        _ => {
            return Err(Error::unsupported(
                name,
                "sample format other than 8/16-bit unsigned",
            ))
        }
    };
    if raw.len() < w * h * channels {
        return Err(Error::decode(
            name,
            "the file is truncated (too few pixels)",
        ));
    }
    let words: Vec<u16> = match channels {
        1 => raw,
        2 => raw.chunks_exact(2).map(|p| p[0]).collect(),
        _ => raw
            .chunks_exact(channels)
            .map(|p| luma(p[0], p[1], p[2]))
            .collect(),
    };
    let word_max = if bps == 8 { 255 } else { 65535 };
    // further pages are counted from their directories only (at most 10000 of them)
    let mut pages = 1usize;
    while dec.more_images() && pages < 10_000 && dec.next_image().is_ok() {
        pages += 1;
    }
    let hint = ContainerHint {
        bits: max_sample
            .filter(|&m| m < word_max && (m + 1).is_power_of_two())
            .map(|m| (m + 1).trailing_zeros() as u8),
        storage: None,
        pages: (pages > 1).then_some(pages),
    };
    Ok((
        StoredFrame {
            width: w,
            height: h,
            words,
            word_bits: bps,
        },
        Container::Tiff,
        hint,
        channels >= 3,
    ))
}

/// Binary and ASCII PGM/PPM (P2, P3, P5, P6), read exactly (no rescaling of `maxval`).
fn decode_pnm(name: &str, bytes: &[u8]) -> Result<(StoredFrame, Container, ContainerHint, bool)> {
    let magic = &bytes[..2.min(bytes.len())];
    let (channels, ascii) = match magic {
        b"P2" => (1, true),
        b"P3" => (3, true),
        b"P5" => (1, false),
        b"P6" => (3, false),
        _ => {
            return Err(Error::unsupported(
                name,
                format!(
                    "PNM variant {} (P2, P3, P5 and P6 are read)",
                    String::from_utf8_lossy(magic)
                ),
            ))
        }
    };
    let mut pos = 2;
    let mut header = [0usize; 3];
    for (i, slot) in header.iter_mut().enumerate() {
        *slot = pnm_token(bytes, &mut pos).ok_or_else(|| {
            Error::decode(
                name,
                format!(
                    "PNM header: missing or bad {}",
                    ["width", "height", "maxval"][i]
                ),
            )
        })?;
    }
    let [w, h, maxval] = header;
    if w == 0 || h == 0 || maxval == 0 || maxval > 65535 {
        return Err(Error::decode(
            name,
            format!("PNM header: size {w} x {h}, maxval {maxval} out of range"),
        ));
    }
    check_size(name, w as u64, h as u64)?;
    let n = w
        .checked_mul(h)
        .and_then(|p| p.checked_mul(channels))
        .filter(|&n| n <= (1 << 30))
        .ok_or_else(|| Error::decode(name, "PNM header: image too large"))?;
    let wide = maxval > 255;
    // reserve no more than the bytes can hold (an ASCII sample takes at least two bytes), so a
    // short file claiming a huge size fails without a large allocation
    let mut samples = Vec::with_capacity(n.min(bytes.len() / 2 + 1));
    if ascii {
        for _ in 0..n {
            let v = pnm_token(bytes, &mut pos)
                .ok_or_else(|| Error::decode(name, "the file is truncated (too few samples)"))?;
            if v > maxval {
                return Err(Error::decode(
                    name,
                    format!("sample {v} exceeds maxval {maxval}"),
                ));
            }
            samples.push(v as u16);
        }
    } else {
        pos += 1; // the single whitespace after maxval
        let bpsamp = if wide { 2 } else { 1 };
        let body = bytes.get(pos..).unwrap_or(&[]);
        if body.len() < n * bpsamp {
            return Err(Error::decode(
                name,
                "the file is truncated (too few pixel bytes)",
            ));
        }
        if wide {
            samples.extend(
                body[..2 * n]
                    .chunks_exact(2)
                    .map(|b| u16::from_be_bytes([b[0], b[1]])),
            );
        } else {
            samples.extend(body[..n].iter().map(|&b| u16::from(b)));
        }
    }
    let words: Vec<u16> = if channels == 1 {
        samples
    } else {
        samples
            .chunks_exact(3)
            .map(|p| luma(p[0], p[1], p[2]))
            .collect()
    };
    let m = maxval as u32;
    let hint = ContainerHint {
        bits: ((m + 1).is_power_of_two() && m != 255 && m != 65535)
            .then(|| (m + 1).trailing_zeros() as u8),
        storage: Some(Storage::AsIs),
        pages: None,
    };
    Ok((
        StoredFrame {
            width: w,
            height: h,
            words,
            word_bits: if wide { 16 } else { 8 },
        },
        Container::Pnm,
        hint,
        channels == 3,
    ))
}

/// Next decimal token of a PNM header/body, skipping whitespace and `#` comments.
fn pnm_token(bytes: &[u8], pos: &mut usize) -> Option<usize> {
    loop {
        match bytes.get(*pos)? {
            b'#' => {
                while *bytes.get(*pos)? != b'\n' {
                    *pos += 1;
                }
            }
            c if c.is_ascii_whitespace() => *pos += 1,
            _ => break,
        }
    }
    let start = *pos;
    while bytes.get(*pos).is_some_and(|c| c.is_ascii_digit()) {
        *pos += 1;
    }
    std::str::from_utf8(&bytes[start..*pos]).ok()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(words: Vec<u16>, word_bits: u8) -> StoredFrame {
        StoredFrame {
            width: words.len(),
            height: 1,
            words,
            word_bits,
        }
    }

    /// What detection makes of `stored` in `container` without metadata or override.
    fn detected(stored: &StoredFrame, container: Container) -> FrameInfo {
        interpret(
            stored,
            container,
            ContainerHint::default(),
            DepthOverride::Auto,
        )
        .unwrap()
    }

    /// Words of a `b`-bit camera stored as-is: a ramp over the lower codes and `at_top`
    /// pixels at `2^b − 1` (saturated), `n` in all.
    fn camera(b: u8, n: usize, at_top: usize) -> StoredFrame {
        let top = (1u32 << b) - 1;
        let words = (0..n)
            .map(|k| {
                if k < at_top {
                    top as u16
                } else {
                    ((k * 7919) % (top as usize - 40)) as u16
                }
            })
            .collect();
        frame(words, 16)
    }

    #[test]
    fn ten_and_twelve_bit_cameras_saturate_at_their_top_code() {
        for b in [10u8, 12] {
            let top = (1u32 << b) - 1;
            let n = 40_000;
            // saturated: 18 % of the pixels at the top code
            let f = camera(b, n, n * 18 / 100);
            let i = detected(&f, Container::Tiff);
            assert_eq!(
                (i.bit_depth, i.storage, i.max_code),
                (b, Storage::AsIs, top),
                "{b}"
            );
            assert!(
                i.notes.iter().any(|t| t.contains("saturated at")),
                "{:?}",
                i.notes
            );
            let img = normalise(&f, &i);
            let saturated = img.data().iter().filter(|&&v| v >= 1.0).count();
            assert_eq!(saturated, n * 18 / 100, "{b}-bit");
            // the same camera MSB-aligned: found by the trailing zeros
            let msb = frame(f.words.iter().map(|w| w << (16 - b)).collect(), 16);
            let m = detected(&msb, Container::Tiff);
            assert_eq!((m.bit_depth, m.storage), (b, Storage::MsbAligned), "{b}");
            assert_eq!(normalise(&msb, &m), img);
        }
    }

    #[test]
    fn a_deeper_frame_whose_maximum_is_4095_by_chance_stays_14_bit() {
        // a dark 14-bit frame: its brightest pixel happens to be 4095, held by a few pixels
        // like the codes below it
        let mut words: Vec<u16> = (0..40_000u32).map(|k| (k * 7919 % 4096) as u16).collect();
        assert_eq!(words.iter().max(), Some(&4095));
        let i = detected(&frame(words.clone(), 16), Container::Tiff);
        assert_eq!((i.bit_depth, i.storage), (14, Storage::AsIs));
        // below 4095 and no clump anywhere: 14-bit too
        words.iter_mut().for_each(|w| *w = (*w).min(4000));
        let i = detected(&frame(words, 16), Container::Tiff);
        assert_eq!(i.bit_depth, 14);
        // a 12-bit camera whose frame holds no saturated pixel cannot be told from a dark
        // 14-bit one: it is read as 14-bit, and no pixel is saturated either way
        let f = camera(12, 40_000, 0);
        let i = detected(&f, Container::Tiff);
        assert_eq!(i.bit_depth, 14);
        assert!(normalise(&f, &i).data().iter().all(|&v| v < 1.0));
    }

    #[test]
    fn detects_msb_aligned_and_as_is_14_bit() {
        let as_is = frame(vec![0, 1, 5000, 16383, 77], 16);
        let msb = frame(as_is.words.iter().map(|v| v << 2).collect(), 16);
        let a = detected(&as_is, Container::Png);
        let m = detected(&msb, Container::Png);
        assert_eq!((a.bit_depth, a.storage), (14, Storage::AsIs));
        assert_eq!((m.bit_depth, m.storage), (14, Storage::MsbAligned));
        assert_eq!(normalise(&as_is, &a), normalise(&msb, &m));
        assert_eq!(normalise(&as_is, &a).data()[3], 1.0);
    }

    #[test]
    fn full_16_bit_and_8_bit() {
        let f = frame(vec![1, 40000, 65535], 16);
        let i = detected(&f, Container::Tiff);
        assert_eq!(i.bit_depth, 16);
        let f8 = frame(vec![4, 8, 252], 8);
        let i8 = detected(&f8, Container::Tiff);
        assert_eq!(i8.bit_depth, 8);
    }

    #[test]
    fn override_is_checked_against_values() {
        let f = frame(vec![1, 40000], 16);
        let r = interpret(
            &f,
            Container::Tiff,
            ContainerHint::default(),
            DepthOverride::AsIs(14),
        );
        assert!(r.is_err());
        assert_eq!(
            "14msb".parse::<DepthOverride>().unwrap(),
            DepthOverride::MsbAligned(14)
        );
        assert!("17".parse::<DepthOverride>().is_err());
    }
}
