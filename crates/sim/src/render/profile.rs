//! A camera profile: what a real camera does to the image the scene forms, on top of the ideal
//! pinhole render. Read from TOML (`data/cameras/*.toml`); every field has a default, and the
//! defaults are the ideal camera, whose frames are byte-identical to the renderer's own.
//!
//! The effects, in the order a frame is developed ([`super::develop`]):
//! 1. the sensor's geometry (`width`, `height`, `hfov_deg`): the pinhole intrinsics;
//! 2. motion blur: the scene is rendered from sub-frame poses spread over `exposure_time_s`
//!    along the UAV's motion, and the sub-frames are averaged (linear light);
//! 3. exposure (`exposure_gain`) and white balance (`white_balance`, per-channel gains);
//! 4. vignetting: brightness falls off as `1 − vignetting · (r / r_corner)²`;
//! 5. defocus: a Gaussian blur of `defocus_sigma_px`;
//! 6. resolution: the image is formed at `resolution_scale` of the sensor's size (area
//!    average) and scaled back up (bilinear), as a driver upscaling a low-resolution mode;
//! 7. tone curve: `v ↦ v^(1/gamma)`;
//! 8. noise: Gaussian with `σ² = noise_sigma² + shot_noise² · v` on 0..1 colour, then 8 bits;
//! 9. JPEG re-encoding at `jpeg_quality` (1..100; 0 = none), as a `CompressedImage` topic;
//! 10. depth noise: Gaussian with `σ = depth_noise_at_1m_m · z²` (a stereo camera's error grows
//!     with the square of the distance), and no return beyond `depth_max_m`.

use crate::camera::{Camera, Intrinsics};
use crate::error::{Result, SimError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A camera's effects on the image. [`CameraProfile::default`] is the ideal camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraProfile {
    /// A name for reports.
    pub name: String,
    /// Image width in pixels (None: the competition camera's 640).
    pub width: Option<usize>,
    /// Image height in pixels (None: 480).
    pub height: Option<usize>,
    /// Horizontal field of view, degrees (None: 80). Square pixels, principal point at the
    /// centre.
    pub hfov_deg: Option<f64>,
    /// Exposure time, seconds: the frame integrates the scene over this interval, centred on
    /// the capture time (0: an instant).
    pub exposure_time_s: f64,
    /// Most sub-frames rendered for motion blur; fewer are used when the motion smears less
    /// than this many pixels.
    pub motion_samples: usize,
    /// Brightness gain (exposure × sensor gain) on linear light.
    pub exposure_gain: f64,
    /// Per-channel gains (red, green, blue) of the white balance.
    pub white_balance: [f64; 3],
    /// Brightness lost at the image corner (0..1).
    pub vignetting: f64,
    /// Gaussian defocus blur, pixels.
    pub defocus_sigma_px: f64,
    /// Resolution of the formed image relative to the sensor's (0 < s ≤ 1).
    pub resolution_scale: f64,
    /// Tone curve exponent: v ↦ v^(1/gamma).
    pub gamma: f64,
    /// Read noise, standard deviation on 0..1 colour (the renderer's 0.007, Gazebo's).
    pub noise_sigma: f64,
    /// Shot noise: standard deviation at full brightness, growing with √v.
    pub shot_noise: f64,
    /// JPEG quality of a re-encoding (1..=100), 0 for none.
    pub jpeg_quality: u8,
    /// Depth noise at 1 m, metres (standard deviation; grows with z²).
    pub depth_noise_at_1m_m: f64,
    /// Farthest depth return, metres (None: the renderer's 10 m).
    pub depth_max_m: Option<f64>,
}

impl Default for CameraProfile {
    fn default() -> Self {
        Self {
            name: "ideal".into(),
            width: None,
            height: None,
            hfov_deg: None,
            exposure_time_s: 0.0,
            motion_samples: 9,
            exposure_gain: 1.0,
            white_balance: [1.0; 3],
            vignetting: 0.0,
            defocus_sigma_px: 0.0,
            resolution_scale: 1.0,
            gamma: 1.0,
            noise_sigma: 0.007,
            shot_noise: 0.0,
            jpeg_quality: 0,
            depth_noise_at_1m_m: 0.0,
            depth_max_m: None,
        }
    }
}

