//! Fault injection: what goes wrong in the field, seeded and described by one structure.
//!
//! # How it works
//!
//! 1. **The profile** ([`Faults`]): one table per fault kind (`[frame_drop]`, `[odometry_freeze]`,
//!    ...), each with its `rate` and its size. Every rate is 0 by default: no faults. Read from
//!    TOML ([`Faults::from_toml_str`], `--faults FILE.toml`), or set key by key
//!    ([`Faults::set`], `--fault frame_drop=0.5`, `--fault odometry_freeze.duration_s=2`).
//! 2. **Per-frame faults** (`frame_*`, `depth_missing`): each capture attempt draws one fault or
//!    none from its own seeded stream ([`FaultPlan::frame`]); the rate is the probability per
//!    frame. [`deliver`] applies it to the rendered frame: what the camera driver hands over.
//! 3. **Per-mission faults** (odometry, wind, rotor, clock): the rate is the probability per
//!    mission. [`Faults::realise`] draws them once at take-off: a time within the flight
//!    (between 15 % and 85 % of the planned duration) and a direction or a rotor where the
//!    kind has one. The [`Simulator`](crate::Simulator) applies them.
//!
//! The injector only *makes* faults. What the UAV does about them (the estimator's gate, the
//! hold, the recapture) reads the delivered data, never the injector.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::render::Frame;

/// A fault whose only parameter is its rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rate {
    /// Probability per frame (frame faults) or per mission (the others).
    pub rate: f64,
}

/// A frame delivered late, with the stamp of its exposure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Stale {
    /// Probability per frame.
    pub rate: f64,
    /// How long before the request the frame was exposed, s.
    pub lag_s: f64,
}

impl Default for Stale {
    fn default() -> Self {
        Self {
            rate: 0.0,
            lag_s: 0.5,
        }
    }
}

/// Odometry that stops updating: the same message, stamp included, for a while.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Freeze {
    /// Probability per mission.
    pub rate: f64,
    /// How long, s.
    pub duration_s: f64,
}

impl Default for Freeze {
    fn default() -> Self {
        Self {
            rate: 0.0,
            duration_s: 1.0,
        }
    }
}

/// Odometry that jumps, as when the estimator re-localises wrongly, and comes back.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Jump {
    /// Probability per mission.
    pub rate: f64,
    /// The horizontal offset, m.
    pub distance_m: f64,
    /// How long the odometry is off, s.
    pub duration_s: f64,
}

impl Default for Jump {
    fn default() -> Self {
        Self {
            rate: 0.0,
            distance_m: 0.5,
            duration_s: 1.0,
        }
    }
}

/// Wind beyond the moderate gusts: an Ornstein–Uhlenbeck force of this σ for the whole flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Storm {
    /// Probability per mission.
    pub rate: f64,
    /// Standard deviation per horizontal axis, N.
    pub force_n: f64,
}

impl Default for Storm {
    fn default() -> Self {
        Self {
            rate: 0.0,
            force_n: 10.0,
        }
    }
}

/// One horizontal push.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gust {
    /// Probability per mission.
    pub rate: f64,
    /// The impulse, N·s.
    pub impulse_n_s: f64,
    /// Over how long, s.
    pub duration_s: f64,
}

impl Default for Gust {
    fn default() -> Self {
        Self {
            rate: 0.0,
            impulse_n_s: 10.0,
            duration_s: 0.5,
        }
    }
}

/// One rotor that gives less thrust than commanded, for the whole flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WeakRotor {
    /// Probability per mission.
    pub rate: f64,
    /// The share of the commanded thrust it gives (0..1).
    pub thrust: f64,
}

impl Default for WeakRotor {
    fn default() -> Self {
        Self {
            rate: 0.0,
            thrust: 0.8,
        }
    }
}

/// The camera's clock off the odometry's by a constant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClockOffset {
    /// Probability per mission.
    pub rate: f64,
    /// The offset's size (its sign is drawn), s.
    pub offset_s: f64,
}

impl Default for ClockOffset {
    fn default() -> Self {
        Self {
            rate: 0.0,
            offset_s: 0.03,
        }
    }
}

