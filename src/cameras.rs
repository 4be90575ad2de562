//! Camera profiles by name or file: the three shipped with the project (`data/cameras/`, built
//! into the binary, so a profile name works from any directory) or a user's TOML file.
//!
//! ```
//! use fruitcount::cameras;
//! let d435 = cameras::profile("realsense_d435")?;
//! assert_eq!(d435.intrinsics().width, 848);
//! assert!(cameras::profile("ideal")?.is_ideal());
//! assert!(cameras::profile("no_such_camera").is_err());
//! # Ok::<(), fruitcount::Error>(())
//! ```

use crate::error::{Error, Result};
use fruitcount_sim::CameraProfile;
use std::path::Path;

/// The shipped profiles: name and TOML text.
pub const BUILT_IN: [(&str, &str); 3] = [
    ("ideal", include_str!("../data/cameras/ideal.toml")),
    (
        "realsense_d435",
        include_str!("../data/cameras/realsense_d435.toml"),
    ),
    ("harsh", include_str!("../data/cameras/harsh.toml")),
];

/// A shipped profile by name, or else a profile file.
///
/// # Errors
/// [`Error::Usage`] for a name that is neither (listing the shipped ones) and for a file that
/// is not a valid profile (naming the line and the key); [`Error::Sim`] when the file cannot be
/// read.
pub fn profile(name_or_path: &str) -> Result<CameraProfile> {
    if let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
        return Ok(CameraProfile::from_toml_str(
            text,
            &format!("camera {name}"),
        )?);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        let names: Vec<&str> = BUILT_IN.iter().map(|b| b.0).collect();
        return Err(Error::Usage(format!(
            "camera `{name_or_path}` is neither a shipped profile ({}) nor a file",
            names.join(", ")
        )));
    }
    Ok(CameraProfile::load(path)?)
}

/// A profile from JSON (a Python dict): its fields over the ideal camera's.
///
/// # Errors
/// [`Error::Usage`] naming an unknown key or the first value out of range.
pub fn from_json(value: serde_json::Value) -> Result<CameraProfile> {
    let p: CameraProfile =
        serde_json::from_value(value).map_err(|e| Error::Usage(format!("camera: {e}")))?;
    p.validate()
        .map_err(|(key, message)| Error::Usage(format!("camera: `{key}` {message}")))?;
    Ok(p)
}

/// Where a request's camera comes from (as [`crate::count::ParamsSource`] for the detector).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum CameraSource {
    /// The ideal camera (today's frames).
    #[default]
    Ideal,
    /// A shipped profile's name or a profile file.
    Named(String),
    /// A profile given as a value (Python's dict).
    Given(CameraProfile),
}

impl CameraSource {
    /// The profile.
    ///
    /// # Errors
    /// As [`profile`].
    pub fn profile(&self) -> Result<CameraProfile> {
        match self {
            CameraSource::Ideal => Ok(CameraProfile::default()),
            CameraSource::Named(name) => profile(name),
            CameraSource::Given(p) => Ok(p.clone()),
        }
    }
}

/// The smear of the plant plane over one exposure, in pixels of the detector's reference camera
/// (`reference_focal_px`, 381.362 px), through which the detector still counts every bed
/// exactly: the robustness matrix ([docs/cameras.md](../docs/cameras.md)) counts all 378
/// standard views of the seven scenarios exactly at 9 px of smear (98.9 % at 13.5 px).
pub const EXACT_SMEAR_PX: f64 = 9.0;

/// The share of [`EXACT_SMEAR_PX`] a pass may use. The matrix smears a level, still frame of
/// the plane; a pass adds the fruit in front of the plane (a few per cent nearer, so more
/// smear), the tilt and the tracking error.
pub const PASS_SMEAR_SHARE: f64 = 0.5;

/// The fastest a camera with `profile`'s exposure may pass a view `standoff_m` from the plant
/// plane: the speed at which the plane smears by [`PASS_SMEAR_SHARE`] of [`EXACT_SMEAR_PX`].
/// `None` for an instant exposure (the ideal camera), which no speed smears.
///
/// The smear in the camera's own pixels is `v · t · f / z` for exposure `t`, focal length `f`
/// and depth `z`. The detector's sizes scale with `f` too, so the limit does not depend on the
/// focal length: `v = share · 9 px · z / (381.362 px · t)`.
///
/// ```
/// use fruitcount::cameras::{pass_speed_limit, profile};
/// // A D435's 10 ms exposure at 3 m: 3.5 m/s (4.5 px of smear in the reference's pixels).
/// let d435 = pass_speed_limit(&profile("realsense_d435")?, 3.0).unwrap();
/// assert!((d435 - 3.54).abs() < 0.01);
/// // 50 ms: 0.71 m/s.
/// assert!((pass_speed_limit(&profile("harsh")?, 3.0).unwrap() - 0.708).abs() < 0.001);
/// assert_eq!(pass_speed_limit(&profile("ideal")?, 3.0), None);
/// # Ok::<(), fruitcount::Error>(())
/// ```
pub fn pass_speed_limit(profile: &CameraProfile, standoff_m: f64) -> Option<f64> {
    let t = profile.exposure_time_s;
    let focal = fruitcount_vision::Params::default().reference_focal_px;
    (t > 0.0).then(|| PASS_SMEAR_SHARE * EXACT_SMEAR_PX * standoff_m / (focal * t))
}
