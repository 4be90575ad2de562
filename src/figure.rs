//! Figures: drawn as SVG with plotters (no system library needed), rasterised to PNG with
//! resvg (pure Rust; text uses the system's fonts, found once per process; where there are
//! none, the figure is drawn without its text).
//!
//! - [`mission_svg`]: a flown mission from above (x–y) and from the side (y–z) over the
//!   greenhouse: shelf units, trays, posts, pipes, the planned path, the path flown, where
//!   each frame was taken, the start and every collision; beside them the mission's numbers.

use crate::mission::Mission;
use crate::{Error, Result};
use fruitcount_sim::{Greenhouse, ObstacleKind};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::{Arc, OnceLock};

const WOOD: RGBColor = RGBColor(196, 150, 70);
const SHELF: RGBColor = RGBColor(240, 226, 196);
const PIPE: RGBColor = RGBColor(120, 120, 120);
const PLANNED: RGBColor = RGBColor(70, 110, 220);
const FLOWN: RGBColor = RGBColor(230, 90, 20);
const FRAME: RGBColor = RGBColor(30, 150, 60);

fn figure_error(e: impl std::fmt::Display) -> Error {
    Error::Figure(e.to_string())
}

/// The fonts resvg draws text with (loaded once).
fn fonts() -> Arc<resvg::usvg::fontdb::Database> {
    static FONTS: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_system_fonts();
            // plotters asks for "sans-serif": map it to a sans face that exists.
            let preferred = ["DejaVu Sans", "Liberation Sans", "Noto Sans", "FreeSans"];
            let families: Vec<String> = db
                .faces()
                .flat_map(|f| f.families.iter().map(|(n, _)| n.clone()))
                .collect();
            if let Some(name) = preferred
                .iter()
                .find(|p| families.iter().any(|f| f == *p))
                .map(|s| s.to_string())
                .or_else(|| families.iter().find(|f| f.contains("Sans")).cloned())
                .or_else(|| families.first().cloned())
            {
                db.set_sans_serif_family(name);
            }
            Arc::new(db)
        })
        .clone()
}

/// Rasterises an SVG document to PNG pixels (RGBA, width, height).
///
/// # Errors
/// [`Error::Figure`] if the SVG does not parse.
pub fn rasterise(svg: &str) -> Result<(Vec<u8>, u32, u32)> {
    let options = resvg::usvg::Options {
        fontdb: fonts(),
        ..Default::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &options).map_err(figure_error)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| figure_error("the figure has no area"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    Ok((pixmap.take(), size.width(), size.height()))
}

/// Writes an SVG document as a PNG file.
///
/// # Errors
/// [`Error::Figure`] for a bad SVG; [`Error::Io`] if the file cannot be written.
pub fn write_png(path: &Path, svg: &str) -> Result<()> {
    let (rgba, w, h) = rasterise(svg)?;
    // Opaque (white background): premultiplied and straight alpha are the same.
    crate::io::write_atomically(path, |out| {
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(out),
            &rgba,
            w,
            h,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| match e {
            image::ImageError::IoError(io) => Error::write(path, io),
            other => figure_error(other),
        })
    })
}

/// Draws the greenhouse from above: shelf footprints, trays, posts and vertical pipes.
fn draw_greenhouse_top(chart: &mut Chart<'_, '_>, gh: &Greenhouse) -> Result<()> {
    chart
        .draw_series(
            gh.shelf_units
                .iter()
                .map(|u| Rectangle::new([(u.min.x, u.min.y), (u.max.x, u.max.y)], SHELF.filled())),
        )
        .map_err(figure_error)?;
    for o in &gh.obstacles {
        let b = o.shape.aabb();
        let c = b.center();
        match o.kind {
            ObstacleKind::Tray(bed) if bed.indices().2 == 0 => {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(b.min.x, b.min.y), (b.max.x, b.max.y)],
                        WOOD.stroke_width(1),
                    )))
                    .map_err(figure_error)?;
            }
            ObstacleKind::Post => {
                chart
                    .draw_series(std::iter::once(Circle::new((c.x, c.y), 3, WOOD.filled())))
                    .map_err(figure_error)?;
            }
            ObstacleKind::VerticalPipe => {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(b.min.x, b.min.y), (b.max.x, b.max.y)],
                        PIPE.filled(),
                    )))
                    .map_err(figure_error)?;
            }
            _ => {}
        }
    }
    Ok(())
}

