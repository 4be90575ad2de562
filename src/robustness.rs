//! The robustness matrix: for camera effects at several levels, the share of the standard views
//! (every bed side of the seven built-in scenarios) whose count is exact by the detector tests'
//! truth rule ([`FrameTruth::count_bounds`]), with depth and without, with the colour constancy
//! on and off. `cargo bench --bench robustness` writes the whole matrix; a test runs the goal
//! levels on a subset.
//!
//! Each view is rendered once as an [`Exposure`] (once more per motion-blur level, from
//! sub-frames along a pass at the speed that gives the level's smear) and developed through
//! every effect's [`CameraProfile`].

use crate::count::fruit_of;
use crate::error::Result;
use crate::sim::camera::{AisleSide, ViewParams};
use crate::sim::{BedId, CameraProfile, Exposure, Motion, RenderOptions, Renderer, Species, World};
use crate::view::FrameTruth;
use crate::vision::{DepthView, Detector, Frame, Params, RgbView};
use nalgebra::Vector3;
use rayon::prelude::*;

/// Exposure time of the motion-blur rows, s: the pass speed is chosen to give the smear.
const MOTION_EXPOSURE_S: f64 = 0.05;

/// One row of the matrix: an effect at one level.
#[derive(Debug, Clone)]
pub struct Effect {
    /// The effect (`exposure`, `white balance warm`, ...).
    pub name: &'static str,
    /// Its level, as a reader would say it (`×0.6`, `σ 1.5 px`).
    pub level: String,
    /// The camera that has it.
    pub profile: CameraProfile,
    /// The smear of a motion-blur row at the plant plane, pixels (0: the UAV is still).
    pub smear_px: f64,
}

fn effect(name: &'static str, level: String, f: impl FnOnce(&mut CameraProfile)) -> Effect {
    let mut profile = CameraProfile {
        name: format!("{name} {level}"),
        ..CameraProfile::default()
    };
    f(&mut profile);
    Effect {
        name,
        level,
        profile,
        smear_px: 0.0,
    }
}

fn motion(px: f64) -> Effect {
    let mut e = effect("motion blur", format!("{px} px"), |p| {
        p.exposure_time_s = MOTION_EXPOSURE_S;
    });
    e.smear_px = px;
    e
}

/// The effects at the levels of the real-camera table (issue 14), plus the `harsh` camera
/// (every effect at once): the goal rows.
pub fn goal_effects() -> Result<Vec<Effect>> {
    let mut harsh = effect("harsh.toml", "all at once".into(), |_| {});
    harsh.profile = crate::cameras::profile("harsh")?;
    harsh.smear_px = 9.0;
    Ok(vec![
        effect("none", "-".into(), |_| {}),
        effect("exposure", "×0.6".into(), |p| p.exposure_gain = 0.6),
        effect("white balance warm", "+15 %".into(), |p| {
            p.white_balance = [1.15, 1.0, 1.0 / 1.15];
        }),
        effect("white balance cool", "+15 %".into(), |p| {
            p.white_balance = [1.0 / 1.15, 1.0, 1.15];
        }),
        effect("defocus", "σ 1.5 px".into(), |p| p.defocus_sigma_px = 1.5),
        motion(9.0),
        effect("JPEG", "quality 60".into(), |p| p.jpeg_quality = 60),
        effect("resolution", "×0.5".into(), |p| p.resolution_scale = 0.5),
        harsh,
    ])
}

