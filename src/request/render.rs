//! `fruitcount render` / `render_bed` (one simulated frame) and `fruitcount plan` /
//! `plan_mission` (a route, not flown).

use crate::cameras::CameraSource;
use crate::error::{Error, Result};
use crate::plan::{MissionSpec, PlanReport};
use crate::planner::Plan;
use crate::sim::camera::{AisleSide, ViewParams};
use crate::sim::{BedId, Camera, Motion, RenderOptions, Species, World};
use crate::view::{self, Countable, FrameTruth, View, ViewPose, WorldSource};
use std::path::PathBuf;

/// A frame as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderRequest {
    /// Look at this bed (1..27) from its standard viewpoint on `side`.
    pub bed: Option<i64>,
    /// The aisle of `bed`: `west` or `east`.
    pub side: Option<String>,
    /// Or an explicit level body pose `x,y,z,yaw`.
    pub pose: Option<String>,
    /// Camera distance from the plant plane for `bed`, metres.
    pub standoff_m: f64,
    /// Camera height above the plant centre for `bed`, metres.
    pub height_m: f64,
    /// A built-in scenario or a scenario file.
    pub scenario: Option<String>,
    /// Or the seed of a generated world.
    pub seed: Option<u64>,
    /// How the seeded world is made (`organisers`, `uniform` or a generator file; `None`: the
    /// organisers-like world).
    pub world: Option<String>,
    /// The mission the seeded world is made for (`Pepper 4 5 19`), as `mission` makes it; the
    /// organisers-like generator draws one when `None`.
    pub mission: Option<String>,
    /// With `seed`: procedurally generated plants.
    pub procedural: bool,
    /// Seed of the image noise.
    pub noise_seed: u64,
    /// Image noise on.
    pub noise: bool,
    /// The UAV's propellers in the frame.
    pub propellers: bool,
    /// The camera: its sensor and its effects on the image (default: the ideal camera).
    pub camera: CameraSource,
    /// The UAV's velocity during the exposure (world frame, m/s): motion blur when the
    /// camera's exposure time is not 0.
    pub velocity: [f64; 3],
    /// Write the colour image here (PNG).
    pub rgb: Option<PathBuf>,
    /// Write the depth image here (.npy).
    pub depth: Option<PathBuf>,
    /// Write the frame's ground truth here (JSON).
    pub truth: Option<PathBuf>,
    /// Write the visible fruit as COCO boxes here (JSON: what labelling tools export).
    pub coco: Option<PathBuf>,
    /// Whether a frame that is written nowhere is an error (the command line: yes; Python
    /// returns the frame).
    pub needs_output: bool,
}

impl Default for RenderRequest {
    fn default() -> Self {
        Self {
            bed: None,
            side: None,
            pose: None,
            standoff_m: ViewParams::default().standoff_m,
            height_m: ViewParams::default().height_above_plant_m,
            scenario: None,
            seed: None,
            world: None,
            mission: None,
            procedural: false,
            noise_seed: 0,
            noise: true,
            propellers: true,
            camera: CameraSource::Ideal,
            velocity: [0.0; 3],
            rgb: None,
            depth: None,
            truth: None,
            coco: None,
            needs_output: false,
        }
    }
}

/// A rendered frame and its world.
#[derive(Debug)]
pub struct RenderDone {
    /// The world rendered.
    pub world: World,
    /// The camera.
    pub camera: Camera,
    /// The view: pose, frame, truth.
    pub view: View,
    /// Its ground truth as `render --truth` writes it.
    pub truth: serde_json::Value,
    /// The bed looked at, for a bed view.
    pub bed: Option<BedId>,
}

impl RenderDone {
    /// Visible fruit of the viewed bed per species (tomato, pepper, eggplant); every visible
    /// fruit for an explicit pose.
    pub fn bed_counts(&self) -> [usize; 3] {
        let mut c = [0; 3];
        for f in &self.view.truth.fruits {
            if self.bed.is_none_or(|b| b == f.bed) {
                c[f.species.index()] += 1;
            }
        }
        c
    }
}

