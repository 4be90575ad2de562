//! `fruitcount calibrate` / `fruitcount.calibrate`: a detector calibrated on a user's labelled
//! photos (COCO boxes), written as a parameters file.

use crate::coco::Labels;
use crate::count::ParamsSource;
use crate::error::{Error, Result};
use crate::io::{RgbImage, check_parent_dir, read_rgb, write_text};
use fruitcount_vision::calibrate::{Calibration, LabelBox, LabelledImage, calibrate};
use fruitcount_vision::hsv::HsvRange;
use fruitcount_vision::{Fruit, Params, Rect, RgbView};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// A calibration as asked for.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CalibrateRequest {
    /// The folder of the photos (the labels' `file_name`s are relative to it).
    pub images: PathBuf,
    /// The COCO labels file.
    pub labels: PathBuf,
    /// `CATEGORY=SPECIES` (tomato, pepper, eggplant) or `CATEGORY=ignore`, for categories not
    /// named after a species.
    pub map: Vec<String>,
    /// The parameters to start from (their colour ranges of unlabelled species, morphology,
    /// plane rules and camera are kept).
    pub params: ParamsSource,
    /// Where to write the calibrated parameters (TOML).
    pub out: Option<PathBuf>,
}

/// A validated calibration: the photos read and their labels checked.
#[derive(Debug)]
pub struct CalibrateJob {
    labels: PathBuf,
    files: Vec<String>,
    photos: Vec<RgbImage>,
    boxes: Vec<Vec<LabelBox>>,
    ignore: Vec<Vec<Rect>>,
    base: Params,
    out: Option<PathBuf>,
}

/// What a calibration found.
#[derive(Debug, Clone, Serialize)]
pub struct CalibrateReport {
    /// Per photo: its file and its counts.
    pub photos: Vec<PhotoCounts>,
    /// The learned colour range of each labelled species, with the range it replaced.
    pub learned: Vec<LearnedRange>,
    /// The scene chosen: `bed` or `open`.
    pub scene: &'static str,
    /// Whether the colour constancy is on in the result.
    pub colour_constancy: bool,
    /// Image width of the pixel sizes (open scenes), else 0.
    pub reference_width_px: f64,
    /// Mean absolute count error per photo with the parameters started from.
    pub mean_error_before: f64,
    /// The same with the calibrated parameters.
    pub mean_error: f64,
    /// Trials counted.
    pub trials: usize,
    /// The file written, if any.
    pub out: Option<PathBuf>,
    /// The calibrated parameters.
    pub params: Params,
}

/// One photo's counts.
#[derive(Debug, Clone, Serialize)]
pub struct PhotoCounts {
    /// Its file, as the labels name it.
    pub file: String,
    /// Labelled fruit per species that must be counted.
    pub labelled: BTreeMap<&'static str, usize>,
    /// … and that may be (with the unsure, `iscrowd` boxes).
    pub at_most: BTreeMap<&'static str, usize>,
    /// Counted before calibration.
    pub before: BTreeMap<&'static str, usize>,
    /// Counted with the calibrated parameters.
    pub counted: BTreeMap<&'static str, usize>,
}

/// One species' learned colours.
#[derive(Debug, Clone, Serialize)]
pub struct LearnedRange {
    /// The species.
    pub species: &'static str,
    /// The learned range.
    pub range: HsvRange,
    /// The range started from.
    pub before: HsvRange,
}