/// Every effect at several levels: the whole matrix.
pub fn all_effects() -> Result<Vec<Effect>> {
    let mut out = vec![effect("none", "-".into(), |_| {})];
    for g in [0.8f64, 0.6, 0.45] {
        out.push(effect("exposure", format!("×{g}"), |p| {
            p.exposure_gain = g
        }));
    }
    for g in [1.3f64, 1.6] {
        out.push(effect("exposure", format!("×{g}"), |p| {
            p.exposure_gain = g
        }));
    }
    for (pct, g) in [(8, 1.08f64), (15, 1.15), (25, 1.25)] {
        out.push(effect("white balance warm", format!("+{pct} %"), |p| {
            p.white_balance = [g, 1.0, 1.0 / g];
        }));
        out.push(effect("white balance cool", format!("+{pct} %"), |p| {
            p.white_balance = [1.0 / g, 1.0, g];
        }));
    }
    for s in [0.75f64, 1.5, 2.25] {
        out.push(effect("defocus", format!("σ {s} px"), |p| {
            p.defocus_sigma_px = s
        }));
    }
    for px in [4.5, 9.0, 13.5] {
        out.push(motion(px));
    }
    for q in [80u8, 60, 40] {
        out.push(effect("JPEG", format!("quality {q}"), |p| {
            p.jpeg_quality = q
        }));
    }
    for s in [0.75f64, 0.5, 0.33] {
        out.push(effect("resolution", format!("×{s}"), |p| {
            p.resolution_scale = s
        }));
    }
    for g in [0.7f64, 1.4, 1.8] {
        out.push(effect("gamma", format!("{g}"), |p| p.gamma = g));
    }
    for s in [0.03f64, 0.05] {
        out.push(effect("noise", format!("σ {s}"), |p| p.noise_sigma = s));
    }
    for v in [0.3f64, 0.5] {
        out.push(effect("vignetting", format!("{v}"), |p| p.vignetting = v));
    }
    out.extend(
        goal_effects()?
            .into_iter()
            .filter(|e| e.name == "harsh.toml"),
    );
    Ok(out)
}

/// One standard view: a world (index into the worlds given), a bed and a side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ViewCase {
    /// Index of its world.
    pub world: usize,
    /// The bed.
    pub bed: BedId,
    /// The side it is seen from.
    pub side: AisleSide,
}

/// Every bed side of every world.
pub fn every_view(worlds: &[World]) -> Vec<ViewCase> {
    let mut out = Vec::new();
    for (w, world) in worlds.iter().enumerate() {
        for bed in &world.greenhouse.beds {
            for side in [AisleSide::West, AisleSide::East] {
                out.push(ViewCase {
                    world: w,
                    bed: bed.id,
                    side,
                });
            }
        }
    }
    out
}

/// Views exact for one effect, in the four detector modes.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Exact {
    /// Views counted.
    pub views: usize,
    /// Exact with depth, constancy on.
    pub depth_on: usize,
    /// Exact with depth, constancy off.
    pub depth_off: usize,
    /// Exact without depth, constancy on.
    pub rgb_on: usize,
    /// Exact without depth, constancy off.
    pub rgb_off: usize,
    /// The views not exact with depth and the constancy on: what was counted against the
    /// truth.
    pub failed: Vec<String>,
}

impl Exact {
    fn add(&mut self, o: &Exact) {
        self.views += o.views;
        self.depth_on += o.depth_on;
        self.depth_off += o.depth_off;
        self.rgb_on += o.rgb_on;
        self.rgb_off += o.rgb_off;
        self.failed.extend(o.failed.iter().cloned());
    }

    /// A share of the views, 0..1.
    pub fn share(&self, n: usize) -> f64 {
        n as f64 / self.views.max(1) as f64
    }
}

