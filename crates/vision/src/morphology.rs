//! Rectangular grey-level (and binary) dilation and erosion, separable, O(1) work per pixel.
//!
//! Algorithm: van Herk (1992) / Gil & Werman (1993). For a window of `k` samples, the line is
//! cut into blocks of `k`; a forward running max `g` inside each block and a backward running
//! max `h` give every window's max as `max(h[i], g[i + k − 1])`: three comparisons per sample
//! whatever `k` is. A `kw × kh` rectangle is a `kw × 1` pass followed by a `1 × kh` pass. Rows
//! are processed line by line; columns are processed a whole row at a time (element-wise over
//! the row, so the compiler vectorises it).
//!
//! Anchor: OpenCV's default, the window of output `x` is `[x − ⌊k/2⌋, x − ⌊k/2⌋ + k − 1]` (centred
//! for odd `k`).
//!
//! Border rule: pixels outside the image do not take part (as OpenCV's default border for
//! morphology: −∞ for dilation, +∞ for erosion), so a dilation never grows from the border and
//! an erosion never eats in from it.
//!
//! Short lines (k ≤ 8) take the direct form instead — the max of k shifted copies of the line,
//! k − 1 element-wise operations that the compiler vectorises — which beats van Herk's three
//! sequential comparisons per pixel there; both give the same result.
//!
//! Works on any `Image<u8>`; binary masks (0/1) stay binary.

use crate::image::{Image, Mask};

#[derive(Clone, Copy)]
enum Op {
    Max,
    Min,
}

impl Op {
    #[inline(always)]
    fn apply(self, a: u8, b: u8) -> u8 {
        match self {
            Op::Max => a.max(b),
            Op::Min => a.min(b),
        }
    }

    fn neutral(self) -> u8 {
        match self {
            Op::Max => 0,
            Op::Min => u8::MAX,
        }
    }
}

/// Van Herk on one line: `out[x] = op(src[x − a ..= x − a + k − 1])`, outside ignored.
/// `pad` is scratch of at least `n + k − 1` values; `g`, `h` likewise.
fn line(src: &[u8], out: &mut [u8], k: usize, op: Op, scratch: &mut LineScratch) {
    let n = src.len();
    let a = k / 2;
    let m = n + k - 1;
    let LineScratch { pad, g, h } = scratch;
    pad.clear();
    pad.resize(m, op.neutral());
    pad[a..a + n].copy_from_slice(src);
    g.resize(m, 0);
    h.resize(m, 0);
    for start in (0..m).step_by(k) {
        let end = (start + k).min(m);
        let mut acc = pad[start];
        g[start] = acc;
        for i in start + 1..end {
            acc = op.apply(acc, pad[i]);
            g[i] = acc;
        }
        let mut acc = pad[end - 1];
        h[end - 1] = acc;
        for i in (start..end - 1).rev() {
            acc = op.apply(acc, pad[i]);
            h[i] = acc;
        }
    }
    for (x, o) in out.iter_mut().enumerate() {
        *o = op.apply(h[x], g[x + k - 1]);
    }
}

#[derive(Default)]
struct LineScratch {
    pad: Vec<u8>,
    g: Vec<u8>,
    h: Vec<u8>,
}

/// Longest line for which the direct form is used.
const DIRECT_MAX: usize = 8;

/// A window of `k` along a line of `n` samples, shortened to `2n + 1` when longer: the
/// centred window then covers the whole line from every sample either way, so the result is
/// the same, and no length overflows however large `k` is.
fn window(k: usize, n: usize) -> usize {
    k.min(n.saturating_mul(2).saturating_add(1))
}

fn horizontal(src: &Image<u8>, k: usize, op: Op) -> Image<u8> {
    let (w, hgt) = (src.width(), src.height());
    let k = window(k, w);
    if k <= 1 || w == 0 {
        return src.clone();
    }
    let mut out = Image::filled(w, hgt, 0u8);
    if k <= DIRECT_MAX {
        horizontal_direct_into(src, k, op, &mut out);
        return out;
    }
    let mut scratch = LineScratch::default();
    for y in 0..hgt {
        line(src.row(y), out.row_mut(y), k, op, &mut scratch);
    }
    out
}

/// The direct form along rows: the max (min) of `k` shifted copies of each padded row.
fn horizontal_direct_into(src: &Image<u8>, k: usize, op: Op, out: &mut Image<u8>) {
    let (w, hgt) = (src.width(), src.height());
    out.resize_for_overwrite(w, hgt, 0);
    let a = k / 2;
    let mut pad = vec![op.neutral(); w + k - 1];
    for y in 0..hgt {
        pad[a..a + w].copy_from_slice(src.row(y));
        let dst = out.row_mut(y);
        dst.copy_from_slice(&pad[..w]);
        for s in 1..k {
            let shifted = &pad[s..s + w];
            match op {
                Op::Max => dst
                    .iter_mut()
                    .zip(shifted)
                    .for_each(|(d, &v)| *d = (*d).max(v)),
                Op::Min => dst
                    .iter_mut()
                    .zip(shifted)
                    .for_each(|(d, &v)| *d = (*d).min(v)),
            }
        }
    }
}

