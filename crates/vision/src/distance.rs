//! Exact Euclidean distance transform (Felzenszwalb & Huttenlocher, "Distance Transforms of
//! Sampled Functions", 2012).
//!
//! For every foreground pixel, the squared Euclidean distance to the nearest background pixel.
//! The 2-D transform is two passes of the 1-D transform of a sampled function (columns, then
//! rows); each 1-D pass is the lower envelope of parabolas rooted at the samples, found in O(n)
//! with a stack. Total O(pixels), exact in integers (the squared distances are sums of two
//! squares, held in `u32`; the envelope's intersections are computed in `f64`).
//!
//! Border rule: pixels outside the given mask count as background, so the transform of a
//! crop around one component is that component's own distance map (a fruit touching the
//! crop's edge is measured to the edge). The detector calls this only on the bounding box of
//! each candidate fruit (grown by one pixel), never on the whole frame.

use crate::image::{Image, Mask};

/// Sentinel for "no background on this line" in the first pass.
const INF: u64 = u64::MAX / 4;

/// One 1-D pass: `d[q] = min_p (q − p)² + f[p]`, with one extra virtual background sample just
/// outside each end of the line (`f = 0` at `p = −1` and `p = n`).
fn pass(f: &[u64], d: &mut [u64], v: &mut Vec<i64>, z: &mut Vec<f64>) {
    let n = f.len();
    // Samples with finite f, plus the two virtual ones at −1 and n.
    let fval = |p: i64| -> u64 {
        if p < 0 || p >= n as i64 {
            0
        } else {
            f[p as usize]
        }
    };
    v.clear();
    z.clear();
    let inter = |q: i64, p: i64| -> f64 {
        let (fq, fp) = (fval(q) as f64, fval(p) as f64);
        ((fq + (q * q) as f64) - (fp + (p * p) as f64)) / (2.0 * (q - p) as f64)
    };
    for q in -1..=n as i64 {
        if fval(q) >= INF {
            continue;
        }
        while let Some(&p) = v.last() {
            let s = inter(q, p);
            if z.last().is_some_and(|&zl| s <= zl) {
                v.pop();
                z.pop();
            } else {
                v.push(q);
                z.push(s);
                break;
            }
        }
        if v.is_empty() {
            v.push(q);
            z.push(f64::NEG_INFINITY);
        }
    }
    let mut j = 0;
    for (q, out) in d.iter_mut().enumerate() {
        let qf = q as f64;
        while j + 1 < z.len() && z[j + 1] < qf {
            j += 1;
        }
        let p = v[j];
        let dq = q as i64 - p;
        *out = (dq * dq) as u64 + fval(p);
    }
}

/// Squared Euclidean distance from each on pixel of `mask` to the nearest off pixel (or to the
/// outside of the mask); 0 on off pixels.
///
/// ```
/// use fruitcount_vision::{Image, distance::squared_distance};
/// // A 5×3 bar: the centre pixel is 2 from the nearest off pixel sideways but 1 up or down;
/// // outside the mask counts as off.
/// let mask = Image::from_vec(5, 3, vec![1u8; 15])?;
/// let d = squared_distance(&mask);
/// assert_eq!(d.row(1), &[1, 4, 4, 4, 1]);
/// assert_eq!(d.row(0), &[1, 1, 1, 1, 1]);
/// // Off pixels are 0; distances are Euclidean: the centre is √2 from the off corner.
/// let mut m = Image::from_vec(3, 3, vec![1u8; 9])?;
/// m.set(0, 0, 0);
/// assert_eq!(squared_distance(&m).data(), &[0, 1, 1, 1, 2, 1, 1, 1, 1]);
/// # Ok::<(), fruitcount_vision::VisionError>(())
/// ```
pub fn squared_distance(mask: &Mask) -> Image<u32> {
    let (w, h) = (mask.width(), mask.height());
    let mut out = Image::filled(w, h, 0u32);
    if w == 0 || h == 0 {
        return out;
    }
    let mut v = Vec::new();
    let mut z = Vec::new();
    // Columns.
    let mut cols = vec![0u64; w * h]; // column-major scratch
    let mut f = vec![0u64; h];
    let mut d = vec![0u64; h];
    for x in 0..w {
        for (y, fy) in f.iter_mut().enumerate() {
            *fy = if mask.get(x, y) != 0 { INF } else { 0 };
        }
        pass(&f, &mut d, &mut v, &mut z);
        cols[x * h..(x + 1) * h].copy_from_slice(&d);
    }
    // Rows.
    let mut f = vec![0u64; w];
    let mut d = vec![0u64; w];
    for y in 0..h {
        for (x, fx) in f.iter_mut().enumerate() {
            *fx = cols[x * h + y];
        }
        pass(&f, &mut d, &mut v, &mut z);
        for (o, &dv) in out.row_mut(y).iter_mut().zip(&d) {
            *o = dv.min(u64::from(u32::MAX)) as u32;
        }
    }
    out
}
