//! Phase 0: colour constancy from the scene itself. The plant cards are white, so a frame
//! measures its own exposure and white balance from its brightest neutral pixels (the cards,
//! or, where none is visible, the brightest near-neutral surfaces: a robust whole-frame
//! estimate) and is mapped, channel by channel, to the white the colour ranges were fitted on.
//!
//! The estimate: on a grid of every 4th pixel of every 4th row, the pixels whose chroma
//! (max − min) is at most a third of their brightness (max) and that are not dark are the
//! neutral candidates; the exposure is the 95th percentile of their green, and the balance the
//! per-channel mean of the candidates with no clipped channel whose green is at least half that
//! (where the cards clip, these are mostly card and leaf mixed: their chroma then varies with
//! the view, 0.92–0.96 red / green in the competition camera's frames). Its gains are
//! `reference / white` per channel. Gains within `constancy_tolerance` of 1 leave the frame as it
//! is, so frames of the camera the ranges were fitted on are classified exactly as without the
//! step.

use super::params::Params;
use crate::image::{ChannelOrder, RgbView};

/// Grid step of the samples, pixels, in both directions.
const STEP: usize = 4;
/// Least brightness (max channel) of a neutral candidate, 0..255.
const MIN_BRIGHTNESS: u8 = 40;
/// A channel at or above this is clipped: it tells nothing of the balance.
const CLIPPED: u8 = 250;
/// Fewest neutral samples for an estimate.
const MIN_SAMPLES: usize = 64;

/// What a frame shows of its white, and the gains that map it to the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WhiteEstimate {
    /// The 95th percentile of the neutral pixels' green, 0..255 (the white cards' level).
    pub brightness: f32,
    /// The balance of the bright unclipped neutral pixels: red / green and blue / green (None
    /// when too few are unclipped).
    pub chroma: Option<[f32; 2]>,
    /// Gains per channel (RGB) to the reference white.
    pub gains: [f32; 3],
    /// How many sampled pixels were neutral.
    pub samples: usize,
}

/// The white of `rgb` and its gains to the reference of `p`; None when the frame shows too few
/// neutral pixels to tell.
///
/// Exposure and balance are measured apart, because the cards of a well-exposed frame are
/// clipped: the balance (red / green, blue / green) from the bright neutral pixels with no
/// clipped channel, the exposure from the 95th percentile of the neutral pixels' green, which a
/// too-dark frame lowers; a frame brighter than the reference is left as bright (its cards
/// clip, and the colour ranges hold above).
pub fn estimate(rgb: &RgbView<'_>, p: &Params) -> Option<WhiteEstimate> {
    estimate_on(crate::simd::Isa::active(), rgb, p)
}