impl RenderRequest {
    /// Applies every rule, renders the frame and writes the files asked for.
    ///
    /// # Errors
    /// [`Error::Usage`]: no place or two, a bad bed, side or pose, a non-positive standoff, the
    /// world rules of [`WorldSource::from_choices`], nothing to write; a pose inside an
    /// obstacle; the files' write failures.
    pub fn run(&self) -> Result<RenderDone> {
        let source = WorldSource::from_choices(
            self.scenario.as_deref(),
            self.seed,
            self.procedural,
            self.world.as_deref(),
        )?;
        let pose = match (self.bed, self.side.as_deref(), self.pose.as_deref()) {
            (Some(bed), Some(side), None) => {
                if !(self.standoff_m > 0.0
                    && self.standoff_m.is_finite()
                    && self.height_m.is_finite())
                {
                    return Err(Error::Usage(
                        "the standoff must be positive and the height finite".into(),
                    ));
                }
                ViewPose::Bed {
                    bed: BedId::new(bed).map_err(|e| Error::Usage(format!("bed: {e}")))?,
                    side: side
                        .parse::<AisleSide>()
                        .map_err(|e| Error::Usage(format!("side: {e}")))?,
                    view: ViewParams {
                        standoff_m: self.standoff_m,
                        height_above_plant_m: self.height_m,
                    },
                }
            }
            (None, None, Some(p)) => view::parse_pose(p)?,
            _ => {
                return Err(Error::Usage(
                    "give either a bed with its side, or a pose".into(),
                ));
            }
        };
        if self.needs_output
            && self.rgb.is_none()
            && self.depth.is_none()
            && self.truth.is_none()
            && self.coco.is_none()
        {
            return Err(Error::Usage(
                "nothing to write: give --rgb, --depth, --truth and/or --coco".into(),
            ));
        }
        if !self.velocity.iter().all(|v| v.is_finite()) {
            return Err(Error::Usage(
                "the velocity must be three finite numbers".into(),
            ));
        }
        let mission = match &self.mission {
            None => None,
            Some(_) if self.seed.is_none() => {
                return Err(Error::Usage(
                    "a mission chooses the world of a seed: give --seed with it".into(),
                ));
            }
            Some(m) => Some(crate::mission::parse_words(std::slice::from_ref(m))?),
        };
        let profile = self.camera.profile()?;
        let world = source.build(mission.as_ref())?;
        let camera = profile.camera();
        let options = RenderOptions {
            noise_sigma: if self.noise {
                RenderOptions::default().noise_sigma
            } else {
                0.0
            },
            seed: self.noise_seed,
            propellers: self.propellers,
        };
        let motion = Motion {
            velocity: self.velocity.into(),
            ..Motion::default()
        };
        let v = view::render_view(&world, &profile, &pose, &motion, &options)?;
        let truth = truth_json(&world, &camera, &v);
        let f = &v.frame;
        if let Some(path) = &self.rgb {
            crate::io::write_png_rgb(path, &f.rgb, f.width, f.height)?;
        }
        if let Some(path) = &self.depth {
            crate::io::write_npy_f32(path, &f.depth, f.height, f.width)?;
        }
        if let Some(path) = &self.truth {
            let text = serde_json::to_string_pretty(&truth).map_err(Error::internal)?;
            crate::io::write_text(path, &(text + "\n"))?;
        }
        if let Some(path) = &self.coco {
            let scale = camera.intrinsics.fx / crate::sim::Intrinsics::default().fx;
            let standoff = match &pose {
                ViewPose::Bed { view, .. } => Some(view.standoff_m),
                ViewPose::Pose { .. } => None,
            };
            let name = self.rgb.as_ref().and_then(|p| p.file_name()).map_or_else(
                || "frame.png".to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            let text = serde_json::to_string_pretty(&coco_json(&v, &name, standoff, scale))
                .map_err(Error::internal)?;
            crate::io::write_text(path, &(text + "\n"))?;
        }
        let bed = match pose {
            ViewPose::Bed { bed, .. } => Some(bed),
            ViewPose::Pose { .. } => None,
        };
        Ok(RenderDone {
            world,
            camera,
            view: v,
            truth,
            bed,
        })
    }
}

/// A frame's ground truth: its world, the pose, the camera, the visible fruit per species and
/// each fruit, and the pixels of every kind of surface.
pub fn truth_json(world: &World, camera: &Camera, v: &View) -> serde_json::Value {
    let counts = v.truth.counts(1);
    let t = v.frame.world_from_camera.translation.vector;
    serde_json::json!({
        "scenario": world.config.name,
        "pose": {
            "position": [v.pose.position.x, v.pose.position.y, v.pose.position.z],
            "roll": v.pose.roll, "pitch": v.pose.pitch, "yaw": v.pose.yaw,
        },
        "camera": {"position": [t.x, t.y, t.z], "intrinsics": camera.intrinsics},
        "counts": Species::ALL
            .iter()
            .map(|s| (s.name().to_string(), counts[s.index()].into()))
            .collect::<serde_json::Map<String, serde_json::Value>>(),
        "fruits": v.truth.fruits,
        "pixel_counts": v.truth.pixel_counts,
    })
}

/// The visible fruit of a frame as a COCO detection file (one image, `file_name`; the three
/// species as categories 1..3; one box per fruit showing at least one pixel, `[x, y, width,
/// height]` in pixels, its area the pixels it shows, its bed and slot as attributes).
///
/// The boxes are those a user would label for counting, by the truth rule
/// ([`FrameTruth::countable`], for a plant plane `standoff_m` away when given; pixel sizes
/// scale by `pixel_scale²`, the camera's focal length over the ICUAS camera's): the fruit a
/// detector must count, and with `iscrowd: 1` (as COCO marks what evaluation ignores) those it
/// may count. The fruit it must not count (of the shelves behind, or too small) are left out,
/// as a labeller leaves them. The attribute `count` names the verdict (`must`, `may`).
pub fn coco_json(
    v: &View,
    file_name: &str,
    standoff_m: Option<f64>,
    pixel_scale: f64,
) -> serde_json::Value {
    let size = (v.frame.width, v.frame.height);
    let annotations: Vec<serde_json::Value> = v
        .truth
        .fruits
        .iter()
        .map(|f| (f, FrameTruth::countable(f, standoff_m, size, pixel_scale)))
        .filter(|(_, count)| *count != Countable::MustNot)
        .enumerate()
        .map(|(i, (f, count))| {
            let [u0, v0, u1, v1] = f.bbox;
            serde_json::json!({
                "id": i + 1,
                "image_id": 1,
                "category_id": f.species.index() + 1,
                "bbox": [u0, v0, u1 - u0 + 1, v1 - v0 + 1],
                "area": f.pixels,
                "iscrowd": u8::from(count != Countable::Must),
                "attributes": {
                    "bed": f.bed.get(), "slot": f.slot, "fruit_id": f.id, "count": count.name(),
                },
            })
        })
        .collect();
    serde_json::json!({
        "info": {"description": "fruitcount render: the visible fruit of one simulated frame"},
        "images": [{"id": 1, "file_name": file_name, "width": v.frame.width, "height": v.frame.height}],
        "categories": Species::ALL
            .iter()
            .map(|s| serde_json::json!({"id": s.index() + 1, "name": s.name()}))
            .collect::<Vec<_>>(),
        "annotations": annotations,
    })
}

/// A plan as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// The species: Tomato, Pepper or Eggplant.
    pub plant: String,
    /// The beds (1..27, no repeats).
    pub beds: Vec<i64>,
    /// Camera distance from the plant plane at the viewpoints, metres.
    pub standoff_m: f64,
    /// Camera height above the plant centre at the viewpoints, metres.
    pub height_m: f64,
    /// Largest speed when passing a viewpoint, m/s (0 stops there); `None`: the mission's, as
    /// the default strategy flies it with `camera` (as fast as its exposure allows: the
    /// tracker's 5 m/s limit for the ideal camera; nearly level for 0.15 m either side).
    pub view_speed: Option<f64>,
    /// The camera the views are fitted to and chosen for, as `mission --camera` takes it.
    pub camera: CameraSource,
    /// Write the 100 Hz trajectory as CSV.
    pub csv: Option<PathBuf>,
    /// Draw the route over the greenhouse (SVG).
    pub svg: Option<PathBuf>,
}

