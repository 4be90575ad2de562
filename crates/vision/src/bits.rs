//! Bit-packed binary masks, 64 pixels per word, and the bed region's kernels on them.
//!
//! A [`BitMask`] holds row `y` in the words `y · stride .. (y + 1) · stride`; column `x` is bit
//! `x % 64` (least significant first) of word `x / 64`. The bits past the width are always 0.
//!
//! Every kernel here gives exactly the result of its byte-mask form (the tests compare them on
//! every width around a word's):
//! - [`dilate_into`] = [`morphology::dilate_mask`](crate::morphology::dilate_mask): OpenCV's
//!   anchor, nothing outside the image. Along rows, the window's OR is built by doubling
//!   (`x | x >> 1`, then by 2, 4, …: O(log k) word operations per 64 pixels); along columns it is
//!   the OR of the window's rows.
//! - [`erode_into`] = [`morphology::erode_mask`](crate::morphology::erode_mask), as the
//!   complement of the complement's dilation.
//! - [`median_into`] = [`median::median_mask`](crate::median::median_mask): a `k × k` majority
//!   with the edge replicated. A word whose whole neighbourhood is off (on) is off (on); the
//!   others count their neighbourhoods in bit-sliced counters (plane `i` holds bit `i` of 64
//!   counts), so a count costs word operations, not pixel ones.
//! - [`BitMask::from_classes_into`] = [`hsv::select`](crate::hsv::select), sixteen pixels per
//!   compare.
//! - [`BitMask::runs`]: the runs of on pixels of a row, from the words' transitions, for
//!   [`Components::label_bits`](crate::components::Components::label_bits).

use crate::image::{Image, Mask, Rect};
use wide::u8x16;

/// A binary mask, 64 pixels per `u64`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BitMask {
    width: usize,
    height: usize,
    stride: usize,
    words: Vec<u64>,
}

/// The bits of a word that are columns of a row `width` wide: all of them but in the last word.
#[inline]
fn valid_bits(width: usize, j: usize) -> u64 {
    let end = width - 64 * j;
    if end >= 64 { !0 } else { (1u64 << end) - 1 }
}

impl BitMask {
    /// A `width × height` mask, all off.
    pub fn new(width: usize, height: usize) -> Self {
        let mut m = Self::default();
        m.reset(width, height);
        m
    }

    /// Resizes to `width × height`, all off, reusing the buffer.
    pub fn reset(&mut self, width: usize, height: usize) {
        self.words.clear();
        self.resize_for_overwrite(width, height);
    }

    /// Resizes to `width × height`, reusing the buffer without clearing it: for a caller that
    /// writes every word (the bits past the width off), as
    /// [`ColourTable::classify_packed_into`](crate::hsv::ColourTable::classify_packed_into) does.
    pub(crate) fn resize_for_overwrite(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.stride = width.div_ceil(64);
        self.words.resize(self.stride * height, 0);
    }

