//! Run-time CPU dispatch, and the crate's only `unsafe`: the vector kernels for x86-64 CPUs with
//! AVX2, beside the portable code that every machine runs and that gives the same bytes.
//!
//! The build targets baseline x86-64 (and any other architecture), so the AVX2 code is compiled
//! for AVX2 in its own functions (`#[target_feature]`) and called only after the CPU has said it
//! has AVX2 (`is_x86_feature_detected!`). [`Isa::active`] is the path of this process: the best
//! the CPU has, unless the environment variable `FRUITCOUNT_SIMD=portable` forces the portable
//! one (read once). Each kernel also takes the path as an argument, so that tests run both on
//! the same input and compare them.
//!
//! Kernels:
//! - [`gather_classes`]: the colour table's lookup of 8 pixels at a time (three-byte pixels
//!   shuffled into eight 32-bit indices, one gather from the table, the eight low bytes
//!   stored). The portable loop does one pixel at a time.
//! - [`gather_pack`]: the same lookup of 64 pixels at a time, whose classes are also packed
//!   into bit-mask words while in registers (one compare and one byte mask per 32 pixels and
//!   selection), so the detector's masks need no second pass over the classes.
//! - [`range_classes`]: the two small tables' lookup (the first frames' classes, before the
//!   colour table is built) of 8 pixels at a time: V, min, the hue's sector numerator and the
//!   two indices in 32-bit lanes, one gather from each table.
//! - [`neutral_samples`]: the colour constancy's samples of a row, 8 per gather, tested for
//!   neutrality in 32-bit lanes and the candidates compacted in order (one permute).
#![allow(unsafe_code)]

use std::sync::OnceLock;

/// An instruction set a kernel can run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// Plain Rust for the build's target: runs on every CPU.
    Portable,
    /// x86-64 with AVX2 (Intel since 2013, AMD since 2015).
    Avx2,
}

impl Isa {
    /// Its name: `portable` or `avx2`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
        }
    }

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            Isa::Avx2 => avx2_detected(),
        }
    }

    /// The path of this process: AVX2 where the CPU has it, unless `FRUITCOUNT_SIMD` is
    /// `portable` (any other value, or none, lets the CPU choose).
    pub fn active() -> Isa {
        static ACTIVE: OnceLock<Isa> = OnceLock::new();
        *ACTIVE.get_or_init(|| {
            let forced = std::env::var("FRUITCOUNT_SIMD").is_ok_and(|v| v.trim() == "portable");
            if !forced && Isa::Avx2.available() {
                Isa::Avx2
            } else {
                Isa::Portable
            }
        })
    }
}

#[cfg(target_arch = "x86_64")]
fn avx2_detected() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(not(target_arch = "x86_64"))]
fn avx2_detected() -> bool {
    false
}

/// Bytes a table given to [`gather_classes`] must have: every 24-bit index and the three bytes
/// after it (a gather reads four bytes).
pub const GATHER_TABLE_LEN: usize = (1 << 24) + 3;

