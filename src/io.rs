//! Image and array files: PNG colour, NumPy `.npy` arrays (float32 depth in metres, uint16
//! depth in millimetres), 16-bit PNG depth.
//!
//! `.npy` is format version 1.0/2.0/3.0 (little-endian `<f4`, `<f8`, `<u2`, C order), as
//! `numpy.save` writes it.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Writes a `(height, width)` float32 array as `.npy`.
///
/// # Errors
/// [`Error::Io`] if the file cannot be written.
pub fn write_npy_f32(path: &Path, data: &[f32], height: usize, width: usize) -> Result<()> {
    let mut header =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    // Magic (6) + version (2) + header length (2) + header + '\n', padded to 64 bytes.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    write_atomically(path, |w| {
        w.write_all(&out).map_err(|e| Error::write(path, e))
    })
}

/// Writes the file `path` so that it appears whole or not at all: `write` fills
/// `<path>.part` beside it, which is flushed to disk and renamed to `path`. A process stopped
/// while writing leaves at most the `.part` file (the next write replaces it); a failed write
/// removes it. What was at `path` before stays until the rename replaces it.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("fruitcount-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("a.txt");
/// fruitcount::io::write_atomically(&path, |w| {
///     use std::io::Write;
///     assert!(!path.exists()); // not yet: only a.txt.part
///     w.write_all(b"whole").map_err(|e| fruitcount::Error::write(&path, e))
/// })
/// .unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"whole");
/// assert!(!dir.join("a.txt.part").exists());
/// ```
///
/// # Errors
/// [`Error::Io`] naming `path` when the file cannot be created, written or renamed; the
/// errors of `write`.
pub fn write_atomically<T>(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<T>,
) -> Result<T> {
    let mut w = create_part(path)?;
    match write(&mut w) {
        Ok(value) => commit_part(path, w).map(|()| value),
        Err(e) => {
            discard_part(path, w);
            Err(e)
        }
    }
}

pub(crate) fn part_of(path: &Path) -> std::path::PathBuf {
    let mut part = path.as_os_str().to_owned();
    part.push(".part");
    std::path::PathBuf::from(part)
}

/// The first half of [`write_atomically`], for a file written over a long time (a live
/// recording): `path` + `.part`, buffered. [`commit_part`] or [`discard_part`] ends it.
///
/// # Errors
/// [`Error::Io`] naming `path` when the file cannot be created.
pub fn create_part(path: &Path) -> Result<std::io::BufWriter<std::fs::File>> {
    let file = std::fs::File::create(part_of(path)).map_err(|e| Error::write(path, e))?;
    Ok(std::io::BufWriter::with_capacity(1 << 20, file))
}

/// Flushes, syncs and renames the `.part` file of [`create_part`] to `path`.
///
/// # Errors
/// [`Error::Io`] naming `path` (the part file is removed).
pub fn commit_part(path: &Path, w: std::io::BufWriter<std::fs::File>) -> Result<()> {
    let part = part_of(path);
    let result = (|| {
        let file = w
            .into_inner()
            .map_err(|e| Error::write(path, e.into_error()))?;
        file.sync_all().map_err(|e| Error::write(path, e))?;
        std::fs::rename(&part, path).map_err(|e| Error::write(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&part);
    }
    result
}

/// Drops the `.part` file of [`create_part`] (the work failed).
pub fn discard_part(path: &Path, w: std::io::BufWriter<std::fs::File>) {
    drop(w);
    let _ = std::fs::remove_file(part_of(path));
}

/// A depth image read from a file, in metres (NaN = no return).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Depth in metres, row-major.
    pub depth_m: Vec<f32>,
}

/// Reads a 2-D `.npy` array as depth: float32/float64 in metres, or uint16 in millimetres
/// (0 = no return).
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, [`Error::Format`] if it is not a 2-D array of
/// one of those types in C order.
pub fn read_npy_depth(path: &Path) -> Result<DepthImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::read(path, e))?;
    parse_npy_depth(&bytes).map_err(|message| Error::Format {
        path: path.to_path_buf(),
        message,
    })
}

