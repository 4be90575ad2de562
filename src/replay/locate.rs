//! Phases 3–4: each frame placed in the greenhouse (its camera pose from the odometry and the
//! mount, the bed it looks at), its fruit located in the world, and the views of one bed's
//! fruit merged by the shared fusion.

use super::counted::Counted;
use super::ingest::OdometryLog;
use super::pose::{Stamped, pose_at};
use super::report::{ReplayBed, ReplayFrame};
use crate::Result;
use crate::fusion::{self, FusionParams};
use crate::plan::MissionSpec;
use crate::recording;
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::{BedId, Camera, Greenhouse};
use fruitcount_vision::Fruit;
use nalgebra::{Isometry3, Point3, Vector3};
use std::collections::BTreeMap;

/// Odometry samples sorted by stamp, and the body frame they are of.
pub(super) struct Odometry {
    pub(super) topic: String,
    samples: Vec<Stamped>,
    body: String,
}

/// The odometry to locate frames with: the named topic, else the competition's, else the only
/// one that is not ground truth.
pub(super) fn odometry(
    named: Option<&str>,
    recorded: &mut BTreeMap<String, OdometryLog>,
) -> Option<Odometry> {
    let topic = named.map(str::to_string).or_else(|| {
        if recorded.contains_key(recording::ODOM_TOPIC) {
            return Some(recording::ODOM_TOPIC.to_string());
        }
        let mut names = recorded.keys().filter(|k| !k.contains("ground_truth"));
        match (names.next(), names.next()) {
            (Some(only), None) => Some(only.clone()),
            _ => None,
        }
    })?;
    // Taken, not copied: a long recording's odometry is its largest part kept in memory.
    let OdometryLog { mut samples, body } = recorded.remove(&topic)?;
    samples.sort_by_key(|x| x.0); // stable: equal stamps keep file order
    Some(Odometry {
        topic,
        samples,
        body,
    })
}

/// Every frame placed and its fruit located.
pub(super) struct Located {
    pub(super) frames: Vec<ReplayFrame>,
    /// Per bed: (frame, world position) of every detection in it.
    views: BTreeMap<BedId, Vec<(usize, [f64; 3])>>,
    frames_per_bed: BTreeMap<BedId, usize>,
    pub(super) not_located: usize,
    /// Where the mount came from: `/tf_static` or `default`.
    pub(super) camera_mount: String,
    pub(super) thumbnails: Vec<(usize, crate::figure::Thumbnail)>,
    greenhouse: Greenhouse,
    /// The airframe's camera mount, where `/tf_static` has none.
    default_mount: Isometry3<f64>,
}

/// Places every counted frame (moving its detections and thumbnail out).
///
/// # Errors
/// Only if the greenhouse layout does not load.
pub(super) fn locate(
    counted: &mut [Counted],
    species: &[Fruit],
    odometry: Option<&Odometry>,
    statics: &[(String, String, Isometry3<f64>)],
    mission: Option<&MissionSpec>,
    fusion_params: &FusionParams,
) -> Result<Located> {
    let mut out = Located::new()?;
    out.frames.reserve(counted.len());
    for (i, c) in counted.iter_mut().enumerate() {
        if let Some(t) = c.thumb.take() {
            out.thumbnails.push((i, t));
        }
        out.add(c, species, odometry, statics, mission, fusion_params);
    }
    Ok(out)
}

impl Odometry {
    /// No samples yet, of `body` on `topic`.
    pub(super) fn new(topic: &str, body: &str) -> Self {
        Self {
            topic: topic.to_string(),
            samples: Vec::new(),
            body: body.to_string(),
        }
    }

    /// Adds a sample, in stamp order (a late one is inserted where it belongs).
    pub(super) fn push(&mut self, t_ns: u64, pose: Isometry3<f64>) {
        let k = self.samples.partition_point(|s| s.0 <= t_ns);
        self.samples.insert(k, (t_ns, pose));
    }

    /// The latest stamp, ns.
    pub(super) fn latest_ns(&self) -> Option<u64> {
        self.samples.last().map(|s| s.0)
    }

    /// Forgets the samples before `t_ns`, but the one just before it (kept for
    /// interpolation).
    pub(super) fn forget_before(&mut self, t_ns: u64) {
        let k = self.samples.partition_point(|s| s.0 < t_ns);
        if k > 1 {
            self.samples.drain(..k - 1);
        }
    }
}

