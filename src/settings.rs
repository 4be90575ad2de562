//! Settings: every knob an evaluation or a sweep may vary, in one serialisable structure with
//! snake_case names, defaults and validation. The command line (`eval --set key=value`,
//! `--settings FILE.toml`), Python (`settings={...}`) and sweep grids all build this one type.
//!
//! | key | what | default |
//! |---|---|---|
//! | `strategy` | `default` (viewpoints passed at speed) or `paper` (stop and hover) | `default` |
//! | `pass_speed` | largest speed when passing a viewpoint, m/s (0 stops there) | the strategy's: as fast as the camera's exposure allows (`cameras::pass_speed_limit`: 5 m/s, the tracker's limit, for the ideal camera; 4.0 for the D435 at its 3.4 m views), paper 0 |
//! | `dwell` | hover at each viewpoint, s | the strategy's: 0, paper 1 |
//! | `steady` | half-length of the steady pass around each viewpoint, m: the view's speed cap and a horizontal acceleration of at most 0.5 m/s² (a 3° tilt) over it (0: the cap at the viewpoint alone) | the strategy's: 0.15, paper 0 |
//! | `distance_weight` | seconds a metre of path adds to a leg's cost in the tour, besides its estimated flight time (0: time alone) | the strategy's: 1.5 (the score's exchange rate), paper 0 |
//! | `choose_views` | choose each bed face's viewpoint among those that cover it nearly as well as the standard view (height and place along the aisle; `fruitcount_sim::coverage`) so that the tour costs least; `false` flies the standard views | the strategy's: `true`, paper `false` |
//! | `stream_hz` | fly-through capture: the camera's frames at this rate along the whole flight besides the views', those that hold a mission bed face counted, and every bed fused in 3-D from all its usable frames (at most the 50 Hz control rate; 0: the views' frames alone) | 0 |
//! | `standoff` | camera distance from the plant plane at the viewpoints, m | 3.0 |
//! | `height_offset` | camera height above the plant centre at the viewpoints, m | 0.7 |
//! | `wind` | wind gusts, standard deviation of the force, N | 0 |
//! | `odometry_noise` | standard deviation of the odometry's position error, m | 0 |
//! | `detector` | detector parameters over the defaults (`detector.fruit_min_area_px = 80`) | none |
//! | `camera` | camera profile fields over the ideal camera's (`camera.exposure_gain = 0.6`; `eval --camera harsh` writes a whole profile's) | the ideal camera |
//! | `world` | how seeded worlds are made: `organisers` (like the organisers' evaluation worlds, for the mission flown) or `uniform` (the 22 models uniformly in random slots) | `organisers` |
//! | `generator` | the organisers-like generator's settings over its fit to the seven scenarios (`generator.fruitless_share = 0.2`; `eval --world FILE.toml` writes a whole file's; see docs/world.md) | the fit |
//! | `faults` | the fault profile (`faults.frame_drop = 0.02`, `faults.odometry_freeze.duration_s = 2`; `eval --faults FILE.toml` writes a whole profile's; see docs/reliability.md) | none |
//!
//! ```
//! use fruitcount::settings::Settings;
//! let mut s = Settings::default();
//! s.set("pass_speed", "1.0")?;
//! s.set("detector.fruit_min_area_px", "80")?;
//! let text = s.to_toml()?;
//! assert_eq!(Settings::from_toml_str(&text, "sweep.toml")?, s);
//! assert!(s.set("pass_sped", "1.0").is_err());
//! assert!(s.set("standoff", "-1").is_err());
//! # Ok::<(), fruitcount::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::eval::Strategy;
use crate::mission::MissionOptions;
use fruitcount_sim::Faults;
use fruitcount_sim::camera::ViewParams;
use fruitcount_vision::{Detector, Params};
use serde::{Deserialize, Serialize};

