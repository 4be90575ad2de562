//! Phase 1a: ROS 2 images to the detector's buffers: `sensor_msgs/msg/Image` colour (rgb8,
//! bgr8, rgba8, bgra8) and depth (32FC1 metres, 16UC1 millimetres), and `CompressedImage`
//! (JPEG/PNG colour, `compressedDepth`).

use crate::{Error, Result};
use fruitcount_ros::msg::{Bytes, CompressedImage, Image};

pub(super) const COLOUR: [&str; 4] = ["rgb8", "bgr8", "rgba8", "bgra8"];
pub(super) const DEPTH: [&str; 2] = ["32FC1", "16UC1"];

/// A colour image as packed RGB.
///
/// # Errors
/// [`Error::Usage`] for other encodings, or data shorter than its rows.
pub fn rgb_of(img: &Image, topic: &str) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    rgb_into(img, topic, &mut out)?;
    Ok(out)
}

/// [`rgb_of`] into `out` (cleared first), so that a stream of frames reuses one buffer: no
/// fresh pages to fault in per frame.
///
/// # Errors
/// As [`rgb_of`].
pub fn rgb_into(img: &Image, topic: &str, out: &mut Vec<u8>) -> Result<()> {
    let (w, h) = (img.width as usize, img.height as usize);
    let (bpp, order) = colour_layout(img, topic)?;
    let rows = rows_of(img, topic, bpp)?;
    out.clear();
    out.reserve(w * h * 3);
    if order == [0, 1, 2] && bpp == 3 {
        // rgb8: the rows as they are.
        for row in rows {
            out.extend_from_slice(&row[..w * 3]);
        }
        return Ok(());
    }
    for row in rows {
        out.extend(
            row[..w * bpp]
                .chunks_exact(bpp)
                .flat_map(|px| [px[order[0]], px[order[1]], px[order[2]]]),
        );
    }
    Ok(())
}

/// Bytes per pixel and where red, green and blue are, of a colour encoding.
pub(super) fn colour_layout(img: &Image, topic: &str) -> Result<(usize, [usize; 3])> {
    Ok(match img.encoding.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        other => {
            return Err(Error::Usage(format!(
                "{topic}: unsupported colour encoding `{other}` (expected one of {})",
                COLOUR.join(", ")
            )));
        }
    })
}

/// A depth image in metres (NaN without a return).
///
/// # Errors
/// [`Error::Usage`] for other encodings, or data shorter than its rows.
pub fn depth_of(img: &Image, topic: &str) -> Result<Vec<f32>> {
    let mut out = Vec::new();
    depth_into(img, topic, &mut out)?;
    Ok(out)
}

/// [`depth_of`] into `out` (cleared first), so that a stream of frames reuses one buffer.
///
/// # Errors
/// As [`depth_of`].
pub fn depth_into(img: &Image, topic: &str, out: &mut Vec<f32>) -> Result<()> {
    let w = img.width as usize;
    let big = img.is_bigendian != 0;
    out.clear();
    out.reserve(w * img.height as usize);
    match img.encoding.as_str() {
        // One `extend` per row of an exact-size iterator: no capacity check per pixel.
        "32FC1" => {
            let valid = |v: f32| {
                if v.is_finite() && v > 0.0 {
                    v
                } else {
                    f32::NAN
                }
            };
            for row in rows_of(img, topic, 4)? {
                let px = row[..w * 4]
                    .chunks_exact(4)
                    .map(|b| [b[0], b[1], b[2], b[3]]);
                if big {
                    out.extend(px.map(|b| valid(f32::from_be_bytes(b))));
                } else {
                    out.extend(px.map(|b| valid(f32::from_le_bytes(b))));
                }
            }
        }
        "16UC1" => {
            let metres = |mm: u16| {
                if mm == 0 {
                    f32::NAN
                } else {
                    f32::from(mm) * 1e-3
                }
            };
            for row in rows_of(img, topic, 2)? {
                let px = row[..w * 2].chunks_exact(2).map(|b| [b[0], b[1]]);
                if big {
                    out.extend(px.map(|b| metres(u16::from_be_bytes(b))));
                } else {
                    out.extend(px.map(|b| metres(u16::from_le_bytes(b))));
                }
            }
        }
        other => {
            return Err(Error::Usage(format!(
                "{topic}: unsupported depth encoding `{other}` (expected 32FC1 metres or 16UC1 millimetres)"
            )));
        }
    }
    Ok(())
}