/// [`estimate`] with its samples tested on the given path (for tests and benchmarks; a path
/// the CPU lacks runs the portable code).
#[doc(hidden)]
pub fn estimate_on(isa: crate::simd::Isa, rgb: &RgbView<'_>, p: &Params) -> Option<WhiteEstimate> {
    let (w, h) = (rgb.width(), rgb.height());
    let bgr = rgb.order() == ChannelOrder::Bgr;
    // The candidates as r | g << 8 | b << 16, in sampling order. Every sample is written to the
    // next free place and kept only when it is a candidate: no branch on the pixel, whose
    // neutrality changes from one sample to the next (the vector path stores eight at a time).
    let mut cands: Vec<u32> = vec![0; (w / STEP + 1) * (h / STEP + 1) + 8];
    let mut n = 0usize;
    for y in (STEP / 2..h).step_by(STEP) {
        let row = rgb.row(y);
        let (done, kept) = crate::simd::neutral_samples(
            isa,
            row,
            STEP / 2,
            STEP,
            bgr,
            MIN_BRIGHTNESS,
            &mut cands[n..],
        );
        n += kept;
        // The other samples x = STEP / 2 + k STEP < w: each the first pixel of a chunk of STEP
        // (the last chunk, shorter, still holds a whole pixel).
        let Some(from) = row.get(3 * (STEP / 2 + STEP * done)..) else {
            continue;
        };
        for px in from.chunks(3 * STEP) {
            let &[a, g, b, ..] = px else {
                continue;
            };
            let (r, b) = if bgr { (b, a) } else { (a, b) };
            let max = r.max(g).max(b);
            let min = r.min(g).min(b);
            let neutral = (max >= MIN_BRIGHTNESS) & (u32::from(max - min) * 3 <= u32::from(max));
            cands[n] = u32::from(r) | u32::from(g) << 8 | u32::from(b) << 16;
            n += usize::from(neutral);
        }
    }
    cands.truncate(n);
    let channels = |c: u32| [c as u8, (c >> 8) as u8, (c >> 16) as u8];
    // The candidates' green, in four interleaved histograms (a run of equal values, as on a
    // card, does not wait on one counter).
    let mut sub = [[0u32; 256]; 4];
    for (i, &c) in cands.iter().enumerate() {
        sub[i & 3][usize::from(channels(c)[1])] += 1;
    }
    let hist: [u32; 256] = std::array::from_fn(|v| sub.iter().map(|s| s[v]).sum());
    if cands.len() < MIN_SAMPLES {
        return None;
    }
    let brightness = percentile(&hist, cands.len(), 0.95) as f32;
    // The balance: bright neutral pixels (at least half the white's level) with no clipped
    // channel. Without a branch on the pixel, in integers: the brightness is a whole level, so
    // `green ≥ brightness / 2` is `2 green ≥ brightness`, and the sums (at most 255 per sample)
    // are exact, as they were in floating point.
    let twice_floor = brightness as u32;
    let (mut sum, mut n) = ([0u32; 3], 0u32);
    for &c in &cands {
        let c = channels(c);
        let unclipped = (c[0] < CLIPPED) & (c[1] < CLIPPED) & (c[2] < CLIPPED);
        let keep = u32::from(unclipped & (2 * u32::from(c[1]) >= twice_floor));
        for k in 0..3 {
            sum[k] += keep * u32::from(c[k]);
        }
        n += keep;
    }
    let sum = sum.map(f64::from);
    let chroma = (n as usize >= MIN_SAMPLES / 4 && sum[1] > 0.0)
        .then(|| [(sum[0] / sum[1]) as f32, (sum[2] / sum[1]) as f32]);
    let [rr, rb] = p.constancy_chroma;
    let balance = chroma.map_or([1.0; 3], |[r, b]| [rr / r, 1.0, rb / b]);
    let exposure = (p.constancy_brightness / brightness.max(1.0)).max(1.0);
    Some(WhiteEstimate {
        brightness,
        chroma,
        gains: balance.map(|g| g * exposure),
        samples: cands.len(),
    })
}

/// The value below which `q` of the `n` counts of `hist` lie.
fn percentile(hist: &[u32; 256], n: usize, q: f64) -> usize {
    let target = (n as f64 * q) as u32;
    let mut acc = 0u32;
    for (v, &c) in hist.iter().enumerate() {
        acc += c;
        if acc > target {
            return v;
        }
    }
    255
}

/// The gains the detector applies to `rgb`: those of its estimate when `p` has the constancy
/// on and they differ from 1 by more than the tolerance, else None (the frame is left as it is).
pub fn gains_for(rgb: &RgbView<'_>, p: &Params) -> Option<[f32; 3]> {
    if !p.colour_constancy {
        return None;
    }
    estimate(rgb, p)
        .map(|e| e.gains)
        .filter(|g| needs_correction(g, p))
}

/// Whether gains differ from 1 by more than the tolerance (so the frame is corrected).
pub fn needs_correction(gains: &[f32; 3], p: &Params) -> bool {
    gains
        .iter()
        .any(|g| (g - 1.0).abs() > p.constancy_tolerance)
}

