//! The referee: what the competition measured of a flight, from the simulated (true) pose,
//! never from the plan.
//!
//! Every physics step it receives the true state, the colliders the UAV touches and the
//! UAV's bounding box, and keeps:
//! - the 3-D path length flown (the sum of the steps' displacements);
//! - the collision events: a contact with an obstacle that was not touched at the previous
//!   step (so a scrape lasting many steps is one event) nor in the last
//!   [`RefereeParams::rebound_s`] (so the chatter of a bouncing contact, touching and leaving
//!   the same post every few milliseconds, is one event too), and each exit from the arena
//!   (the UAV's box crossing a wall or the ceiling);
//! - the time the count was reported and the time the UAV came back within
//!   [`RefereeParams::return_radius_m`] of the start after that: the mission time;
//! - the reason a run is void: over a shelf unit's footprint (the body centre), the time
//!   limit, or a crash (touching the floor, or tilting past 80°).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::greenhouse::{Greenhouse, ObstacleKind};
use crate::state::UavState;

/// The referee's rules.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RefereeParams {
    /// How close to the start counts as returned, m.
    pub return_radius_m: f64,
    /// The time limit, s.
    pub time_limit_s: f64,
    /// A tilt beyond this is a crash, radians.
    pub crash_tilt_rad: f64,
    /// Touching the same obstacle again within this time of the last touch is the same
    /// collision event, s.
    pub rebound_s: f64,
}

impl Default for RefereeParams {
    fn default() -> Self {
        Self {
            return_radius_m: 0.2,
            time_limit_s: 600.0,
            crash_tilt_rad: 80f64.to_radians(),
            rebound_s: 0.5,
        }
    }
}

/// Something the UAV touches at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Contact {
    /// The obstacle with this index in [`Greenhouse::obstacles`].
    Obstacle(usize),
    /// The floor.
    Floor,
}

/// What a collision event was with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "with")]
pub enum Struck {
    /// An obstacle of the greenhouse.
    Obstacle {
        /// Its index in [`Greenhouse::obstacles`].
        index: usize,
        /// What it is.
        kind: ObstacleKind,
    },
    /// The floor.
    Floor,
    /// The arena's boundary (the UAV left it).
    ArenaBoundary,
}

/// One collision event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// When, s.
    pub t_s: f64,
    /// Where the UAV's centre was, m.
    pub position: Point3<f64>,
    /// What it struck.
    #[serde(flatten)]
    pub struck: Struck,
}

/// Why a run is void.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum Void {
    /// The UAV flew over a shelf unit (over the plants).
    OverShelfUnit {
        /// When, s.
        t_s: f64,
        /// Which unit (index in [`Greenhouse::shelf_units`]).
        unit: usize,
        /// Where, m.
        position: Point3<f64>,
    },
    /// The mission was not over within the time limit.
    TimeLimit {
        /// The limit, s.
        limit_s: f64,
    },
    /// The UAV crashed.
    Crashed {
        /// When, s.
        t_s: f64,
        /// Where, m.
        position: Point3<f64>,
    },
}

impl std::fmt::Display for Void {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Void::OverShelfUnit {
                t_s,
                unit,
                position,
            } => write!(
                f,
                "flew over shelf unit {} at t = {t_s:.2} s ({:.2}, {:.2}, {:.2})",
                unit + 1,
                position.x,
                position.y,
                position.z
            ),
            Void::TimeLimit { limit_s } => write!(f, "exceeded the time limit of {limit_s} s"),
            Void::Crashed { t_s, position } => write!(
                f,
                "crashed at t = {t_s:.2} s ({:.2}, {:.2}, {:.2})",
                position.x, position.y, position.z
            ),
        }
    }
}

/// The referee's record of a flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Mission time: from the start to the return after the report (or to the end of a
    /// void run), s.
    pub time_s: f64,
    /// The 3-D path length flown, m.
    pub distance_m: f64,
    /// The collision events, in time order.
    pub collisions: Vec<Collision>,
    /// When the count was reported, s.
    pub reported_s: Option<f64>,
    /// Whether the UAV came back to the start after the report.
    pub returned: bool,
    /// Why the run is void, if it is.
    pub void: Option<Void>,
}

/// The referee.
#[derive(Debug, Clone)]
pub struct Referee {
    params: RefereeParams,
    start: Point3<f64>,
    last: Point3<f64>,
    t_s: f64,
    distance_m: f64,
    touching: Vec<Contact>,
    /// When each obstacle touched so far was last touched, s.
    last_touch: Vec<(Contact, f64)>,
    outside: bool,
    collisions: Vec<Collision>,
    reported_s: Option<f64>,
    returned: bool,
    void: Option<Void>,
}

impl Referee {
    /// A referee for a flight that starts (and must end) at `start`.
    pub fn new(start: Point3<f64>, params: RefereeParams) -> Self {
        Self {
            params,
            start,
            last: start,
            t_s: 0.0,
            distance_m: 0.0,
            touching: Vec::new(),
            last_touch: Vec::new(),
            outside: false,
            collisions: Vec::new(),
            reported_s: None,
            returned: false,
            void: None,
        }
    }

    /// The count was reported at `t_s`.
    pub fn report(&mut self, t_s: f64) {
        self.reported_s.get_or_insert(t_s);
    }

