//! Median filters with a square odd window, for binary masks and for 8-bit images.
//!
//! - Masks ([`median_mask`]): the median of 0/1 values is 1 exactly when more than half of the
//!   `k²` window is on, so the filter is a box count — column sums slid down the image (O(1)
//!   per pixel) and k shifted adds along each row (O(k), element-wise, so vectorised; faster
//!   than a sequential running sum for the small k a median uses).
//! - 8-bit, 3×3 ([`median_u8`] with `k = 3`): each column's three values are sorted once
//!   (lo ≤ mid ≤ hi); the median of the 3×3 window is `med3(max of the three lo, med3 of the
//!   three mid, min of the three hi)` (Paeth's and Smith's decomposition), about 10 min/max per
//!   pixel with no branches.
//! - 8-bit, larger `k`: Huang's sliding histogram (Huang, Yang & Tang 1979), O(k) per pixel.
//!
//! Border rule: replicate (the edge pixel is repeated outward), as `cv2.medianBlur` does.
//! An even or zero `k` is rejected by the caller's parameter check; here `k` is rounded up to odd.

use crate::image::{Image, Mask};

fn odd(k: usize) -> usize {
    if k.is_multiple_of(2) { k + 1 } else { k }
}

/// Median of a binary mask over a `k × k` window (`k` odd; an even `k` is taken as `k + 1`),
/// replicate border. Output is 0/1.
///
/// ```
/// use fruitcount_vision::{Image, median::median_mask};
/// // A lone pixel is noise to a 3×3 median; a solid 3×3 block keeps its core.
/// let mut m = Image::filled(7, 7, 0u8);
/// m.set(1, 1, 1);
/// for y in 3..6 {
///     for x in 3..6 {
///         m.set(x, y, 1);
///     }
/// }
/// let f = median_mask(&m, 3);
/// assert_eq!(f.get(1, 1), 0);
/// assert_eq!(f.get(4, 4), 1);
/// ```
pub fn median_mask(src: &Mask, k: usize) -> Mask {
    let mut out = Mask::empty();
    median_mask_into(src, k, &mut out);
    out
}

/// [`median_mask`] into an existing mask, reusing its buffer.
pub fn median_mask_into(src: &Mask, k: usize, out: &mut Mask) {
    let k = odd(k);
    let (w, h) = (src.width(), src.height());
    out.resize_for_overwrite(w, h, 0);
    if k == 1 || w == 0 || h == 0 {
        for (o, &v) in out.data_mut().iter_mut().zip(src.data()) {
            *o = u8::from(v != 0);
        }
        return;
    }
    let r = k / 2;
    let clamp_y = |y: isize| y.clamp(0, h as isize - 1) as usize;
    // Column sums over rows y − r ..= y + r (replicate border), held with r replicated
    // columns on each side so that the row sum is k shifted adds.
    let mut col = vec![0u16; w + 2 * r];
    for dy in -(r as isize)..=r as isize {
        for (c, &v) in col[r..r + w].iter_mut().zip(src.row(clamp_y(dy))) {
            *c += u16::from(v != 0);
        }
    }
    let threshold = (k * k / 2) as u16;
    let mut sum = vec![0u16; w];
    for y in 0..h {
        if y > 0 {
            let add = src.row(clamp_y(y as isize + r as isize));
            let sub = src.row(clamp_y(y as isize - r as isize - 1));
            for ((c, &a), &s) in col[r..r + w].iter_mut().zip(add).zip(sub) {
                *c = *c + u16::from(a != 0) - u16::from(s != 0);
            }
        }
        let (first, last) = (col[r], col[r + w - 1]);
        col[..r].fill(first);
        col[r + w..].fill(last);
        sum.copy_from_slice(&col[..w]);
        for s in 1..k {
            sum.iter_mut()
                .zip(&col[s..s + w])
                .for_each(|(a, &b)| *a += b);
        }
        for (o, &s) in out.row_mut(y).iter_mut().zip(&sum) {
            *o = u8::from(s > threshold);
        }
    }
}

