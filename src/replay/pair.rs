//! Phase 1b: colour and depth paired by stamp, mutual nearest within the tolerance, as they
//! stream in.

use super::decode::stamp_ns;
use fruitcount_ros::msg::Image;
use std::collections::VecDeque;

/// Pairs colour and depth images by stamp as they stream in (each topic in stamp order): a
/// colour image and a depth image are a pair when each is the other's nearest, within the
/// tolerance.
pub(super) struct Pairer {
    pub(super) colour: VecDeque<Image>,
    pub(super) depth: VecDeque<Image>,
    tol_ns: u64,
    pub(super) unpaired: [usize; 2],
    /// The stamp of the last colour image decided.
    last_colour: Option<u64>,
}

impl Pairer {
    /// A pairer of images at most `tol_ns` apart.
    pub(super) fn new(tol_ns: u64) -> Self {
        Self {
            colour: VecDeque::new(),
            depth: VecDeque::new(),
            tol_ns,
            unpaired: [0, 0],
            last_colour: None,
        }
    }

    /// The pairs decided so far (at the end, every one left).
    pub(super) fn drain(&mut self, at_end: bool) -> Vec<(Image, Image)> {
        let mut out = Vec::new();
        // An image still waiting after this many of its own kind has no partner coming
        // (bounds memory on a bag with only one of the two).
        const BACKLOG: usize = 64;
        while self.colour.len() > BACKLOG {
            self.colour.pop_front();
            self.unpaired[0] += 1;
        }
        while self.depth.len() > BACKLOG {
            self.depth.pop_front();
            self.unpaired[1] += 1;
        }
        while let Some(c) = self.colour.front() {
            let t = stamp_ns(c);
            while self
                .depth
                .front()
                .is_some_and(|d| stamp_ns(d) + self.tol_ns < t)
            {
                self.depth.pop_front();
                self.unpaired[1] += 1;
            }
            // c's nearest depth is known once a depth at or after it has arrived; whether a
            // later colour is nearer that depth, once the next colour has.
            // A depth with exactly c's stamp is its partner whatever comes next (nothing is
            // nearer, and ties go to the earlier colour): decided at once, as a live stream
            // needs.
            let exact = self.depth.iter().any(|d| stamp_ns(d) == t);
            let ready = at_end
                || exact
                || (self.depth.back().is_some_and(|d| stamp_ns(d) >= t) && self.colour.len() >= 2);
            if !ready {
                break;
            }
            let best = self
                .depth
                .iter()
                .enumerate()
                .take_while(|(_, d)| stamp_ns(d) <= t + self.tol_ns)
                .min_by_key(|(_, d)| stamp_ns(d).abs_diff(t))
                .map(|(k, d)| (k, stamp_ns(d)));
            let next = self.colour.get(1).map(stamp_ns);
            // Mutual nearest: the depth is no nearer to the next colour (ties go to the
            // earlier) nor to the previous one.
            let mutual = best.filter(|&(_, d)| {
                let dt = d.abs_diff(t);
                next.is_none_or(|n| n.abs_diff(d) >= dt)
                    && self.last_colour.is_none_or(|p| p.abs_diff(d) > dt)
            });
            let Some(c) = self.colour.pop_front() else {
                break;
            };
            self.last_colour = Some(t);
            match mutual {
                Some((k, _)) => {
                    // Depths before it are nearer to c or earlier colours than to any later
                    // one: they have no partner left.
                    self.unpaired[1] += k;
                    self.depth.drain(..k);
                    if let Some(d) = self.depth.pop_front() {
                        out.push((c, d));
                    }
                }
                None => self.unpaired[0] += 1,
            }
        }
        if at_end {
            self.unpaired[1] += self.depth.len();
            self.depth.clear();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fruitcount_ros::msg::Header;
    use rand::{Rng, SeedableRng};

    fn img(ns: u64) -> Image {
        Image {
            header: Header::at(ns, "cam"),
            ..Image::default()
        }
    }

    fn pairer() -> Pairer {
        Pairer {
            colour: VecDeque::new(),
            depth: VecDeque::new(),
            tol_ns: 20_000_000,
            unpaired: [0, 0],
            last_colour: None,
        }
    }

    #[test]
    fn streaming_pairs_are_the_offline_pairs_and_mutual_nearest_ones() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200 {
            let mut colour = Vec::new();
            let mut depth = Vec::new();
            let mut t = 1_000_000_000u64;
            for _ in 0..rng.random_range(0..40) {
                t += rng.random_range(25_000_000..40_000_000);
                if rng.random_bool(0.9) {
                    colour.push(t);
                }
                if rng.random_bool(0.8) {
                    let offset = if rng.random_bool(0.3) {
                        8_000_000
                    } else {
                        rng.random_range(0..16_000_000)
                    };
                    depth.push(t + offset - 8_000_000);
                }
            }
            depth.sort_unstable();
            // Streaming: messages in stamp order, draining after each.
            let mut events: Vec<(u64, bool)> = colour
                .iter()
                .map(|&c| (c, true))
                .chain(depth.iter().map(|&d| (d, false)))
                .collect();
            events.sort_unstable();
            let mut s = pairer();
            let mut streamed = Vec::new();
            for (ns, is_colour) in events {
                if is_colour {
                    s.colour.push_back(img(ns));
                } else {
                    s.depth.push_back(img(ns));
                }
                streamed.extend(s.drain(false));
            }
            streamed.extend(s.drain(true));
            let key = |v: &[(Image, Image)]| -> Vec<(u64, u64)> {
                v.iter().map(|(c, d)| (stamp_ns(c), stamp_ns(d))).collect()
            };
            // Offline: everything first.
            let mut o = pairer();
            o.colour.extend(colour.iter().map(|&c| img(c)));
            o.depth.extend(depth.iter().map(|&d| img(d)));
            let offline = o.drain(true);
            assert_eq!(key(&streamed), key(&offline));
            assert_eq!(s.unpaired, o.unpaired);
            let pairs = key(&streamed);
            assert_eq!(pairs.len() + s.unpaired[0], colour.len());
            assert_eq!(pairs.len() + s.unpaired[1], depth.len());
            // Brute force: mutual nearest neighbours within the tolerance are always paired.
            let nearest = |x: u64, ys: &[u64]| ys.iter().copied().min_by_key(|y| y.abs_diff(x));
            for &c in &colour {
                if let Some(d) = nearest(c, &depth)
                    && d.abs_diff(c) <= 20_000_000
                    && nearest(d, &colour) == Some(c)
                {
                    assert!(pairs.contains(&(c, d)), "{c} {d} not paired: {pairs:?}");
                }
            }
        }
    }

    #[test]
    fn a_pair_with_equal_stamps_is_decided_when_its_second_image_arrives() {
        let mut p = pairer();
        p.colour.push_back(img(1_000_000_000));
        assert!(p.drain(false).is_empty());
        p.depth.push_back(img(1_000_000_000));
        assert_eq!(p.drain(false).len(), 1);
        // Unequal stamps still wait for the next colour image.
        p.colour.push_back(img(1_033_000_000));
        p.depth.push_back(img(1_034_000_000));
        assert!(p.drain(false).is_empty());
        p.colour.push_back(img(1_066_000_000));
        assert_eq!(p.drain(false).len(), 1);
    }

    #[test]
    fn a_bag_with_colour_only_does_not_hold_every_image() {
        let mut p = pairer();
        for i in 0..1000u64 {
            p.colour.push_back(img(i * 33_000_000));
            assert!(p.drain(false).is_empty());
            assert!(p.colour.len() <= 64);
        }
        assert_eq!(p.unpaired[0], 1000 - 64);
    }
}
