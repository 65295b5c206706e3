//! Madgwick's gradient-descent filter (S. Madgwick, "An efficient orientation filter for
//! inertial and inertial/magnetic sensor arrays", 2010), as in ALGORITHMS.md: the gyro
//! step by the exact exponential map, then one normalised gradient step of length
//! β·dt on the objective ½|R(q)ᵀẑ − â|² (+ ½|R(q)ᵀd − m̂|² with a magnetometer).
//!
//! Fixed point: the gradient only matters through its direction, so it is computed at
//! half scale in Q58 (Q30 × Q30 products shifted by 2: every sum stays below 2⁶²) and
//! normalised by block floating point, which keeps its direction exact even when the
//! filter has converged and the gradient is tiny.

use crate::imu::ImuSample;
use crate::math::q::{round_shift, sat32};
use crate::math::wide::{mul_i32_i33, mul_i32_u32};
use crate::math::{Quat, Rate, Vec3, Q30};

use super::driver::{Correction, Fusion, Integration};

/// Madgwick's gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MadgwickParams {
    /// β, rad/s (default 3/64 = 0.046875): the rate at which the correction turns the estimate.
    pub beta: Rate,
    /// Use the magnetometer when the sample has one (default true).
    pub use_magnetometer: bool,
}

impl MadgwickParams {
    /// The defaults, evaluated at compile time (a run-time `lit` would link fixed's
    /// string parser: 31 KB of flash).
    pub const DEFAULT: Self = Self {
        beta: Rate::lit("0.046875"),
        use_magnetometer: true,
    };
}

impl Default for MadgwickParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Madgwick's correction: its parameters and the error-feedback remainder of the
/// gradient step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MadgwickCorrection {
    p: MadgwickParams,
    /// Bits of the last step below Q30, in Q70 (< 2^40).
    residual: [i64; 4],
}

impl From<MadgwickParams> for MadgwickCorrection {
    fn from(p: MadgwickParams) -> Self {
        Self {
            p,
            residual: [0; 4],
        }
    }
}

/// The Madgwick filter.
pub type Madgwick = Fusion<MadgwickCorrection>;

/// (a · b) >> 2 for Q30 values held in i64 (|a|, |b| ≤ 2^32): Q58.
#[inline(always)]
fn p(a: i64, b: i64) -> i64 {
    (a * b) >> 2
}

/// [`p`] for a quaternion component `a` (an i32) and |b| ≤ 2^32 (a difference of unit
/// vectors' components): the exact product is [`mul_i32_i33`] (|a·b| < 2^62).
#[inline(always)]
fn pq(a: i64, b: i64) -> i64 {
    mul_i32_i33(a as i32, b) >> 2
}

/// Half the gradient Jᵀf of the gravity objective, Q58.
fn gravity_gradient(q: [i64; 4], f: [i64; 3]) -> [i64; 4] {
    let [w, x, y, z] = q;
    [
        -pq(y, f[0]) + pq(x, f[1]),
        pq(z, f[0]) + pq(w, f[1]) - 2 * pq(x, f[2]),
        -pq(w, f[0]) + pq(z, f[1]) - 2 * pq(y, f[2]),
        pq(x, f[0]) + pq(y, f[1]),
    ]
}

/// Half the gradient of the magnetic objective with reference d = [0, d_y, d_z], Q58.
fn magnetic_gradient(q: [i64; 4], d: [i64; 2], f: [i64; 3]) -> [i64; 4] {
    let [w, x, y, z] = q;
    let [dy, dz] = d;
    let m = |a: i64, b: i64| round_shift(a * b, 30); // Q30 × Q30 → Q30

    // Half Jacobian rows ∂g_i/∂q / 2, in Q30 (|entries| ≤ 3).
    let j1 = [
        m(z, dy) - m(y, dz),
        m(y, dy) + m(z, dz),
        m(x, dy) - m(w, dz),
        m(w, dy) + m(x, dz),
    ];
    let j2 = [
        m(x, dz),
        -2 * m(x, dy) + m(w, dz),
        m(z, dz),
        -2 * m(z, dy) + m(y, dz),
    ];
    let j3 = [
        -m(x, dy),
        -m(w, dy) - 2 * m(x, dz),
        m(z, dy) - 2 * m(y, dz),
        m(y, dy),
    ];
    core::array::from_fn(|i| p(j1[i], f[0]) + p(j2[i], f[1]) + p(j3[i], f[2]))
}

impl Correction for MadgwickCorrection {
    const INTEGRATION: Integration = Integration::StepQ36;

