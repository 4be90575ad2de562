//! Procedural leaf textures for the plant slabs: a white card with a leafy green plant, drawn
//! by the project (seeded; no image file is used).
//!
//! Algorithm: 5-8 stems rise from the bottom centre into the bush; about 220 lanceolate leaves
//! (a lens-shaped blade with a lighter midrib and a darker rim) are attached at random points
//! of the bush ellipse, pointing outwards, and painted in random order, with shades between
//! the dark and light greens measured on the competition's plant texture (lighter at the top
//! and rim of the bush). The result covers about half of the card, as the Gazebo plant does. Cost: O(leaves x leaf
//! area), about 25 ms for a 512 x 512 texture; textures are cached per variant and generated in
//! parallel on first use.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

/// Texture side in texels.
pub const TEXTURE_SIZE: usize = 512;

/// A square RGB texture, row-major, row 0 at the top of the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct LeafTexture {
    /// Side in texels.
    pub size: usize,
    /// Linear RGB in 0..1 per texel.
    pub texels: Vec<[f32; 3]>,
}

impl LeafTexture {
    /// The texel at texture coordinates `s` (left to right) and `t` (top to bottom) in 0..1.
    #[inline]
    pub fn sample(&self, s: f32, t: f32) -> [f32; 3] {
        let n = self.size;
        let x = ((s * n as f32) as isize).clamp(0, n as isize - 1) as usize;
        let y = ((t * n as f32) as isize).clamp(0, n as isize - 1) as usize;
        self.texels[y * n + x]
    }

    /// The share of texels that are not white background.
    pub fn coverage(&self) -> f64 {
        let leaf = self.texels.iter().filter(|c| c[2] < 0.95).count();
        leaf as f64 / self.texels.len() as f64
    }

    /// Draws variant `variant` (any number; the same variant gives the same texture).
    pub fn generate(variant: u32) -> Self {
        let n = TEXTURE_SIZE;
        let mut tex = vec![[1.0f32; 3]; n * n];
        let mut rng = ChaCha8Rng::seed_from_u64(
            0x6c65_6166 ^ u64::from(variant).wrapping_mul(0x9e37_79b9_7f4a_7c15),
        );
        // Dark, mid and light leaf greens (linear 0..1) measured on the Gazebo plant texture.
        let dark = [0.20f32, 0.31, 0.14];
        let light = [0.80f32, 0.94, 0.74];
        let root = (0.5 + rng.random_range(-0.03..0.03), 0.97);
        let center = (
            0.5 + rng.random_range(-0.03..0.03),
            0.5 + rng.random_range(-0.03..0.03),
        );
        let stems = rng.random_range(5..=8);
        let mut leaves: Vec<Leaf> = Vec::new();
        let mut stem_ends = Vec::new();
        for _ in 0..stems {
            // Stems from the root to random points of the inner bush.
            let a = rng.random_range(-2.7..-0.45f64);
            let r = rng.random_range(0.15..0.32f64);
            let end = (center.0 + r * a.cos(), center.1 + 0.1 + r * a.sin());
            stem_ends.push((end, rng.random_range(-0.1..0.1)));
        }
        // Lanceolate leaves attached inside the bush ellipse, pointing outwards (and up).
        let count = rng.random_range(280..=320);
        for _ in 0..count {
            let (rx, ry) = (0.3, 0.32);
            let (u, a) = (
                rng.random_range(0.0..1.0f64).sqrt(),
                rng.random_range(0.0..std::f64::consts::TAU),
            );
            let base = (center.0 + rx * u * a.cos(), center.1 + ry * u * a.sin());
            let out = (base.1 - center.1 - 0.12).atan2(base.0 - center.0);
            let spread = if u < 0.45 { 3.1 } else { 0.6 };
            let dir = out + rng.random_range(-spread..spread);
            let size = rng.random_range(0.10..0.18) * (1.0 - 0.25 * u);
            // Lighter towards the top and the rim of the bush, darker inside and below.
            let shade =
                (0.55 * u as f32 + 0.35 * (1.0 - base.1 as f32) + rng.random_range(-0.35..0.35f32))
                    .clamp(0.0, 1.0);
            leaves.push(Leaf::new(base, dir, size, shade));
        }
        // Painter's order: random, so light and dark leaves overlap irregularly.
        for i in (1..leaves.len()).rev() {
            leaves.swap(i, rng.random_range(0..=i));
        }
        // Painted front to back: the last leaf first, then the others, then the stems, each
        // texel only where nothing nearer was painted. That is the painter's picture (each
        // texel takes the value of the last thing painted over it, which depends on that
        // thing alone), without working out texels that are then painted over.
        let mut painted = vec![false; n * n];
        for leaf in leaves.iter().rev() {
            leaf.paint(&mut tex, &mut painted, n, dark, light);
        }
        for &(end, bend) in stem_ends.iter().rev() {
            draw_stem(&mut tex, &mut painted, n, root, end, bend, dark);
        }
        Self {
            size: n,
            texels: tex,
        }
    }

