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

use crate::bits::BitMask;
use crate::image::{ChannelOrder, Image, Mask, RgbView};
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
/// The channels are read in the view's [`ChannelOrder`](crate::ChannelOrder).
pub fn convert_image(rgb: &RgbView<'_>) -> [Image<u8>; 3] {
    let (w, h) = (rgb.width(), rgb.height());
    let mut out = [
        Image::filled(w, h, 0u8),
        Image::filled(w, h, 0u8),
        Image::filled(w, h, 0u8),
    ];
    let t = tables();
    let (ri, bi) = rgb.order().red_blue();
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

/// Up to eight [`HsvRange`]s compiled into two tables of range bits, indexed by what a pixel
/// gives without any division: `sv[v · 256 + diff]` holds the bits of the ranges whose S and V
/// bounds the pair (V, S(V, diff)) meets, and `hue[diff · 1536 + h″]` those whose hue bounds
/// H(h′, diff) meets, where `h″ = h′ + diff ∈ [0, 6·diff]` is the sector-offset numerator of the
/// hue. A pixel is in range `i` exactly when bit `i` is set in both: two lookups and an AND per
/// pixel, whatever the number of ranges, and the result is exactly OpenCV's. The tables take
/// 450 kB and about a millisecond to build; the detector keeps them per thread.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeTable {
    /// Three bytes past the last index: a vector gather reads four bytes at an index.
    sv: Box<[u8; SV_LEN]>,
    hue: Box<[u8; HUE_LEN]>,
    ranges: Vec<HsvRange>,
}

const HUE_ROW: usize = 1536;
const SV_LEN: usize = 256 * 256 + 3;
const HUE_LEN: usize = 256 * HUE_ROW;

impl RangeTable {
    /// The most ranges one table holds.
    pub const MAX_RANGES: usize = 8;

    /// Compiles `ranges` (at most [`RangeTable::MAX_RANGES`]; extra ones are ignored).
    pub fn new(ranges: &[HsvRange]) -> Self {
        let ranges: Vec<HsvRange> = ranges.iter().take(Self::MAX_RANGES).copied().collect();
        let t = tables();
        let mut hue_bits = [0u8; 256];
        let mut sat_bits = [0u8; 256];
        let mut val_bits = [0u8; 256];
        for (i, r) in ranges.iter().enumerate() {
            let bit = 1u8 << i;
            for x in 0..=255u8 {
                let hue = if r.h_min <= r.h_max {
                    x >= r.h_min && x <= r.h_max
                } else {
                    x >= r.h_min || x <= r.h_max
                };
                if hue {
                    hue_bits[usize::from(x)] |= bit;
                }
                if (r.s_min..=r.s_max).contains(&x) {
                    sat_bits[usize::from(x)] |= bit;
                }
                if (r.v_min..=r.v_max).contains(&x) {
                    val_bits[usize::from(x)] |= bit;
                }
            }
        }
        let mut sv: Box<[u8; SV_LEN]> = vec![0u8; SV_LEN]
            .into_boxed_slice()
            .try_into()
            .unwrap_or_else(|_| unreachable!());
        for v in 0..256usize {
            for diff in 0..=v {
                let s = ((diff as i32) * t.sdiv[v] + HALF) >> SHIFT;
                sv[v * 256 + diff] = sat_bits[s as usize] & val_bits[v];
            }
        }
        let mut hue: Box<[u8; HUE_LEN]> = vec![0u8; HUE_LEN]
            .into_boxed_slice()
            .try_into()
            .unwrap_or_else(|_| unreachable!());
        for diff in 0..256usize {
            for hh in 0..=6 * diff {
                let hp = hh as i32 - diff as i32;
                let mut h = (hp * t.hdiv[diff] + HALF) >> SHIFT;
                if h < 0 {
                    h += 180;
                }
                hue[diff * HUE_ROW + hh] = hue_bits[h.clamp(0, 255) as usize];
            }
        }
        Self { sv, hue, ranges }
    }

    /// The ranges compiled, in bit order.
    pub fn ranges(&self) -> &[HsvRange] {
        &self.ranges
    }