    /// Resizes to `width × height`, all on, reusing the buffer.
    pub fn reset_on(&mut self, width: usize, height: usize) {
        self.reset(width, height);
        for y in 0..height {
            let row = self.row_mut(y);
            for (j, w) in row.iter_mut().enumerate() {
                *w = valid_bits(width, j);
            }
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Words per row.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The words of row `y`.
    pub fn row(&self, y: usize) -> &[u64] {
        &self.words[y * self.stride..(y + 1) * self.stride]
    }

    /// The words of row `y`, mutable. Keep the bits past the width off.
    pub fn row_mut(&mut self, y: usize) -> &mut [u64] {
        &mut self.words[y * self.stride..(y + 1) * self.stride]
    }

    /// Whether pixel (x, y) is on.
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.row(y)[x / 64] >> (x % 64) & 1 == 1
    }

    /// Turns on the pixels `x0..x1` of row `y`.
    pub fn fill_run(&mut self, y: usize, x0: usize, x1: usize) {
        if x0 >= x1 {
            return;
        }
        let row = self.row_mut(y);
        let (j0, j1) = (x0 / 64, (x1 - 1) / 64);
        let first = !0u64 << (x0 % 64);
        let last = !0u64 >> (63 - (x1 - 1) % 64);
        if j0 == j1 {
            row[j0] |= first & last;
        } else {
            row[j0] |= first;
            row[j0 + 1..j1].fill(!0);
            row[j1] |= last;
        }
    }

    /// The mask of a byte mask's non-zero pixels.
    pub fn from_mask(m: &Mask) -> Self {
        let mut out = Self::new(m.width(), m.height());
        for y in 0..m.height() {
            pack_row(m.row(y), 0xFF, out.row_mut(y));
        }
        out
    }

    /// The byte mask (0/1) of the same pixels.
    pub fn to_mask(&self) -> Mask {
        let mut out = Mask::empty();
        self.to_mask_into(&mut out);
        out
    }

    /// [`BitMask::to_mask`] into an existing mask.
    pub fn to_mask_into(&self, out: &mut Mask) {
        out.resize_for_overwrite(self.width, self.height, 0);
        for y in 0..self.height {
            let words = self.row(y);
            for (x, o) in out.row_mut(y).iter_mut().enumerate() {
                *o = (words[x / 64] >> (x % 64) & 1) as u8;
            }
        }
    }

    /// The pixels of a classes image ([`hsv::classify`](crate::hsv::classify)) having any of
    /// `bits`, as [`hsv::select_into`](crate::hsv::select_into) gives them.
    pub fn from_classes_into(classes: &Image<u8>, bits: u8, out: &mut Self) {
        out.reset(classes.width(), classes.height());
        for y in 0..classes.height() {
            pack_row(classes.row(y), bits, out.row_mut(y));
        }
    }

    /// The pixels of `rect` (inside the mask) into `out`, `rect`'s corner at (0, 0).
    pub fn crop_into(&self, rect: Rect, out: &mut Self) {
        out.reset(rect.width(), rect.height());
        if rect.width() == 0 {
            return;
        }
        let (ws, bs) = (rect.x0 / 64, (rect.x0 % 64) as u32);
        let stride = out.stride;
        let last = valid_bits(out.width, stride - 1);
        for y in 0..rect.height() {
            let src = &self.row(rect.y0 + y)[ws..];
            let dst = out.row_mut(y);
            for (j, d) in dst.iter_mut().enumerate() {
                let lo = src[j] >> bs;
                let hi = if bs == 0 {
                    0
                } else {
                    src.get(j + 1).map_or(0, |&v| v << (64 - bs))
                };
                *d = lo | hi;
            }
            dst[stride - 1] &= last;
        }
    }

    /// Pixel-wise AND with `other` (same size), in place.
    pub fn and_assign(&mut self, other: &Self) {
        for (a, &b) in self.words.iter_mut().zip(&other.words) {
            *a &= b;
        }
    }

    /// Every pixel flipped, in place (the bits past the width stay off).
    pub fn not_assign(&mut self) {
        let stride = self.stride;
        if stride == 0 {
            return;
        }
        let last = valid_bits(self.width, stride - 1);
        for row in self.words.chunks_exact_mut(stride) {
            for w in row.iter_mut() {
                *w = !*w;
            }
            row[stride - 1] &= last;
        }
    }

    /// Number of pixels that are on.
    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Pixel-wise AND NOT `other` (same size), in place.
    pub fn and_not_assign(&mut self, other: &Self) {
        for (a, &b) in self.words.iter_mut().zip(&other.words) {
            *a &= !b;
        }
    }

    /// The smallest rectangle holding every on pixel, if any.
    pub fn bounding_box(&self) -> Option<Rect> {
        let mut b: Option<Rect> = None;
        for y in 0..self.height {
            let row = self.row(y);
            let Some(j0) = row.iter().position(|&w| w != 0) else {
                continue;
            };
            let j1 = row.iter().rposition(|&w| w != 0).unwrap_or(j0);
            let first = 64 * j0 + row[j0].trailing_zeros() as usize;
            let last = 64 * j1 + 64 - row[j1].leading_zeros() as usize;
            b = Some(match b {
                None => Rect {
                    x0: first,
                    y0: y,
                    x1: last,
                    y1: y + 1,
                },
                Some(r) => Rect {
                    x0: r.x0.min(first),
                    y0: r.y0,
                    x1: r.x1.max(last),
                    y1: y + 1,
                },
            });
        }
        b
    }

    /// The runs of on pixels of row `y`, as `(x0, x1)` (half-open), left to right.
    pub fn runs(&self, y: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let row = self.row(y);
        let width = self.width;
        // Bit x of a transition word is set where pixel x differs from pixel x − 1 (pixel −1 is
        // off); they alternate starts and ends. The bits past the width are off, so a run that
        // reaches the width ends at a transition, or at the row's end.
        let mut j = 0;
        let mut t = 0u64;
        let mut carry = 0u64;
        let mut start: Option<usize> = None;
        let mut done = false;
        std::iter::from_fn(move || {
            loop {
                if t == 0 {
                    if j == row.len() {
                        if done {
                            return None;
                        }
                        done = true;
                        return start.take().map(|s| (s, width));
                    }
                    let w = row[j];
                    t = w ^ (w << 1 | carry);
                    carry = w >> 63;
                    j += 1;
                    continue;
                }
                let x = 64 * (j - 1) + t.trailing_zeros() as usize;
                t &= t - 1;
                match start.take() {
                    None => start = Some(x),
                    Some(s) => return Some((s, x)),
                }
            }
        })
    }
}

/// Packs one row of bytes into words: bit set where `byte & bits != 0`.
fn pack_row(src: &[u8], bits: u8, dst: &mut [u64]) {
    pack_row_many(src, [bits], [dst]);
}

/// Packs one row of bytes into `N` rows of words at once (one read of the bytes): bit set in
/// `dsts[k]` where `byte & bits[k] != 0`.
pub(crate) fn pack_row_many<const N: usize>(src: &[u8], bits: [u8; N], mut dsts: [&mut [u64]; N]) {
    let sel = bits.map(u8x16::splat);
    let zero = u8x16::splat(0);
    for (j, chunk) in src.chunks(64).enumerate() {
        let mut words = [0u64; N];
        let mut quads = chunk.chunks_exact(16);
        for (q, c) in quads.by_ref().enumerate() {
            let v = u8x16::new(c.try_into().unwrap_or([0; 16]));
            for (w, s) in words.iter_mut().zip(&sel) {
                // Lanes equal to zero after the AND are off.
                let off = (v & *s).simd_eq(zero).to_bitmask() as u64;
                *w |= (!off & 0xFFFF) << (16 * q);
            }
        }
        let done = chunk.len() / 16 * 16;
        for (i, &c) in quads.remainder().iter().enumerate() {
            for (w, &b) in words.iter_mut().zip(&bits) {
                *w |= u64::from(c & b != 0) << (done + i);
            }
        }
        for (d, w) in dsts.iter_mut().zip(words) {
            d[j] = w;
        }
    }
}

/// The pixels of a classes image having any of `bits[k]` into `outs[k]`, for the rows `rows`
/// (the others off), reading each row once: [`BitMask::from_classes_into`] for `N`
/// selections.
pub fn classes_into_many<const N: usize>(
    classes: &Image<u8>,
    rows: std::ops::Range<usize>,
    bits: [u8; N],
    outs: [&mut BitMask; N],
) {
    let mut outs = outs;
    for o in outs.iter_mut() {
        o.reset(classes.width(), classes.height());
    }
    for y in rows {
        let dsts = outs.each_mut().map(|o| o.row_mut(y));
        pack_row_many(classes.row(y), bits, dsts);
    }
}

/// `out` bit x = OR of `src` bits x + t for t in 0..len (`right`), or x − t; off outside.
/// `cur` and `tmp` are scratch of `src.len()` words. By doubling: `cur` is the OR over the
/// shifts 0..span and doubles its span each step; `out` takes it, shifted by what it already
/// covers, at each set bit of `len`: O(log len) passes over the row.
fn window_or(
    src: &[u64],
    len: usize,
    right: bool,
    cur: &mut [u64],
    tmp: &mut [u64],
    out: &mut [u64],
) {
    out.fill(0);
    if len == 0 {
        return;
    }
    cur.copy_from_slice(src);
    let (mut off, mut span, mut rest) = (0usize, 1usize, len);
    loop {
        if rest & 1 == 1 {
            or_shifted(out, cur, off, right);
            off += span;
        }
        rest >>= 1;
        if rest == 0 {
            break;
        }
        tmp.copy_from_slice(cur);
        or_shifted(cur, tmp, span, right);
        span *= 2;
    }
}

/// `dst` |= `src` shifted: bit x takes `src` bit x + s (`right`) or x − s; off outside.
fn or_shifted(dst: &mut [u64], src: &[u64], s: usize, right: bool) {
    let n = src.len();
    let (ws, bs) = (s / 64, (s % 64) as u32);
    if ws >= n {
        return;
    }
    if right {
        // dst[i] takes src[i + ws] (and the low bits of src[i + ws + 1]).
        let from = &src[ws..];
        if bs == 0 {
            dst.iter_mut().zip(from).for_each(|(d, &v)| *d |= v);
            return;
        }
        for (d, pair) in dst.iter_mut().zip(from.windows(2)) {
            *d |= pair[0] >> bs | pair[1] << (64 - bs);
        }
        dst[from.len() - 1] |= from[from.len() - 1] >> bs;
    } else {
        // dst[i + ws] takes src[i] (and the high bits of src[i − 1]).
        let to = &mut dst[ws..];
        if bs == 0 {
            to.iter_mut().zip(src).for_each(|(d, &v)| *d |= v);
            return;
        }
        to[0] |= src[0] << bs;
        for (d, pair) in to[1..].iter_mut().zip(src.windows(2)) {
            *d |= pair[1] << bs | pair[0] >> (64 - bs);
        }
    }
}

/// A window of `k` along a line of `n`, shortened to `2n + 1` when longer (the same result).
fn window(k: usize, n: usize) -> usize {
    k.min(n.saturating_mul(2).saturating_add(1))
}

/// Dilation with a `kw × kh` rectangle, exactly [`crate::morphology::dilate_mask`]'s result:
/// the window of output (x, y) is columns `x − kw/2 ..= x − kw/2 + kw − 1` and rows likewise,
/// nothing outside the image.
///
/// ```
/// use fruitcount_vision::bits::{self, BitMask};
/// let mut m = BitMask::new(70, 3);
/// m.fill_run(1, 63, 64); // one pixel, at the end of the first word
/// let mut d = BitMask::default();
/// bits::dilate_into(&m, 3, 3, &mut d);
/// assert_eq!(d.runs(0).collect::<Vec<_>>(), vec![(62, 65)]);
/// assert_eq!(d.count(), 9);
/// ```
pub fn dilate_into(src: &BitMask, kw: usize, kh: usize, out: &mut BitMask) {
    let (w, h) = (src.width, src.height);
    let (kw, kh) = (window(kw.max(1), w), window(kh.max(1), h));
    out.reset(w, h);
    if w == 0 || h == 0 {
        return;
    }
    crate::scratch::with_scratch(&DILATE_SCRATCH, |sc| {
        // Rows first, by runs: a plant mask's rows have a few runs each (a greenhouse frame's
        // about 3), the OR of 25 of its rows ten times as many.
        let DilateScratch { rows, g, hh } = sc;
        dilate_rows(src, kw, rows);
        dilate_columns(rows, kh, out, g, hh);
    });
}

#[derive(Default)]
struct DilateScratch {
    rows: BitMask,
    g: Vec<u64>,
    hh: Vec<u64>,
}

thread_local! {
    static DILATE_SCRATCH: std::cell::RefCell<DilateScratch> = std::cell::RefCell::new(DilateScratch::default());
}

/// The most transitions per word of a row for which rows are dilated by runs; denser masks
/// take the doubling passes.
const RUNS_PER_WORD_MAX: usize = 8;

/// Rows: output bit x = OR of `src` over x − a ..= x + b, a = kw / 2, b = kw − 1 − a.
fn dilate_rows(src: &BitMask, kw: usize, rows: &mut BitMask) {
    let (w, h, stride) = (src.width, src.height, src.stride);
    rows.reset(w, h);
    let a = kw / 2;
    let last = valid_bits(w, stride - 1);
    if kw == 1 {
        rows.words.copy_from_slice(&src.words);
        return;
    }
    let b = kw - 1 - a;
    let (mut cur, mut tmp, mut left) = (vec![0u64; stride], vec![0u64; stride], vec![0u64; stride]);
    for y in 0..h {
        let s = src.row(y);
        let transitions: u32 = s
            .iter()
            .scan(0u64, |carry, &v| {
                let t = v ^ (v << 1 | *carry);
                *carry = v >> 63;
                Some(t.count_ones())
            })
            .sum();
        if transitions as usize <= RUNS_PER_WORD_MAX * stride {
            // By runs: a pixel p is in the windows of x = p − b ..= p + a.
            for (x0, x1) in src.runs(y) {
                rows.fill_run(y, x0.saturating_sub(b), (x1 + a).min(w));
            }
            continue;
        }
        // By doubling passes over the row.
        let dst = rows.row_mut(y);
        window_or(s, kw - a, true, &mut cur, &mut tmp, dst);
        // Shifts 1..=a to the left: the OR over 0..a, one further.
        window_or(s, a, false, &mut cur, &mut tmp, &mut left);
        or_shifted(dst, &left, 1, false);
        dst[stride - 1] &= last;
    }
}

/// Columns: output row y = OR of rows y − b ..= y + (kh − 1 − b), b = kh / 2, by van Herk's
/// blocks of kh rows (a forward OR `g` and a backward OR `hh` in each block, over the rows
/// padded with b off rows before and kh − 1 − b after): two ORs per word whatever kh is.
fn dilate_columns(
    rows: &BitMask,
    kh: usize,
    out: &mut BitMask,
    g: &mut Vec<u64>,
    hh: &mut Vec<u64>,
) {
    let (h, stride) = (rows.height, rows.stride);
    out.reset(rows.width, h);
    if kh == 1 {
        out.words.copy_from_slice(&rows.words);
        return;
    }
    let b = kh / 2;
    let m = h + kh - 1;
    let padded = |i: usize| -> Option<&[u64]> { (i >= b && i - b < h).then(|| rows.row(i - b)) };
    // Every row of both is written below: they are not cleared first.
    g.resize(m * stride, 0);
    hh.resize(m * stride, 0);
    let zeros = vec![0u64; stride];
    let row_or_zero = |i: usize| padded(i).unwrap_or(&zeros);
    for start in (0..m).step_by(kh) {
        let end = (start + kh).min(m);
        // Forward within the block (no copies: each row is the previous one OR'd with its own).
        g[start * stride..(start + 1) * stride].copy_from_slice(row_or_zero(start));
        for i in start + 1..end {
            let (before, at) = g.split_at_mut(i * stride);
            let prev = &before[(i - 1) * stride..];
            for ((c, &p), &v) in at[..stride].iter_mut().zip(prev).zip(row_or_zero(i)) {
                *c = p | v;
            }
        }
        // Backward within the block.
        hh[(end - 1) * stride..end * stride].copy_from_slice(row_or_zero(end - 1));
        for i in (start..end - 1).rev() {
            let (at, after) = hh.split_at_mut((i + 1) * stride);
            for ((c, &n), &v) in at[i * stride..]
                .iter_mut()
                .zip(&after[..stride])
                .zip(row_or_zero(i))
            {
                *c = n | v;
            }
        }
    }
    for y in 0..h {
        let (hr, gr) = (
            &hh[y * stride..(y + 1) * stride],
            &g[(y + kh - 1) * stride..(y + kh) * stride],
        );
        for ((o, &p), &q) in out.row_mut(y).iter_mut().zip(hr).zip(gr) {
            *o = p | q;
        }
    }
}

/// Erosion with a `kw × kh` rectangle, exactly [`crate::morphology::erode_mask`]'s result:
/// the complement of the complement's dilation (the same window; outside the image counts as
/// on for an erosion and as off for the dilation of the complement).
///
/// ```
/// use fruitcount_vision::bits::{self, BitMask};
/// let mut m = BitMask::new(80, 5);
/// for y in 0..5 {
///     m.fill_run(y, 60, 70);
/// }
/// let mut e = BitMask::default();
/// bits::erode_into(&m, 3, 3, &mut e);
/// // The border rows stay (nothing outside eats in); the columns lose one on each side.
/// assert_eq!(e.runs(0).collect::<Vec<_>>(), vec![(61, 69)]);
/// assert_eq!(e.count(), 5 * 8);
/// ```
pub fn erode_into(src: &BitMask, kw: usize, kh: usize, out: &mut BitMask) {
    crate::scratch::with_scratch(&ERODE_SCRATCH, |flipped| {
        flipped.clone_from(src);
        flipped.not_assign();
        dilate_into(flipped, kw, kh, out);
        out.not_assign();
    });
}

thread_local! {
    static ERODE_SCRATCH: std::cell::RefCell<BitMask> = std::cell::RefCell::new(BitMask::default());
}

/// The largest median window counted in bits (its k² fits the eight planes of a counter); a
/// larger one goes through the byte form.
const MEDIAN_BITS_MAX: usize = 15;

/// Median of a binary mask over a `k × k` window (`k` odd; an even `k` is taken as `k + 1`),
/// the edge replicated: exactly [`crate::median::median_mask`]'s result. A pixel is on when
/// more than half of its window is.
///
/// ```
/// use fruitcount_vision::bits::{self, BitMask};
/// let mut m = BitMask::new(100, 5);
/// m.fill_run(2, 10, 11); // a lone pixel: noise
/// for y in 1..4 {
///     m.fill_run(y, 62, 66); // a block across a word boundary keeps its core
/// }
/// let mut f = BitMask::default();
/// bits::median_into(&m, 3, &mut f);
/// assert!(!f.get(10, 2));
/// assert_eq!(f.runs(2).collect::<Vec<_>>(), vec![(62, 66)]);
/// ```
pub fn median_into(src: &BitMask, k: usize, out: &mut BitMask) {
    let k = if k.is_multiple_of(2) { k + 1 } else { k };
    let (w, h) = (src.width, src.height);
    out.reset(w, h);
    if w == 0 || h == 0 {
        return;
    }
    if k == 1 {
        out.words.copy_from_slice(&src.words);
        return;
    }
    if k > MEDIAN_BITS_MAX {
        let mut m = Mask::empty();
        crate::median::median_mask_into(&src.to_mask(), k, &mut m);
        *out = BitMask::from_mask(&m);
        return;
    }
    crate::scratch::with_scratch(&MEDIAN_SCRATCH, |sc| match k {
        3 => median_counted::<3>(src, sc, out),
        5 => median_counted::<5>(src, sc, out),
        7 => median_counted::<7>(src, sc, out),
        9 => median_counted::<9>(src, sc, out),
        11 => median_counted::<11>(src, sc, out),
        13 => median_counted::<13>(src, sc, out),
        _ => median_counted::<15>(src, sc, out),
    });
}

#[derive(Default)]
struct MedianScratch {
    line: Vec<u64>,
    counts: Vec<u64>,
    kind: Vec<u8>,
}

thread_local! {
    static MEDIAN_SCRATCH: std::cell::RefCell<MedianScratch> = std::cell::RefCell::new(MedianScratch::default());
}

/// A word's row window is all off, all on, or mixed.
const OFF: u8 = 1;
const ON: u8 = 2;

/// The median for k = `K`, 3 ≤ k ≤ [`MEDIAN_BITS_MAX`], k odd.
///
/// 1. Per row and word, the count of on pixels in each column's row window (x − r ..= x + r,
///    edge replicated): `k` shifted copies of the row added into bit-sliced planes (plane `i`
///    holds bit `i` of the 64 counts), and whether the window is all off or all on (a word
///    whose windows reach only off, or only on, pixels gets its counts, 0 or k, at once).
/// 2. Per output word, when the k rows' windows are all off (on) the word is off (on);
///    otherwise the k rows' counts are added (bit-sliced) and compared with k²/2.
///
/// (`K` is a constant so that the loops over the window and the planes unroll.)
fn median_counted<const K: usize>(src: &BitMask, sc: &mut MedianScratch, out: &mut BitMask) {
    let k = K;
    let (w, h, stride) = (src.width, src.height, src.stride);
    let r = k / 2;
    let column_planes = (usize::BITS - k.leading_zeros()) as usize; // bits of k, at most 4
    let total = (k * k) as u32;
    let planes = (32 - total.leading_zeros()) as usize; // bits of k², at most 8
    let threshold = total / 2;
    let MedianScratch { line, counts, kind } = sc;
    // Every entry of both is written in step 1: they are not cleared first.
    counts.resize(h * stride * 4, 0);
    kind.resize(h * stride, 0);
    // 1. Row windows. The row with a word on either side and the edge pixel replicated into
    // them and into the bits past the width: column c is bit c + 64.
    line.clear();
    line.resize(stride + 2, 0);
    let tail = !valid_bits(w, stride - 1);
    for y in 0..h {
        let s = src.row(y);
        let fill = 0u64.wrapping_sub(u64::from(src.get(w - 1, y)));
        line[0] = 0u64.wrapping_sub(s[0] & 1);
        line[1..=stride].copy_from_slice(s);
        line[stride] |= tail & fill;
        line[stride + 1] = fill;
        for j in 0..stride {
            let (prev, cur, next) = (line[j], line[j + 1], line[j + 2]);
            let at = (y * stride + j) * 4;
            // The window reaches r bits into the words on either side. All off there: every
            // count is 0; all on: every count is k.
            let (before, after) = (prev >> (64 - r), next << (64 - r));
            if cur | before | after == 0 {
                counts[at..at + 4].fill(0);
                kind[y * stride + j] = OFF;
                continue;
            }
            if cur == !0 && before == !0 >> (64 - r) && after == !0 << (64 - r) {
                for (i, p) in counts[at..at + 4].iter_mut().enumerate() {
                    *p = 0u64.wrapping_sub(u64::from(i < column_planes && k >> i & 1 == 1));
                }
                kind[y * stride + j] = ON;
                continue;
            }
            let mut c = [0u64; 4];
            let (mut any, mut all) = (0u64, !0u64);
            for t in 0..k {
                // Column x + t − r.
                let shifted = match t.cmp(&r) {
                    std::cmp::Ordering::Equal => cur,
                    std::cmp::Ordering::Greater => {
                        let d = (t - r) as u32;
                        cur >> d | next << (64 - d)
                    }
                    std::cmp::Ordering::Less => {
                        let d = (r - t) as u32;
                        cur << d | prev >> (64 - d)
                    }
                };
                any |= shifted;
                all &= shifted;
                let mut carry = shifted;
                for p in c.iter_mut().take(column_planes) {
                    let n = *p & carry;
                    *p ^= carry;
                    carry = n;
                }
            }
            counts[at..at + 4].copy_from_slice(&c);
            kind[y * stride + j] = if any == 0 {
                OFF
            } else if all == !0 {
                ON
            } else {
                0
            };
        }
    }
    // 2. Columns of row windows.
    for y in 0..h {
        let rows = |d: usize| (y + d).saturating_sub(r).min(h - 1);
        for j in 0..stride {
            let (mut off, mut on) = (true, true);
            for d in 0..k {
                let kd = kind[rows(d) * stride + j];
                off &= kd == OFF;
                on &= kd == ON;
            }
            let word = if off {
                0
            } else if on {
                !0
            } else {
                let mut sum = [0u64; 8];
                for d in 0..k {
                    let at = (rows(d) * stride + j) * 4;
                    let c = &counts[at..at + 4];
                    let mut carry = 0u64;
                    for (i, s) in sum.iter_mut().enumerate().take(planes) {
                        let b = if i < column_planes { c[i] } else { 0 };
                        let x = *s ^ b;
                        let n = (*s & b) | (carry & x);
                        *s = x ^ carry;
                        carry = n;
                    }
                }
                // Greater than half the window, from the top plane down.
                let (mut gt, mut eq) = (0u64, !0u64);
                for i in (0..planes).rev() {
                    if threshold >> i & 1 == 1 {
                        eq &= sum[i];
                    } else {
                        gt |= eq & sum[i];
                        eq &= !sum[i];
                    }
                }
                gt
            };
            out.words[y * stride + j] = word & valid_bits(w, j);
        }
    }
}