impl CalibrateRequest {
    /// Reads the labels and the photos and checks every rule; nothing is written.
    ///
    /// # Errors
    /// [`Error::Io`] for a file that cannot be read; [`Error::Format`] naming the labels file
    /// and the entry for labels that are not COCO, name no photo, name a photo that is not in
    /// the folder or of another size, a box outside its photo, a category that maps to no
    /// species, or a species mapped to that has no box; [`Error::Usage`] for a bad `--map`.
    pub fn validate(&self) -> Result<CalibrateJob> {
        if let Some(out) = &self.out {
            check_parent_dir(out)?;
        }
        let base = self.params.params()?;
        let text =
            std::fs::read_to_string(&self.labels).map_err(|e| Error::read(&self.labels, e))?;
        let bad = |message: String| Error::Format {
            path: self.labels.clone(),
            message,
        };
        let labels = Labels::from_json(&text).map_err(|e| bad(format!("not COCO labels: {e}")))?;
        let species = self.species_of_categories(&labels)?;
        if labels.images.is_empty() {
            return Err(bad("names no image".into()));
        }
        let mut index = BTreeMap::new();
        let (mut files, mut photos) = (Vec::new(), Vec::new());
        for (i, im) in labels.images.iter().enumerate() {
            let path = self.images.join(&im.file_name);
            if !path.is_file() {
                return Err(bad(format!(
                    "image {} (`{}`) is not in {}",
                    im.id,
                    im.file_name,
                    self.images.display()
                )));
            }
            let photo = read_rgb(&path)?;
            let (w, h) = (photo.width as u32, photo.height as u32);
            if (im.width != 0 && im.width != w) || (im.height != 0 && im.height != h) {
                return Err(bad(format!(
                    "image {} (`{}`) is {w}x{h}, not the {}x{} the labels give",
                    im.id, im.file_name, im.width, im.height
                )));
            }
            if index.insert(im.id, i).is_some() {
                return Err(bad(format!("image id {} is given twice", im.id)));
            }
            files.push(im.file_name.clone());
            photos.push(photo);
        }
        let mut boxes = vec![Vec::new(); photos.len()];
        let mut ignore = vec![Vec::new(); photos.len()];
        for (k, a) in labels.annotations.iter().enumerate() {
            let entry = if a.id != 0 {
                format!("annotation {}", a.id)
            } else {
                format!("annotation #{k}")
            };
            let Some(&i) = index.get(&a.image_id) else {
                return Err(bad(format!(
                    "{entry}: image_id {} names no image",
                    a.image_id
                )));
            };
            let Some(CategoryOf { fruit, .. }) = species.get(&a.category_id) else {
                return Err(bad(format!(
                    "{entry}: category_id {} names no category",
                    a.category_id
                )));
            };
            let (w, h) = (photos[i].width as f64, photos[i].height as f64);
            let [x, y, bw, bh] = a.bbox;
            // Half a pixel of slack: tools round box corners to the pixel grid either way.
            let inside = [x, y, bw, bh].iter().all(|v| v.is_finite())
                && bw > 0.0
                && bh > 0.0
                && x >= -0.5
                && y >= -0.5
                && x + bw <= w + 0.5
                && y + bh <= h + 0.5;
            let rect = Rect {
                x0: x.max(0.0).floor() as usize,
                y0: y.max(0.0).floor() as usize,
                x1: ((x + bw).ceil().max(0.0) as usize).min(w as usize),
                y1: ((y + bh).ceil().max(0.0) as usize).min(h as usize),
            };
            if !inside || rect.x0 >= rect.x1 || rect.y0 >= rect.y1 {
                return Err(bad(format!(
                    "{entry} (image `{}`, {w}x{h}): the box [{x}, {y}, {bw}, {bh}] is not inside \
                     the image",
                    files[i]
                )));
            }
            match *fruit {
                Some(fruit) => boxes[i].push(LabelBox {
                    fruit,
                    rect,
                    unsure: a.iscrowd != 0,
                }),
                None => ignore[i].push(rect),
            }
        }
        for (i, b) in boxes.iter().enumerate() {
            if b.is_empty() {
                return Err(bad(format!(
                    "image {} (`{}`) has no box of a species: label its fruit, or leave the image \
                     out (unlabelled, its fruit would be learned as background)",
                    labels.images[i].id, files[i]
                )));
            }
        }
        // A category the user mapped to a species must have a box to learn it from.
        for k in &labels.categories {
            let Some(CategoryOf {
                fruit: Some(fruit),
                mapped: true,
            }) = species.get(&k.id)
            else {
                continue;
            };
            let name = &k.name;
            if !boxes
                .iter()
                .flatten()
                .any(|b| b.fruit == *fruit && !b.unsure)
            {
                return Err(bad(format!(
                    "category `{name}` (--map {name}={fruit}) has no box in any image: its colours \
                     cannot be learned"
                )));
            }
        }
        Ok(CalibrateJob {
            labels: self.labels.clone(),
            files,
            photos,
            boxes,
            ignore,
            base,
            out: self.out.clone(),
        })
    }