impl Located {
    /// Nothing placed yet.
    ///
    /// # Errors
    /// Only if the greenhouse layout does not load.
    pub(super) fn new() -> Result<Self> {
        Ok(Self {
            frames: Vec::new(),
            views: BTreeMap::new(),
            frames_per_bed: BTreeMap::new(),
            not_located: 0,
            camera_mount: "default".to_string(),
            thumbnails: Vec::new(),
            greenhouse: Greenhouse::icuas24()?,
            default_mount: Camera::default().body_from_camera(),
        })
    }

    /// Places one counted frame (the next, [`Located::frames`]'s length being its index),
    /// moving its detections out: its camera pose from the odometry at its stamp and the mount
    /// (`/tf_static`, else the airframe's), the bed it looks at, and every detection in the
    /// world.
    pub(super) fn add(
        &mut self,
        c: &mut Counted,
        species: &[Fruit],
        odometry: Option<&Odometry>,
        statics: &[(String, String, Isometry3<f64>)],
        mission: Option<&MissionSpec>,
        fusion_params: &FusionParams,
    ) {
        let i = self.frames.len();
        let n = c.count.fruits.len();
        let mut frame = ReplayFrame {
            t_s: c.t_ns as f64 * 1e-9,
            depth_offset_ms: c.depth_offset_ns.map(|n| n as f64 * 1e-6),
            counts: species
                .iter()
                .map(|f| (f.name(), c.count.count(*f)))
                .collect(),
            detections: Vec::new(), // moved in below, once located
            bed: None,
            side: None,
            in_bed: 0,
            world_m: vec![None; n],
            detection_in_bed: vec![false; n],
        };
        let greenhouse = &self.greenhouse;
        let mut mount_from_tf = false;
        let placed = odometry.and_then(|o| {
            let world_from_body = pose_at(&o.samples, c.t_ns)?;
            let mount = statics
                .iter()
                .find(|(p, ch, _)| *p == o.body && *ch == c.frame_id)
                .map(|(_, _, iso)| {
                    mount_from_tf = true;
                    *iso
                })
                .unwrap_or(self.default_mount);
            let wfc = world_from_body * mount;
            let (bed, side) = fusion::viewed_bed(greenhouse, &wfc, 1.0)?;
            if mission.is_some_and(|m| !m.beds.contains(&bed)) {
                return None;
            }
            Some((wfc, bed, side))
        });
        if mount_from_tf {
            self.camera_mount = "/tf_static".into();
        }
        match placed {
            Some((wfc, bed, side)) => {
                frame.bed = Some(bed.get());
                frame.side = Some(match side {
                    AisleSide::West => "west",
                    AisleSide::East => "east",
                });
                *self.frames_per_bed.entry(bed).or_insert(0) += 1;
                for (k, d) in c.count.fruits.iter().enumerate() {
                    let Some(p) = d.position_m else { continue };
                    let p = wfc * Point3::from(Vector3::from(p));
                    frame.world_m[k] = Some([p.x, p.y, p.z]);
                    if fusion::in_bed(greenhouse, bed, &p, fusion_params) {
                        frame.in_bed += 1;
                        frame.detection_in_bed[k] = true;
                        self.views
                            .entry(bed)
                            .or_default()
                            .push((i, [p.x, p.y, p.z]));
                    }
                }
            }
            None => self.not_located += 1,
        }
        frame.detections = std::mem::take(&mut c.count.fruits);
        self.frames.push(frame);
    }

    /// The distinct fruit of one bed so far.
    pub(super) fn bed_count(&self, bed: BedId, fusion_params: &FusionParams) -> usize {
        let v = self.views.get(&bed).map_or(&[][..], Vec::as_slice);
        let groups = fusion::group_views(v, fusion_params.merge_radius_m);
        groups.iter().copied().max().map_or(0, |m| m + 1)
    }

    /// Forgets every view (the frames stay): fusion starts again.
    pub(super) fn forget_views(&mut self) {
        self.views.clear();
        self.frames_per_bed.clear();
    }

    /// The distinct fruit per bed (the mission's beds when it is known, else every bed a frame
    /// looked at), and their sum.
    pub(super) fn fuse(
        &self,
        mission: Option<&MissionSpec>,
        fusion_params: &FusionParams,
    ) -> (usize, Vec<ReplayBed>) {
        let beds: Vec<BedId> = match mission {
            Some(m) => m.beds.clone(),
            None => self.frames_per_bed.keys().copied().collect(),
        };
        let per_bed: Vec<ReplayBed> = beds
            .iter()
            .map(|b| ReplayBed {
                bed: b.get(),
                count: self.bed_count(*b, fusion_params),
                frames: self.frames_per_bed.get(b).copied().unwrap_or(0),
                views: self.views.get(b).map_or(0, Vec::len),
            })
            .collect();
        (per_bed.iter().map(|b| b.count).sum(), per_bed)
    }
}