#[inline(always)]
fn sort3(a: u8, b: u8, c: u8) -> (u8, u8, u8) {
    let lo = a.min(b);
    let hi = a.max(b);
    (lo.min(c), lo.max(c).min(hi), hi.max(c))
}

#[inline(always)]
fn med3(a: u8, b: u8, c: u8) -> u8 {
    a.max(b).min(a.min(b).max(c))
}

fn median3(src: &Image<u8>) -> Image<u8> {
    let (w, h) = (src.width(), src.height());
    let mut out = Image::filled(w, h, 0u8);
    // Column triples padded by one replicated column on each side.
    let mut lo = vec![0u8; w + 2];
    let mut mid = vec![0u8; w + 2];
    let mut hi = vec![0u8; w + 2];
    for y in 0..h {
        let up = src.row(y.saturating_sub(1));
        let cur = src.row(y);
        let down = src.row((y + 1).min(h - 1));
        for x in 0..w {
            let (l, m, u) = sort3(up[x], cur[x], down[x]);
            lo[x + 1] = l;
            mid[x + 1] = m;
            hi[x + 1] = u;
        }
        for v in [&mut lo, &mut mid, &mut hi] {
            v[0] = v[1];
            v[w + 1] = v[w];
        }
        let row = out.row_mut(y);
        for x in 0..w {
            let a = lo[x].max(lo[x + 1]).max(lo[x + 2]);
            let b = med3(mid[x], mid[x + 1], mid[x + 2]);
            let c = hi[x].min(hi[x + 1]).min(hi[x + 2]);
            row[x] = med3(a, b, c);
        }
    }
    out
}

fn median_huang(src: &Image<u8>, k: usize) -> Image<u8> {
    let (w, h) = (src.width(), src.height());
    let r = k / 2;
    let rank = (k * k / 2) as u32; // 0-based rank of the median
    let px = |x: isize, y: isize| {
        src.get(
            x.clamp(0, w as isize - 1) as usize,
            y.clamp(0, h as isize - 1) as usize,
        )
    };
    let mut out = Image::filled(w, h, 0u8);
    for y in 0..h as isize {
        let mut hist = [0u32; 256];
        for dy in -(r as isize)..=r as isize {
            for dx in -(r as isize)..=r as isize {
                hist[px(dx, y + dy) as usize] += 1;
            }
        }
        // Median tracked as a value and the count of samples strictly below it.
        let mut m = 0usize;
        let mut below = 0u32;
        let settle = |hist: &[u32; 256], m: &mut usize, below: &mut u32| {
            while *below + hist[*m] <= rank {
                *below += hist[*m];
                *m += 1;
            }
            while *below > rank {
                *m -= 1;
                *below -= hist[*m];
            }
        };
        settle(&hist, &mut m, &mut below);
        out.set(0, y as usize, m as u8);
        for x in 1..w as isize {
            for dy in -(r as isize)..=r as isize {
                let gone = px(x - r as isize - 1, y + dy) as usize;
                let new = px(x + r as isize, y + dy) as usize;
                hist[gone] -= 1;
                if gone < m {
                    below -= 1;
                }
                hist[new] += 1;
                if new < m {
                    below += 1;
                }
            }
            settle(&hist, &mut m, &mut below);
            out.set(x as usize, y as usize, m as u8);
        }
    }
    out
}

/// Median of an 8-bit image over a `k × k` window (`k` odd; an even `k` is taken as `k + 1`),
/// replicate border.
pub fn median_u8(src: &Image<u8>, k: usize) -> Image<u8> {
    let k = odd(k);
    if k == 1 || src.width() == 0 || src.height() == 0 {
        return src.clone();
    }
    if k == 3 {
        median3(src)
    } else {
        median_huang(src, k)
    }
}