    /// Number of ranges compiled.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// Whether no range was compiled.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }

    #[inline(always)]
    fn bits(&self, r: u8, g: u8, b: u8) -> u8 {
        let v = r.max(g).max(b);
        let mn = r.min(g).min(b);
        let diff = i32::from(v - mn);
        let (vi, r, g, b) = (i32::from(v), i32::from(r), i32::from(g), i32::from(b));
        // h′ + diff, non-negative in every sector; selected without branches, since on grey
        // pixels with noise the sector changes from one pixel to the next.
        let in_r = -i32::from(vi == r); // all ones when V = R
        let in_g = -i32::from(vi == g) & !in_r;
        let in_b = !(in_r | in_g);
        let hh =
            (in_r & (g - b + diff)) | (in_g & (b - r + 3 * diff)) | (in_b & (r - g + 5 * diff));
        // Both indices are in bounds by construction (hh ≤ 6·diff ≤ 1530); the masks let the
        // compiler see it.
        let hue_index =
            ((diff as usize) * HUE_ROW + hh as usize) & (HUE_LEN.next_power_of_two() - 1);
        let sv_index = usize::from(u16::from(v) << 8 | (diff as u16));
        self.sv[sv_index] & self.hue.get(hue_index).copied().unwrap_or(0)
    }
}

/// One pass over the image: for every pixel, the bits of the ranges of `table` its HSV colour
/// lies in (bit `i` for range `i`). The channels are read in the view's order.
pub fn classify(rgb: &RgbView<'_>, table: &RangeTable) -> Image<u8> {
    let mut out = Image::filled(0, 0, 0u8);
    classify_into(rgb, table, &mut out);
    out
}

/// [`classify`] into an existing image (resized to the input), reusing its buffer (eight
/// pixels per pair of vector gathers where the CPU can: [`Isa::active`](crate::simd::Isa::active)).
pub fn classify_into(rgb: &RgbView<'_>, table: &RangeTable, out: &mut Image<u8>) {
    classify_into_on(crate::simd::Isa::active(), rgb, table, out);
}

/// [`classify_into`] on the given path (for tests and benchmarks; a path the CPU lacks runs
/// the portable code).
#[doc(hidden)]
pub fn classify_into_on(
    isa: crate::simd::Isa,
    rgb: &RgbView<'_>,
    table: &RangeTable,
    out: &mut Image<u8>,
) {
    let (w, h) = (rgb.width(), rgb.height());
    out.resize_for_overwrite(w, h, 0);
    let (ri, bi) = rgb.order().red_blue();
    for y in 0..h {
        let (src, dst) = (rgb.row(y), out.row_mut(y));
        let done =
            crate::simd::range_classes(isa, &table.sv[..], &table.hue[..], src, ri == 2, dst);
        let (src, dst) = (&src[3 * done..], &mut dst[done..]);
        for (o, p) in dst.iter_mut().zip(src.chunks_exact(3)) {
            let p: &[u8; 3] = p.try_into().unwrap_or(&[0; 3]);
            *o = table.bits(p[ri], p[1], p[bi]);
        }
    }
}

/// The range bits of every one of the 2^24 colours: one lookup per pixel. Built from a
/// [`RangeTable`] (so exactly its result) in parallel, in a few tens of milliseconds, and 16 MiB
/// large: worth it for a stream of frames, not for one (the detector switches to it after a few
/// frames with the same ranges).
pub struct ColourTable {
    bits: Box<[u8]>,
    ranges: Vec<HsvRange>,
}

impl std::fmt::Debug for ColourTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColourTable")
            .field("ranges", &self.ranges)
            .finish_non_exhaustive()
    }
}