/// The mission figure (SVG): from above, from the side, and the numbers.
///
/// # Errors
/// [`Error::Figure`] if plotters fails (it does not on valid data).
pub fn mission_svg(m: &Mission) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1400, 860)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let (left, right) = root.split_horizontally(620);
        let (side, info) = right.split_vertically(440);
        top_view(&left, m)?;
        side_view(&side, m)?;
        info_panel(&info, m)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// How a chart labels its x axis.
#[derive(Clone, Copy)]
enum Ticks<'n> {
    /// plotters' own numbers.
    Auto,
    /// About this many whole numbers.
    Integers(usize),
    /// A name at each whole x from 0 (categories).
    Names(&'n [&'n str]),
}

/// A chart with the project's style on `area`: caption, axis descriptions, light grid.
fn styled_chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    desc: (&str, &str),
    ticks: Ticks<'_>,
) -> Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(38)
        .y_label_area_size(52)
        .build_cartesian_2d(x, y)
        .map_err(figure_error)?;
    let name = |x: &f64| match ticks {
        Ticks::Names(names) => {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() {
                names[k as usize].to_string()
            } else {
                String::new()
            }
        }
        Ticks::Integers(_) => format!("{x:.0}"),
        Ticks::Auto => format!("{x:.1}"),
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(desc.0)
        .y_desc(desc.1)
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(230, 230, 230));
    match ticks {
        Ticks::Auto => {}
        Ticks::Integers(n) => {
            mesh.x_labels(n).x_label_formatter(&name);
        }
        Ticks::Names(names) => {
            mesh.x_labels(names.len() * 2 + 1).x_label_formatter(&name);
        }
    }
    mesh.draw().map_err(figure_error)?;
    Ok(chart)
}

fn top_view(area: &Area<'_>, m: &Mission) -> Result<()> {
    let gh = &m.world.greenhouse;
    let a = gh.arena;
    let mut chart = styled_chart(
        area,
        "from above",
        a.min.x..a.max.x,
        a.min.y..a.max.y,
        ("x (m)", "y (m)"),
        Ticks::Auto,
    )?;
    draw_greenhouse_top(&mut chart, gh)?;
    draw_paths(&mut chart, m, |p| (p[0], p[1]))?;
    Ok(())
}

fn side_view(area: &Area<'_>, m: &Mission) -> Result<()> {
    let gh = &m.world.greenhouse;
    let a = gh.arena;
    let mut chart = styled_chart(
        area,
        "from the side (looking along +x)",
        a.min.y..a.max.y,
        a.min.z..a.max.z,
        ("y (m)", "z (m)"),
        Ticks::Auto,
    )?;
    for o in &gh.obstacles {
        let b = o.shape.aabb();
        let style = match o.kind {
            ObstacleKind::Tray(bed) if bed.indices().0 == 0 => WOOD.mix(0.5).filled(),
            ObstacleKind::HorizontalPipe | ObstacleKind::VerticalPipe => PIPE.mix(0.5).filled(),
            _ => continue,
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.min.y, b.min.z), (b.max.y, b.max.z)],
                style,
            )))
            .map_err(figure_error)?;
    }
    draw_paths(&mut chart, m, |p| (p[1], p[2]))?;
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// The planned path, the flown path, the frames, the start and the collisions, projected by
/// `project`.
fn draw_paths<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    m: &Mission,
    project: impl Fn([f64; 3]) -> (f64, f64) + Copy,
) -> Result<()> {
    chart
        .draw_series(LineSeries::new(
            m.plan.samples.iter().map(|s| project(s.position)),
            PLANNED.stroke_width(2),
        ))
        .map_err(figure_error)?
        .label("planned")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PLANNED.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            m.flight.trace.iter().map(|r| {
                let p = r.state.position;
                project([p.x, p.y, p.z])
            }),
            FLOWN.stroke_width(1),
        ))
        .map_err(figure_error)?
        .label("flown")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], FLOWN.stroke_width(2)));
    chart
        .draw_series(m.frames.iter().map(|f| {
            let p = f.truth.position;
            TriangleMarker::new(project([p.x, p.y, p.z]), 6, FRAME.filled())
        }))
        .map_err(figure_error)?
        .label("frame taken")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, FRAME.filled()));
    let s = m.plan.samples.first().map_or([0.0; 3], |s| s.position);
    chart
        .draw_series(std::iter::once(Circle::new(project(s), 6, BLACK.filled())))
        .map_err(figure_error)?
        .label("start")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.filled()));
    let collisions = &m.flight.verdict.collisions;
    if !collisions.is_empty() {
        chart
            .draw_series(collisions.iter().map(|c| {
                let p = c.position;
                Cross::new(project([p.x, p.y, p.z]), 9, RED.stroke_width(3))
            }))
            .map_err(figure_error)?
            .label("collision")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, RED.stroke_width(3)));
    }
    draw_legend(chart, SeriesLabelPosition::UpperRight)
}