/// Every fault kind with its rate and size. The default has every rate 0: no faults.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Faults {
    /// A camera frame that never arrives.
    pub frame_drop: Rate,
    /// A black frame.
    pub frame_black: Rate,
    /// A frame with random stripes of garbage rows.
    pub frame_stripes: Rate,
    /// A half-written frame: the rows from a random one on are zero.
    pub frame_half: Rate,
    /// A frame without its depth image.
    pub depth_missing: Rate,
    /// A frame delivered late, with the stale stamp of its exposure.
    pub frame_stale: Stale,
    /// Odometry frozen for a while.
    pub odometry_freeze: Freeze,
    /// Odometry that jumps and comes back.
    pub odometry_jump: Jump,
    /// Wind beyond the controller's comfort.
    pub wind_storm: Storm,
    /// A single gust.
    pub gust: Gust,
    /// One rotor at reduced thrust.
    pub weak_rotor: WeakRotor,
    /// The camera's clock off the odometry's.
    pub clock_offset: ClockOffset,
}

/// The fault kinds, by their snake_case names (the profile's table names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// See [`Faults::frame_drop`].
    FrameDrop,
    /// See [`Faults::frame_black`].
    FrameBlack,
    /// See [`Faults::frame_stripes`].
    FrameStripes,
    /// See [`Faults::frame_half`].
    FrameHalf,
    /// See [`Faults::depth_missing`].
    DepthMissing,
    /// See [`Faults::frame_stale`].
    FrameStale,
    /// See [`Faults::odometry_freeze`].
    OdometryFreeze,
    /// See [`Faults::odometry_jump`].
    OdometryJump,
    /// See [`Faults::wind_storm`].
    WindStorm,
    /// See [`Faults::gust`].
    Gust,
    /// See [`Faults::weak_rotor`].
    WeakRotor,
    /// See [`Faults::clock_offset`].
    ClockOffset,
}

impl FaultKind {
    /// Every kind, frame faults first.
    pub const ALL: [FaultKind; 12] = [
        FaultKind::FrameDrop,
        FaultKind::FrameBlack,
        FaultKind::FrameStripes,
        FaultKind::FrameHalf,
        FaultKind::DepthMissing,
        FaultKind::FrameStale,
        FaultKind::OdometryFreeze,
        FaultKind::OdometryJump,
        FaultKind::WindStorm,
        FaultKind::Gust,
        FaultKind::WeakRotor,
        FaultKind::ClockOffset,
    ];

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::FrameDrop => "frame_drop",
            FaultKind::FrameBlack => "frame_black",
            FaultKind::FrameStripes => "frame_stripes",
            FaultKind::FrameHalf => "frame_half",
            FaultKind::DepthMissing => "depth_missing",
            FaultKind::FrameStale => "frame_stale",
            FaultKind::OdometryFreeze => "odometry_freeze",
            FaultKind::OdometryJump => "odometry_jump",
            FaultKind::WindStorm => "wind_storm",
            FaultKind::Gust => "gust",
            FaultKind::WeakRotor => "weak_rotor",
            FaultKind::ClockOffset => "clock_offset",
        }
    }

    /// Whether it is drawn per frame (else per mission).
    pub fn per_frame(self) -> bool {
        matches!(
            self,
            FaultKind::FrameDrop
                | FaultKind::FrameBlack
                | FaultKind::FrameStripes
                | FaultKind::FrameHalf
                | FaultKind::DepthMissing
                | FaultKind::FrameStale
        )
    }
}

impl std::fmt::Display for FaultKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

fn invalid(message: String) -> SimError {
    SimError::Invalid {
        what: "faults".into(),
        message,
    }
}

