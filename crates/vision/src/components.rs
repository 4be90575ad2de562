//! Connected-component labelling of binary masks, 8-connectivity, with per-component stats.
//!
//! Algorithm: run-based two-scan labelling. The first scan cuts each row into runs of on pixels
//! and joins every run to the runs of the row above that it touches (8-connectivity: the
//! column intervals overlap after growing by one pixel), with union–find (union by smaller
//! root, path halving). The second scan is over the runs, not the pixels: it resolves each run's
//! root, numbers the components in raster order of their first pixel, and accumulates area,
//! bounding box and coordinate sums. Cost: O(pixels) for the run extraction, then
//! O(runs · α(runs)); a label image is only painted on request ([`Components::label_image`]).
//!
//! Border rule: none (nothing outside the image is on).

use crate::bits::BitMask;
use crate::image::{Image, Mask, Rect};

/// A horizontal run of on pixels: row `y`, columns `x0..x1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u32,
    /// First column.
    pub x0: u32,
    /// One past the last column.
    pub x1: u32,
}

/// Statistics of one component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComponentStats {
    /// Number of pixels.
    pub area: usize,
    /// Bounding box (half-open).
    pub bbox: Rect,
    /// Sum of the x coordinates of the pixels.
    pub sum_x: u64,
    /// Sum of the y coordinates of the pixels.
    pub sum_y: u64,
}

impl ComponentStats {
    /// Centroid (mean pixel coordinate) as (x, y).
    pub fn centroid(&self) -> (f64, f64) {
        let a = self.area.max(1) as f64;
        (self.sum_x as f64 / a, self.sum_y as f64 / a)
    }
}

/// The components of a mask: the runs, the component of each run and every component's stats.
/// Components are numbered 0.. in raster order of their first pixel.
#[derive(Clone, Debug)]
pub struct Components {
    width: usize,
    height: usize,
    /// Every run of on pixels, in raster order.
    pub runs: Vec<Run>,
    /// The component of each run.
    pub run_label: Vec<u32>,
    /// Stats per component.
    pub stats: Vec<ComponentStats>,
    /// Run indices grouped by component: those of component `l` are
    /// `by_label[offsets[l]..offsets[l + 1]]`.
    by_label: Vec<u32>,
    offsets: Vec<usize>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra < rb {
        parent[rb as usize] = ra;
    } else if rb < ra {
        parent[ra as usize] = rb;
    }
}

/// Appends the runs of one row.
fn row_runs(row: &[u8], y: u32, runs: &mut Vec<Run>) {
    let w = row.len();
    let mut x = 0;
    while x < w {
        // Skip off pixels eight at a time.
        while x + 8 <= w && row[x..x + 8].iter().all(|&v| v == 0) {
            x += 8;
        }
        while x < w && row[x] == 0 {
            x += 1;
        }
        if x == w {
            break;
        }
        let start = x;
        while x < w && row[x] != 0 {
            x += 1;
        }
        runs.push(Run {
            y,
            x0: start as u32,
            x1: x as u32,
        });
    }
}

impl Components {
    /// Width of the labelled image.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the labelled image.
    pub fn height(&self) -> usize {
        self.height
    }

    /// ```
    /// use fruitcount_vision::{Image, components::Components};
    /// // Two diagonal pixels are one component (8-connected); a pixel apart is another.
    /// let mut m = Image::filled(5, 3, 0u8);
    /// m.set(0, 0, 1);
    /// m.set(1, 1, 1);
    /// m.set(4, 2, 1);
    /// let c = Components::label(&m);
    /// assert_eq!(c.stats.len(), 2);
    /// assert_eq!(c.stats[0].area, 2);
    /// assert_eq!(c.stats[0].centroid(), (0.5, 0.5));
    /// assert_eq!((c.stats[1].bbox.x0, c.stats[1].bbox.y0), (4, 2));
    /// ```
    /// Labels `mask` (non-zero = on) with 8-connectivity.
    pub fn label(mask: &Mask) -> Self {
        Self::from_rows(mask.width(), mask.height(), |y, runs| {
            row_runs(mask.row(y), y as u32, runs)
        })
    }

    /// Labels a bit-packed mask: the same components as [`Components::label`] of its byte
    /// mask, its runs read from the words' transitions.
    pub fn label_bits(mask: &BitMask) -> Self {
        Self::from_rows(mask.width(), mask.height(), |y, runs| {
            runs.extend(mask.runs(y).map(|(x0, x1)| Run {
                y: y as u32,
                x0: x0 as u32,
                x1: x1 as u32,
            }))
        })
    }