/// `dst[x] = table[r | g << 8 | b << 16]` for the pixels `x` of `src` (three bytes each, red
/// first, or blue first when `bgr`), as far as the vector path goes: it returns how many
/// pixels it did (0 on the portable path, or when `table` is shorter than
/// [`GATHER_TABLE_LEN`]); the caller does the rest.
pub fn gather_classes(isa: Isa, table: &[u8], src: &[u8], bgr: bool, dst: &mut [u8]) -> usize {
    if isa != Isa::Avx2 || table.len() < GATHER_TABLE_LEN || !avx2_detected() {
        return 0;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU has AVX2 (checked just above), the only requirement of the
        // `#[target_feature(enable = "avx2")]` function beyond its arguments, which are slices.
        unsafe { avx2::gather_classes(table, src, bgr, dst) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (src, bgr, dst);
        0
    }
}

/// [`gather_classes`] that also packs the classes it writes into bit rows, 64 pixels per word
/// ([`crate::bits`]' layout), in the same pass: for every block `j` of 64 pixels it did,
/// `words[k][j]` has bit `t` set where `dst[64 j + t] & bits[k] != 0`. Returns how many pixels
/// it did, a multiple of 64 (0 on the portable path, or when `table` is shorter than
/// [`GATHER_TABLE_LEN`]); the caller does the rest of the row, classes and words.
pub fn gather_pack<const N: usize>(
    isa: Isa,
    table: &[u8],
    src: &[u8],
    bgr: bool,
    dst: &mut [u8],
    bits: [u8; N],
    words: &mut [&mut [u64]; N],
) -> usize {
    if isa != Isa::Avx2 || table.len() < GATHER_TABLE_LEN || !avx2_detected() {
        return 0;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU has AVX2 (checked just above), the only requirement of the
        // `#[target_feature(enable = "avx2")]` function beyond its arguments, which are slices.
        unsafe { avx2::gather_pack(table, src, bgr, dst, bits, words) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (src, bgr, dst, bits, words);
        0
    }
}

/// The colour constancy's neutral candidates among the samples of one row: of the pixels
/// `first + step · k` of `row` (three bytes each, red first, or blue first when `bgr`), those
/// whose largest channel is at least `min_max` and at least three times their chroma
/// (max − min), each written as `r | g << 8 | b << 16` to `out`, in order, as far as the vector
/// path goes. Returns how many samples it looked at (from k = 0) and how many it wrote (0 and 0
/// on the portable path); the caller does the rest.
pub fn neutral_samples(
    isa: Isa,
    row: &[u8],
    first: usize,
    step: usize,
    bgr: bool,
    min_max: u8,
    out: &mut [u32],
) -> (usize, usize) {
    // The vector path's byte offsets are 32-bit lanes.
    if isa != Isa::Avx2 || !avx2_detected() || step == 0 || row.len() > i32::MAX as usize {
        return (0, 0);
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU has AVX2 (checked just above), the only requirement of the
        // `#[target_feature(enable = "avx2")]` function beyond its arguments, which are slices.
        unsafe { avx2::neutral_samples(row, first, step, bgr, min_max, out) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (row, first, bgr, min_max, out);
        (0, 0)
    }
}

/// Per mask of eight lanes, the indices of its set lanes in order (then zeros), a byte each.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const COMPACT: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut m = 0;
    while m < 256 {
        let (mut lane, mut at) = (0, 0);
        while lane < 8 {
            if m >> lane & 1 == 1 {
                t[m] |= (lane as u64) << (8 * at);
                at += 1;
            }
            lane += 1;
        }
        m += 1;
    }
    t
};

/// Bytes the `sv` table given to [`range_classes`] must have (index `v << 8 | diff`, and the
/// three bytes after it).
pub const RANGE_SV_LEN: usize = 256 * 256 + 3;
/// Bytes the `hue` table given to [`range_classes`] must have (index `diff · 1536 + h″` is at
/// most 393 210, and the three bytes after it).
pub const RANGE_HUE_LEN: usize = 256 * 1536;

/// The two small tables' classes ([`RangeTable`](crate::hsv::RangeTable)) of the pixels of
/// `src` into `dst`, as far as the vector path goes: per pixel `sv[v << 8 | diff] &
/// hue[diff · 1536 + h″]`, with V the largest channel, diff = V − min and h″ the hue's sector
/// numerator (`g − b + diff` when V = R, else `b − r + 3 diff` when V = G, else
/// `r − g + 5 diff`). Returns how many pixels it did (0 on the portable path or with short
/// tables); the caller does the rest.
pub fn range_classes(
    isa: Isa,
    sv: &[u8],
    hue: &[u8],
    src: &[u8],
    bgr: bool,
    dst: &mut [u8],
) -> usize {
    if isa != Isa::Avx2 || sv.len() < RANGE_SV_LEN || hue.len() < RANGE_HUE_LEN || !avx2_detected()
    {
        return 0;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU has AVX2 (checked just above), the only requirement of the
        // `#[target_feature(enable = "avx2")]` function beyond its arguments, which are slices
        // (their lengths checked above too).
        unsafe { avx2::range_classes(sv, hue, src, bgr, dst) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (src, bgr, dst);
        0
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    /// Eight pixels' bytes (24, loaded as the 16 at their start in the low lane and the 16 at
    /// their end in the high lane: pixels 4..8 at bytes 4..16 of it) into eight 32-bit numbers
    /// r | g << 8 | b << 16.
    #[target_feature(enable = "avx2")]
    fn pixel_shuffle(bgr: bool) -> __m256i {
        if bgr {
            _mm256_setr_epi8(
                2, 1, 0, -1, 5, 4, 3, -1, 8, 7, 6, -1, 11, 10, 9, -1, 6, 5, 4, -1, 9, 8, 7, -1, 12,
                11, 10, -1, 15, 14, 13, -1,
            )
        } else {
            _mm256_setr_epi8(
                0, 1, 2, -1, 3, 4, 5, -1, 6, 7, 8, -1, 9, 10, 11, -1, 4, 5, 6, -1, 7, 8, 9, -1, 10,
                11, 12, -1, 13, 14, 15, -1,
            )
        }
    }

    /// The eight pixels at byte `at` of `src` (see [`pixel_shuffle`]).
    ///
    /// # Safety
    /// `at + 24 ≤ src.len()`.
    #[target_feature(enable = "avx2")]
    unsafe fn eight_pixels(src: &[u8], at: usize, shuffle: __m256i) -> __m256i {
        debug_assert!(at + 24 <= src.len());
        let sp = src.as_ptr();
        // SAFETY: at + 24 ≤ src.len() (the caller's promise), so both unaligned 16-byte loads
        // (bytes at..at + 16 and at + 8..at + 24) are inside `src`.
        let (lo, hi) = unsafe {
            (
                _mm_loadu_si128(sp.add(at).cast()),
                _mm_loadu_si128(sp.add(at + 8).cast()),
            )
        };
        _mm256_shuffle_epi8(_mm256_set_m128i(hi, lo), shuffle)
    }

    /// The low bytes of eight 32-bit lanes, as eight bytes.
    #[target_feature(enable = "avx2")]
    fn low_bytes(v: __m256i) -> __m128i {
        let pick = _mm256_setr_epi8(
            0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 4, 8, 12, -1, -1, -1,
            -1, -1, -1, -1, -1, -1, -1, -1, -1,
        );
        let b = _mm256_shuffle_epi8(v, pick);
        _mm_unpacklo_epi32(_mm256_castsi256_si128(b), _mm256_extracti128_si256::<1>(b))
    }

    /// See [`super::range_classes`]; the tables are at least `RANGE_SV_LEN` and
    /// `RANGE_HUE_LEN` long.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn range_classes(
        sv: &[u8],
        hue: &[u8],
        src: &[u8],
        bgr: bool,
        dst: &mut [u8],
    ) -> usize {
        debug_assert!(sv.len() >= super::RANGE_SV_LEN && hue.len() >= super::RANGE_HUE_LEN);
        let byte = _mm256_set1_epi32(0xFF);
        let (svp, hp) = (sv.as_ptr(), hue.as_ptr());
        eight_at_a_time(src, bgr, dst, |px| {
            let r = _mm256_and_si256(px, byte);
            let g = _mm256_and_si256(_mm256_srli_epi32::<8>(px), byte);
            let b = _mm256_srli_epi32::<16>(px);
            let v = _mm256_max_epi32(_mm256_max_epi32(r, g), b);
            let diff = _mm256_sub_epi32(v, _mm256_min_epi32(_mm256_min_epi32(r, g), b));
            // The sector, as in `RangeTable::bits`: red when V = R, else green when V = G.
            let in_r = _mm256_cmpeq_epi32(v, r);
            let in_g = _mm256_andnot_si256(in_r, _mm256_cmpeq_epi32(v, g));
            let d3 = _mm256_add_epi32(diff, _mm256_slli_epi32::<1>(diff));
            let d5 = _mm256_add_epi32(diff, _mm256_slli_epi32::<2>(diff));
            let h_r = _mm256_add_epi32(_mm256_sub_epi32(g, b), diff);
            let h_g = _mm256_add_epi32(_mm256_sub_epi32(b, r), d3);
            let h_b = _mm256_add_epi32(_mm256_sub_epi32(r, g), d5);
            let hh = _mm256_blendv_epi8(_mm256_blendv_epi8(h_b, h_g, in_g), h_r, in_r);
            // diff · 1536 + h″ and v << 8 | diff.
            let hue_i = _mm256_add_epi32(
                _mm256_add_epi32(_mm256_slli_epi32::<10>(diff), _mm256_slli_epi32::<9>(diff)),
                hh,
            );
            let sv_i = _mm256_or_si256(_mm256_slli_epi32::<8>(v), diff);
            // SAFETY: v and diff are at most 255 and h″ at most 6 · diff, so sv_i ≤ 65 535 and
            // hue_i ≤ 393 210; with the tables' lengths (65 539 and 393 216 bytes at least)
            // each 4-byte read at the table + index is inside the table. No alignment needed.
            let (s, hb) = unsafe {
                (
                    _mm256_i32gather_epi32::<1>(svp.cast(), sv_i),
                    _mm256_i32gather_epi32::<1>(hp.cast(), hue_i),
                )
            };
            _mm256_and_si256(s, hb)
        })
    }

    /// See [`super::gather_classes`]; `table.len() >= GATHER_TABLE_LEN`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn gather_classes(
        table: &[u8],
        src: &[u8],
        bgr: bool,
        dst: &mut [u8],
    ) -> usize {
        debug_assert!(table.len() >= super::GATHER_TABLE_LEN);
        let tp = table.as_ptr();
        eight_at_a_time(src, bgr, dst, |idx| {
            // SAFETY: every index is below 2^24 (its top byte is zeroed), and the table has
            // at least 2^24 + 3 bytes, so each 4-byte read at `tp + index` is inside it; a
            // gather has no alignment requirement.
            unsafe { _mm256_i32gather_epi32::<1>(tp.cast(), idx) }
        })
    }

    /// See [`super::gather_pack`]; `table.len() >= GATHER_TABLE_LEN`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn gather_pack<const N: usize>(
        table: &[u8],
        src: &[u8],
        bgr: bool,
        dst: &mut [u8],
        bits: [u8; N],
        words: &mut [&mut [u64]; N],
    ) -> usize {
        debug_assert!(table.len() >= super::GATHER_TABLE_LEN);
        let tp = table.as_ptr();
        let shuffle = pixel_shuffle(bgr);
        let byte = _mm256_set1_epi32(0xFF);
        // After the two packs, the 32-bit groups of four classes are in the order 0, 2, 4, 6
        // (low lane) and 1, 3, 5, 7 (high lane) of the pixels' quads: put them back in order.
        let order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
        let sel = bits.map(|b| _mm256_set1_epi8(b as i8));
        let zero = _mm256_setzero_si256();
        let n = words
            .iter()
            .fold(dst.len().min(src.len() / 3), |n, w| n.min(64 * w.len()));
        let dp = dst.as_mut_ptr();
        let mut i = 0;
        while i + 64 <= n {
            let mut halves = [zero; 2];
            for (h, half) in halves.iter_mut().enumerate() {
                let mut quads = [zero; 4];
                for (q, g) in quads.iter_mut().enumerate() {
                    // SAFETY: the group's bytes end at or before 3 (i + 64) ≤ 3n ≤ src.len().
                    let idx = unsafe { eight_pixels(src, 3 * (i + 32 * h + 8 * q), shuffle) };
                    // SAFETY: every index is below 2^24 (the shuffle zeroes its top byte),
                    // and the table has at least 2^24 + 3 bytes, so each 4-byte read at
                    // `tp + index` is inside it; a gather has no alignment requirement.
                    let got = unsafe { _mm256_i32gather_epi32::<1>(tp.cast(), idx) };
                    *g = _mm256_and_si256(got, byte);
                }
                let lo = _mm256_packus_epi32(quads[0], quads[1]);
                let hi = _mm256_packus_epi32(quads[2], quads[3]);
                *half = _mm256_permutevar8x32_epi32(_mm256_packus_epi16(lo, hi), order);
            }
            // SAFETY: i + 64 ≤ n ≤ dst.len(), so both 32-byte stores are inside `dst`.
            unsafe {
                _mm256_storeu_si256(dp.add(i).cast(), halves[0]);
                _mm256_storeu_si256(dp.add(i + 32).cast(), halves[1]);
            }
            for (w, s) in words.iter_mut().zip(&sel) {
                // The lanes that are zero after the AND are off.
                let off = |v| {
                    let z = _mm256_cmpeq_epi8(_mm256_and_si256(v, *s), zero);
                    u64::from(_mm256_movemask_epi8(z) as u32)
                };
                w[i / 64] = !(off(halves[0]) | off(halves[1]) << 32);
            }
            i += 64;
        }
        i
    }

    /// See [`super::neutral_samples`]; `step > 0`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn neutral_samples(
        row: &[u8],
        first: usize,
        step: usize,
        bgr: bool,
        min_max: u8,
        out: &mut [u32],
    ) -> (usize, usize) {
        let byte = _mm256_set1_epi32(0xFF);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let stride = _mm256_set1_epi32((3 * step) as i32);
        let least = _mm256_set1_epi32(i32::from(min_max) - 1);
        let rp = row.as_ptr();
        let (mut k, mut n) = (0usize, 0usize);
        // Eight samples: the last one's four-byte read ends at 3 (first + step (k + 7)) + 4,
        // inside the row; eight lanes are stored at out[n..n + 8].
        while 3 * (first + step * (k + 7)) + 4 <= row.len() && n + 8 <= out.len() {
            let at = 3 * (first + step * k);
            let idx = _mm256_add_epi32(
                _mm256_set1_epi32(at as i32),
                _mm256_mullo_epi32(lanes, stride),
            );
            // SAFETY: the lanes' offsets are at..=at + 3 step · 7 and each reads four bytes,
            // the last ending inside `row` (the loop's condition); no alignment needed.
            let v = unsafe { _mm256_i32gather_epi32::<1>(rp.cast(), idx) };
            let c0 = _mm256_and_si256(v, byte);
            let g = _mm256_and_si256(_mm256_srli_epi32::<8>(v), byte);
            let c2 = _mm256_and_si256(_mm256_srli_epi32::<16>(v), byte);
            let (r, b) = if bgr { (c2, c0) } else { (c0, c2) };
            let max = _mm256_max_epi32(_mm256_max_epi32(r, g), b);
            let min = _mm256_min_epi32(_mm256_min_epi32(r, g), b);
            let diff = _mm256_sub_epi32(max, min);
            let d3 = _mm256_add_epi32(diff, _mm256_slli_epi32::<1>(diff));
            let neutral =
                _mm256_andnot_si256(_mm256_cmpgt_epi32(d3, max), _mm256_cmpgt_epi32(max, least));
            let mask = _mm256_movemask_ps(_mm256_castsi256_ps(neutral)) as usize;
            let packed = _mm256_or_si256(
                _mm256_or_si256(r, _mm256_slli_epi32::<8>(g)),
                _mm256_slli_epi32::<16>(b),
            );
            let order = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(super::COMPACT[mask] as i64));
            let kept = _mm256_permutevar8x32_epi32(packed, order);
            // SAFETY: n + 8 ≤ out.len() (the loop's condition), so the 32-byte store at
            // out[n] is inside `out`.
            unsafe { _mm256_storeu_si256(out.as_mut_ptr().add(n).cast(), kept) };
            n += mask.count_ones() as usize;
            k += 8;
        }
        (k, n)
    }

    /// The loop both kernels share: per 8 pixels of `src`, `classes` of their eight 32-bit
    /// lanes r | g << 8 | b << 16, whose low bytes are stored to `dst`. Returns how many pixels
    /// it did: every whole group of eight.
    #[target_feature(enable = "avx2")]
    fn eight_at_a_time(
        src: &[u8],
        bgr: bool,
        dst: &mut [u8],
        mut classes: impl FnMut(__m256i) -> __m256i,
    ) -> usize {
        let n = dst.len().min(src.len() / 3);
        let shuffle = pixel_shuffle(bgr);
        let dp = dst.as_mut_ptr();
        let mut i = 0;
        while i + 8 <= n {
            // SAFETY: the group's bytes end at 3 (i + 8) ≤ 3n ≤ src.len().
            let px = unsafe { eight_pixels(src, 3 * i, shuffle) };
            let eight = low_bytes(classes(px));
            // SAFETY: i + 8 ≤ n ≤ dst.len(), so the 8-byte store at `dp + i` is inside `dst`.
            unsafe { _mm_storel_epi64(dp.add(i).cast(), eight) };
            i += 8;
        }
        i
    }
}