impl Faults {
    /// Reads a profile from TOML; `what` names it in errors.
    ///
    /// # Errors
    /// [`SimError::Parse`] for TOML of another shape (an unknown kind or key included);
    /// [`SimError::Invalid`] for a rate outside 0..1 or a size out of range.
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let faults: Self = toml::from_str(text).map_err(|e| SimError::toml(what, text, &e))?;
        faults.validate().map_err(|e| match e {
            SimError::Invalid { message, .. } => SimError::Invalid {
                what: what.to_string(),
                message,
            },
            other => other,
        })?;
        Ok(faults)
    }

    /// Reads a profile file.
    ///
    /// # Errors
    /// [`SimError::Io`], or as [`Faults::from_toml_str`].
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The profile as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Whether every rate is 0.
    pub fn is_none(&self) -> bool {
        FaultKind::ALL.iter().all(|&k| self.rate(k) == 0.0)
    }

    /// The rate of `kind`.
    pub fn rate(&self, kind: FaultKind) -> f64 {
        match kind {
            FaultKind::FrameDrop => self.frame_drop.rate,
            FaultKind::FrameBlack => self.frame_black.rate,
            FaultKind::FrameStripes => self.frame_stripes.rate,
            FaultKind::FrameHalf => self.frame_half.rate,
            FaultKind::DepthMissing => self.depth_missing.rate,
            FaultKind::FrameStale => self.frame_stale.rate,
            FaultKind::OdometryFreeze => self.odometry_freeze.rate,
            FaultKind::OdometryJump => self.odometry_jump.rate,
            FaultKind::WindStorm => self.wind_storm.rate,
            FaultKind::Gust => self.gust.rate,
            FaultKind::WeakRotor => self.weak_rotor.rate,
            FaultKind::ClockOffset => self.clock_offset.rate,
        }
    }

    /// Sets one value from the command line: `kind=rate` (`frame_drop=0.5`) or
    /// `kind.key=value` (`odometry_freeze.duration_s=2`).
    ///
    /// # Errors
    /// [`SimError::Invalid`] naming the unknown kind or key, a value that is not a number, or a
    /// value out of range.
    pub fn set(&mut self, item: &str) -> Result<()> {
        let (key, value) = item
            .split_once('=')
            .ok_or_else(|| invalid(format!("`{item}` is not `kind=rate` or `kind.key=value`")))?;
        let (kind, field) = key.trim().split_once('.').unwrap_or((key.trim(), "rate"));
        let number: f64 = value
            .trim()
            .parse()
            .map_err(|_| invalid(format!("`{item}`: `{}` is not a number", value.trim())))?;
        let kinds = || {
            FaultKind::ALL
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut table = toml::Table::try_from(*self).map_err(|e| invalid(e.to_string()))?;
        let entry = table
            .get_mut(kind)
            .and_then(|v| v.as_table_mut())
            .ok_or_else(|| invalid(format!("unknown fault kind `{kind}` (known: {})", kinds())))?;
        if !entry.contains_key(field) {
            let keys: Vec<&str> = entry.keys().map(String::as_str).collect();
            return Err(invalid(format!(
                "`{kind}` has no `{field}` (it has {})",
                keys.join(", ")
            )));
        }
        entry.insert(field.to_string(), toml::Value::Float(number));
        let next: Self = table.try_into().map_err(|e| invalid(e.to_string()))?;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Checks the rates (0..1; the frame faults' sum too: one fault per frame at most) and
    /// the sizes.
    ///
    /// # Errors
    /// [`SimError::Invalid`] naming the value.
    pub fn validate(&self) -> Result<()> {
        for k in FaultKind::ALL {
            let r = self.rate(k);
            if !(0.0..=1.0).contains(&r) {
                return Err(invalid(format!("{k}.rate is {r}: expected 0 to 1")));
            }
        }
        let frame_sum: f64 = FaultKind::ALL
            .iter()
            .filter(|k| k.per_frame())
            .map(|&k| self.rate(k))
            .sum();
        if frame_sum > 1.0 {
            return Err(invalid(format!(
                "the frame faults' rates add up to {frame_sum}: expected at most 1"
            )));
        }
        let sizes = [
            ("frame_stale.lag_s", self.frame_stale.lag_s, 0.0, 10.0),
            (
                "odometry_freeze.duration_s",
                self.odometry_freeze.duration_s,
                0.0,
                600.0,
            ),
            (
                "odometry_jump.distance_m",
                self.odometry_jump.distance_m,
                0.0,
                100.0,
            ),
            (
                "odometry_jump.duration_s",
                self.odometry_jump.duration_s,
                0.0,
                600.0,
            ),
            ("wind_storm.force_n", self.wind_storm.force_n, 0.0, 1000.0),
            ("gust.impulse_n_s", self.gust.impulse_n_s, 0.0, 1000.0),
            ("gust.duration_s", self.gust.duration_s, 1e-3, 60.0),
            ("weak_rotor.thrust", self.weak_rotor.thrust, 0.0, 1.0),
            (
                "clock_offset.offset_s",
                self.clock_offset.offset_s,
                0.0,
                10.0,
            ),
        ];
        for (name, v, lo, hi) in sizes {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(invalid(format!("{name} is {v}: expected {lo} to {hi}")));
            }
        }
        Ok(())
    }

    /// Draws the per-mission faults of a flight planned to last `duration_s`, from `seed`.
    pub fn realise(&self, seed: u64, duration_s: f64) -> FaultPlan {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0FA0_17ED_5EED_0001);
        let mut events = Vec::new();
        // Every kind draws the same numbers whether it fires or not, so that one kind's rate
        // does not move another's events.
        for kind in FaultKind::ALL.iter().copied().filter(|k| !k.per_frame()) {
            let fires = rng.random::<f64>() < self.rate(kind);
            let t_s = duration_s * (0.15 + 0.7 * rng.random::<f64>());
            let angle = std::f64::consts::TAU * rng.random::<f64>();
            let pick = rng.random_range(0..4usize);
            let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            if !fires {
                continue;
            }
            // (start, duration, size, rotor); whole-flight faults start at take-off.
            let (t_s, duration_s, size, rotor) = match kind {
                FaultKind::OdometryFreeze => (t_s, self.odometry_freeze.duration_s, 0.0, 0),
                FaultKind::OdometryJump => (
                    t_s,
                    self.odometry_jump.duration_s,
                    self.odometry_jump.distance_m,
                    0,
                ),
                FaultKind::Gust => (
                    t_s,
                    self.gust.duration_s,
                    self.gust.impulse_n_s / self.gust.duration_s,
                    0,
                ),
                FaultKind::WindStorm => (0.0, f64::INFINITY, self.wind_storm.force_n, 0),
                FaultKind::WeakRotor => (0.0, f64::INFINITY, self.weak_rotor.thrust, pick),
                _ => (0.0, f64::INFINITY, sign * self.clock_offset.offset_s, 0),
            };
            let event = FaultEvent {
                kind,
                t_s,
                duration_s,
                size,
                direction: [angle.cos(), angle.sin()],
                rotor,
            };
            events.push(event);
        }
        FaultPlan {
            faults: *self,
            seed,
            events,
        }
    }
}