impl Default for PlanRequest {
    fn default() -> Self {
        Self {
            plant: String::new(),
            beds: Vec::new(),
            standoff_m: ViewParams::default().standoff_m,
            height_m: ViewParams::default().height_above_plant_m,
            view_speed: None,
            camera: CameraSource::Ideal,
            csv: None,
            svg: None,
        }
    }
}

/// A plan and its report.
#[derive(Debug)]
pub struct PlanDone {
    /// The mission.
    pub mission: MissionSpec,
    /// The plan.
    pub plan: Plan,
    /// Planning time, seconds.
    pub wall_s: f64,
    /// The mission's bounds.
    pub bound: crate::bound::MissionBound,
    /// The faces no pose covers, flown from their standard views.
    pub uncovered: Vec<crate::plan::Uncovered>,
}

impl PlanDone {
    /// The report of `plan --json`, as one line of JSON (its fields in their declared order, then
    /// the mission's `bound`);
    /// with `costs`, plus the cost matrix the tour was solved on (seconds: estimated flight
    /// times plus the default strategy's distance weight × length; node 0 the start,
    /// then the viewpoints in bed order).
    pub fn report_json(&self, costs: bool) -> Result<String> {
        #[derive(serde::Serialize)]
        struct Full<'a> {
            #[serde(flatten)]
            report: PlanReport,
            bound: &'a crate::bound::MissionBound,
            #[serde(skip_serializing_if = "<[_]>::is_empty")]
            uncovered: &'a [crate::plan::Uncovered],
            #[serde(skip_serializing_if = "Option::is_none")]
            costs: Option<Vec<Vec<f64>>>,
        }
        crate::to_json(&Full {
            report: PlanReport::new(&self.mission, &self.plan),
            bound: &self.bound,
            uncovered: &self.uncovered,
            costs: costs.then(|| crate::plan::cost_rows(&self.plan.costs)),
        })
    }
}