impl ColourTable {
    /// Tabulates `table` over all colours (rayon over the red channel).
    pub fn new(table: &RangeTable) -> Self {
        use rayon::prelude::*;
        // Three bytes more than the colours: a vector gather reads four bytes at an index.
        let mut bits = vec![0u8; crate::simd::GATHER_TABLE_LEN].into_boxed_slice();
        bits[..1 << 24]
            .par_chunks_mut(1 << 16)
            .enumerate()
            .for_each(|(b, plane)| {
                let b = b as u8;
                for (gr, o) in plane.iter_mut().enumerate() {
                    *o = table.bits(gr as u8, (gr >> 8) as u8, b);
                }
            });
        Self {
            bits,
            ranges: table.ranges.clone(),
        }
    }

    /// [`ColourTable::classify_into`] of the image whose channels are first mapped through
    /// `luts` (red, green, blue: a per-channel correction), without writing that image.
    pub fn classify_mapped_into(
        &self,
        rgb: &RgbView<'_>,
        luts: &[[u8; 256]; 3],
        out: &mut Image<u8>,
    ) {
        let (w, h) = (rgb.width(), rgb.height());
        out.resize_for_overwrite(w, h, 0);
        let (ri, bi) = rgb.order().red_blue();
        let [lr, lg, lb] = luts;
        for y in 0..h {
            let src = rgb.row(y);
            let dst = out.row_mut(y);
            for (o, p) in dst.iter_mut().zip(src.chunks_exact(3)) {
                let i = (usize::from(lb[usize::from(p[bi])]) << 16)
                    | (usize::from(lg[usize::from(p[1])]) << 8)
                    | usize::from(lr[usize::from(p[ri])]);
                *o = self.bits[i & 0xFF_FFFF];
            }
        }
    }

    /// The ranges tabulated, in bit order.
    pub fn ranges(&self) -> &[HsvRange] {
        &self.ranges
    }

    /// [`classify_into`], by table lookup (eight pixels per vector gather where the CPU can:
    /// [`Isa::active`](crate::simd::Isa::active)).
    pub fn classify_into(&self, rgb: &RgbView<'_>, out: &mut Image<u8>) {
        self.classify_into_on(crate::simd::Isa::active(), rgb, out);
    }

    /// [`ColourTable::classify_into`] on the given path (for tests and benchmarks; a path the
    /// CPU lacks runs the portable code).
    #[doc(hidden)]
    pub fn classify_into_on(&self, isa: crate::simd::Isa, rgb: &RgbView<'_>, out: &mut Image<u8>) {
        let (w, h) = (rgb.width(), rgb.height());
        out.resize_for_overwrite(w, h, 0);
        for y in 0..h {
            self.classify_row(isa, rgb.row(y), rgb.order(), out.row_mut(y));
        }
    }

    /// [`ColourTable::classify_into`], with the pixels having any of `bits[k]` packed into
    /// `masks[k]` in the same pass (each a [`BitMask::from_classes_into`] of the classes
    /// written): 64 pixels per step where the CPU can, the classes packed while in registers.
    pub fn classify_packed_into<const N: usize>(
        &self,
        rgb: &RgbView<'_>,
        bits: [u8; N],
        out: &mut Image<u8>,
        masks: [&mut BitMask; N],
    ) {
        self.classify_packed_into_on(crate::simd::Isa::active(), rgb, bits, out, masks);
    }

    /// [`ColourTable::classify_packed_into`] on the given path (for tests and benchmarks; a
    /// path the CPU lacks runs the portable code).
    #[doc(hidden)]
    pub fn classify_packed_into_on<const N: usize>(
        &self,
        isa: crate::simd::Isa,
        rgb: &RgbView<'_>,
        bits: [u8; N],
        out: &mut Image<u8>,
        mut masks: [&mut BitMask; N],
    ) {
        let (w, h) = (rgb.width(), rgb.height());
        out.resize_for_overwrite(w, h, 0);
        // Every word is written below (the gather's whole words, then `pack_row_many`'s).
        for m in &mut masks {
            m.resize_for_overwrite(w, h);
        }
        let bgr = rgb.order() == ChannelOrder::Bgr;
        for y in 0..h {
            let (src, dst) = (rgb.row(y), out.row_mut(y));
            let mut rows = masks.each_mut().map(|m| m.row_mut(y));
            let done = crate::simd::gather_pack(isa, &self.bits, src, bgr, dst, bits, &mut rows);
            // The row's last pixels (under 64, or all of them on the portable path).
            let dst = &mut dst[done..];
            self.classify_row(isa, &src[3 * done..], rgb.order(), dst);
            crate::bits::pack_row_many(dst, bits, rows.map(|r| &mut r[done / 64..]));
        }
    }