    /// The cached texture of a variant (generated on first use).
    pub fn cached(variant: u32) -> &'static LeafTexture {
        static CACHE: [OnceLock<LeafTexture>; crate::config::TEXTURE_VARIANTS as usize] =
            [const { OnceLock::new() }; crate::config::TEXTURE_VARIANTS as usize];
        let v = (variant % crate::config::TEXTURE_VARIANTS) as usize;
        CACHE[v].get_or_init(|| LeafTexture::generate(v as u32))
    }
}

#[allow(clippy::many_single_char_names)]
fn quad_point(a: (f64, f64), b: (f64, f64), bend: f64, f: f64) -> (f64, f64) {
    // A quadratic Bezier from a to b whose control point is pushed sideways by `bend`.
    let m = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let c = (m.0 - dy * bend * 2.0, m.1 + dx * bend * 2.0);
    let g = 1.0 - f;
    (
        g * g * a.0 + 2.0 * g * f * c.0 + f * f * b.0,
        g * g * a.1 + 2.0 * g * f * c.1 + f * f * b.1,
    )
}

fn draw_stem(
    tex: &mut [[f32; 3]],
    painted: &mut [bool],
    n: usize,
    a: (f64, f64),
    b: (f64, f64),
    bend: f64,
    color: [f32; 3],
) {
    let steps = 400;
    for i in 0..=steps {
        let p = quad_point(a, b, bend, i as f64 / steps as f64);
        let (cx, cy) = (p.0 * n as f64, p.1 * n as f64);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (x, y) = (cx as isize + dx, cy as isize + dy);
                if x >= 0 && y >= 0 && (x as usize) < n && (y as usize) < n {
                    let i = y as usize * n + x as usize;
                    if !painted[i] {
                        tex[i] = color;
                        painted[i] = true;
                    }
                }
            }
        }
    }
}

/// The green at shade `k` in 0..1: dark -> mid -> light, the mid green the texture's median.
fn leaf_color(dark: [f32; 3], light: [f32; 3], k: f32) -> [f32; 3] {
    const MID: [f32; 3] = [0.41, 0.61, 0.31];
    let (a, b, f) = if k < 0.5 {
        (dark, MID, 2.0 * k)
    } else {
        (MID, light, 2.0 * k - 1.0)
    };
    [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * f)
}

struct Leaf {
    base: (f64, f64),
    dir: f64,
    length: f64,
    width: f64,
    shade: f32,
}

impl Leaf {
    fn new(base: (f64, f64), dir: f64, length: f64, shade: f32) -> Self {
        Self {
            base,
            dir,
            length,
            width: length * 0.36,
            shade,
        }
    }

    /// Whether the texel centre at `(px, py)` from the base (the leaf frame's direction
    /// `(c, s)`) is on the blade: its place along the blade (0 at the base, 1 at the tip) and
    /// across it (0 at the midrib, 1 at the rim).
    #[inline]
    fn blade_at(&self, px: f64, py: f64, c: f64, s: f64) -> Option<(f64, f64)> {
        let along = (px * c + py * s) / self.length;
        if !(0.0..=1.0).contains(&along) {
            return None;
        }
        let across = (-px * s + py * c) / (self.width / 2.0);
        // The half-width below is at most 1 (sn in 0..=1, and sn (1.25 − 0.25 sn) rounds to at
        // most 1), so a texel this far across is outside whatever sn is: the sine is not
        // worked out for it.
        if across.abs() >= 1.0 {
            return None;
        }
        // The blade's half-width profile, about sin(pi a)^0.8 (fuller than a lens).
        let sn = (std::f64::consts::PI * along).sin();
        let half = sn * (1.25 - 0.25 * sn);
        if across.abs() >= half {
            return None;
        }
        Some((along, across.abs() / half))
    }