/// Every knob of a mission an evaluation may vary (see the module's table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// How missions are flown.
    pub strategy: Strategy,
    /// Largest speed when passing a viewpoint, m/s (None: the strategy's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pass_speed: Option<f64>,
    /// Hover at each viewpoint, s (None: the strategy's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dwell: Option<f64>,
    /// Half-length of the steady pass around each viewpoint, m (None: the strategy's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady: Option<f64>,
    /// Seconds a metre of path adds to a leg's cost in the tour (None: the strategy's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance_weight: Option<f64>,
    /// Choose each face's viewpoint among those that cover it (None: the strategy's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub choose_views: Option<bool>,
    /// Fly-through capture's rate, Hz (0: the views' frames alone).
    #[serde(skip_serializing_if = "is_zero")]
    pub stream_hz: f64,
    /// Camera distance from the plant plane at the viewpoints, m.
    pub standoff: f64,
    /// Camera height above the plant centre at the viewpoints, m.
    pub height_offset: f64,
    /// Wind gusts, standard deviation of the gust force, N.
    pub wind: f64,
    /// Standard deviation of the odometry's position error, m.
    pub odometry_noise: f64,
    /// Detector parameters over the defaults (the fields of `data/detector.toml`).
    #[serde(skip_serializing_if = "serde_json::Map::is_empty")]
    pub detector: serde_json::Map<String, serde_json::Value>,
    /// Camera profile fields over the ideal camera's (the fields of `data/cameras/ideal.toml`).
    #[serde(skip_serializing_if = "serde_json::Map::is_empty")]
    pub camera: serde_json::Map<String, serde_json::Value>,
    /// How seeded worlds are made: `organisers` or `uniform`.
    #[serde(skip_serializing_if = "is_organisers")]
    pub world: String,
    /// The organisers-like generator's settings over its fit (the fields of
    /// [`fruitcount_sim::OrganisersWorlds`]).
    #[serde(skip_serializing_if = "serde_json::Map::is_empty")]
    pub generator: serde_json::Map<String, serde_json::Value>,
    /// The faults injected (none by default).
    #[serde(skip_serializing_if = "Faults::is_none")]
    pub faults: Faults,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_organisers(world: &str) -> bool {
    world == "organisers"
}

/// The fields of `given` where it differs from `default`, as a settings table (`camera`,
/// `generator`).
fn fields_over<T: Serialize>(
    default: &T,
    given: &T,
) -> Result<serde_json::Map<String, serde_json::Value>> {
    let default = serde_json::to_value(default).map_err(Error::internal)?;
    match serde_json::to_value(given).map_err(Error::internal)? {
        serde_json::Value::Object(m) => Ok(m
            .into_iter()
            .filter(|(k, v)| default.get(k) != Some(v))
            .collect()),
        _ => Err(Error::internal("a settings table is not an object")),
    }
}

/// Each field of `table` rewritten as `full` (the value the table parses to) holds it.
fn as_written_in<T: Serialize>(
    table: &mut serde_json::Map<String, serde_json::Value>,
    full: &T,
) -> Result<()> {
    let full = serde_json::to_value(full).map_err(Error::internal)?;
    for (k, v) in table.iter_mut() {
        if let Some(c) = full.get(k) {
            *v = c.clone();
        }
    }
    Ok(())
}

impl Default for Settings {
    fn default() -> Self {
        let view = ViewParams::default();
        Self {
            strategy: Strategy::Default,
            pass_speed: None,
            dwell: None,
            steady: None,
            distance_weight: None,
            choose_views: None,
            stream_hz: 0.0,
            standoff: view.standoff_m,
            height_offset: view.height_above_plant_m,
            wind: 0.0,
            odometry_noise: 0.0,
            detector: serde_json::Map::new(),
            camera: serde_json::Map::new(),
            world: "organisers".into(),
            generator: serde_json::Map::new(),
            faults: Faults::default(),
        }
    }
}

impl Settings {
    /// The defaults with `strategy`.
    pub fn with_strategy(strategy: Strategy) -> Self {
        Self {
            strategy,
            ..Self::default()
        }
    }