    fn post_step(&mut self, q_prev: Quat, q_pred: Quat, s: &ImuSample, dt: u32) -> Quat {
        let q = q_prev.to_bits().map(|v| v as i64);
        let mut g = [0i64; 4];
        if let Some(a) = s.accel.and_then(|a| a.direction()) {
            let v = q_prev.up_in_body().to_bits();
            let ab = a.to_bits();
            let f: [i64; 3] = core::array::from_fn(|i| v[i] as i64 - ab[i] as i64);
            g = gravity_gradient(q, f);
        }
        let mag = s
            .mag
            .filter(|_| self.p.use_magnetometer)
            .and_then(|m| m.normalize());
        if let Some(m) = mag {
            // World field h = R(q) m̂; reference d = [0, √(h_x² + h_y²), h_z].
            let h = q_prev.rotate(m).to_bits().map(|v| v as i64);
            let dy = ((h[0] * h[0] + h[1] * h[1]) as u64).isqrt() as i64;
            let d = [dy, h[2]];
            // Predicted field in camera axes R(q)ᵀ d, and its error.
            let pred = q_prev
                .conj()
                .rotate(Vec3::<Q30>::from_bits([0, sat32(dy), sat32(h[2])]))
                .to_bits();
            let mb = m.to_bits();
            let fm: [i64; 3] = core::array::from_fn(|i| pred[i] as i64 - mb[i] as i64);
            let gm = magnetic_gradient(q, d, fm);
            g = core::array::from_fn(|i| g[i].saturating_add(gm[i]));
        }
        let Some(gn) = Quat::normalize_raw(g) else {
            return q_pred; // at the optimum: no step
        };
        // β·dt: Rate Q25 × Q32 = Q57, kept at Q40 (>> 17): β·dt ≈ 5·10⁻⁵ is then
        // resolved to 2·10⁻⁸ relative. Rounding it to Q30 instead (a fraction of a unit
        // of a ~50 000-unit step, the same fraction at every step for a steady dt) would
        // lengthen every step alike: 10⁻⁵ relative, arcseconds within a minute.
        let step = round_shift(mul_i32_u32(self.p.beta.to_bits(), dt), 17);
        let qp = q_pred.to_bits();
        let gb = gn.to_bits();
        let mut r = [0i64; 4];
        for i in 0..4 {
            let bits = if (0..1 << 32).contains(&step) {
                // step (Q40) × ĝ (Q30) < 2^62; the bits below Q30 are carried to the
                // next step (error feedback).
                // 0 ≤ step < 2^32: one 32 × 32-bit product.
                let acc = mul_i32_u32(gb[i], step as u32) + self.residual[i];
                let bits = acc >> 40;
                self.residual[i] = acc - (bits << 40);
                bits
            } else {
                // β·dt > 2^-8 rad (an unusually strong gain): plain rounding.
                self.residual[i] = 0;
                round_shift(round_shift(step, 10) * gb[i] as i64, 30)
            };
            r[i] = qp[i] as i64 - bits;
        }
        // |r|² = 1 + |step|² within rounding: the near-unit renormalisation keeps every
        // bit (the general path would first drop one, the same way at every step).
        Quat::renormalize_raw(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::{FusionParams, OrientationFilter};

    #[test]
    fn converges_from_a_wrong_tilt() {
        let mut f = Madgwick::new(
            FusionParams {
                rest: None,
                ..Default::default()
            },
            MadgwickParams {
                beta: Rate::lit("0.2"),
                ..Default::default()
            }
            .into(),
        );
        let tilt = 20f64.to_radians();
        f.update(&ImuSample::from_f64(
            0.0,
            [0.0; 3],
            Some([9.81 * tilt.sin(), 0.0, 9.81 * tilt.cos()]),
            None,
        ))
        .unwrap();
        for k in 1..=5000 {
            let s = ImuSample::from_f64(k as f64 * 1e-3, [0.0; 3], Some([0.0, 0.0, 9.81]), None);
            f.update(&s).unwrap();
        }
        // β = 0.2 rad/s turns 20° = 0.35 rad in under 2 s; the rest is the β·dt dither.
        let up = f.orientation().up_in_body().to_f64();
        let err = up[0].hypot(up[1]).asin().to_degrees();
        assert!(err < 0.05, "tilt error {err}°");
    }

    #[test]
    fn magnetometer_recovers_heading() {
        let mut f = Madgwick::new(
            FusionParams {
                rest: None,
                ..Default::default()
            },
            MadgwickParams {
                beta: Rate::lit("0.3"),
                ..Default::default()
            }
            .into(),
        );
        // Level camera, field pointing north and down (northern hemisphere), but the
        // body is yawed 30°: body-frame field = Rz(−30°) · [0, 20, −40].
        let yaw = 30f64.to_radians();
        let m = [20.0 * yaw.sin(), 20.0 * yaw.cos(), -40.0];
        for k in 0..=10_000 {
            let s = ImuSample::from_f64(k as f64 * 1e-3, [0.0; 3], Some([0.0, 0.0, 9.81]), Some(m));
            f.update(&s).unwrap();
        }
        let q = f.orientation().to_f64();
        let heading = 2.0 * q[3].atan2(q[0]);
        assert!(
            (heading - yaw).abs() < 0.01,
            "heading {}°",
            heading.to_degrees()
        );
    }
}