fn vertical_direct_into(src: &Image<u8>, k: usize, op: Op, out: &mut Image<u8>) {
    let (w, n) = (src.width(), src.height());
    let a = k / 2;
    out.reset(w, n, op.neutral());
    for y in 0..n {
        let lo = y.saturating_sub(a);
        let hi = (y + k - a).min(n); // exclusive
        let dst = out.row_mut(y);
        for yy in lo..hi {
            let row = src.row(yy);
            match op {
                Op::Max => dst.iter_mut().zip(row).for_each(|(d, &v)| *d = (*d).max(v)),
                Op::Min => dst.iter_mut().zip(row).for_each(|(d, &v)| *d = (*d).min(v)),
            }
        }
    }
}

#[inline(always)]
fn combine_rows(dst: &mut [u8], a: &[u8], b: &[u8], op: Op) {
    match op {
        Op::Max => dst
            .iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&x, &y))| *d = x.max(y)),
        Op::Min => dst
            .iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&x, &y))| *d = x.min(y)),
    }
}

thread_local! {
    /// The van Herk column buffers (g and h, one row per padded line), kept between calls.
    static COLUMN_SCRATCH: std::cell::RefCell<(Vec<u8>, Vec<u8>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

fn vertical_into(src: &Image<u8>, k: usize, op: Op, out: &mut Image<u8>) {
    let (w, n) = (src.width(), src.height());
    let k = window(k, n);
    if k <= 1 || n == 0 || w == 0 {
        out.reset(w, n, 0);
        out.data_mut().copy_from_slice(src.data());
        return;
    }
    if k <= DIRECT_MAX {
        return vertical_direct_into(src, k, op, out);
    }
    let a = k / 2;
    let m = n + k - 1;
    let neutral = vec![op.neutral(); w];
    let padded_row = |i: usize| -> &[u8] {
        if i >= a && i - a < n {
            src.row(i - a)
        } else {
            &neutral
        }
    };
    crate::scratch::with_scratch(&COLUMN_SCRATCH, |scratch| {
        let (g, h) = scratch;
        g.clear();
        g.resize(m * w, 0);
        h.clear();
        h.resize(m * w, 0);
        for start in (0..m).step_by(k) {
            let end = (start + k).min(m);
            g[start * w..(start + 1) * w].copy_from_slice(padded_row(start));
            for i in start + 1..end {
                let (prev, cur) = g.split_at_mut(i * w);
                combine_rows(&mut cur[..w], &prev[(i - 1) * w..], padded_row(i), op);
            }
            h[(end - 1) * w..end * w].copy_from_slice(padded_row(end - 1));
            for i in (start..end - 1).rev() {
                let (cur, next) = h.split_at_mut((i + 1) * w);
                combine_rows(&mut cur[i * w..], &next[..w], padded_row(i), op);
            }
        }
        out.reset(w, n, 0);
        for y in 0..n {
            combine_rows(
                out.row_mut(y),
                &h[y * w..(y + 1) * w],
                &g[(y + k - 1) * w..(y + k) * w],
                op,
            );
        }
    });
}

fn vertical(src: &Image<u8>, k: usize, op: Op) -> Image<u8> {
    let mut out = Image::filled(0, 0, 0u8);
    vertical_into(src, k, op, &mut out);
    out
}

/// Dilation with a `kw × kh` rectangle (`kw` columns wide, `kh` rows tall). A size of 0 or 1
/// leaves that direction unchanged.
pub fn dilate(src: &Image<u8>, kw: usize, kh: usize) -> Image<u8> {
    vertical(&horizontal(src, kw, Op::Max), kh, Op::Max)
}

/// Erosion with a `kw × kh` rectangle (`kw` columns wide, `kh` rows tall). A size of 0 or 1
/// leaves that direction unchanged.
pub fn erode(src: &Image<u8>, kw: usize, kh: usize) -> Image<u8> {
    vertical(&horizontal(src, kw, Op::Min), kh, Op::Min)
}

/// Rows of a binary mask by runs: the output is initialised to `!target` and each run of
/// `target` pixels in the input is written out grown by the window, every output pixel at most
/// once (the fill resumes where the previous one ended), so the cost is O(width) per row
/// whatever `k` is, and the fills are `memset`s.
fn horizontal_mask_into(src: &Mask, k: usize, target: u8, out: &mut Mask) {
    let (w, h) = (src.width(), src.height());
    out.reset(w, h, 1 - target);
    if w == 0 {
        return;
    }
    let k = k.max(1);
    let a = k / 2;
    let before = k - 1 - a; // a run at x0 reaches back to x0 − before
    for y in 0..h {
        let row = src.row(y);
        let dst = out.row_mut(y);
        let mut filled = 0usize; // dst[..filled] is final
        let mut x = 0usize;
        while x < w {
            x = next_where(row, x, target == 1);
            if x == w {
                break;
            }
            let start = x;
            x = next_where(row, x, target != 1);
            let lo = start.saturating_sub(before).max(filled);
            let hi = (x + a).min(w);
            if lo < hi {
                dst[lo..hi].fill(target);
                filled = hi;
            }
        }
    }
}

const ONES: u64 = 0x0101_0101_0101_0101;
const HIGHS: u64 = 0x8080_8080_8080_8080;

/// The first index at or after `x` whose pixel is on (`on`) or off (`!on`), or `row.len()`;
/// eight pixels per step while none matches.
#[inline]
fn next_where(row: &[u8], mut x: usize, on: bool) -> usize {
    let w = row.len();
    while x + 8 <= w {
        let word = u64::from_le_bytes([
            row[x],
            row[x + 1],
            row[x + 2],
            row[x + 3],
            row[x + 4],
            row[x + 5],
            row[x + 6],
            row[x + 7],
        ]);
        // Some byte non-zero / some byte zero (the classic has-zero-byte test).
        let hit = if on {
            word != 0
        } else {
            (word.wrapping_sub(ONES) & !word & HIGHS) != 0
        };
        if hit {
            break;
        }
        x += 8;
    }
    while x < w && (row[x] != 0) != on {
        x += 1;
    }
    x
}

fn normalised_into(src: &Mask, out: &mut Mask) {
    out.reset(src.width(), src.height(), 0);
    for (o, &v) in out.data_mut().iter_mut().zip(src.data()) {
        *o = u8::from(v != 0);
    }
}

thread_local! {
    /// The rows pass's output, kept between calls.
    static ROWS_SCRATCH: std::cell::RefCell<Mask> = std::cell::RefCell::new(Mask::empty());
}

fn mask_op_into(src: &Mask, kw: usize, kh: usize, target: u8, out: &mut Mask) {
    let op = if target == 1 { Op::Max } else { Op::Min };
    let kw = window(kw, src.width());
    crate::scratch::with_scratch(&ROWS_SCRATCH, |rows| {
        if kw > DIRECT_MAX {
            horizontal_mask_into(src, kw, target, rows);
        } else if kw > 1 {
            // Short lines: the vectorised direct form on the 0/1 mask beats the run scan.
            normalised_into(src, out);
            horizontal_direct_into(out, kw, op, rows);
        } else {
            normalised_into(src, rows);
        }
        vertical_into(rows, kh, op, out);
    });
}

/// Dilation of a binary mask (non-zero = on; output 0/1) with a `kw × kh` rectangle: the same
/// result as [`dilate`], faster on masks (rows longer than 8 by runs, columns as in
/// [`dilate`]).
///
/// ```
/// use fruitcount_vision::{Image, morphology::dilate_mask};
/// // One on pixel grows into a 3×1 line (the window is centred; it is clipped at the border).
/// let mut m = Image::filled(5, 2, 0u8);
/// m.set(2, 0, 1);
/// let d = dilate_mask(&m, 3, 1);
/// assert_eq!(d.row(0), &[0, 1, 1, 1, 0]);
/// assert_eq!(d.row(1), &[0, 0, 0, 0, 0]);
/// ```
pub fn dilate_mask(src: &Mask, kw: usize, kh: usize) -> Mask {
    let mut out = Mask::empty();
    dilate_mask_into(src, kw, kh, &mut out);
    out
}

/// [`dilate_mask`] into an existing mask, reusing its buffer.
pub fn dilate_mask_into(src: &Mask, kw: usize, kh: usize, out: &mut Mask) {
    mask_op_into(src, kw, kh, 1, out);
}

/// Erosion of a binary mask (non-zero = on; output 0/1) with a `kw × kh` rectangle: the same
/// result as [`erode`], faster on masks (runs of off pixels grow the off set).
pub fn erode_mask(src: &Mask, kw: usize, kh: usize) -> Mask {
    let mut out = Mask::empty();
    erode_mask_into(src, kw, kh, &mut out);
    out
}

/// [`erode_mask`] into an existing mask, reusing its buffer.
pub fn erode_mask_into(src: &Mask, kw: usize, kh: usize, out: &mut Mask) {
    mask_op_into(src, kw, kh, 0, out);
}
