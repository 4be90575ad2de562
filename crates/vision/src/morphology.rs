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
//! Works on any `Image<u8>`; binary masks (0/1) stay binary.

use crate::image::Image;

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

fn horizontal(src: &Image<u8>, k: usize, op: Op) -> Image<u8> {
    let (w, hgt) = (src.width(), src.height());
    if k <= 1 || w == 0 {
        return src.clone();
    }
    let mut out = Image::filled(w, hgt, 0u8);
    let mut scratch = LineScratch::default();
    for y in 0..hgt {
        line(src.row(y), out.row_mut(y), k, op, &mut scratch);
    }
    out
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

fn vertical(src: &Image<u8>, k: usize, op: Op) -> Image<u8> {
    let (w, n) = (src.width(), src.height());
    if k <= 1 || n == 0 || w == 0 {
        return src.clone();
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
    // g and h hold one full row per padded line.
    let mut g = vec![0u8; m * w];
    let mut h = vec![0u8; m * w];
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
    let mut out = Image::filled(w, n, 0u8);
    for y in 0..n {
        combine_rows(
            out.row_mut(y),
            &h[y * w..(y + 1) * w],
            &g[(y + k - 1) * w..(y + k) * w],
            op,
        );
    }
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
