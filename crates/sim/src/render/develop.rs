//! A frame through a [`CameraProfile`]: sub-frames along the UAV's motion for the exposure,
//! then the sensor's effects in the order the profile's documentation gives.
//!
//! Everything is a pure function of the world, the pose, the motion, the options and the
//! profile: the noise comes from the renderer's fixed table indexed by a hash of (seed, pixel),
//! so a frame is the same whatever the thread count.

use super::{Frame, RenderOptions, Renderer, mix, normal_table, quantise};
use crate::camera::UavPose;
use crate::render::profile::CameraProfile;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rayon::prelude::*;

/// How the UAV moves while the shutter is open: the velocity of its body centre (world frame)
/// and its angular velocity (body frame), held over the exposure (a constant twist: over the
/// few milliseconds of an exposure the simulated trajectory is this to first order).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Linear velocity, world frame, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, body frame, rad/s.
    pub angular_velocity_body: Vector3<f64>,
}

/// Salt of the depth noise's hash, so that it is independent of the colour noise.
const DEPTH_SALT: u64 = 0xd3b7_1c0f_5a4e_9b21;

impl Renderer {
    /// The frame a camera with `profile` takes from `pose` while moving with `motion`.
    ///
    /// The renderer must have been built for `profile.camera()` (its intrinsics). An ideal
    /// profile gives exactly [`Renderer::render`]'s frame (with the profile's noise level;
    /// `options.noise_sigma` 0 turns the noise off).
    pub fn capture(
        &self,
        pose: &UavPose,
        motion: &Motion,
        options: &RenderOptions,
        profile: &CameraProfile,
    ) -> Frame {
        // A noise level of 0 in `options` turns the noise off; otherwise the profile's is used.
        let options = RenderOptions {
            noise_sigma: if options.noise_sigma > 0.0 {
                profile.noise_sigma as f32
            } else {
                0.0
            },
            ..*options
        };
        if profile.is_ideal() {
            return self.render(pose, &options);
        }
        let poses = self.sub_frame_poses(pose, motion, profile);
        self.develop(&poses, &options, profile)
    }

    /// The optical frames of the sub-frames of one exposure: an odd number, the middle one at
    /// the capture time, spaced evenly over the exposure (midpoint rule).
    pub fn sub_frame_poses(
        &self,
        pose: &UavPose,
        motion: &Motion,
        profile: &CameraProfile,
    ) -> Vec<Isometry3<f64>> {
        let body = pose.world_from_body();
        let e = profile.exposure_time_s;
        let n = sub_frames(motion, e, self.camera.intrinsics.fx, profile.motion_samples);
        let body_from_camera = self.camera.body_from_camera();
        (0..n)
            .map(|k| {
                let tau = e * ((k as f64 + 0.5) / n as f64 - 0.5);
                let mut b = body;
                b.translation.vector += motion.velocity * tau;
                b.rotation *= UnitQuaternion::from_scaled_axis(motion.angular_velocity_body * tau);
                b * body_from_camera
            })
            .collect()
    }

    /// Renders the sub-frames at `poses` (optical frames; an odd number, depth and ids from the
    /// middle one) and develops them through `profile`.
    pub fn develop(
        &self,
        poses: &[Isometry3<f64>],
        options: &RenderOptions,
        profile: &CameraProfile,
    ) -> Frame {
        self.exposure(poses, options.propellers)
            .develop(options, profile)
    }

    /// The light gathered over the sub-frames at `poses` (an odd number; depth and ids from the
    /// middle one), before the sensor: develop it with [`Exposure::develop`] (several
    /// profiles may develop one exposure).
    pub fn exposure(&self, poses: &[Isometry3<f64>], propellers: bool) -> Exposure {
        let k = self.camera.intrinsics;
        let (w, h) = (k.width, k.height);
        let mid = poses.len() / 2;
        let mut light = vec![0f32; w * h * 3];
        let mut t_mid = Vec::new();
        let mut ids = Vec::new();
        for (i, p) in poses.iter().enumerate() {
            let (rgb, t, id) = self.linear(p, propellers);
            if poses.len() == 1 {
                light = rgb;
            } else {
                light.par_iter_mut().zip(&rgb).for_each(|(a, b)| *a += b);
            }
            if i == mid {
                t_mid = t;
                ids = id;
            }
        }
        if poses.len() > 1 {
            let inv = 1.0 / poses.len() as f32;
            light.par_iter_mut().for_each(|v| *v *= inv);
        }
        Exposure {
            width: w,
            height: h,
            light,
            optical_depth: t_mid,
            ids,
            world_from_camera: poses[mid],
            near_m: k.near_m,
            far_m: k.far_m,
        }
    }
}