    /// Labels the runs that `row_runs(y, runs)` appends for each row `y`, left to right.
    fn from_rows(w: usize, h: usize, mut row_runs: impl FnMut(usize, &mut Vec<Run>)) -> Self {
        let mut runs = Vec::new();
        let mut parent: Vec<u32> = Vec::new();
        let mut prev = 0..0; // runs of the previous row
        for y in 0..h {
            let start = runs.len();
            row_runs(y, &mut runs);
            let end = runs.len();
            parent.extend(start as u32..end as u32);
            // Merge with the previous row: two runs touch when [x0 − 1, x1 + 1) overlaps.
            let mut j = prev.start;
            for i in start..end {
                let r = runs[i];
                while j < prev.end && runs[j].x1 < r.x0 {
                    j += 1;
                }
                let mut k = j;
                while k < prev.end && runs[k].x0 <= r.x1 {
                    union(&mut parent, i as u32, k as u32);
                    k += 1;
                }
            }
            prev = start..end;
        }
        // Number roots in raster order of their first run.
        let mut label_of_root = vec![u32::MAX; runs.len()];
        let mut run_label = Vec::with_capacity(runs.len());
        let mut stats: Vec<ComponentStats> = Vec::new();
        for (i, r) in runs.iter().enumerate() {
            let root = find(&mut parent, i as u32) as usize;
            if label_of_root[root] == u32::MAX {
                label_of_root[root] = stats.len() as u32;
                stats.push(ComponentStats {
                    area: 0,
                    bbox: Rect {
                        x0: usize::MAX,
                        y0: usize::MAX,
                        x1: 0,
                        y1: 0,
                    },
                    sum_x: 0,
                    sum_y: 0,
                });
            }
            let l = label_of_root[root];
            run_label.push(l);
            let s = &mut stats[l as usize];
            let (x0, x1, y) = (r.x0 as u64, r.x1 as u64, r.y as u64);
            let n = x1 - x0;
            s.area += n as usize;
            s.sum_x += (x0 + x1 - 1) * n / 2;
            s.sum_y += y * n;
            s.bbox.x0 = s.bbox.x0.min(r.x0 as usize);
            s.bbox.x1 = s.bbox.x1.max(r.x1 as usize);
            s.bbox.y0 = s.bbox.y0.min(r.y as usize);
            s.bbox.y1 = s.bbox.y1.max(r.y as usize + 1);
        }
        // Counting sort of the runs by component.
        let mut offsets = vec![0usize; stats.len() + 1];
        for &l in &run_label {
            offsets[l as usize + 1] += 1;
        }
        for i in 0..stats.len() {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut by_label = vec![0u32; runs.len()];
        for (i, &l) in run_label.iter().enumerate() {
            by_label[fill[l as usize]] = i as u32;
            fill[l as usize] += 1;
        }
        Self {
            width: w,
            height: h,
            runs,
            run_label,
            stats,
            by_label,
            offsets,
        }
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.stats.len()
    }

    /// Whether there is no component.
    pub fn is_empty(&self) -> bool {
        self.stats.is_empty()
    }

    /// The label image: 0 for off pixels, `1 + component` for on pixels (OpenCV's convention
    /// of `connectedComponents`, where 0 is the background).
    pub fn label_image(&self) -> Image<u32> {
        let mut out = Image::filled(self.width, self.height, 0u32);
        for (r, &l) in self.runs.iter().zip(&self.run_label) {
            out.row_mut(r.y as usize)[r.x0 as usize..r.x1 as usize].fill(l + 1);
        }
        out
    }

    /// The runs of one component.
    pub fn runs_of(&self, label: usize) -> impl Iterator<Item = &Run> + '_ {
        self.by_label[self.offsets[label]..self.offsets[label + 1]]
            .iter()
            .map(|&i| &self.runs[i as usize])
    }

    /// Whether component `label` reaches the image's edge (its box touches a border).
    pub fn touches_edge(&self, label: usize) -> bool {
        let b = self.stats[label].bbox;
        b.x0 == 0 || b.y0 == 0 || b.x1 == self.width || b.y1 == self.height
    }

    /// Writes into `out`, resized to the labelled image, the pixels of the components whose
    /// label `keep` accepts.
    ///
    /// ```
    /// use fruitcount_vision::{Image, bits::BitMask, components::Components};
    /// // A blade entering from the top edge, and a speck of its colour in the middle.
    /// let mut m = Image::filled(8, 6, 0u8);
    /// for x in 0..3 {
    ///     m.set(x, 0, 1);
    /// }
    /// m.set(4, 3, 1);
    /// let c = Components::label(&m);
    /// let mut edge = BitMask::default();
    /// c.select_into(|l| c.touches_edge(l), &mut edge);
    /// assert_eq!(edge.count(), 3);
    /// assert!(edge.get(0, 0) && !edge.get(4, 3));
    /// ```
    pub fn select_into(&self, mut keep: impl FnMut(usize) -> bool, out: &mut BitMask) {
        out.reset(self.width, self.height);
        for l in 0..self.stats.len() {
            if keep(l) {
                for r in self.runs_of(l) {
                    out.fill_run(r.y as usize, r.x0 as usize, r.x1 as usize);
                }
            }
        }
    }

    /// A mask of the component's bounding box grown by `margin` pixels (clipped to the image),
    /// with the component's pixels on; returns the mask and the box it covers.
    pub fn component_mask(&self, label: usize, margin: usize) -> (Mask, Rect) {
        let rect = self.stats[label]
            .bbox
            .expand(margin, self.width, self.height);
        let mut m = Image::filled(rect.width(), rect.height(), 0u8);
        for r in self.runs_of(label) {
            let y = r.y as usize - rect.y0;
            m.row_mut(y)[r.x0 as usize - rect.x0..r.x1 as usize - rect.x0].fill(1);
        }
        (m, rect)
    }
}