/// One per-mission fault as drawn: when, for how long, how big.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultEvent {
    /// The kind.
    pub kind: FaultKind,
    /// When it starts, s from take-off (0 for whole-flight faults).
    pub t_s: f64,
    /// How long it lasts, s (infinite for the whole flight).
    #[serde(with = "finite_or_null")]
    pub duration_s: f64,
    /// Its size: jump m, gust force N, storm σ N, rotor thrust share, clock offset s.
    pub size: f64,
    /// Its horizontal direction (jump, gust), unit.
    pub direction: [f64; 2],
    /// The weak rotor (0..4: front left, back left, back right, front right).
    pub rotor: usize,
}

impl FaultEvent {
    /// Whether it is on at `t_s`.
    pub fn active(&self, t_s: f64) -> bool {
        t_s >= self.t_s && t_s < self.t_s + self.duration_s
    }
}

/// Infinite durations as `null` in JSON (which has no infinity).
mod finite_or_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

/// What the camera does to one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameFault {
    /// Never arrives.
    Drop,
    /// Arrives black.
    Black,
    /// Arrives with stripes of garbage rows.
    Stripes,
    /// Arrives half-written (the rows from a random one on are zero).
    Half,
    /// Arrives without depth.
    DepthMissing,
    /// Arrives late: the frame of an earlier exposure, with its stamp.
    Stale,
}

impl FrameFault {
    /// Its kind.
    pub fn kind(self) -> FaultKind {
        match self {
            FrameFault::Drop => FaultKind::FrameDrop,
            FrameFault::Black => FaultKind::FrameBlack,
            FrameFault::Stripes => FaultKind::FrameStripes,
            FrameFault::Half => FaultKind::FrameHalf,
            FrameFault::DepthMissing => FaultKind::DepthMissing,
            FrameFault::Stale => FaultKind::FrameStale,
        }
    }
}