fn info_panel(area: &Area<'_>, m: &Mission) -> Result<()> {
    let r = &m.report;
    let beds: Vec<String> = r.beds.iter().map(u8::to_string).collect();
    let wrong: Vec<String> = r
        .per_bed
        .iter()
        .filter(|b| b.count != b.truth)
        .map(|b| format!("bed {}: {} of {}", b.bed, b.count, b.truth))
        .collect();
    let mut lines = vec![
        format!("{} {}   ({})", r.plant, beds.join(" "), r.world),
        format!(
            "counted {} of {}{}",
            r.count,
            r.truth,
            if wrong.is_empty() {
                " — every bed exact".to_string()
            } else {
                format!(" — wrong: {}", wrong.join(", "))
            }
        ),
        format!(
            "time {:.1} s (planned {:.1} s), distance {:.1} m (planned {:.1} m)",
            r.time_s, r.flight.planned_duration_s, r.distance_m, r.flight.planned_length_m
        ),
        format!(
            "tracking error max {:.2} m, rms {:.2} m; tilt max {:.1}°",
            r.flight.max_tracking_error_m, r.flight.rms_tracking_error_m, r.flight.max_tilt_deg
        ),
        format!("collisions: {}", r.collisions),
    ];
    if let Some(v) = &r.void {
        lines.push(format!("VOID: {v}"));
    }
    if let Some(f) = &r.faults {
        let recaptures = m.frames.iter().filter(|f| f.attempt > 0).count();
        lines.push(format!(
            "faults: {} injected, {} noticed; frames taken again: {recaptures}",
            f.injected.len(),
            f.noticed.len()
        ));
    }
    if !r.complete {
        let beds: Vec<String> = r.incomplete_beds.iter().map(u8::to_string).collect();
        lines.push(format!(
            "INCOMPLETE: bed {} not counted from both sides",
            beds.join(", ")
        ));
    }
    let p = &r.points;
    lines.push(format!(
        "score {:.2} = fruit {:.2} + time {:.2} + distance {:.2} − collisions {:.2}",
        p.total, p.fruit, p.time, p.distance, p.collision
    ));
    for (i, line) in lines.iter().enumerate() {
        let color =
            if line.starts_with("VOID") || (line.starts_with("collisions") && r.collisions > 0) {
                RED
            } else {
                BLACK
            };
        area.draw(&Text::new(
            line.clone(),
            (30, 40 + 36 * i as i32),
            ("sans-serif", 19).into_font().color(&color),
        ))
        .map_err(figure_error)?;
    }
    Ok(())
}