/// The per-channel tables (red, green, blue) that multiply a value by its gain, rounded and
/// clamped to 8 bits.
pub fn luts(gains: &[f32; 3]) -> [[u8; 256]; 3] {
    gains.map(|g| {
        let mut lut = [0u8; 256];
        for (v, o) in lut.iter_mut().enumerate() {
            *o = (v as f32 * g + 0.5).clamp(0.0, 255.0) as u8;
        }
        lut
    })
}

/// `rgb` with each channel multiplied by its gain (RGB order of `gains`), into `out` (same
/// channel order as `rgb`).
pub fn apply(rgb: &RgbView<'_>, gains: &[f32; 3], out: &mut Vec<u8>) {
    let luts = luts(gains);
    let (l0, l2) = match rgb.order() {
        ChannelOrder::Rgb => (&luts[0], &luts[2]),
        ChannelOrder::Bgr => (&luts[2], &luts[0]),
    };
    let l1 = &luts[1];
    let row_len = rgb.width() * 3;
    out.resize(row_len * rgb.height(), 0);
    for (y, dst) in out.chunks_exact_mut(row_len).enumerate() {
        for (o, px) in dst
            .chunks_exact_mut(3)
            .zip(rgb.row(y)[..row_len].chunks_exact(3))
        {
            o[0] = l0[px[0] as usize];
            o[1] = l1[px[1] as usize];
            o[2] = l2[px[2] as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A frame: the left half a white card of colour `card`, the right half green leaves.
    fn frame(card: [u8; 3]) -> (usize, usize, Vec<u8>) {
        let (w, h) = (64, 48);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for _y in 0..h {
            for x in 0..w {
                rgb.extend_from_slice(if x < w / 2 { &card } else { &[60, 140, 50] });
            }
        }
        (w, h, rgb)
    }

    #[test]
    fn the_card_gives_the_gains_to_the_reference_white() {
        let p = Params::default();
        let (w, h, rgb) = frame([150, 120, 100]);
        let view = RgbView::new(w, h, &rgb).unwrap();
        let e = estimate(&view, &p).unwrap();
        assert_eq!(e.brightness, 120.0);
        assert_eq!(e.chroma, Some([1.25, 100.0 / 120.0]));
        assert!(needs_correction(&e.gains, &p));
        let mut out = Vec::new();
        apply(&view, &e.gains, &mut out);
        // The card now has the reference balance and brightness.
        let [rr, rb] = p.constancy_chroma;
        let g = p.constancy_brightness;
        let want = [rr * g, g, rb * g].map(|v| (v + 0.5) as u8);
        for k in 0..3 {
            assert!(out[k].abs_diff(want[k]) <= 1, "{:?} vs {want:?}", &out[..3]);
        }
        // Leaves are not neutral: they do not move the estimate, and keep their hue order.
        let leaf = &out[(w - 1) * 3..w * 3];
        assert!(leaf[1] > leaf[0] && leaf[1] > leaf[2]);
    }

    #[test]
    fn bgr_frames_give_the_same_estimate() {
        let p = Params::default();
        let (w, h, rgb) = frame([150, 120, 100]);
        let bgr: Vec<u8> = rgb.chunks(3).flat_map(|c| [c[2], c[1], c[0]]).collect();
        let a = estimate(&RgbView::new(w, h, &rgb).unwrap(), &p).unwrap();
        let view = RgbView::new(w, h, &bgr)
            .unwrap()
            .with_order(ChannelOrder::Bgr);
        let b = estimate(&view, &p).unwrap();
        assert_eq!(a, b);
        let mut out = Vec::new();
        apply(&view, &b.gains, &mut out);
        let mut want = Vec::new();
        apply(&RgbView::new(w, h, &rgb).unwrap(), &a.gains, &mut want);
        let want_bgr: Vec<u8> = want.chunks(3).flat_map(|c| [c[2], c[1], c[0]]).collect();
        assert_eq!(out, want_bgr);
    }

    /// [`estimate`] as first written: every sample indexed, the balance summed in floating
    /// point behind a branch.
    fn reference_estimate(rgb: &RgbView<'_>, p: &Params) -> Option<WhiteEstimate> {
        let (w, h) = (rgb.width(), rgb.height());
        let (ri, bi) = rgb.order().red_blue();
        let mut cands = Vec::new();
        for y in (STEP / 2..h).step_by(STEP) {
            let row = rgb.row(y);
            for x in (STEP / 2..w).step_by(STEP) {
                let c = [row[3 * x + ri], row[3 * x + 1], row[3 * x + bi]];
                let max = c[0].max(c[1]).max(c[2]);
                let min = c[0].min(c[1]).min(c[2]);
                if max >= MIN_BRIGHTNESS && u32::from(max - min) * 3 <= u32::from(max) {
                    cands.push(c);
                }
            }
        }
        let mut hist = [0u32; 256];
        for c in &cands {
            hist[usize::from(c[1])] += 1;
        }
        if cands.len() < MIN_SAMPLES {
            return None;
        }
        let brightness = percentile(&hist, cands.len(), 0.95) as f32;
        let floor = brightness * 0.5;
        let (mut sum, mut n) = ([0f64; 3], 0usize);
        for c in &cands {
            if c.iter().all(|&v| v < CLIPPED) && f32::from(c[1]) >= floor {
                for k in 0..3 {
                    sum[k] += f64::from(c[k]);
                }
                n += 1;
            }
        }
        let chroma = (n >= MIN_SAMPLES / 4 && sum[1] > 0.0)
            .then(|| [(sum[0] / sum[1]) as f32, (sum[2] / sum[1]) as f32]);
        let [rr, rb] = p.constancy_chroma;
        let balance = chroma.map_or([1.0; 3], |[r, b]| [rr / r, 1.0, rb / b]);
        let exposure = (p.constancy_brightness / brightness.max(1.0)).max(1.0);
        Some(WhiteEstimate {
            brightness,
            chroma,
            gains: balance.map(|g| g * exposure),
            samples: cands.len(),
        })
    }

    #[test]
    fn the_estimate_is_the_straightforward_one_on_random_frames() {
        let p = Params::default();
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut estimated = 0;
        for _ in 0..400 {
            let (w, h) = (1 + (next() % 90) as usize, 1 + (next() % 90) as usize);
            let pad = (next() % 4) as usize;
            let stride = 3 * w + pad;
            // Near-neutral pixels of any level (clipped ones too) among coloured ones.
            let data: Vec<u8> = (0..stride * h / 3 + 1)
                .flat_map(|_| {
                    let r = next();
                    let level = (r & 0xFF) as u8;
                    if r >> 8 & 3 == 0 {
                        [level, (r >> 16) as u8, (r >> 24) as u8]
                    } else {
                        let jitter = |k: u32| level.saturating_sub((r >> k & 0x1F) as u8);
                        [jitter(10), jitter(20), jitter(30)]
                    }
                })
                .take(stride * h)
                .collect();
            for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
                let view = RgbView::with_stride(w, h, stride, &data)
                    .unwrap()
                    .with_order(order);
                let want = reference_estimate(&view, &p);
                for isa in [crate::simd::Isa::Portable, crate::simd::Isa::Avx2] {
                    let got = estimate_on(isa, &view, &p);
                    assert_eq!(got, want, "{isa:?} {w}×{h}+{pad} {order:?}");
                }
                estimated += usize::from(want.is_some_and(|e| e.chroma.is_some()));
            }
        }
        // Enough of the frames have a white and a balance for the comparison to mean something.
        assert!(estimated > 100, "{estimated}");
    }

    #[test]
    fn a_frame_without_neutral_pixels_is_not_estimated() {
        let p = Params::default();
        let (w, h) = (32, 32);
        let rgb: Vec<u8> = (0..w * h).flat_map(|_| [60u8, 140, 50]).collect();
        assert!(estimate(&RgbView::new(w, h, &rgb).unwrap(), &p).is_none());
    }
}