impl PlanRequest {
    /// Applies every rule, plans, and writes the files asked for.
    ///
    /// # Errors
    /// [`Error::Usage`]: a bad mission, a non-positive standoff, a negative view speed; the
    /// planner's failures; the files' write failures.
    pub fn run(&self) -> Result<PlanDone> {
        let mission = MissionSpec::new(&self.plant, &self.beds)?;
        if !(self.standoff_m > 0.0 && self.standoff_m.is_finite() && self.height_m.is_finite()) {
            return Err(Error::Usage(
                "the standoff must be positive and the height finite".into(),
            ));
        }
        let view_speed = self
            .view_speed
            .map(|v| super::non_negative("the view speed", v))
            .transpose()?;
        let world = crate::sim::Greenhouse::icuas24()?;
        let mut options = crate::mission::MissionOptions::seeded(0);
        crate::eval::Strategy::Default.apply(&mut options);
        options.camera = self.camera.profile()?;
        let camera = options.camera.camera();
        // The views as a mission fits them to its camera (the standard views for the ideal one).
        let view = camera.fit_view(
            &ViewParams {
                standoff_m: self.standoff_m,
                height_above_plant_m: self.height_m,
            },
            &world,
        );
        if let Some(v) = view_speed {
            options.pass = crate::mission::PassSpeed::Plan;
            options.plan.view_speed = v;
        }
        let params = options.plan_params(&view);
        let started = std::time::Instant::now();
        let plan = crate::plan::plan_mission(&world, &camera, &mission, &view, &params)?;
        let wall_s = started.elapsed().as_secs_f64();
        let uncovered = crate::plan::uncovered_faces(&world, &camera, &mission.beds, &view)?;
        let bound = crate::bound::mission_bound(
            &world,
            &camera,
            &mission,
            &plan.viewpoints,
            &crate::bound::BoundParams::default(),
        )?;
        if let Some(path) = &self.csv {
            crate::io::write_text(path, &crate::plan::trajectory_csv(&plan))?;
        }
        if let Some(path) = &self.svg {
            let roadmap = crate::plan::roadmap(&world)?;
            let choices = params
                .choose_views
                .then(|| crate::plan::view_choices(&world, &camera, &roadmap, &mission.beds, &view))
                .transpose()?;
            let svg =
                crate::plan::plan_svg(&world, &roadmap, &plan, &mission.beds, choices.as_deref());
            crate::io::write_text(path, &svg)?;
        }
        Ok(PlanDone {
            mission,
            plan,
            wall_s,
            bound,
            uncovered,
        })
    }
}