    /// Each category's species, by `--map` or by its own name.
    fn species_of_categories(&self, labels: &Labels) -> Result<BTreeMap<u64, CategoryOf>> {
        let mut map: BTreeMap<String, Option<Fruit>> = BTreeMap::new();
        for m in &self.map {
            let Some((name, to)) = m.split_once('=') else {
                return Err(Error::Usage(format!(
                    "--map {m}: expected CATEGORY=SPECIES (tomato, pepper, eggplant or ignore)"
                )));
            };
            let to = match to.trim() {
                t if t.eq_ignore_ascii_case("ignore") => None,
                t => Some(t.parse::<Fruit>().map_err(|_| {
                    Error::Usage(format!(
                        "--map {m}: `{t}` is no species (tomato, pepper, eggplant or ignore)"
                    ))
                })?),
            };
            if !labels.categories.iter().any(|c| c.name == name.trim()) {
                let names: Vec<&str> = labels.categories.iter().map(|c| c.name.as_str()).collect();
                return Err(Error::Usage(format!(
                    "--map {m}: {} has no category `{}` (it has: {})",
                    self.labels.display(),
                    name.trim(),
                    names.join(", ")
                )));
            }
            map.insert(name.trim().to_string(), to);
        }
        let mut out = BTreeMap::new();
        for c in &labels.categories {
            let mapped = map.contains_key(&c.name);
            let fruit = match map.get(&c.name) {
                Some(f) => *f,
                None => Some(c.name.parse::<Fruit>().map_err(|_| Error::Format {
                    path: self.labels.clone(),
                    message: format!(
                        "category `{}` (id {}) maps to no species: give --map {}=tomato, \
                         =pepper, =eggplant or =ignore",
                        c.name, c.id, c.name
                    ),
                })?),
            };
            out.insert(c.id, CategoryOf { fruit, mapped });
        }
        Ok(out)
    }
}

/// What a labels category stands for.
#[derive(Debug, Clone, Copy)]
struct CategoryOf {
    /// Its species (None: ignored).
    fruit: Option<Fruit>,
    /// Whether `--map` named it (else its own name is the species).
    mapped: bool,
}

impl CalibrateJob {
    /// Calibrates, writes the parameters file if asked, and reports.
    ///
    /// # Errors
    /// [`Error::Vision`] from the calibration; [`Error::Io`] if the file cannot be written.
    pub fn run(&self) -> Result<CalibrateReport> {
        let images: Vec<LabelledImage<'_>> = self
            .photos
            .iter()
            .zip(self.boxes.iter().zip(&self.ignore))
            .map(|(p, (b, i))| {
                Ok(LabelledImage {
                    rgb: RgbView::new(p.width, p.height, &p.rgb)?,
                    boxes: b.clone(),
                    ignore: i.clone(),
                })
            })
            .collect::<Result<_>>()?;
        let c = calibrate(&images, &self.base)?;
        let report = self.report(&c);
        if let Some(out) = &self.out {
            write_text(out, &self.toml(&report)?)?;
        }
        Ok(report)
    }