fn parse_npy_depth(bytes: &[u8]) -> std::result::Result<DepthImage, String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not a NumPy .npy file".into());
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header = bytes
        .get(start..start + len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or("truncated .npy header")?;
    let field = |key: &str| -> Option<&str> {
        let i = header.find(&format!("'{key}'"))? + key.len() + 2;
        let rest = header[i..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest)
    };
    let descr = field("descr")
        .and_then(|r| r.strip_prefix('\'')?.split('\'').next())
        .ok_or("no dtype in the .npy header")?;
    if field("fortran_order").is_some_and(|r| r.starts_with("True")) {
        return Err("Fortran-order arrays are not supported; save a C-order array".into());
    }
    let shape_text = field("shape")
        .and_then(|r| r.strip_prefix('(')?.split(')').next())
        .ok_or("no shape in the .npy header")?;
    let shape: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| format!("bad shape ({shape_text})"))
        })
        .collect::<std::result::Result<_, _>>()?;
    let [height, width] = shape[..] else {
        return Err(format!(
            "expected a 2-D depth array, got shape ({shape_text})"
        ));
    };
    let data = &bytes[start + len..];
    let n = height * width;
    let need = |size: usize| {
        if data.len() < n * size {
            Err(format!(
                "truncated: {} data bytes for {height}x{width} {descr}",
                data.len()
            ))
        } else {
            Ok(())
        }
    };
    let depth_m: Vec<f32> = match descr {
        "<f4" => {
            need(4)?;
            data.chunks_exact(4)
                .take(n)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        }
        "<f8" => {
            need(8)?;
            data.chunks_exact(8)
                .take(n)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32)
                .collect()
        }
        "<u2" => {
            need(2)?;
            data.chunks_exact(2)
                .take(n)
                .map(|c| match u16::from_le_bytes([c[0], c[1]]) {
                    0 => f32::NAN,
                    mm => f32::from(mm) / 1000.0,
                })
                .collect()
        }
        other => {
            return Err(format!(
                "unsupported dtype {other}: expected float32 metres or uint16 millimetres"
            ));
        }
    };
    Ok(DepthImage {
        width,
        height,
        depth_m,
    })
}

/// Writes 8-bit RGB as PNG.
///
/// # Errors
/// [`Error::Io`] if the file cannot be written.
pub fn write_png_rgb(path: &Path, rgb: &[u8], width: usize, height: usize) -> Result<()> {
    write_atomically(path, |w| {
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(w),
            rgb,
            width as u32,
            height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::write(path, std::io::Error::other(e)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_f32_round_trips_with_nan_and_aligned_header() {
        let dir = std::env::temp_dir().join(format!("fruitcount-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d.npy");
        let data = vec![1.5f32, f32::NAN, 0.0, -2.0, 3.25, 10.0];
        write_npy_f32(&path, &data, 2, 3).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let back = read_npy_depth(&path).unwrap();
        assert_eq!((back.height, back.width), (2, 3));
        for (a, b) in data.iter().zip(&back.depth_m) {
            assert!(a == b || (a.is_nan() && b.is_nan()));
        }
    }

    #[test]
    fn npy_u16_millimetres_become_metres_and_zero_nan() {
        let header = "{'descr': '<u2', 'fortran_order': False, 'shape': (1, 3), }";
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        for v in [0u16, 1500, 65535] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let d = parse_npy_depth(&bytes).unwrap();
        assert!(d.depth_m[0].is_nan());
        assert_eq!(d.depth_m[1], 1.5);
        assert_eq!(d.depth_m[2], 65.535);
    }

    #[test]
    fn npy_rejects_garbage_truncation_and_wrong_rank() {
        assert!(parse_npy_depth(b"hello world, not numpy").is_err());
        let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4), }";
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        bytes.extend_from_slice(&[0u8; 12]);
        assert!(parse_npy_depth(&bytes).unwrap_err().contains("truncated"));
        let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }";
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        assert!(parse_npy_depth(&bytes).unwrap_err().contains("2-D"));
    }
}

/// An 8-bit RGB image read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Interleaved red, green, blue, row-major.
    pub rgb: Vec<u8>,
}