/// The light of one exposure on the sensor (linear 0..1 RGB, averaged over its sub-frames), with
/// the depth and ids of its middle sub-frame.
#[derive(Debug, Clone)]
pub struct Exposure {
    width: usize,
    height: usize,
    light: Vec<f32>,
    optical_depth: Vec<f32>,
    ids: Vec<u32>,
    world_from_camera: Isometry3<f64>,
    near_m: f64,
    far_m: f64,
}

impl Exposure {
    /// The frame `profile`'s sensor makes of this light (its geometry fields are not used: the
    /// exposure was rendered for one).
    pub fn develop(&self, options: &RenderOptions, profile: &CameraProfile) -> Frame {
        let (w, h) = (self.width, self.height);
        let mut light = self.light.clone();
        expose(&mut light, w, h, profile);
        if profile.defocus_sigma_px > 0.0 {
            gaussian_blur(&mut light, w, h, profile.defocus_sigma_px as f32);
        }
        if profile.resolution_scale < 1.0 {
            light = rescale(&light, w, h, profile.resolution_scale as f32);
        }
        let mut rgb = finish(&light, w, h, options, profile);
        if profile.jpeg_quality > 0 {
            rgb = jpeg_round_trip(&rgb, w, h, profile.jpeg_quality).unwrap_or(rgb);
        }
        let far = profile.depth_max_m.unwrap_or(self.far_m);
        let depth = depth_of(
            &self.optical_depth,
            w,
            options.seed,
            profile,
            self.near_m,
            far,
        );
        Frame {
            width: w,
            height: h,
            rgb,
            depth,
            ids: self.ids.clone(),
            world_from_camera: self.world_from_camera,
        }
    }
}

/// Sub-frames for an exposure of `e` s: about one per pixel of smear (the motion's image speed
/// bounded with the scene at 1 m), odd, at most `most` (rounded down to odd).
fn sub_frames(motion: &Motion, e: f64, f: f64, most: usize) -> usize {
    if e <= 0.0 {
        return 1;
    }
    let smear_px = e * f * (motion.velocity.norm() / 1.0 + motion.angular_velocity_body.norm());
    let most = if most.is_multiple_of(2) {
        most - 1
    } else {
        most
    }
    .max(1);
    let n = (smear_px.ceil() as usize + 1).min(most);
    if n.is_multiple_of(2) { n + 1 } else { n }.min(most)
}

/// Exposure, white balance and vignetting, in place on linear light.
fn expose(light: &mut [f32], w: usize, h: usize, p: &CameraProfile) {
    let gains = p.white_balance.map(|g| (g * p.exposure_gain) as f32);
    let (cx, cy) = ((w as f32 - 1.0) / 2.0, (h as f32 - 1.0) / 2.0);
    let inv_corner = 1.0 / (cx * cx + cy * cy).max(1e-6);
    let vig = p.vignetting as f32;
    light
        .par_chunks_mut(w * 3)
        .enumerate()
        .for_each(|(v, row)| {
            let dy = v as f32 - cy;
            for (u, px) in row.chunks_exact_mut(3).enumerate() {
                let dx = u as f32 - cx;
                let fall = 1.0 - vig * (dx * dx + dy * dy) * inv_corner;
                for (c, x) in px.iter_mut().enumerate() {
                    *x *= gains[c] * fall;
                }
            }
        });
}