    /// Whether everything but the strategy is the default (such a run's results lines are
    /// those of an evaluation without settings).
    pub fn is_default_but_strategy(&self) -> bool {
        *self == Self::with_strategy(self.strategy)
    }

    /// The settings as JSON (the keys of the module's table; unset ones left out).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }

    /// Settings from JSON (a Python dict, a sweep point), checked.
    ///
    /// # Errors
    /// [`Error::Usage`] for an unknown key, a value of the wrong type or out of range.
    pub fn from_json(value: serde_json::Value) -> Result<Self> {
        let s: Settings =
            serde_json::from_value(value).map_err(|e| Error::Usage(format!("settings: {e}")))?;
        s.validate()?;
        s.canonical()
    }

    /// Settings from a TOML file's text (`what` names it in errors), checked.
    ///
    /// # Errors
    /// [`Error::Usage`] naming the file, the line and the key.
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let s: Settings = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let message = e.message().replace('\n', " ");
            Error::Usage(match line {
                Some(l) => format!("{what}: line {l}: {message}"),
                None => format!("{what}: {message}"),
            })
        })?;
        s.validate()
            .map_err(|e| Error::Usage(format!("{what}: {e}")))?;
        s.canonical()
    }

    /// Settings from a TOML file.
    ///
    /// # Errors
    /// [`Error::Io`] when it cannot be read; as [`Settings::from_toml_str`].
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The settings as a TOML document.
    ///
    /// # Errors
    /// [`Error::Internal`] only.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(Error::internal)
    }

    /// Sets `key` (`pass_speed`, `detector.fruit_min_area_px`, …) from the text of a value
    /// (a TOML value: `1.0`, `paper`, `"paper"`, `true`), as `--set key=value` does.
    ///
    /// # Errors
    /// [`Error::Usage`] for an unknown key, a bad value or one out of range; the settings are
    /// then unchanged.
    pub fn set(&mut self, key: &str, value: &str) -> Result<()> {
        if let Some(fault) = key.strip_prefix("faults.") {
            return self
                .faults
                .set(&format!("{fault}={value}"))
                .map_err(|e| Error::Usage(format!("settings: {e} (in `--set {key}={value}`)")));
        }
        let parsed: serde_json::Value = match toml::from_str::<toml::Table>(&format!("v = {value}"))
        {
            Ok(mut t) => match t.remove("v") {
                // JSON has no NaN or infinity: refuse them here, by name.
                Some(toml::Value::Float(f)) if !f.is_finite() => {
                    return Err(Error::Usage(format!(
                        "settings: {key} must be a finite number, not {value}"
                    )));
                }
                Some(v) => serde_json::to_value(v).map_err(Error::internal)?,
                None => serde_json::Value::Null,
            },
            // Bare words are text: `--set strategy=paper`.
            Err(_) => serde_json::Value::String(value.to_string()),
        };
        let mut json = self.to_json();
        let obj = json
            .as_object_mut()
            .ok_or_else(|| Error::internal("settings are not an object"))?;
        match key.split_once('.') {
            None => {
                obj.insert(key.to_string(), parsed);
            }
            Some((table @ ("detector" | "camera" | "generator"), field)) if !field.is_empty() => {
                let d = obj
                    .entry(table)
                    .or_insert_with(|| serde_json::Value::Object(Default::default()));
                if let Some(d) = d.as_object_mut() {
                    d.insert(field.to_string(), parsed);
                }
            }
            Some(_) => {
                return Err(Error::Usage(format!("settings: unknown setting `{key}`")));
            }
        }
        *self = Self::from_json(json).map_err(|e| match e {
            Error::Usage(m) => Error::Usage(format!("{m} (in `--set {key}={value}`)")),
            other => other,
        })?;
        Ok(())
    }

    /// `key=value` items (`--set`), applied in order over these settings.
    ///
    /// # Errors
    /// As [`Settings::set`]; an item without `=`.
    pub fn set_all(&mut self, items: &[String]) -> Result<()> {
        for item in items {
            let (k, v) = item
                .split_once('=')
                .ok_or_else(|| Error::Usage(format!("settings: `{item}` is not key=value")))?;
            self.set(k.trim(), v.trim())?;
        }
        Ok(())
    }

    /// Checks every value's range, and that the detector parameters are valid.
    ///
    /// # Errors
    /// [`Error::Usage`] naming the key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, what: &str, v: f64| {
            Err(Error::Usage(format!(
                "settings: {key} must be {what}, not {v}"
            )))
        };
        for (key, v) in [
            ("pass_speed", self.pass_speed),
            ("dwell", self.dwell),
            ("steady", self.steady),
            ("distance_weight", self.distance_weight),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return bad(key, "a finite value ≥ 0", v);
            }
        }
        if self.pass_speed.is_some_and(|v| v > 5.0) {
            return bad(
                "pass_speed",
                "at most the tracker's 5 m/s",
                self.pass_speed.unwrap_or_default(),
            );
        }
        if self.steady.is_some_and(|v| v > 5.0) {
            return bad(
                "steady",
                "at most 5 m on either side of a view",
                self.steady.unwrap_or_default(),
            );
        }
        crate::mission::check_stream_hz(self.stream_hz)
            .map_err(|e| Error::Usage(format!("settings: stream_hz {e}")))?;
        if !(self.standoff.is_finite() && self.standoff > 0.0 && self.standoff <= 6.0) {
            return bad("standoff", "in (0, 6] m", self.standoff);
        }
        if !(self.height_offset.is_finite() && self.height_offset.abs() <= 2.0) {
            return bad("height_offset", "within ±2 m", self.height_offset);
        }
        for (key, v) in [("wind", self.wind), ("odometry_noise", self.odometry_noise)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, "a finite value ≥ 0", v);
            }
        }
        self.detector_params()?;
        self.generator()?;
        self.faults
            .validate()
            .map_err(|e| Error::Usage(format!("settings: {e}")))?;
        self.camera_profile().map(|_| ())
    }

    /// The camera: the ideal camera with `camera` over it.
    ///
    /// # Errors
    /// [`Error::Usage`] for an unknown field or a value out of range.
    pub fn camera_profile(&self) -> Result<fruitcount_sim::CameraProfile> {
        if self.camera.is_empty() {
            return Ok(fruitcount_sim::CameraProfile::default());
        }
        crate::cameras::from_json(serde_json::Value::Object(self.camera.clone()))
            .map_err(|e| Error::Usage(format!("settings: {e}")))
    }

    /// Sets the camera to `profile`: the fields where it differs from the ideal camera.
    ///
    /// # Errors
    /// [`Error::Internal`] only.
    pub fn set_camera(&mut self, profile: &fruitcount_sim::CameraProfile) -> Result<()> {
        self.camera = fields_over(&fruitcount_sim::CameraProfile::default(), profile)?;
        Ok(())
    }

    /// The same settings with each detector override written as the parameter's own type (an
    /// integer `90` for a float field becomes `90.0`, a partial colour range the whole range),
    /// so that equal settings serialise equally whatever wrote them.
    fn canonical(mut self) -> Result<Self> {
        if !self.detector.is_empty() {
            let full = self.detector_params()?;
            as_written_in(&mut self.detector, &full)?;
        }
        if !self.camera.is_empty() {
            let full = self.camera_profile()?;
            as_written_in(&mut self.camera, &full)?;
        }
        if let crate::view::Generator::Organisers(g) = self.generator()?
            && !self.generator.is_empty()
        {
            as_written_in(&mut self.generator, &g)?;
        }
        Ok(self)
    }

    /// How seeded worlds are made: `world`, with `generator` over the organisers' fit.
    ///
    /// # Errors
    /// [`Error::Usage`] for another world, generator settings with the uniform world, an
    /// unknown generator field or one out of range.
    pub fn generator(&self) -> Result<crate::view::Generator> {
        use crate::view::Generator;
        match self.world.as_str() {
            "organisers" => {
                let g: fruitcount_sim::OrganisersWorlds =
                    serde_json::from_value(serde_json::Value::Object(self.generator.clone()))
                        .map_err(|e| Error::Usage(format!("settings: generator: {e}")))?;
                g.validate()
                    .map_err(|e| Error::Usage(format!("settings: {e}")))?;
                Ok(Generator::Organisers(g))
            }
            "uniform" if self.generator.is_empty() => Ok(Generator::Uniform),
            "uniform" => Err(Error::Usage(
                "settings: generator settings are the organisers' world's: not with world = uniform"
                    .into(),
            )),
            other => Err(Error::Usage(format!(
                "settings: world must be one of {}, not `{other}`",
                crate::view::GENERATOR_NAMES.join(", ")
            ))),
        }
    }

    /// Sets the world to `generator`: its name, and for a generator from a file its fields
    /// where they differ from the fit.
    ///
    /// # Errors
    /// [`Error::Internal`] only.
    pub fn set_generator(&mut self, generator: &crate::view::Generator) -> Result<()> {
        use crate::view::Generator;
        self.world = generator.name().into();
        self.generator = match generator {
            Generator::Uniform => serde_json::Map::new(),
            Generator::Organisers(g) => {
                fields_over(&fruitcount_sim::OrganisersWorlds::default(), g)?
            }
        };
        Ok(())
    }

    /// The detector parameters: the defaults with `detector` over them.
    ///
    /// # Errors
    /// [`Error::Usage`] for an unknown field or an invalid value.
    pub fn detector_params(&self) -> Result<Params> {
        if self.detector.is_empty() {
            return Ok(Params::default());
        }
        let p =
            crate::count::params_over_defaults(serde_json::Value::Object(self.detector.clone()))
                .map_err(|e| Error::Usage(format!("settings: detector: {e}")))?;
        p.validate()
            .map_err(|e| Error::Usage(format!("settings: detector: {e}")))?;
        Ok(p)
    }

    /// Sets these settings in a mission's options (the world seed seeds the disturbances).
    ///
    /// # Errors
    /// As [`Settings::detector_params`] and [`Settings::generator`]; a world setting for a
    /// scenario's world.
    pub fn apply(&self, options: &mut MissionOptions) -> Result<()> {
        self.strategy.apply(options);
        if let Some(v) = self.pass_speed {
            options.pass = crate::mission::PassSpeed::Plan;
            options.plan.view_speed = v;
        }
        if let Some(d) = self.dwell {
            options.plan.dwell_s = d;
        }
        if let Some(m) = self.steady {
            options.plan.steady_m = m;
        }
        if let Some(w) = self.distance_weight {
            options.plan.distance_weight = w;
        }
        if let Some(c) = self.choose_views {
            options.plan.choose_views = c;
        }
        options.stream_hz = self.stream_hz;
        options.view = ViewParams {
            standoff_m: self.standoff,
            height_above_plant_m: self.height_offset,
        };
        options.flight.disturbance =
            fruitcount_sim::Disturbance::of_levels(self.wind, self.odometry_noise, options.seed);
        if !self.detector.is_empty() {
            options.detector = Detector::new(self.detector_params()?)?;
        }
        options.camera = self.camera_profile()?;
        options.faults = self.faults;
        let generator = self.generator()?;
        match &mut options.world {
            crate::view::WorldSource::Seeded { generator: g, .. } => *g = generator,
            _ if generator == crate::view::Generator::default() => {}
            _ => {
                return Err(Error::Usage(
                    "settings: world and generator apply to seeded worlds, not to a scenario's \
                     or procedural plants"
                        .into(),
                ));
            }
        }
        Ok(())
    }
}