/// The most a decoded image may take, bytes: a 7680×4320 (8K) RGB frame is 99.5 MB. A header
/// declaring more is refused before anything is allocated. Fuzzing found a 648-byte JPEG
/// declaring 14092×6928 pixels, which took 558 MiB to decode; then, within 256 MiB, 900-byte
/// JPEGs of 35–69 megapixels that took 2–5 s each.
pub const MAX_IMAGE_BYTES: u64 = 100 << 20;
/// The longest side of a decoded image, pixels.
pub const MAX_IMAGE_SIDE: u32 = 8_192;

/// Decodes a PNG or JPEG (of `format`, or sniffed) within [`MAX_IMAGE_BYTES`] and
/// [`MAX_IMAGE_SIDE`].
///
/// # Errors
/// The decoder's, or a limit error for a larger image.
pub fn decode_image(
    bytes: &[u8],
    format: Option<image::ImageFormat>,
) -> image::ImageResult<image::DynamicImage> {
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes));
    match format {
        Some(f) => reader.set_format(f),
        None => reader = reader.with_guessed_format()?,
    }
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_IMAGE_BYTES);
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    reader.limits(limits);
    reader.decode()
}

/// Reads a colour image (PNG or JPEG; grey or RGBA are converted to RGB).
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, [`Error::Format`] if it is not a PNG or JPEG.
pub fn read_rgb(path: &Path) -> Result<RgbImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::read(path, e))?;
    let img = decode_image(&bytes, None).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        message: format!("not a readable PNG or JPEG image ({e})"),
    })?;
    let rgb = img.to_rgb8();
    Ok(RgbImage {
        width: rgb.width() as usize,
        height: rgb.height() as usize,
        rgb: rgb.into_raw(),
    })
}

/// Reads a depth image: `.npy` (float32/float64 metres or uint16 millimetres), a 16-bit grey
/// PNG in millimetres (the ROS `16UC1` convention) or an 8-bit grey PNG in whole metres (the
/// Gazebo photo tool's files). 0 means no return (NaN) in the integer encodings.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, [`Error::Format`] if it is none of those.
pub fn read_depth(path: &Path) -> Result<DepthImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::read(path, e))?;
    if bytes.starts_with(b"\x93NUMPY") {
        return parse_npy_depth(&bytes).map_err(|message| Error::Format {
            path: path.to_path_buf(),
            message,
        });
    }
    let format = |message: String| Error::Format {
        path: path.to_path_buf(),
        message,
    };
    if !bytes.starts_with(b"\x89PNG") {
        return Err(format(
            "not a depth image: expected .npy (float32 metres or uint16 millimetres) or a grey PNG"
                .into(),
        ));
    }
    let img =
        decode_image(&bytes, None).map_err(|e| format(format!("not a readable PNG ({e})")))?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let to_m = |v: f32, scale: f32| if v == 0.0 { f32::NAN } else { v * scale };
    let depth_m = match img {
        image::DynamicImage::ImageLuma16(g) => g
            .into_raw()
            .into_iter()
            .map(|v| to_m(f32::from(v), 1e-3))
            .collect(),
        image::DynamicImage::ImageLuma8(g) => g
            .into_raw()
            .into_iter()
            .map(|v| to_m(f32::from(v), 1.0))
            .collect(),
        other => {
            return Err(format(format!(
                "a depth PNG must be single-channel grey (16-bit millimetres or 8-bit metres), got {:?}",
                other.color()
            )));
        }
    };
    Ok(DepthImage {
        width,
        height,
        depth_m,
    })
}

/// Writes a text file.
///
/// # Errors
/// [`Error::Io`] if the file cannot be written.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|e| Error::write(path, e))
    })
}

/// Checks, before long work, that `path` could be created: its folder exists and is a
/// folder.
///
/// # Errors
/// [`Error::Io`] naming the folder.
pub fn check_parent_dir(path: &Path) -> Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match std::fs::metadata(parent) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(Error::write(
            path,
            std::io::Error::new(
                std::io::ErrorKind::NotADirectory,
                format!("{} is not a folder", parent.display()),
            ),
        )),
        Err(e) => Err(Error::write(path, e)),
    }
}