/// A separable Gaussian blur of interleaved RGB, edges clamped.
fn gaussian_blur(light: &mut [f32], w: usize, h: usize, sigma: f32) {
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= sum);
    let mut tmp = vec![0f32; light.len()];
    // Rows.
    tmp.par_chunks_mut(w * 3)
        .zip(light.par_chunks(w * 3))
        .for_each(|(out, row)| {
            for u in 0..w {
                let mut acc = [0f32; 3];
                for (j, &kj) in k.iter().enumerate() {
                    let x = (u as isize + j as isize - r).clamp(0, w as isize - 1) as usize;
                    for c in 0..3 {
                        acc[c] += kj * row[x * 3 + c];
                    }
                }
                out[u * 3..u * 3 + 3].copy_from_slice(&acc);
            }
        });
    // Columns.
    light
        .par_chunks_mut(w * 3)
        .enumerate()
        .for_each(|(v, out)| {
            out.fill(0.0);
            for (j, &kj) in k.iter().enumerate() {
                let y = (v as isize + j as isize - r).clamp(0, h as isize - 1) as usize;
                let src = &tmp[y * w * 3..(y + 1) * w * 3];
                for (o, s) in out.iter_mut().zip(src) {
                    *o += kj * s;
                }
            }
        });
}

/// The image formed at `scale` of the size (area average), scaled back up (bilinear).
fn rescale(light: &[f32], w: usize, h: usize, scale: f32) -> Vec<f32> {
    let (lw, lh) = (
        ((w as f32 * scale).round() as usize).max(1),
        ((h as f32 * scale).round() as usize).max(1),
    );
    let (sx, sy) = (w as f64 / lw as f64, h as f64 / lh as f64);
    // Area average: each low-resolution pixel averages the sensor pixels whose centres fall in
    // its footprint.
    let mut low = vec![0f32; lw * lh * 3];
    low.par_chunks_mut(lw * 3).enumerate().for_each(|(j, row)| {
        let (y0, y1) = (
            (j as f64 * sy).round() as usize,
            (((j + 1) as f64 * sy).round() as usize).clamp(1, h),
        );
        for i in 0..lw {
            let (x0, x1) = (
                (i as f64 * sx).round() as usize,
                (((i + 1) as f64 * sx).round() as usize).clamp(1, w),
            );
            let (x0, y0) = (x0.min(x1 - 1), y0.min(y1 - 1));
            let mut acc = [0f32; 3];
            for y in y0..y1 {
                for x in x0..x1 {
                    for c in 0..3 {
                        acc[c] += light[(y * w + x) * 3 + c];
                    }
                }
            }
            let n = ((y1 - y0) * (x1 - x0)) as f32;
            for c in 0..3 {
                row[i * 3 + c] = acc[c] / n;
            }
        }
    });
    let mut out = vec![0f32; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(v, row)| {
        let fy = ((v as f64 + 0.5) / sy - 0.5).clamp(0.0, (lh - 1) as f64);
        let (y0, ty) = (fy.floor() as usize, (fy - fy.floor()) as f32);
        let y1 = (y0 + 1).min(lh - 1);
        for u in 0..w {
            let fx = ((u as f64 + 0.5) / sx - 0.5).clamp(0.0, (lw - 1) as f64);
            let (x0, tx) = (fx.floor() as usize, (fx - fx.floor()) as f32);
            let x1 = (x0 + 1).min(lw - 1);
            for c in 0..3 {
                let at = |x: usize, y: usize| low[(y * lw + x) * 3 + c];
                let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
                let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
                row[u * 3 + c] = top * (1.0 - ty) + bottom * ty;
            }
        }
    });
    out
}

/// Tone curve, noise and 8 bits (the renderer's own quantisation when the curve is 1 and
/// there is no shot noise).
fn finish(
    light: &[f32],
    w: usize,
    h: usize,
    options: &RenderOptions,
    p: &CameraProfile,
) -> Vec<u8> {
    let noise = normal_table();
    let inv_gamma = (1.0 / p.gamma) as f32;
    let (read2, shot2) = (
        options.noise_sigma * options.noise_sigma,
        (p.shot_noise * p.shot_noise) as f32,
    );
    let mut rgb = vec![0u8; w * h * 3];
    rgb.par_chunks_mut(w * 3)
        .zip(light.par_chunks(w * 3))
        .enumerate()
        .for_each(|(v, (out, row))| {
            for u in 0..w {
                let px = (v * w + u) as u64;
                let hsh = mix(options.seed ^ px.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                for c in 0..3 {
                    let mut value = row[u * 3 + c];
                    if p.gamma != 1.0 {
                        value = value.clamp(0.0, 1.0).powf(inv_gamma);
                    }
                    let sigma = if shot2 > 0.0 {
                        (read2 + shot2 * value.max(0.0)).sqrt()
                    } else {
                        options.noise_sigma
                    };
                    let n = noise[((hsh >> (c * 16)) & 0xffff) as usize] * sigma;
                    out[u * 3 + c] = quantise(value, n);
                }
            }
        });
    rgb
}

/// The frame encoded as JPEG at `quality` and decoded again.
fn jpeg_round_trip(rgb: &[u8], w: usize, h: usize, quality: u8) -> Option<Vec<u8>> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality)
        .write_image(rgb, w as u32, h as u32, image::ExtendedColorType::Rgb8)
        .ok()?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg).ok()?;
    Some(img.to_rgb8().into_raw())
}