/// A bar chart (SVG) of `bars` (x, height) with unit-wide bars centred on x.
fn bar_chart(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    x_range: (f64, f64),
    bars: &[(f64, f64)],
    x_labels: Option<&[&str]>,
    color: RGBColor,
) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 460)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let top = bars.iter().map(|b| b.1).fold(0.0, f64::max).max(1.0) * 1.12;
        let ticks = x_labels.map_or(Ticks::Integers(14), Ticks::Names);
        let mut chart = styled_chart(
            &root,
            title,
            x_range.0..x_range.1,
            0.0..top,
            (x_desc, y_desc),
            ticks,
        )?;
        chart
            .draw_series(
                bars.iter()
                    .map(|&(x, h)| Rectangle::new([(x - 0.4, 0.0), (x + 0.4, h)], color.filled())),
            )
            .map_err(figure_error)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// The evaluation's figures as (file name, SVG): the bed, mission-length and species
/// distributions (the paper's Figure 4), the score distribution, and each score term against
/// the number of beds.
///
/// # Errors
/// [`Error::Figure`] if plotters fails; [`Error::Usage`] for no records.
pub fn eval_figures(records: &[crate::eval::Outcome]) -> Result<Vec<(&'static str, String)>> {
    if records.is_empty() {
        return Err(Error::Usage("no missions to draw".into()));
    }
    let mut out = schedule_charts(records)?;
    out.push(("scores.png", score_histogram(records)?));
    out.push(("terms_vs_beds.png", terms_against_beds(records)?));
    if records.iter().any(|r| r.bound.is_some()) {
        out.push(("achieved_vs_bound.png", achieved_against_bound(records)?));
    }
    Ok(out)
}

/// Each mission's total against the best it could score through its plan's views
/// ([`crate::bound`]), with the line of equality and the line 10 % below it.
fn achieved_against_bound(records: &[crate::eval::Outcome]) -> Result<String> {
    let points: Vec<(f64, f64, usize)> = records
        .iter()
        .filter_map(|r| {
            r.bound
                .map(|b| (b.views.best, r.points.total, r.beds.len()))
        })
        .collect();
    let n = points.len();
    let hi = points
        .iter()
        .map(|p| p.0.max(p.1))
        .fold(0.0f64, f64::max)
        .max(1.0)
        * 1.05;
    let lo = points.iter().map(|p| p.1).fold(0.0f64, f64::min).min(0.0);
    let (mb, ma) = points.iter().fold((0.0, 0.0), |(x, y), p| {
        (x + p.0 / n as f64, y + p.1 / n as f64)
    });
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let mut chart = styled_chart(
            &root,
            &format!("achieved against the best possible through the views ({n} missions)"),
            lo..hi,
            lo..hi,
            (
                "best possible score through the plan's views",
                "achieved score",
            ),
            Ticks::Auto,
        )?;
        chart
            .draw_series(LineSeries::new(
                vec![(lo, lo), (hi, hi)],
                BLACK.stroke_width(1),
            ))
            .map_err(figure_error)?
            .label("achieved = best possible")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
        chart
            .draw_series(LineSeries::new(
                vec![(lo, 0.9 * lo), (hi, 0.9 * hi)],
                RGBColor(150, 150, 150).stroke_width(1),
            ))
            .map_err(figure_error)?
            .label("10 % below it")
            .legend(|(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    RGBColor(150, 150, 150).stroke_width(1),
                )
            });
        chart
            .draw_series(points.iter().map(|&(b, a, beds)| {
                // Darker for longer missions.
                let shade = 0.25 + 0.6 * (beds.min(27) as f64 / 27.0);
                Circle::new((b, a), 3, PLANNED.mix(shade).filled())
            }))
            .map_err(figure_error)?
            .label("a mission (darker: more beds)")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, PLANNED.filled()));
        chart
            .draw_series(std::iter::once(Cross::new(
                (mb, ma),
                8,
                RED.stroke_width(3),
            )))
            .map_err(figure_error)?
            .label(format!(
                "the means: {ma:.2} of {mb:.2} ({:.0} %)",
                100.0 * ma / mb
            ))
            .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(3)));
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// What the scheduler drew: how often each bed, each number of beds and each species occur.
fn schedule_charts(records: &[crate::eval::Outcome]) -> Result<Vec<(&'static str, String)>> {
    let n = records.len();
    let mut beds = [0usize; 27];
    let mut lengths = [0usize; 28];
    let mut species = [0usize; 3];
    for r in records {
        for &b in &r.beds {
            if (1..=27).contains(&b) {
                beds[usize::from(b) - 1] += 1;
            }
        }
        lengths[r.beds.len().min(27)] += 1;
        if let Some(k) = ["Tomato", "Pepper", "Eggplant"]
            .iter()
            .position(|s| *s == r.plant)
        {
            species[k] += 1;
        }
    }
    let mut out = Vec::new();
    let bars: Vec<(f64, f64)> = (0..27).map(|k| ((k + 1) as f64, beds[k] as f64)).collect();
    out.push((
        "beds.png",
        bar_chart(
            &format!("how often each bed is in a mission ({n} missions)"),
            "bed",
            "missions",
            (0.3, 27.7),
            &bars,
            None,
            PLANNED,
        )?,
    ));
    let bars: Vec<(f64, f64)> = (1..=27).map(|k| (k as f64, lengths[k] as f64)).collect();
    out.push((
        "lengths.png",
        bar_chart(
            &format!("beds per mission ({n} missions)"),
            "number of beds",
            "missions",
            (0.3, 27.7),
            &bars,
            None,
            FRAME,
        )?,
    ));
    let bars: Vec<(f64, f64)> = (0..3).map(|k| (k as f64, species[k] as f64)).collect();
    out.push((
        "species.png",
        bar_chart(
            &format!("species per mission ({n} missions)"),
            "species",
            "missions",
            (-0.6, 2.6),
            &bars,
            Some(&["tomato", "pepper", "eggplant"]),
            FLOWN,
        )?,
    ));
    Ok(out)
}