/// A `sensor_msgs/msg/CompressedImage` as the raw image it encodes: colour (JPEG or PNG, as
/// `image_transport`'s `compressed`) becomes `rgb8`; `compressedDepth` (a 12-byte header, then a
/// 16-bit PNG) becomes `16UC1` millimetres, or for `32FC1` the metres its inverse-depth
/// quantisation (`depth = a / (v - b)`, 0: no return) encodes.
///
/// # Errors
/// [`Error::Usage`] for data that does not decode.
pub fn uncompress(c: &CompressedImage, topic: &str) -> Result<Image> {
    let bad = |what: String| {
        Error::Usage(format!(
            "{topic}: compressed image (`{}`): {what}",
            c.format
        ))
    };
    let raw = |width: u32, height: u32, encoding: &str, bpp: u32, data: Vec<u8>| Image {
        header: c.header.clone(),
        height,
        width,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: width * bpp,
        data: Bytes(data),
    };
    if c.format.contains("compressedDepth") {
        let d = &c.data.0;
        if d.len() < 12 {
            return Err(bad("shorter than its 12-byte header".into()));
        }
        let a = f32::from_le_bytes([d[4], d[5], d[6], d[7]]);
        let b = f32::from_le_bytes([d[8], d[9], d[10], d[11]]);
        let png = crate::io::decode_image(&d[12..], Some(image::ImageFormat::Png))
            .map_err(|e| bad(e.to_string()))?
            .into_luma16();
        let (w, h) = png.dimensions();
        if c.format.starts_with("32FC1") {
            let data = png
                .as_raw()
                .iter()
                .flat_map(|&v| {
                    let m = if v == 0 {
                        f32::NAN
                    } else {
                        a / (f32::from(v) - b)
                    };
                    m.to_le_bytes()
                })
                .collect();
            Ok(raw(w, h, "32FC1", 4, data))
        } else {
            let data = png.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect();
            Ok(raw(w, h, "16UC1", 2, data))
        }
    } else {
        let rgb = crate::io::decode_image(&c.data.0, None)
            .map_err(|e| bad(e.to_string()))?
            .into_rgb8();
        let (w, h) = rgb.dimensions();
        Ok(raw(w, h, "rgb8", 3, rgb.into_raw()))
    }
}

pub(super) fn rows_of<'a>(
    img: &'a Image,
    topic: &str,
    bpp: usize,
) -> Result<std::slice::ChunksExact<'a, u8>> {
    let (w, h) = (img.width as usize, img.height as usize);
    let step = img.step as usize;
    if w == 0 || h == 0 || step < w * bpp || img.data.0.len() < step * h {
        return Err(Error::Usage(format!(
            "{topic}: image {w}x{h} {} with step {step} holds {} bytes, expected {}",
            img.encoding,
            img.data.0.len(),
            (w * bpp).max(step) * h
        )));
    }
    Ok(img.data.0[..step * h].chunks_exact(step))
}

pub(super) fn stamp_ns(img: &Image) -> u64 {
    img.header.stamp.nanos()
}

/// The message type of a channel's schema, `""` without one.
pub(super) fn schema_of<'a>(m: &'a mcap::Message<'_>) -> &'a str {
    m.channel.schema.as_ref().map_or("", |s| s.name.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fruitcount_ros::msg::Bytes;
    use proptest::prelude::*;

    fn image(w: u32, h: u32, encoding: &str, bpp: u32, pad: u32, big: bool, data: &[u8]) -> Image {
        let step = w * bpp + pad;
        let mut bytes = data.to_vec();
        bytes.resize((step * h) as usize, 0);
        Image {
            width: w,
            height: h,
            encoding: encoding.into(),
            is_bigendian: u8::from(big),
            step,
            data: Bytes(bytes),
            ..Default::default()
        }
    }

    proptest! {
        /// The decoders against a per-pixel reference, for every encoding, padded rows and
        /// both byte orders; into a buffer still holding a larger frame, too (a stream's
        /// reused buffer).
        #[test]
        fn decoders_agree_with_indexing_each_pixel(
            w in 1u32..9, h in 1u32..5, pad in 0u32..5, big: bool,
            data in prop::collection::vec(any::<u8>(), 400),
            kind in 0usize..6,
        ) {
            let (encoding, bpp) = [("rgb8", 3), ("bgr8", 3), ("rgba8", 4), ("bgra8", 4), ("32FC1", 4), ("16UC1", 2)][kind];
            let img = image(w, h, encoding, bpp, pad, big, &data);
            let (step, bpp) = (img.step as usize, bpp as usize);
            let at = |x: usize, y: usize| &img.data.0[y * step + x * bpp..][..bpp];
            let pixels = (0..h as usize).flat_map(|y| (0..w as usize).map(move |x| (x, y)));
            if kind < 4 {
                let order = if kind % 2 == 0 { [0, 1, 2] } else { [2, 1, 0] };
                let want: Vec<u8> = pixels.flat_map(|(x, y)| order.map(|k| at(x, y)[k])).collect();
                prop_assert_eq!(rgb_of(&img, "t").unwrap(), want.clone());
                let mut reused = vec![7u8; 1000];
                rgb_into(&img, "t", &mut reused).unwrap();
                prop_assert_eq!(reused, want);
            } else {
                let want: Vec<f32> = pixels.map(|(x, y)| {
                    let b = at(x, y);
                    if kind == 4 {
                        let b = [b[0], b[1], b[2], b[3]];
                        let v = if big { f32::from_be_bytes(b) } else { f32::from_le_bytes(b) };
                        if v.is_finite() && v > 0.0 { v } else { f32::NAN }
                    } else {
                        let mm = if big { u16::from_be_bytes([b[0], b[1]]) } else { u16::from_le_bytes([b[0], b[1]]) };
                        if mm == 0 { f32::NAN } else { f32::from(mm) * 1e-3 }
                    }
                }).collect();
                let mut reused = vec![1.5f32; 999];
                depth_into(&img, "t", &mut reused).unwrap();
                for got in [depth_of(&img, "t").unwrap(), reused] {
                    prop_assert_eq!(got.len(), want.len());
                    for (g, e) in got.iter().zip(&want) {
                        prop_assert!(g.to_bits() == e.to_bits() || (g.is_nan() && e.is_nan()));
                    }
                }
            }
        }
    }
}