/// Depth with the profile's noise, NaN outside (near, far).
fn depth_of(t: &[f32], w: usize, seed: u64, p: &CameraProfile, near: f64, far: f64) -> Vec<f32> {
    let noise = normal_table();
    let (near, far) = (near as f32, far as f32);
    let k = p.depth_noise_at_1m_m as f32;
    let mut out = vec![f32::NAN; t.len()];
    out.par_chunks_mut(w)
        .zip(t.par_chunks(w))
        .enumerate()
        .for_each(|(v, (o, row))| {
            for (u, (o, &t)) in o.iter_mut().zip(row).enumerate() {
                let mut z = t;
                if k > 0.0 && z.is_finite() {
                    let px = (v * w + u) as u64;
                    let hsh = mix((seed ^ DEPTH_SALT) ^ px.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                    z += noise[(hsh & 0xffff) as usize] * k * z * z;
                }
                if z > near && z < far {
                    *o = z;
                }
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_frames_are_odd_and_bounded() {
        let still = Motion::default();
        assert_eq!(sub_frames(&still, 0.01, 381.0, 9), 1);
        let fast = Motion {
            velocity: Vector3::new(0.0, 2.0, 0.0),
            ..Motion::default()
        };
        assert_eq!(sub_frames(&fast, 0.0, 381.0, 9), 1);
        assert_eq!(sub_frames(&fast, 0.05, 381.0, 9), 9);
        assert_eq!(sub_frames(&fast, 0.05, 381.0, 8), 7);
        let slow = Motion {
            velocity: Vector3::new(0.0, 0.1, 0.0),
            ..Motion::default()
        };
        // 0.1 m/s × 10 ms × 381 px = 0.38 px: ceil + 1 = 2, made odd: 3.
        assert_eq!(sub_frames(&slow, 0.01, 381.0, 9), 3);
    }

    #[test]
    fn a_blur_keeps_a_constant_image_and_the_mean() {
        let (w, h) = (21, 13);
        let mut flat = vec![0.4f32; w * h * 3];
        gaussian_blur(&mut flat, w, h, 1.5);
        assert!(flat.iter().all(|&v| (v - 0.4).abs() < 1e-5));
        // A single bright pixel away from the edges keeps its energy.
        let mut dot = vec![0f32; w * h * 3];
        dot[(6 * w + 10) * 3] = 1.0;
        gaussian_blur(&mut dot, w, h, 1.5);
        let sum: f32 = dot.iter().step_by(3).sum();
        assert!((sum - 1.0).abs() < 1e-4, "{sum}");
        assert!(dot[(6 * w + 10) * 3] < 0.1);
    }

    #[test]
    fn rescale_keeps_a_constant_image_and_halves_the_detail() {
        let (w, h) = (16, 8);
        let flat = vec![0.25f32; w * h * 3];
        assert!(
            rescale(&flat, w, h, 0.5)
                .iter()
                .all(|&v| (v - 0.25).abs() < 1e-6)
        );
        // A one-pixel line becomes a wider, dimmer one.
        let mut line = vec![0f32; w * h * 3];
        for y in 0..h {
            line[(y * w + 8) * 3] = 1.0;
        }
        let out = rescale(&line, w, h, 0.5);
        let row: Vec<f32> = (0..w).map(|x| out[(4 * w + x) * 3]).collect();
        assert!(row[8] < 0.75 && row[8] > 0.2, "{row:?}");
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 0.2, "{row:?}");
    }
}