/// The total score per mission in 5-point bins, with the mean.
fn score_histogram(records: &[crate::eval::Outcome]) -> Result<String> {
    let n = records.len();
    let totals: Vec<f64> = records.iter().map(|r| r.points.total).collect();
    let lo = (totals.iter().copied().fold(f64::INFINITY, f64::min) / 5.0).floor() * 5.0;
    let hi = (totals.iter().copied().fold(f64::NEG_INFINITY, f64::max) / 5.0).floor() * 5.0 + 5.0;
    let bins = (((hi - lo) / 5.0).round() as usize).max(1);
    let mut counts = vec![0usize; bins];
    for t in &totals {
        let k = (((t - lo) / 5.0).floor() as usize).min(bins - 1);
        counts[k] += 1;
    }
    let mean = totals.iter().sum::<f64>() / n as f64;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 460)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let top = counts.iter().copied().max().unwrap_or(1) as f64 * 1.12;
        let mut chart = styled_chart(
            &root,
            &format!("total score per mission ({n} missions, mean {mean:.2})"),
            lo..hi,
            0.0..top,
            ("score p", "missions"),
            Ticks::Auto,
        )?;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                let x = lo + 5.0 * k as f64;
                Rectangle::new([(x + 0.3, 0.0), (x + 4.7, c as f64)], PLANNED.filled())
            }))
            .map_err(figure_error)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(mean, 0.0), (mean, top)],
                BLACK.stroke_width(2),
            )))
            .map_err(figure_error)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// Each term against the number of beds: every mission as a dot, the mean per length as a