/// The matrix: for each effect, how many of `views` count exactly in each mode. `params` are
/// the detector's (its constancy flag is set for each mode).
///
/// # Errors
/// Invalid detector parameters.
pub fn matrix(
    worlds: &[World],
    views: &[ViewCase],
    effects: &[Effect],
    params: &Params,
) -> Result<Vec<Exact>> {
    let on = Detector::new(Params {
        colour_constancy: true,
        ..params.clone()
    })?;
    let off = Detector::new(Params {
        colour_constancy: false,
        ..params.clone()
    })?;
    let renderers: Vec<Renderer> = worlds
        .iter()
        .map(|w| Renderer::new(w, CameraProfile::default().camera()))
        .collect();
    let view = ViewParams::default();
    let per_view: Vec<Vec<Exact>> = views
        .par_iter()
        .enumerate()
        .map(|(i, case)| -> Result<Vec<Exact>> {
            let (world, renderer) = (&worlds[case.world], &renderers[case.world]);
            let camera = renderer.camera().clone();
            let Ok(pose) = camera.bed_view(&world.greenhouse, case.bed, case.side, &view) else {
                return Ok(vec![Exact::default(); effects.len()]);
            };
            let options = RenderOptions {
                seed: i as u64,
                ..RenderOptions::default()
            };
            let still = renderer.exposure(&[camera.world_from_camera(&pose)], true);
            let mut out = Vec::with_capacity(effects.len());
            for e in effects {
                let moving;
                let exposure: &Exposure = if e.smear_px > 0.0 {
                    // Along the aisle (world y) at the speed that smears the plant plane by
                    // `smear_px`: v = smear d / (f e).
                    let v = e.smear_px * view.standoff_m
                        / (camera.intrinsics.fx * e.profile.exposure_time_s);
                    let motion = Motion {
                        velocity: Vector3::new(0.0, v, 0.0),
                        ..Motion::default()
                    };
                    let poses = renderer.sub_frame_poses(&pose, &motion, &e.profile);
                    moving = renderer.exposure(&poses, true);
                    &moving
                } else {
                    &still
                };
                let frame = exposure.develop(&options, &e.profile);
                let mut exact = judge(world, &frame, &on, &off, view.standoff_m)?;
                for f in &mut exact.failed {
                    *f = format!(
                        "{} bed {} {:?}: {f}",
                        world.config.name, case.bed, case.side
                    );
                }
                out.push(exact);
            }
            Ok(out)
        })
        .collect::<Result<_>>()?;
    let mut totals = vec![Exact::default(); effects.len()];
    for v in &per_view {
        for (t, e) in totals.iter_mut().zip(v) {
            t.add(e);
        }
    }
    Ok(totals)
}

/// Whether one frame counts exactly, in the four modes.
fn judge(
    world: &World,
    frame: &crate::sim::Frame,
    on: &Detector,
    off: &Detector,
    standoff_m: f64,
) -> Result<Exact> {
    let truth = FrameTruth::of(frame, world);
    let rgb = RgbView::new(frame.width, frame.height, &frame.rgb)?;
    let depth = DepthView::new(frame.width, frame.height, &frame.depth)?;
    let with = Frame::new(rgb, Some(depth))?;
    let without = Frame::new(rgb, None)?;
    let mut failed = Vec::new();
    let mut exact = |d: &Detector, f: &Frame<'_>, tell: bool| -> Result<usize> {
        let got = d.count(f)?;
        let mut ok = true;
        for s in Species::ALL {
            let (sure, maybe) = truth.count_bounds(s, standoff_m, (frame.width, frame.height), 1.0);
            let n = got.count(fruit_of(s));
            if !(sure..=maybe).contains(&n) {
                ok = false;
                if tell {
                    failed.push(format!("{s:?} {n} of {sure}..={maybe}"));
                }
            }
        }
        Ok(usize::from(ok))
    };
    Ok(Exact {
        views: 1,
        depth_on: exact(on, &with, true)?,
        depth_off: exact(off, &with, false)?,
        rgb_on: exact(on, &without, false)?,
        rgb_off: exact(off, &without, false)?,
        failed,
    })
}

/// The matrix as a Markdown table: one row per effect, the exact share in each mode.
pub fn markdown(effects: &[Effect], rows: &[Exact]) -> String {
    let mut s = String::from(
        "| effect | level | RGB-D, constancy on | RGB-D, off | RGB only, constancy on | RGB only, off |\n|---|---|---|---|---|---|\n",
    );
    for (e, r) in effects.iter().zip(rows) {
        let pct = |n: usize| format!("{:.1} %", 100.0 * r.share(n));
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            e.name,
            e.level,
            pct(r.depth_on),
            pct(r.depth_off),
            pct(r.rgb_on),
            pct(r.rgb_off)
        ));
    }
    s
}

