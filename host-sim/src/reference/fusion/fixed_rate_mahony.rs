//! Mahony's filter at one fixed sample period (ALGORITHMS.md § Mahony at a fixed rate),
//! the f64 twin of the core's `FixedRateMahony`: the equations of the `ahrs` crate's
//! `Mahony::update_imu`, with the clamped integral of [`MahonyParams`]:
//!
//! ```text
//! v   = R(q)ᵀ ẑ
//! e   = â × v                           (0 for |a| outside [0.125, 256) m/s²)
//! b_I = clamp(b_I + k_i·dt·e, ±limit)
//! q   ← normalise(q + ½ q ⊗ (0, ω + k_p·e + b_I)·dt)
//! ```

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::initial::initial_orientation;
use super::{predicted_up, MahonyParams};

/// The specific-force magnitudes (m/s²) that give a direction: below, free fall; from
/// the upper bound on, a sensor beyond any full-scale range.
const DIRECTION_RANGE: (f64, f64) = (0.125, 256.0);

/// The fixed-rate Mahony filter in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedRateMahonyFilter {
    params: MahonyParams,
    dt: f64,
    max_dt: f64,
    q: Quaternion<f64>,
    integral: Vector3<f64>,
    /// The previous sample's time, s (None before the first).
    last: Option<f64>,
}

impl FixedRateMahonyFilter {
    /// A filter with `params` at the sample period `dt` (s), at the identity; [`update`]
    /// holds the orientation over an interval longer than `max_dt` (s).
    ///
    /// [`update`]: Self::update
    pub fn new(params: MahonyParams, dt: f64, max_dt: f64) -> Self {
        FixedRateMahonyFilter {
            params,
            dt,
            max_dt,
            q: Quaternion::identity(),
            integral: Vector3::zeros(),
            last: None,
        }
    }

    /// One sample of a logged stream at time `t` (s): the first aligns the orientation
    /// with its accelerometer reading; a later one is one [`step`](Self::step) of the
    /// period (without a reading, of the gyro alone), except after an interval over
    /// `max_dt`, where the orientation is held; a time not after the previous one is
    /// ignored.
    pub fn update(&mut self, t: f64, gyro: Vector3<f64>, accel: Option<Vector3<f64>>) {
        match self.last {
            None => self.q = initial_orientation(accel).into_inner(),
            Some(last) if t <= last => return,
            Some(last) if t - last > self.max_dt => {}
            Some(_) => self.step(gyro, accel.unwrap_or_else(Vector3::zeros)),
        }
        self.last = Some(t);
    }

    /// One sample: ω (rad/s) and the specific force a (m/s²), camera axes.
    pub fn step(&mut self, gyro: Vector3<f64>, accel: Vector3<f64>) {
        let p = self.params;
        let n = accel.norm();
        let e = if (DIRECTION_RANGE.0..DIRECTION_RANGE.1).contains(&n) {
            (accel / n).cross(&predicted_up(&self.q))
        } else {
            Vector3::zeros()
        };
        let lim = p.integral_limit;
        self.integral = (self.integral + p.ki * self.dt * e).map(|b| b.clamp(-lim, lim));
        let w = gyro + p.kp * e + self.integral;
        let dq = self.q * Quaternion::from_imag(w) * (0.5 * self.dt);
        let q = self.q + dq;
        self.q = q / q.norm();
    }

    /// The orientation R_wc.
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::new_normalize(self.q)
    }
}