    /// The classes of one row's pixels `src` (in `order`) into `dst`.
    fn classify_row(&self, isa: crate::simd::Isa, src: &[u8], order: ChannelOrder, dst: &mut [u8]) {
        let (ri, bi) = order.red_blue();
        let done = crate::simd::gather_classes(isa, &self.bits, src, ri == 2, dst);
        let (src, dst) = (&src[3 * done..], &mut dst[done..]);
        let n = dst.len();
        if ri == 0 && n > 1 {
            // The table's index is the pixel's three bytes read as one little-endian
            // number: one four-byte load per pixel (the last pixel of the row has no fourth
            // byte to read, so it takes the general way).
            for (x, o) in dst[..n - 1].iter_mut().enumerate() {
                let q: [u8; 4] = src[3 * x..3 * x + 4].try_into().unwrap_or([0; 4]);
                *o = self.bits[(u32::from_le_bytes(q) & 0xFF_FFFF) as usize];
            }
        }
        let first = if ri == 0 && n > 1 { n - 1 } else { 0 };
        for (o, p) in dst[first..]
            .iter_mut()
            .zip(src[3 * first..].chunks_exact(3))
        {
            let i = (usize::from(p[bi]) << 16) | (usize::from(p[1]) << 8) | usize::from(p[ri]);
            *o = self.bits[i & 0xFF_FFFF];
        }
    }
}

/// The mask of the pixels of a [`classify`] image that have any of the bits of `bits`.
pub fn select(classes: &Image<u8>, bits: u8) -> Mask {
    let mut out = Mask::empty();
    select_into(classes, bits, &mut out);
    out
}

/// [`select`] into an existing mask, reusing its buffer.
pub fn select_into(classes: &Image<u8>, bits: u8, out: &mut Mask) {
    out.resize_for_overwrite(classes.width(), classes.height(), 0);
    for (o, &c) in out.data_mut().iter_mut().zip(classes.data()) {
        *o = u8::from(c & bits != 0);
    }
}

/// Converts every pixel to HSV once and writes one mask per range (1 where the pixel's HSV lies
/// in the range), like `cv2.inRange` after `cv2.cvtColor` for each range. The channels are
/// read in the view's order.
///
/// ```
/// use fruitcount_vision::hsv::{self, HsvRange};
/// use fruitcount_vision::RgbView;
/// // Pure red is H 0, S 255, V 255 in OpenCV's 8-bit HSV; a red range wrapping through 0
/// // (h_min > h_max) takes it, a green one does not.
/// let pixels = [255u8, 0, 0, 0, 255, 0];
/// let red = HsvRange { h_min: 170, h_max: 10, s_min: 100, s_max: 255, v_min: 100, v_max: 255 };
/// let green = HsvRange { h_min: 50, h_max: 70, s_min: 100, s_max: 255, v_min: 100, v_max: 255 };
/// let masks = hsv::threshold(&RgbView::new(2, 1, &pixels)?, &[red, green]);
/// assert_eq!(masks[0].data(), &[1, 0]);
/// assert_eq!(masks[1].data(), &[0, 1]);
/// assert_eq!(hsv::rgb_to_hsv([255, 0, 0]), hsv::Hsv { h: 0, s: 255, v: 255 });
/// # Ok::<(), fruitcount_vision::VisionError>(())
/// ```
pub fn threshold(rgb: &RgbView<'_>, ranges: &[HsvRange]) -> Vec<Mask> {
    let mut masks = Vec::with_capacity(ranges.len());
    for chunk in ranges.chunks(RangeTable::MAX_RANGES) {
        let classes = classify(rgb, &RangeTable::new(chunk));
        masks.extend((0..chunk.len()).map(|i| select(&classes, 1 << i)));
    }
    masks
}