/// A figure of the detections on one standard view: the ideal frame, then the harsh camera's
/// (moving at the speed of its 9 px smear) with the colour constancy off and on. Boxes in the
/// species' colours. Returns RGBA pixels, width, height.
///
/// # Errors
/// A view that does not exist; invalid detector parameters; the figure's rendering.
pub fn harsh_figure(world: &World, bed: BedId, side: AisleSide) -> Result<(Vec<u8>, u32, u32)> {
    let harsh = crate::cameras::profile("harsh")?;
    let renderer = Renderer::new(world, harsh.camera());
    let camera = renderer.camera().clone();
    let view = ViewParams::default();
    let pose = camera.bed_view(&world.greenhouse, bed, side, &view)?;
    let v = 9.0 * view.standoff_m / (camera.intrinsics.fx * harsh.exposure_time_s);
    let motion = Motion {
        velocity: Vector3::new(0.0, v, 0.0),
        ..Motion::default()
    };
    let options = RenderOptions::default();
    let ideal = renderer.render(&pose, &options);
    let rough = renderer.capture(&pose, &motion, &options, &harsh);
    let truth = FrameTruth::of(&ideal, world);
    let off = Detector::new(Params {
        colour_constancy: false,
        ..Params::default()
    })?;
    let on = Detector::default();
    let colour = |f: crate::vision::Fruit| match f {
        crate::vision::Fruit::Tomato => "#ff2a2a",
        crate::vision::Fruit::Pepper => "#ffd400",
        crate::vision::Fruit::Eggplant => "#ff40ff",
    };
    let want: Vec<String> = Species::ALL
        .iter()
        .map(|&s| {
            let (sure, _) =
                truth.count_bounds(s, view.standoff_m, (ideal.width, ideal.height), 1.0);
            format!("{sure} {}", s.name())
        })
        .collect();
    let mut thumbs = Vec::new();
    let mut captions = Vec::new();
    let mut boxes = Vec::new();
    for (frame, detector, what) in [
        (&ideal, &on, "ideal camera"),
        (&rough, &off, "harsh.toml, constancy off"),
        (&rough, &on, "harsh.toml, constancy on"),
    ] {
        let rgb = RgbView::new(frame.width, frame.height, &frame.rgb)?;
        let depth = DepthView::new(frame.width, frame.height, &frame.depth)?;
        let got = detector.count(&Frame::new(rgb, Some(depth))?)?;
        let found: Vec<String> = crate::vision::Fruit::ALL
            .iter()
            .map(|&f| format!("{} {f}", got.count(f)))
            .collect();
        thumbs.push(crate::figure::Thumbnail::shrink(
            frame.width,
            frame.height,
            &frame.rgb,
            1,
        ));
        captions.push(format!("{what}: {}", found.join(", ")));
        boxes.push(
            got.fruits
                .iter()
                .map(|d| {
                    let b = &d.bbox;
                    (
                        [b.x0 as f64, b.y0 as f64, b.x1 as f64, b.y1 as f64],
                        colour(d.fruit),
                        true,
                    )
                })
                .collect::<Vec<_>>(),
        );
    }
    let tiles: Vec<crate::figure::Tile<'_>> = thumbs
        .iter()
        .zip(captions)
        .zip(boxes)
        .map(|((image, caption), boxes)| crate::figure::Tile {
            image,
            caption,
            boxes,
        })
        .collect();
    let title = format!(
        "{} bed {bed} {side:?} · truth {} · harsh: ×0.6 exposure, +15 % warm, σ 1.5 px defocus, 9 px motion, half resolution, JPEG 60, γ 1.4, noise 0.03",
        world.config.name,
        want.join(", ")
    );
    crate::figure::contact_sheet(&title, &tiles, 3)
}