    /// The texels `from..to` of a row (its texel centres at `py` from the base, in the leaf
    /// frame's direction `(c, s)`) that can hold the blade: those whose centre is within
    /// 0 ≤ along ≤ 1 and |across| < 1 (what [`Leaf::blade_at`] asks of each texel), solved
    /// for x in exact arithmetic and widened by two texels, far more than the rounding of
    /// either side can move a bound. Every texel the test paints is in it; it only spares the
    /// test the texels of the box that are far from the blade.
    fn row_span(&self, py: f64, c: f64, s: f64, n: usize) -> (usize, usize) {
        // px in [lo, hi] from a·px + b in [min, max] (a not tiny), else unbounded.
        let solve = |a: f64, b: f64, min: f64, max: f64| {
            if a.abs() < 1e-9 {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                let (p, q) = ((min - b) / a, (max - b) / a);
                (p.min(q), p.max(q))
            }
        };
        let half = self.width / 2.0;
        let along = solve(c, py * s, 0.0, self.length);
        let across = solve(-s, py * c, -half, half);
        let (px_lo, px_hi) = (along.0.max(across.0), along.1.min(across.1));
        if px_lo > px_hi {
            return (0, 0);
        }
        // px = (x + 0.5) / n − base.0.
        let x = |px: f64| (px + self.base.0) * n as f64 - 0.5;
        let from = (x(px_lo) - 2.0).floor().max(0.0) as usize;
        let to = ((x(px_hi) + 2.0).ceil().max(0.0) as usize).min(n);
        (from, to)
    }

    /// Paints the blade on the texels not yet `painted`, and marks them.
    fn paint(
        &self,
        tex: &mut [[f32; 3]],
        painted: &mut [bool],
        n: usize,
        dark: [f32; 3],
        light: [f32; 3],
    ) {
        let (c, s) = (self.dir.cos(), self.dir.sin());
        // Every painted texel lies in the blade's rectangle [0, length] x [-width/2, width/2]
        // of the leaf frame, so in the box of its base and tip widened by width/2.
        let tip = (self.base.0 + c * self.length, self.base.1 + s * self.length);
        let pad = self.width / 2.0 + 1.0 / n as f64;
        let lo = |a: f64, b: f64| ((a.min(b) - pad) * n as f64).floor().max(0.0) as usize;
        let hi = |a: f64, b: f64| (((a.max(b) + pad) * n as f64).ceil().max(0.0) as usize).min(n);
        let (x_lo, x_hi) = (lo(self.base.0, tip.0), hi(self.base.0, tip.0));
        for y in lo(self.base.1, tip.1)..hi(self.base.1, tip.1) {
            let py = (y as f64 + 0.5) / n as f64 - self.base.1;
            let (from, to) = self.row_span(py, c, s, n);
            for x in from.max(x_lo)..to.min(x_hi) {
                if painted[y * n + x] {
                    continue;
                }
                let px = (x as f64 + 0.5) / n as f64 - self.base.0;
                let Some((along, edge)) = self.blade_at(px, py, c, s) else {
                    continue;
                };
                let edge = edge as f32; // 0 at the midrib, 1 at the rim
                let mut k = self.shade * 0.85 + 0.1 * (1.0 - along as f32);
                if edge < 0.08 {
                    k += 0.25; // lighter midrib
                }
                k -= 0.22 * edge * edge; // darker rim
                tex[y * n + x] = leaf_color(dark, light, k.clamp(0.0, 1.0));
                painted[y * n + x] = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::Leaf;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_row_span_holds_every_texel_of_its_row_on_the_blade() {
        // Random leaves (the directions exactly along the axes among them), every texel of
        // the texture tested on its own.
        let n = 128;
        let mut rng = ChaCha8Rng::seed_from_u64(26);
        let mut on_blade = 0;
        for k in 0..300 {
            let dir = match k % 10 {
                0 => 0.0,
                1 => std::f64::consts::FRAC_PI_2,
                2 => std::f64::consts::PI,
                3 => -std::f64::consts::FRAC_PI_2,
                _ => rng.random_range(-3.2..3.2),
            };
            let base = (rng.random_range(0.1..0.9), rng.random_range(0.1..0.9));
            let leaf = Leaf::new(base, dir, rng.random_range(0.05..0.3), 0.5);
            let (c, s) = (leaf.dir.cos(), leaf.dir.sin());
            for y in 0..n {
                let py = (y as f64 + 0.5) / n as f64 - leaf.base.1;
                let (from, to) = leaf.row_span(py, c, s, n);
                for x in 0..n {
                    let px = (x as f64 + 0.5) / n as f64 - leaf.base.0;
                    if leaf.blade_at(px, py, c, s).is_some() {
                        on_blade += 1;
                        assert!(
                            (from..to).contains(&x),
                            "leaf {k}: texel ({x}, {y}) outside {from}..{to}"
                        );
                    }
                }
            }
        }
        assert!(on_blade > 10_000, "the leaves cover {on_blade} texels");
    }
}
