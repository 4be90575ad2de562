//! RGB → HSV in OpenCV's 8-bit convention, fused with range thresholding.
//!
//! Algorithm: OpenCV's `cvtColor(…, COLOR_RGB2HSV)` for `CV_8U` (imgproc `RGB2HSV_b`): V is the
//! largest channel; with `diff = V − min`, `S = (diff · ⌊255·2¹²/V⌉ + 2¹¹) >> 12` and
//! `H = (h′ · ⌊180·2¹²/(6·diff)⌉ + 2¹¹) >> 12` (arithmetic shift), where `h′ = G − B` if V = R,
//! `B − R + 2·diff` if V = G, else `R − G + 4·diff`; negative H gets +180. The two 256-entry
//! reciprocal tables are OpenCV's, rounded half away from zero, so the result is bit-identical
//! (H in 0..180, S and V in 0..255).
//!
//! [`threshold`] converts each pixel once and tests it against several [`HsvRange`]s, writing
//! one mask per range in the same pass (the way `cv2.inRange` is used after `cvtColor`, without
//! the intermediate HSV image). Cost: O(pixels × ranges), one read of the colour image.
//! No border: the operation is per pixel.

use crate::image::{Image, Mask, RgbView};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

const SHIFT: u32 = 12;
const HALF: i32 = 1 << (SHIFT - 1);

struct Tables {
    sdiv: [i32; 256],
    hdiv: [i32; 256],
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut sdiv = [0i32; 256];
        let mut hdiv = [0i32; 256];
        for i in 1..256 {
            // OpenCV's `saturate_cast<int>(double)` rounds to nearest. No entry is a tie
            // (1044480/i and 122880/i are never n + 0.5 for i < 256), so `round` matches.
            sdiv[i] = ((255 << SHIFT) as f64 / i as f64).round() as i32;
            hdiv[i] = ((180 << SHIFT) as f64 / (6.0 * i as f64)).round() as i32;
        }
        Tables { sdiv, hdiv }
    })
}

/// One colour in OpenCV's 8-bit HSV: `h` in 0..180, `s` and `v` in 0..=255.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Hsv {
    /// Hue, degrees / 2.
    pub h: u8,
    /// Saturation.
    pub s: u8,
    /// Value.
    pub v: u8,
}

#[inline(always)]
fn convert(t: &Tables, r: i32, g: i32, b: i32) -> Hsv {
    let v = r.max(g).max(b);
    let vmin = r.min(g).min(b);
    let diff = v - vmin;
    let s = (diff * t.sdiv[v as usize] + HALF) >> SHIFT;
    let hp = if v == r {
        g - b
    } else if v == g {
        b - r + 2 * diff
    } else {
        r - g + 4 * diff
    };
    let mut h = (hp * t.hdiv[diff as usize] + HALF) >> SHIFT;
    if h < 0 {
        h += 180;
    }
    Hsv {
        h: h as u8,
        s: s as u8,
        v: v as u8,
    }
}

/// Converts one colour, exactly as OpenCV's `COLOR_RGB2HSV` does for 8-bit images.
pub fn rgb_to_hsv(rgb: [u8; 3]) -> Hsv {
    convert(
        tables(),
        i32::from(rgb[0]),
        i32::from(rgb[1]),
        i32::from(rgb[2]),
    )
}

/// Converts a whole image to three planes (H, S, V), like `cv2.cvtColor(img, COLOR_RGB2HSV)`.
/// With `bgr` the input's channels are read as blue, green, red.
pub fn convert_image(rgb: &RgbView<'_>, bgr: bool) -> [Image<u8>; 3] {
    let (w, h) = (rgb.width(), rgb.height());
    let mut out = [
        Image::filled(w, h, 0u8),
        Image::filled(w, h, 0u8),
        Image::filled(w, h, 0u8),
    ];
    let t = tables();
    let (ri, bi) = if bgr { (2, 0) } else { (0, 2) };
    for y in 0..h {
        let row = rgb.row(y);
        for x in 0..w {
            let p = &row[3 * x..3 * x + 3];
            let c = convert(t, i32::from(p[ri]), i32::from(p[1]), i32::from(p[bi]));
            out[0].set(x, y, c.h);
            out[1].set(x, y, c.s);
            out[2].set(x, y, c.v);
        }
    }
    out
}

/// An inclusive box in HSV space, as given to `cv2.inRange(hsv, lower, upper)`. When
/// `h_min > h_max` the hue range wraps through 0 (red): `h ≥ h_min or h ≤ h_max`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsvRange {
    /// Lowest hue (0..180).
    pub h_min: u8,
    /// Highest hue (0..180); below `h_min` means the range wraps through 0.
    pub h_max: u8,
    /// Lowest saturation.
    pub s_min: u8,
    /// Highest saturation.
    pub s_max: u8,
    /// Lowest value.
    pub v_min: u8,
    /// Highest value.
    pub v_max: u8,
}

impl HsvRange {
    /// Whether `c` lies in the range.
    #[inline(always)]
    pub fn contains(&self, c: Hsv) -> bool {
        let hue = if self.h_min <= self.h_max {
            c.h >= self.h_min && c.h <= self.h_max
        } else {
            c.h >= self.h_min || c.h <= self.h_max
        };
        hue && c.s >= self.s_min && c.s <= self.s_max && c.v >= self.v_min && c.v <= self.v_max
    }
}

/// Converts every pixel to HSV once and writes one mask per range (1 where the pixel's HSV lies
/// in the range). With `bgr` the input's channels are read as blue, green, red.
pub fn threshold(rgb: &RgbView<'_>, ranges: &[HsvRange], bgr: bool) -> Vec<Mask> {
    let (w, h) = (rgb.width(), rgb.height());
    let mut masks: Vec<Mask> = ranges.iter().map(|_| Image::filled(w, h, 0u8)).collect();
    let t = tables();
    let (ri, bi) = if bgr { (2, 0) } else { (0, 2) };
    for y in 0..h {
        let row = rgb.row(y);
        let base = y * w;
        for x in 0..w {
            let p = &row[3 * x..3 * x + 3];
            let c = convert(t, i32::from(p[ri]), i32::from(p[1]), i32::from(p[bi]));
            for (m, r) in masks.iter_mut().zip(ranges) {
                m.data_mut()[base + x] = u8::from(r.contains(c));
            }
        }
    }
    masks
}
