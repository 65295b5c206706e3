//! The camera's motion and its attitude, kept apart: what the warp needs and what the
//! horizon needs are not the same orientation.
//!
//! A filter with an accelerometer (Mahony, Madgwick, VQF) corrects its orientation toward
//! gravity at every sample. Those corrections are re-estimates of where the world is, not
//! rotations of the camera; but a warp built from the corrected orientation shows them as
//! image motion between rows and between frames (vibration of ±1.5 m/s² turned into tilt
//! corrections by Mahony's k_p; VQF's inclination still converging after start-up). Here
//! the two are separated:
//!
//! ```text
//! ω̃_k  = ω_k − b̂_k                     (b̂_k: the filter's own bias estimate after sample k)
//! q_m   = strapdown(ω̃)                  (the driver's integration, no correction: "motion")
//! q_f   = the filter's orientation      (gravity-aligned world: "attitude")
//! up_m  = R(q_m) · R(q_f)ᵀ ẑ            (the world's up direction in q_m's world frame)
//! ```
//!
//! The timeline, and with it the warp and the smoother, takes q_m: consecutive rows and
//! frames differ by exactly the integrated, bias-corrected gyro (the lab's model of the
//! camera's rotation). Gravity reaches the virtual camera only through up_m, which the
//! horizon lock levels against ([`crate::smoother::HorizonLock`]): the correction moves
//! the virtual camera's target slowly, under the crop guarantee, instead of moving the
//! image. The filter's bias estimate still improves the motion — that is a correction of
//! the rate, which the lab calls `gyro_bias`.
//!
//! The cost is a second strapdown step per sample ([`GyroIntegrator`]).

use crate::imu::ImuSample;
use crate::math::{Quat, Vec3, Q30};

use super::{FusionError, FusionParams, GyroIntegrator, NoCorrection, OrientationFilter, Update};

/// A filter plus the strapdown integration of its bias-corrected gyro.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CameraMotion<F> {
    filter: F,
    strapdown: GyroIntegrator,
}

impl<F: OrientationFilter> CameraMotion<F> {
    /// Splits `filter`'s output; `params` gives the strapdown's gap length and sample
    /// convention (use the filter's own; its rest detector is not used: the bias comes
    /// from the filter).
    pub fn new(filter: F, params: FusionParams) -> Self {
        Self {
            filter,
            strapdown: GyroIntegrator::new(
                FusionParams {
                    rest: None,
                    ..params
                },
                NoCorrection,
            ),
        }
    }

    /// Takes one sample: the filter first, then the strapdown with the filter's new bias.
    pub fn update(&mut self, s: &ImuSample) -> Result<Update, FusionError> {
        let u = self.filter.update(s)?;
        let corrected = ImuSample {
            gyro: s.gyro.saturating_sub(self.filter.gyro_bias()),
            ..*s
        };
        // The strapdown sees the same instants as the filter: a sample the filter took,
        // it takes too (same time checks, same gaps).
        self.strapdown.update(&corrected)?;
        Ok(u)
    }

    /// q_m: the camera's motion (bias-corrected gyro only), for the timeline and the warp.
    pub fn motion(&self) -> Quat {
        self.strapdown.orientation()
    }

    /// q_f: the filter's attitude (gravity-aligned).
    pub fn attitude(&self) -> Quat {
        self.filter.orientation()
    }

    /// up_m = R(q_m) R(q_f)ᵀ ẑ: the world's up direction in the motion's world frame (Q30,
    /// unit up to rounding). ẑ itself when the filter makes no correction.
    pub fn up(&self) -> Vec3<Q30> {
        self.motion().rotate(self.attitude().up_in_body())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::{AnyFilter, FilterKind};

    /// A camera at rest, level, whose accelerometer reads a tilt of 2° about x that the
    /// gyro never saw (the initial alignment came from a disturbed first sample): the
    /// filter's attitude turns toward the tilt, the motion does not turn at all, and up_m
    /// shows the tilt the filter found.
    #[test]
    fn the_correction_moves_up_not_the_motion() {
        let mut m = CameraMotion::new(
            AnyFilter::new(FilterKind::Mahony, false),
            FusionParams::default(),
        );
        let g = 9.81f64;
        let tilt = 2f64.to_radians();
        // First sample level (body z up), then tilted by 2° about x: a = g [0, sin, cos].
        let level = ImuSample::from_f64(0.0, [0.0; 3], Some([0.0, 0.0, g]), None);
        m.update(&level).unwrap();
        let start = m.motion();
        for k in 1..=20_000 {
            let s = ImuSample::from_f64(
                k as f64 * 1e-3,
                [0.0; 3],
                Some([0.0, g * tilt.sin(), g * tilt.cos()]),
                None,
            );
            m.update(&s).unwrap();
        }
        let moved = start.conj().mul(m.motion()).to_f64();
        let turned = 2.0
            * (1.0 - moved[0] * moved[0])
                .max(0.0)
                .sqrt()
                .atan2(moved[0].abs());
        assert!(turned < 1e-8, "the motion turned by {turned} rad");
        let f = start.conj().mul(m.attitude()).to_f64();
        let filter_turn = 2.0 * (1.0 - f[0] * f[0]).max(0.0).sqrt().atan2(f[0].abs());
        assert!(
            (filter_turn - tilt).abs() < 0.05 * tilt,
            "the filter turned by {filter_turn} rad, want {tilt}"
        );
        // up_m: the measured gravity direction, in the (unturned) motion frame.
        let up = m.up().to_f64();
        let angle_from_z = up[2].clamp(-1.0, 1.0).acos();
        assert!((angle_from_z - tilt).abs() < 0.05 * tilt, "{up:?}");
    }

    #[test]
    fn without_a_correction_up_is_the_world_z() {
        let mut m = CameraMotion::new(
            AnyFilter::new(FilterKind::Gyro, false),
            FusionParams::default(),
        );
        for k in 0..1000 {
            let s = ImuSample::from_f64(
                k as f64 * 1e-3,
                [0.3, -0.2, 0.5],
                Some([0.0, 0.0, 9.81]),
                None,
            );
            m.update(&s).unwrap();
        }
        let up = m.up().to_f64();
        assert!(up[0].abs() < 1e-8 && up[1].abs() < 1e-8 && (up[2] - 1.0).abs() < 1e-8);
        assert_eq!(m.motion(), m.attitude());
    }
}