/// line.
fn terms_against_beds(records: &[crate::eval::Outcome]) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        type Term = fn(&crate::eval::Outcome) -> f64;
        let terms: [(&str, RGBColor, Term); 5] = [
            ("p_f (fruit)", FRAME, |r| r.points.fruit),
            ("p_t (time)", PLANNED, |r| r.points.time),
            ("p_d (distance)", FLOWN, |r| r.points.distance),
            ("p_c (collisions)", RED, |r| r.points.collision),
            ("p (total)", BLACK, |r| r.points.total),
        ];
        let all = records
            .iter()
            .flat_map(|r| terms.iter().map(move |t| (t.2)(r)));
        let (y0, y1) = all.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let mut chart = styled_chart(
            &root,
            "score terms against the number of beds",
            0.0..28.0,
            (y0 - 5.0)..(y1 + 10.0),
            ("number of beds", "points"),
            Ticks::Auto,
        )?;
        for (name, color, f) in terms {
            chart
                .draw_series(
                    records.iter().map(|r| {
                        Circle::new((r.beds.len() as f64, f(r)), 2, color.mix(0.35).filled())
                    }),
                )
                .map_err(figure_error)?;
            let means: Vec<(f64, f64)> = (1..=27)
                .filter_map(|k| {
                    let v: Vec<f64> = records
                        .iter()
                        .filter(|r| r.beds.len() == k)
                        .map(f)
                        .collect();
                    (!v.is_empty()).then(|| (k as f64, v.iter().sum::<f64>() / v.len() as f64))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(means, color.stroke_width(2)))
                .map_err(figure_error)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// Writes the evaluation's figures into `dir` (created if needed); their paths.
///
/// # Errors
/// [`Error::Io`] if the folder cannot be made or written.
pub fn write_eval_figures(
    dir: &Path,
    records: &[crate::eval::Outcome],
) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))?;
    let mut paths = Vec::new();
    for (name, svg) in eval_figures(records)? {
        let path = dir.join(name);
        write_png(&path, &svg)?;
        paths.push(path);
    }
    Ok(paths)
}