    /// Observes one step: the true state, what the UAV touches (sorted or not) and its
    /// bounding box (min, max corners).
    pub fn observe(
        &mut self,
        greenhouse: &Greenhouse,
        state: &UavState,
        contacts: &[Contact],
        aabb: (&Vector3<f64>, &Vector3<f64>),
    ) {
        if self.finished() {
            return;
        }
        let p = state.position;
        self.t_s = state.t_s;
        self.distance_m += (p - self.last).norm();
        self.last = p;

        let mut now: Vec<Contact> = contacts.to_vec();
        now.sort_unstable();
        now.dedup();
        for c in &now {
            let last = self.last_touch.iter_mut().find(|(k, _)| k == c);
            let rebound = last
                .as_ref()
                .is_some_and(|(_, t)| state.t_s - *t <= self.params.rebound_s);
            match last {
                Some((_, t)) => *t = state.t_s,
                None => self.last_touch.push((*c, state.t_s)),
            }
            if self.touching.binary_search(c).is_err() && !rebound {
                let struck = match *c {
                    Contact::Obstacle(index) => Struck::Obstacle {
                        index,
                        kind: greenhouse
                            .obstacles
                            .get(index)
                            .map_or(ObstacleKind::Post, |o| o.kind),
                    },
                    Contact::Floor => Struck::Floor,
                };
                self.collisions.push(Collision {
                    t_s: state.t_s,
                    position: p,
                    struck,
                });
                if *c == Contact::Floor && self.void.is_none() {
                    self.void = Some(Void::Crashed {
                        t_s: state.t_s,
                        position: p,
                    });
                }
            }
        }
        self.touching = now;

        let arena = &greenhouse.arena;
        let (lo, hi) = aabb;
        let outside = lo.x < arena.min.x
            || lo.y < arena.min.y
            || hi.x > arena.max.x
            || hi.y > arena.max.y
            || hi.z > arena.max.z;
        if outside && !self.outside {
            self.collisions.push(Collision {
                t_s: state.t_s,
                position: p,
                struck: Struck::ArenaBoundary,
            });
        }
        self.outside = outside;

        if self.void.is_none() {
            if let Some(unit) = greenhouse
                .shelf_units
                .iter()
                .position(|u| p.x > u.min.x && p.x < u.max.x && p.y > u.min.y && p.y < u.max.y)
            {
                self.void = Some(Void::OverShelfUnit {
                    t_s: state.t_s,
                    unit,
                    position: p,
                });
            } else if state.tilt_rad() > self.params.crash_tilt_rad
                || !p.coords.iter().all(|x| x.is_finite())
            {
                self.void = Some(Void::Crashed {
                    t_s: state.t_s,
                    position: p,
                });
            } else if state.t_s > self.params.time_limit_s {
                self.void = Some(Void::TimeLimit {
                    limit_s: self.params.time_limit_s,
                });
            }
        }
        if self.reported_s.is_some()
            && self.void.is_none()
            && (p - self.start).norm() <= self.params.return_radius_m
        {
            self.returned = true;
        }
    }

    /// Whether the flight is over (returned, or void).
    pub fn finished(&self) -> bool {
        self.returned || self.void.is_some()
    }

    /// The record so far.
    pub fn verdict(&self) -> Verdict {
        Verdict {
            time_s: self.t_s,
            distance_m: self.distance_m,
            collisions: self.collisions.clone(),
            reported_s: self.reported_s,
            returned: self.returned,
            void: self.void,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn at(t_s: f64, x: f64) -> UavState {
        UavState {
            t_s,
            position: Point3::new(x, 1.5, 2.0),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            angular_velocity_body: Vector3::zeros(),
        }
    }

    #[test]
    fn a_chattering_contact_is_one_event_and_a_later_one_another() {
        #![allow(clippy::unwrap_used)]
        let g = Greenhouse::icuas24().unwrap();
        let start = Point3::new(1.5, 1.5, 2.0);
        let mut r = Referee::new(start, RefereeParams::default());
        let lo = Vector3::new(1.0, 1.0, 1.5);
        let hi = Vector3::new(2.0, 2.0, 2.5);
        let post = [Contact::Obstacle(30)];
        let steps: [(f64, &[Contact]); 7] = [
            (0.005, &[]),
            (0.010, &post),
            (0.015, &[]),
            (0.020, &post), // bounce: the same event
            (0.025, &post),
            (1.000, &[]),
            (1.100, &post), // 1.075 s after the last touch: a new event
        ];
        for (t, c) in steps {
            r.observe(&g, &at(t, 1.5), c, (&lo, &hi));
        }
        let v = r.verdict();
        assert_eq!(v.collisions.len(), 2, "{:?}", v.collisions);
        assert_eq!(v.collisions[0].t_s, 0.010);
        assert_eq!(v.collisions[1].t_s, 1.100);
        assert!(v.void.is_none());
    }

    #[test]
    fn distance_and_return_are_measured_from_the_observed_poses() {
        #![allow(clippy::unwrap_used)]
        let g = Greenhouse::icuas24().unwrap();
        let start = Point3::new(1.5, 1.5, 2.0);
        let mut r = Referee::new(start, RefereeParams::default());
        let (lo, hi) = (Vector3::new(1.0, 1.0, 1.5), Vector3::new(2.0, 2.0, 2.5));
        // Out 1 m and back: 2 m flown; the clock stops within 0.2 m after the report.
        for (t, x) in [(1.0, 2.0), (2.0, 2.5), (3.0, 2.0), (4.0, 1.65), (5.0, 1.5)] {
            if t == 3.0 {
                r.report(t);
            }
            r.observe(&g, &at(t, x), &[], (&lo, &hi));
        }
        let v = r.verdict();
        assert!(v.returned);
        assert_eq!(v.time_s, 4.0);
        assert!((v.distance_m - 1.85).abs() < 1e-12);
    }
}