impl CameraProfile {
    /// Reads and checks a profile file.
    ///
    /// # Errors
    /// [`SimError::Io`] when it cannot be read; [`SimError::Parse`] naming the file, the line
    /// and the key for bad TOML, an unknown key or a value out of range.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and checks a profile; `what` names it in errors.
    ///
    /// # Errors
    /// As [`CameraProfile::load`].
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let p: Self = toml::from_str(text).map_err(|e| SimError::toml(what, text, &e))?;
        p.validate().map_err(|(key, message)| {
            let line = line_of_key(text, key);
            SimError::Parse {
                what: what.to_string(),
                message: match line {
                    Some(l) => format!("line {l}: `{key}` {message}"),
                    None => format!("`{key}` {message}"),
                },
            }
        })?;
        Ok(p)
    }

    /// Checks every field; the first offending key and what is wrong with it.
    ///
    /// # Errors
    /// `(key, message)`.
    pub fn validate(&self) -> std::result::Result<(), (&'static str, String)> {
        fn finite_in(v: f64, lo: f64, hi: f64) -> bool {
            v.is_finite() && v >= lo && v <= hi
        }
        let checks: [(&'static str, bool, &str); 14] = [
            (
                "width",
                self.width.is_none_or(|w| (16..=8192).contains(&w)),
                "must be 16..=8192 pixels",
            ),
            (
                "height",
                self.height.is_none_or(|h| (16..=8192).contains(&h)),
                "must be 16..=8192 pixels",
            ),
            (
                "hfov_deg",
                self.hfov_deg
                    .is_none_or(|f| f.is_finite() && f > 1.0 && f < 170.0),
                "must be between 1 and 170 degrees",
            ),
            (
                "exposure_time_s",
                finite_in(self.exposure_time_s, 0.0, 1.0),
                "must be 0..=1 seconds",
            ),
            (
                "motion_samples",
                (1..=64).contains(&self.motion_samples),
                "must be 1..=64",
            ),
            (
                "exposure_gain",
                finite_in(self.exposure_gain, 0.0, 100.0) && self.exposure_gain > 0.0,
                "must be positive (at most 100)",
            ),
            (
                "white_balance",
                self.white_balance
                    .iter()
                    .all(|&g| g > 0.0 && finite_in(g, 0.0, 100.0)),
                "must be three positive gains (at most 100)",
            ),
            (
                "vignetting",
                finite_in(self.vignetting, 0.0, 1.0),
                "must be 0..=1",
            ),
            (
                "defocus_sigma_px",
                finite_in(self.defocus_sigma_px, 0.0, 50.0),
                "must be 0..=50 pixels",
            ),
            (
                "resolution_scale",
                finite_in(self.resolution_scale, 0.01, 1.0),
                "must be in 0.01..=1",
            ),
            (
                "gamma",
                finite_in(self.gamma, 0.1, 10.0),
                "must be in 0.1..=10",
            ),
            (
                "noise_sigma",
                finite_in(self.noise_sigma, 0.0, 1.0) && finite_in(self.shot_noise, 0.0, 1.0),
                "must be 0..=1 (and so must shot_noise)",
            ),
            (
                "jpeg_quality",
                self.jpeg_quality <= 100,
                "must be 1..=100, or 0 for no re-encoding",
            ),
            (
                "depth_noise_at_1m_m",
                finite_in(self.depth_noise_at_1m_m, 0.0, 1.0)
                    && self.depth_max_m.is_none_or(|d| d.is_finite() && d > 0.0),
                "must be 0..=1 m (and depth_max_m positive)",
            ),
        ];
        for (key, ok, message) in checks {
            if !ok {
                return Err((key, message.to_string()));
            }
        }
        Ok(())
    }

    /// Whether the image effects are the ideal camera's (noise aside): such a frame is the
    /// renderer's own.
    pub fn is_ideal(&self) -> bool {
        self.exposure_time_s == 0.0
            && self.exposure_gain == 1.0
            && self.white_balance == [1.0; 3]
            && self.vignetting == 0.0
            && self.defocus_sigma_px == 0.0
            && self.resolution_scale == 1.0
            && self.gamma == 1.0
            && self.shot_noise == 0.0
            && self.jpeg_quality == 0
            && self.depth_noise_at_1m_m == 0.0
            && self.depth_max_m.is_none()
            && self.width.is_none()
            && self.height.is_none()
            && self.hfov_deg.is_none()
    }

    /// The intrinsics of this sensor (the competition camera where a field is not given).
    pub fn intrinsics(&self) -> Intrinsics {
        let base = Intrinsics::default();
        let width = self.width.unwrap_or(base.width);
        let height = self.height.unwrap_or(base.height);
        let mut k = Intrinsics {
            width,
            height,
            far_m: self.depth_max_m.unwrap_or(base.far_m),
            ..base
        };
        if self.width.is_some() || self.height.is_some() || self.hfov_deg.is_some() {
            let hfov = self.hfov_deg.unwrap_or(80.0).to_radians();
            let f = if self.hfov_deg.is_none() && self.width.is_none() {
                base.fx
            } else {
                width as f64 / 2.0 / (hfov / 2.0).tan()
            };
            k.fx = f;
            k.fy = f;
            k.cx = (width as f64 + 1.0) / 2.0;
            k.cy = (height as f64 + 1.0) / 2.0;
        }
        k
    }

    /// The competition camera mount and propellers with this sensor.
    pub fn camera(&self) -> Camera {
        Camera {
            intrinsics: self.intrinsics(),
            ..Camera::default()
        }
    }
}

/// The 1-based line of the first `key = …` in `text`.
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_default_is_ideal_and_keeps_the_competition_camera() {
        let p = CameraProfile::default();
        assert!(p.is_ideal());
        assert_eq!(p.intrinsics(), Intrinsics::default());
        assert!(CameraProfile::from_toml_str("", "x").unwrap().is_ideal());
    }

    #[test]
    fn bad_values_name_the_line_and_the_key() {
        let e = CameraProfile::from_toml_str("name = \"a\"\nexposure_time_s = -0.01\n", "c.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "c.toml is not valid: line 2: `exposure_time_s` must be 0..=1 seconds"
        );
        let e = CameraProfile::from_toml_str("\nexposure = 2\n", "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml is not valid: line 2, column 1: unknown field `exposure`"));
        let e = CameraProfile::from_toml_str("white_balance = [1, 1]", "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1"), "{e}");
    }

    #[test]
    fn a_field_of_view_gives_the_focal_length() {
        let p = CameraProfile {
            width: Some(848),
            height: Some(480),
            hfov_deg: Some(90.0),
            ..CameraProfile::default()
        };
        let k = p.intrinsics();
        assert!((k.fx - 424.0).abs() < 1e-9 && k.fy == k.fx);
        assert_eq!((k.cx, k.cy), (424.5, 240.5));
    }
}