/// A colour image, packed RGB.
#[derive(Debug, Clone, PartialEq)]
pub struct Thumbnail {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width × height × 3` bytes.
    pub rgb: Vec<u8>,
    /// The factor from the original image's pixels to this one's (0.5: half size).
    pub scale: f64,
}

impl Thumbnail {
    /// Shrinks `rgb` by an integer factor `k` (box filter over k×k blocks).
    pub fn shrink(width: usize, height: usize, rgb: &[u8], k: usize) -> Self {
        let k = k.max(1);
        let (w, h) = ((width / k).max(1), (height / k).max(1));
        let mut out = vec![0u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    let mut sum = 0u32;
                    let mut n = 0u32;
                    for dy in 0..k {
                        for dx in 0..k {
                            let (sx, sy) = (x * k + dx, y * k + dy);
                            if sx < width && sy < height {
                                sum += u32::from(rgb[(sy * width + sx) * 3 + c]);
                                n += 1;
                            }
                        }
                    }
                    out[(y * w + x) * 3 + c] = (sum / n.max(1)) as u8;
                }
            }
        }
        Self {
            width: w,
            height: h,
            rgb: out,
            scale: 1.0 / k as f64,
        }
    }
}

/// One tile of a contact sheet: an image, its caption and boxes drawn on it.
#[derive(Debug, Clone)]
pub struct Tile<'a> {
    /// The image.
    pub image: &'a Thumbnail,
    /// One line above it.
    pub caption: String,
    /// Boxes in the original image's pixels `[x0, y0, x1, y1]`, with a CSS colour and whether
    /// the line is solid (else dashed).
    pub boxes: Vec<([f64; 4], &'static str, bool)>,
}

/// A contact sheet: tiles in rows of `columns` under a title, boxes and text drawn by resvg
/// over the pixels. Returns RGBA pixels, width, height.
///
/// # Errors
/// [`Error::Figure`] for an empty sheet.
pub fn contact_sheet(
    title: &str,
    tiles: &[Tile<'_>],
    columns: usize,
) -> Result<(Vec<u8>, u32, u32)> {
    use std::fmt::Write;
    let columns = columns.clamp(1, tiles.len().max(1));
    let (tw, th) = tiles.iter().fold((1, 1), |(w, h), t| {
        (w.max(t.image.width), h.max(t.image.height))
    });
    let (margin, caption, head) = (8usize, 20usize, 34usize);
    let rows = tiles.len().div_ceil(columns);
    let width = margin + columns * (tw + margin);
    let height = head + rows * (caption + th + margin) + margin;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(width as u32, height as u32)
        .ok_or_else(|| figure_error("the sheet has no area"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    let mut svg = String::new();
    let _ = write!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}"><text x="{margin}" y="24" font-family="sans-serif" font-size="17" fill="#222">{}</text>"##,
        xml_escape(title)
    );
    let data = pixmap.data_mut();
    for (i, t) in tiles.iter().enumerate() {
        let (x0, y0) = (
            margin + (i % columns) * (tw + margin),
            head + (i / columns) * (caption + th + margin) + caption,
        );
        for y in 0..t.image.height {
            for x in 0..t.image.width {
                let s = (y * t.image.width + x) * 3;
                let d = ((y0 + y) * width + x0 + x) * 4;
                data[d..d + 3].copy_from_slice(&t.image.rgb[s..s + 3]);
                data[d + 3] = 255;
            }
        }
        let _ = write!(
            svg,
            r##"<text x="{x0}" y="{}" font-family="sans-serif" font-size="13" fill="#222">{}</text>"##,
            y0 - 5,
            xml_escape(&t.caption)
        );
        let k = t.image.scale;
        for (b, colour, solid) in &t.boxes {
            let dash = if *solid {
                ""
            } else {
                r#" stroke-dasharray="3 2""#
            };
            let _ = write!(
                svg,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="{colour}" stroke-width="1.6"{dash}/>"#,
                x0 as f64 + b[0] * k - 1.0,
                y0 as f64 + b[1] * k - 1.0,
                (b[2] - b[0]) * k + 2.0,
                (b[3] - b[1]) * k + 2.0,
            );
        }
    }
    svg.push_str("</svg>");
    let options = resvg::usvg::Options {
        fontdb: fonts(),
        ..Default::default()
    };
    let tree = resvg::usvg::Tree::from_str(&svg, &options).map_err(figure_error)?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    Ok((pixmap.take(), width as u32, height as u32))
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Writes RGBA pixels as a PNG file.
///
/// # Errors
/// [`Error::Io`] if the file cannot be written.
pub fn write_rgba_png(path: &Path, rgba: &[u8], width: u32, height: u32) -> Result<()> {
    image::save_buffer(path, rgba, width, height, image::ColorType::Rgba8).map_err(|e| match e {
        image::ImageError::IoError(io) => Error::write(path, io),
        other => figure_error(other),
    })
}

/// The legend of a chart's labelled series, in the project's style.
fn draw_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, position: SeriesLabelPosition) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(figure_error)
}

/// One line of a sweep figure: its label and its points (setting value, mean, 95 % half-width).
pub type SweepSeries = (String, Vec<(f64, f64, f64)>);

/// A sweep's figure (SVG): the mean total score against one setting, with its 95 % interval as
/// error bars, one line per combination of the other settings.
///
/// # Errors
/// [`Error::Usage`] without points; [`Error::Figure`] if plotters fails.
pub fn sweep_chart(title: &str, x_label: &str, series: &[SweepSeries]) -> Result<String> {
    let all: Vec<(f64, f64, f64)> = series.iter().flat_map(|s| s.1.iter().copied()).collect();
    if all.is_empty() {
        return Err(Error::Usage("no points to draw".into()));
    }
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let (x0, x1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, y1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1 - finite(p.2)), b.max(p.1 + finite(p.2)))
        });
    let pad_x = ((x1 - x0) * 0.08).max(0.05);
    let pad_y = ((y1 - y0) * 0.15).max(1.0);
    let colours = [PLANNED, FLOWN, FRAME, RED, BLACK, RGBColor(150, 60, 200)];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (820, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let mut chart = styled_chart(
            &root,
            title,
            (x0 - pad_x)..(x1 + pad_x),
            (y0 - pad_y)..(y1 + pad_y),
            (x_label, "mean total score p"),
            Ticks::Auto,
        )?;
        for (k, (label, points)) in series.iter().enumerate() {
            let colour = colours[k % colours.len()];
            chart
                .draw_series(points.iter().filter(|p| p.2.is_finite()).map(|&(x, m, h)| {
                    ErrorBar::new_vertical(x, m - h, m, m + h, colour.stroke_width(2), 10)
                }))
                .map_err(figure_error)?;
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p.0, p.1)),
                    colour.stroke_width(2),
                ))
                .map_err(figure_error)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}