/// The faults of one flight: the profile, its seed and the per-mission events drawn.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FaultPlan {
    /// The profile.
    pub faults: Faults,
    /// The seed of every draw.
    pub seed: u64,
    /// The per-mission faults drawn at take-off.
    pub events: Vec<FaultEvent>,
}

impl FaultPlan {
    /// No faults.
    pub fn none() -> Self {
        Self::default()
    }

    /// The event of `kind`, if drawn.
    pub fn event(&self, kind: FaultKind) -> Option<&FaultEvent> {
        self.events.iter().find(|e| e.kind == kind)
    }

    /// The fault of the capture `key` (its own stream: the same key always draws the same;
    /// the flight keys each capture by its leg and index, [`crate::flight::capture_key`]).
    pub fn frame(&self, key: usize) -> Option<FrameFault> {
        let f = &self.faults;
        let mut rng =
            ChaCha8Rng::seed_from_u64(self.seed ^ 0x00FF_A175_F7A3_0000 ^ ((key as u64) << 8));
        let u: f64 = rng.random();
        let mut edge = 0.0;
        for (rate, fault) in [
            (f.frame_drop.rate, FrameFault::Drop),
            (f.frame_black.rate, FrameFault::Black),
            (f.frame_stripes.rate, FrameFault::Stripes),
            (f.frame_half.rate, FrameFault::Half),
            (f.depth_missing.rate, FrameFault::DepthMissing),
            (f.frame_stale.rate, FrameFault::Stale),
        ] {
            edge += rate;
            if u < edge {
                return Some(fault);
            }
        }
        None
    }

    /// The clock offset of the camera's stamps, s (0 without the fault).
    pub fn clock_offset_s(&self) -> f64 {
        self.event(FaultKind::ClockOffset).map_or(0.0, |e| e.size)
    }
}