    fn report(&self, c: &Calibration) -> CalibrateReport {
        let named = |n: &[usize; 3]| -> BTreeMap<&'static str, usize> {
            Fruit::ALL
                .iter()
                .map(|f| (f.name(), n[f.index()]))
                .collect()
        };
        CalibrateReport {
            photos: self
                .files
                .iter()
                .zip(&c.images)
                .map(|(file, n)| PhotoCounts {
                    file: file.clone(),
                    labelled: named(&n.labelled),
                    at_most: named(&n.at_most),
                    before: named(&n.before),
                    counted: named(&n.counted),
                })
                .collect(),
            learned: c
                .learned
                .iter()
                .map(|&f| LearnedRange {
                    species: f.name(),
                    range: c.params.range_of(f),
                    before: self.base.range_of(f),
                })
                .collect(),
            scene: c.params.scene.name(),
            colour_constancy: c.params.colour_constancy,
            reference_width_px: c.params.reference_width_px,
            mean_error_before: c.mean_error_before(),
            mean_error: c.mean_error(),
            trials: c.trials,
            out: self.out.clone(),
            params: c.params.clone(),
        }
    }

    fn toml(&self, r: &CalibrateReport) -> Result<String> {
        let body = toml::to_string(&r.params).map_err(Error::internal)?;
        Ok(format!(
            "# Detector parameters written by `fruitcount calibrate` from the {} photos of {}\n\
             # (mean absolute count error on them: {:.2} -> {:.2} fruit per photo). Use it with\n\
             # `fruitcount count --params FILE` or `fruitcount.count_fruits(..., params=\"FILE\")`.\n\n{body}",
            r.photos.len(),
            self.labels.display(),
            r.mean_error_before,
            r.mean_error
        ))
    }
}

impl CalibrateReport {
    /// The report as the command line prints it.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let total: usize = self.photos.iter().flat_map(|p| p.labelled.values()).sum();
        let _ = writeln!(
            out,
            "calibrated on {} photos ({total} labelled fruit) in {} trials",
            self.photos.len(),
            self.trials
        );
        let scene = match self.scene {
            "open" => format!(
                "open (no bed region; sizes relative to a {} px wide image)",
                self.reference_width_px
            ),
            s => format!("{s} (the greenhouse's plant beds)"),
        };
        let _ = writeln!(
            out,
            "  scene: {scene}; colour constancy {}",
            if self.colour_constancy { "on" } else { "off" }
        );
        let show = |r: &HsvRange| {
            format!(
                "H {:>3}..{:<3} S {:>3}..{:<3} V {:>3}..{:<3}",
                r.h_min, r.h_max, r.s_min, r.s_max, r.v_min, r.v_max
            )
        };
        for l in &self.learned {
            let _ = writeln!(
                out,
                "  {:<8} {}  (was {})",
                l.species,
                show(&l.range),
                show(&l.before)
            );
        }
        let kept: Vec<&str> = Fruit::ALL
            .iter()
            .map(|f| f.name())
            .filter(|n| !self.learned.iter().any(|l| l.species == *n))
            .collect();
        if !kept.is_empty() {
            let _ = writeln!(
                out,
                "  {}: no box, its range kept as it was",
                kept.join(", ")
            );
        }
        let counts = |n: &BTreeMap<&'static str, usize>| -> String {
            Fruit::ALL
                .iter()
                .map(|f| n.get(f.name()).copied().unwrap_or(0).to_string())
                .collect::<Vec<_>>()
                .join("/")
        };
        let width = self
            .photos
            .iter()
            .map(|p| p.file.len())
            .max()
            .unwrap_or(4)
            .max(5);
        let _ = writeln!(
            out,
            "  {:<width$}  labelled  before  calibrated   (tomato/pepper/eggplant)",
            "photo"
        );
        for p in &self.photos {
            let _ = writeln!(
                out,
                "  {:<width$}  {:<8}  {:<6}  {}",
                p.file,
                if p.labelled == p.at_most {
                    counts(&p.labelled)
                } else {
                    format!("{}..{}", counts(&p.labelled), counts(&p.at_most))
                },
                counts(&p.before),
                counts(&p.counted)
            );
        }
        let _ = write!(
            out,
            "  mean absolute count error: {:.2} -> {:.2} fruit per photo",
            self.mean_error_before, self.mean_error
        );
        if let Some(path) = &self.out {
            let _ = write!(
                out,
                "\nwrote {} (use it: fruitcount count --params {})",
                path.display(),
                path.display()
            );
        }
        out
    }
}
