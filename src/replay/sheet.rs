//! The contact sheet: thumbnails of (at most about 48, evenly spread) frames with their
//! detections boxed.

use super::report::ReplayReport;
use crate::{Error, Result};
use fruitcount_vision::Fruit;
use std::path::Path;

/// The replay as a contact sheet (RGBA, width, height): every kept thumbnail with its
/// detections boxed (solid: in the bed the frame looks at, or every box without odometry;
/// dashed: not located, or outside that bed), a caption per frame and the count as title.
///
/// # Errors
/// [`Error::Usage`] without thumbnails; [`Error::Figure`].
pub fn contact_sheet(r: &ReplayReport) -> Result<(Vec<u8>, u32, u32)> {
    if r.thumbnails.is_empty() {
        return Err(Error::Usage(
            "no frames to draw (replay with thumbnails on, and at least one frame)".into(),
        ));
    }
    let colour = |f: Fruit| match f {
        Fruit::Tomato => "#ff2a2a",
        Fruit::Pepper => "#ffd400",
        Fruit::Eggplant => "#c040ff",
    };
    let tiles: Vec<crate::figure::Tile<'_>> = r
        .thumbnails
        .iter()
        .map(|(i, t)| {
            let f = &r.frames[*i];
            let n: usize = f.counts.values().sum();
            let place = match (f.bed, f.side) {
                (Some(b), Some(s)) => format!(" · bed {b} {s} · {} in bed", f.in_bed),
                _ => String::new(),
            };
            crate::figure::Tile {
                image: t,
                caption: format!("#{i} · {:.2} s · {n} found{place}", f.t_s),
                boxes: f
                    .detections
                    .iter()
                    .zip(&f.detection_in_bed)
                    .map(|(d, &inside)| {
                        let b = &d.bbox;
                        (
                            [b.x0 as f64, b.y0 as f64, b.x1 as f64, b.y1 as f64],
                            colour(d.fruit),
                            inside || r.count.is_none(),
                        )
                    })
                    .collect(),
            }
        })
        .collect();
    let shown = if tiles.len() < r.frames.len() {
        format!(", {} of {} frames shown", tiles.len(), r.frames.len())
    } else {
        String::new()
    };
    let count = match r.count {
        Some(c) => {
            let beds: Vec<String> = r
                .per_bed
                .iter()
                .map(|b| format!("bed {}: {}", b.bed, b.count))
                .collect();
            format!("count {c} ({})", beds.join(", "))
        }
        None => "no odometry: per-frame counts".into(),
    };
    let name = Path::new(&r.file)
        .file_name()
        .map_or(r.file.clone(), |n| n.to_string_lossy().into_owned());
    let mission = r
        .mission
        .as_ref()
        .map_or(String::new(), |m| format!(" · {m}"));
    let title = format!(
        "{name}{mission} · {} · {count}{shown}",
        r.species.join(", ")
    );
    crate::figure::contact_sheet(&title, &tiles, 3)
}

/// Writes [`contact_sheet`] as a PNG file (nothing when no frame was counted).
///
/// # Errors
/// As [`contact_sheet`]; [`Error::Io`] when the file cannot be written.
pub fn write_sheet(r: &ReplayReport, path: &Path) -> Result<()> {
    if r.frames.is_empty() {
        return Ok(());
    }
    let (rgba, w, h) = contact_sheet(r)?;
    crate::figure::write_rgba_png(path, &rgba, w, h)
}