/// What the camera driver hands over for a rendered frame with `fault`: nothing for a drop,
/// else the frame as corrupted (a stale frame is rendered at its earlier exposure by the
/// flight, and delivered as is). `seed` draws the stripes and the half-frame's row.
pub fn deliver(mut frame: Frame, fault: Option<FrameFault>, seed: u64) -> Option<Frame> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5791_9E5D_0000_0003);
    let (w, h) = (frame.width, frame.height);
    match fault {
        None | Some(FrameFault::Stale) => {}
        Some(FrameFault::Drop) => return None,
        Some(FrameFault::Black) => {
            frame.rgb.fill(0);
            frame.depth.fill(f32::NAN);
        }
        Some(FrameFault::Stripes) => {
            // 3–8 bands of 4–40 rows, each one garbage colour (a torn transfer).
            for _ in 0..rng.random_range(3..=8) {
                let rows = rng.random_range(4..=40usize);
                let top = rng.random_range(0..h.saturating_sub(rows).max(1));
                let colour: [u8; 3] = rng.random();
                for v in top..(top + rows).min(h) {
                    for px in frame.rgb[v * w * 3..(v + 1) * w * 3].chunks_exact_mut(3) {
                        px.copy_from_slice(&colour);
                    }
                }
            }
        }
        Some(FrameFault::Half) => {
            let from = rng.random_range(h / 4..=3 * h / 4);
            frame.rgb[from * w * 3..].fill(0);
            frame.depth[from * w..].fill(0.0);
        }
        Some(FrameFault::DepthMissing) => frame.depth = Vec::new(),
    }
    Some(frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_has_no_faults_and_draws_none() {
        let f = Faults::default();
        assert!(f.is_none());
        let plan = f.realise(7, 100.0);
        assert!(plan.events.is_empty());
        assert!((0..200).all(|v| plan.frame(v).is_none()));
    }

    #[test]
    fn set_takes_kind_rate_and_kind_key_value_and_names_what_is_wrong() {
        let mut f = Faults::default();
        f.set("frame_drop=0.5").unwrap();
        f.set("odometry_freeze.duration_s=2").unwrap();
        assert_eq!(f.frame_drop.rate, 0.5);
        assert_eq!(f.odometry_freeze.duration_s, 2.0);
        let e = f.set("frame_drip=0.5").unwrap_err().to_string();
        assert!(e.contains("unknown fault kind `frame_drip`"), "{e}");
        let e = f.set("gust.speed=3").unwrap_err().to_string();
        assert!(e.contains("`gust` has no `speed`"), "{e}");
        let e = f.set("gust=lots").unwrap_err().to_string();
        assert!(e.contains("not a number"), "{e}");
        let e = f.set("frame_black=0.7").unwrap_err().to_string();
        assert!(e.contains("add up to 1.2"), "{e}");
        assert_eq!(
            f.frame_black.rate, 0.0,
            "a refused value leaves the profile alone"
        );
    }

    #[test]
    fn frame_rates_are_the_drawn_shares() {
        let mut f = Faults::default();
        f.set("frame_drop=0.2").unwrap();
        f.set("frame_black=0.1").unwrap();
        let plan = f.realise(3, 100.0);
        let n = 20_000;
        let drops = (0..n)
            .filter(|&v| plan.frame(v) == Some(FrameFault::Drop))
            .count();
        let blacks = (0..n)
            .filter(|&v| plan.frame(n + v) == Some(FrameFault::Black))
            .count();
        // Binomial: σ = sqrt(n p (1-p)) ≈ 57 and 42; 5σ bounds.
        assert!((drops as f64 - 4000.0).abs() < 290.0, "{drops}");
        assert!((blacks as f64 - 2000.0).abs() < 210.0, "{blacks}");
    }

    #[test]
    fn a_rate_of_one_always_fires_within_the_flight() {
        let mut f = Faults::default();
        f.set("odometry_freeze=1").unwrap();
        f.set("gust=1").unwrap();
        for seed in 0..50 {
            let plan = f.realise(seed, 80.0);
            assert_eq!(plan.events.len(), 2);
            for e in &plan.events {
                assert!((12.0..=68.0).contains(&e.t_s), "{e:?}");
            }
            // Other kinds' rates do not move an event.
            let mut g = f;
            g.set("weak_rotor=1").unwrap();
            let other = g.realise(seed, 80.0);
            assert_eq!(other.event(FaultKind::Gust), plan.event(FaultKind::Gust));
        }
    }

    #[test]
    fn the_profile_reads_back_from_its_toml_and_refuses_unknown_keys() {
        let mut f = Faults::default();
        f.set("weak_rotor=0.25").unwrap();
        let back = Faults::from_toml_str(&f.to_toml(), "x").unwrap();
        assert_eq!(back, f);
        let e = Faults::from_toml_str("[frame_drop]\nrat = 0.1\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml") && e.contains("line 2"), "{e}");
        let e = Faults::from_toml_str("[gust]\nrate = 2\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml: gust.rate is 2"), "{e}");
    }

    fn frame() -> Frame {
        let (w, h) = (64, 48);
        Frame {
            width: w,
            height: h,
            rgb: (0..w * h * 3).map(|i| (i * 7 % 251) as u8).collect(),
            depth: vec![2.0; w * h],
            ids: vec![0; w * h],
            world_from_camera: nalgebra::Isometry3::identity(),
        }
    }

    #[test]
    fn deliver_does_what_each_fault_says() {
        assert!(deliver(frame(), Some(FrameFault::Drop), 1).is_none());
        assert_eq!(deliver(frame(), None, 1), Some(frame()));
        assert_eq!(deliver(frame(), Some(FrameFault::Stale), 1), Some(frame()));
        let black = deliver(frame(), Some(FrameFault::Black), 1).unwrap();
        assert!(black.rgb.iter().all(|&b| b == 0));
        let no_depth = deliver(frame(), Some(FrameFault::DepthMissing), 1).unwrap();
        assert!(no_depth.depth.is_empty());
        let half = deliver(frame(), Some(FrameFault::Half), 1).unwrap();
        assert!(
            half.rgb[half.rgb.len() - 64 * 3 * 12..]
                .iter()
                .all(|&b| b == 0)
        );
        let striped = deliver(frame(), Some(FrameFault::Stripes), 1).unwrap();
        assert_ne!(striped.rgb, frame().rgb);
    }
}
