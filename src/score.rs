//! The competition's score of one mission (DESIGN.md, "The score").
//!
//! ```text
//! p_f = 50 (1 − 4 |c_r − c_t| / c_t)     counted c_r vs true c_t
//! p_t = 25 exp(1 − t_m / 100 s)           mission time
//! p_d = 25 exp(2 (1 − d_m / 150 m))       3-D path length flown
//! p_c = 25 k                              k collision events
//! p   = p_f + p_t + p_d − p_c             no clamping; 0 if the run is void
//! ```
//!
//! **c_t = 0** (no fruit of the species on the listed beds) would divide by zero. The rule
//! chosen here divides by max(c_t, 1): an exact "0" earns the full 50 points, and each fruit
//! wrongly counted costs 200 points, as a one-fruit error does on a bed holding one fruit.
//! It is the continuous extension of the formula at c_t = 1 and keeps p_f's scale.

use serde::{Deserialize, Serialize};

/// The score terms of one mission.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Points {
    /// p_f, the counting term.
    pub fruit: f64,
    /// p_t, the time term.
    pub time: f64,
    /// p_d, the distance term.
    pub distance: f64,
    /// p_c, the collision penalty (subtracted).
    pub collision: f64,
    /// p = p_f + p_t + p_d − p_c, or 0 for a void run.
    pub total: f64,
}

impl Points {
    /// The score of a mission that counted `counted` of `truth` fruit, took `time_s` and flew
    /// `distance_m` with `collisions` events. A void run scores 0 in every term.
    pub fn new(
        counted: usize,
        truth: usize,
        time_s: f64,
        distance_m: f64,
        collisions: usize,
        void: bool,
    ) -> Self {
        if void {
            return Self {
                fruit: 0.0,
                time: 0.0,
                distance: 0.0,
                collision: 0.0,
                total: 0.0,
            };
        }
        let error = (counted as f64 - truth as f64).abs();
        let fruit = 50.0 * (1.0 - 4.0 * error / (truth.max(1) as f64));
        let time = 25.0 * (1.0 - time_s / 100.0).exp();
        let distance = 25.0 * (2.0 * (1.0 - distance_m / 150.0)).exp();
        let collision = 25.0 * collisions as f64;
        Self {
            fruit,
            time,
            distance,
            collision,
            total: fruit + time + distance - collision,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_terms() {
        // 42 of 42 in 100 s over 150 m, no collision: 50 + 25 + 25.
        let p = Points::new(42, 42, 100.0, 150.0, 0, false);
        assert_eq!(
            (p.fruit, p.time, p.distance, p.collision),
            (50.0, 25.0, 25.0, 0.0)
        );
        assert_eq!(p.total, 100.0);
        // 40 of 42 in 60 s over 75 m with 2 collisions:
        // p_f = 50 (1 − 8/42) = 40.476190…, p_t = 25 e^0.4 = 37.295617…,
        // p_d = 25 e^1 = 67.957045…, p_c = 50.
        let p = Points::new(40, 42, 60.0, 75.0, 2, false);
        assert!((p.fruit - 40.476_190_476_190_48).abs() < 1e-12);
        assert!((p.time - 37.295_617_441_031_76).abs() < 1e-9);
        assert!((p.distance - 67.957_045_711_476_13).abs() < 1e-9);
        assert_eq!(p.collision, 50.0);
        assert!((p.total - (p.fruit + p.time + p.distance - 50.0)).abs() < 1e-12);
        // No clamping: a bad count goes negative.
        assert_eq!(Points::new(1, 2, 100.0, 150.0, 0, false).fruit, -50.0);
    }

    #[test]
    fn no_true_fruit_divides_by_one_and_void_is_zero() {
        assert_eq!(Points::new(0, 0, 100.0, 150.0, 0, false).fruit, 50.0);
        assert_eq!(Points::new(1, 0, 100.0, 150.0, 0, false).fruit, -150.0);
        let v = Points::new(42, 42, 10.0, 10.0, 0, true);
        assert_eq!(v.total, 0.0);
        assert_eq!(v.fruit, 0.0);
    }
}
