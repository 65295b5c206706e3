//! Mahony's explicit complementary filter (Mahony, Hamel, Pflimlin, "Nonlinear
//! Complementary Filters on the Special Orthogonal Group", IEEE TAC 2008), as in
//! ALGORITHMS.md:
//!
//! ```text
//! v   = R(q_{k−1})ᵀ ẑ                  (predicted up in camera axes)
//! e   = â_k × v                        (rotation that takes v toward the measurement)
//! b_I = clamp(b_I + k_i e dt, ±limit)  (integral term: a slow gyro-bias estimate)
//! ω  += k_p e + b_I
//! ```
//!
//! Why e = â × v pulls the estimate: the predicted up evolves as v̇ = v × ω, so adding
//! k_p (â × v) to ω gives v̇ = k_p (â − v (v·â)), a motion of v toward â.

use crate::imu::ImuSample;
use crate::math::q::{round_shift, sat32};
use crate::math::wide::{mul_i32, mul_i32_small, mul_i32_u32, mul_u32, mul_u32_small};
use crate::math::{Quat, Rate, Vec3};
use fixed::types::I16F16;

use super::driver::{Correction, Fusion, Integration};

/// Mahony gains. Q16.16 gains cover 0…32767 with 1.5·10⁻⁵ resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MahonyParams {
    /// Proportional gain k_p, 1/s (default 0.5).
    pub kp: I16F16,
    /// Integral gain k_i, 1/s² (default 2⁻⁷ = 0.0078125).
    pub ki: I16F16,
    /// Limit of each integral component, rad/s (default 0.125).
    pub integral_limit: Rate,
}

impl MahonyParams {
    /// The defaults, evaluated at compile time (a run-time `lit` would link fixed's
    /// string parser: 31 KB of flash).
    pub const DEFAULT: Self = Self {
        kp: I16F16::lit("0.5"),
        ki: I16F16::lit("0.0078125"),
        integral_limit: Rate::lit("0.125"),
    };
}

impl Default for MahonyParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Guard bits of the integral state (Q25 + 20 = Q45): its increments k_i·e·dt are
/// ~10⁻⁸ rad/s, a third of a Rate unit.
const GUARD: u32 = 20;

/// Mahony's correction state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MahonyCorrection {
    p: MahonyParams,
    /// b_I in Rate units with GUARD extra fraction bits.
    integral: [i64; 3],
}

impl From<MahonyParams> for MahonyCorrection {
    fn from(p: MahonyParams) -> Self {
        Self {
            p,
            integral: [0; 3],
        }
    }
}

impl MahonyCorrection {
    /// The integral term b_I (rad/s).
    pub fn integral(&self) -> Vec3<Rate> {
        Vec3::<Rate>::from_bits(self.integral.map(|v| sat32(round_shift(v, GUARD))))
    }
}

/// The Mahony filter.
pub type Mahony = Fusion<MahonyCorrection>;

impl Correction for MahonyCorrection {
    const INTEGRATION: Integration = Integration::StepQ36;

    fn rate_correction(&mut self, q: Quat, s: &ImuSample, dt: u32) -> [i64; 3] {
        // One Newton step from a finer seed: â is exact in direction, its length within
        // 2·10⁻⁸ of 1, so e (and k_p) is off by at most that fraction.
        let Some(a) = s.accel.and_then(|a| a.direction_once()) else {
            // No direction to correct toward: the integral term still applies.
            return self.integral.map(|v| round_shift(v, GUARD));
        };
        let e = a.cross_unit(q.up_in_body()).to_bits();
        let kp = self.p.kp.to_bits();
        // k_p·e exactly; a gain below 1 (Q16 < 2^16) is a short product on the M0.
        let kp_e = |e: i32| {
            if kp >= 0 {
                mul_i32_small(e, kp as u32)
            } else {
                mul_i32(kp, e)
            }
        };
        let lim = (self.p.integral_limit.to_bits().max(0) as i64) << GUARD;
        // k_i·dt once per sample: Q16 × Q32 = Q48 (|·| < 2^63), rounded to Q46 (2⁻⁴⁶ ≈
        // 1.4·10⁻¹⁴, 2·10⁻⁹ of the default k_i·dt at 1 kHz). When that fits i32
        // (k_i·dt < 2⁻¹⁵: the default k_i up to dt = 3.9 ms) each increment k_i·dt·e is
        // one 32 × 32-bit product; otherwise the split product per component.
        let ki = self.p.ki.to_bits();
        let ki_dt46 = ki_dt_q46(ki, dt);
        let mut c = [0i64; 3];
        for i in 0..3 {
            let inc = integral_increment(ki, e[i], dt, ki_dt46);
            // |b_I| ≤ lim < 2^51 and |inc| < 2^61: the sum cannot wrap before the clamp.
            self.integral[i] = (self.integral[i] + inc).clamp(-lim, lim);
            // k_p·e: Q46 → Rate Q25 by >> 21 (|k_p e| < 2^62: the bias add is safe).
            c[i] = ((kp_e(e[i]) + (1 << 20)) >> 21)
                + ((self.integral[i] + (1 << (GUARD - 1))) >> GUARD);
        }
        c
    }
}

/// k_i·dt in Q46 when it fits i32 (Q16 × Q32 = Q48, |·| < 2^63, rounded by two bits
/// without an add that could wrap).
fn ki_dt_q46(ki: i32, dt: u32) -> Option<i32> {
    // A gain ≥ 0 as u32: the same product, two MULS on the M0 for k_i < 1 (Q16 < 2^16).
    let p = if ki >= 0 {
        mul_u32_small(dt, ki as u32) as i64
    } else {
        mul_i32_u32(ki, dt)
    };
    let v = ((p >> 1) + 1) >> 1;
    (v == v as i32 as i64).then_some(v as i32)
}

/// k_i·e·dt in the integral's Q45: e (Q30) × k_i·dt (Q46) = Q76, shifted right by 31
/// with rounding (|·| < 2^61) when k_i·dt fits; otherwise k_i·e (Q16 × Q30 = Q46 → Q45)
/// times dt (Q32), shifted right by 32.
fn integral_increment(ki: i32, e: i32, dt: u32, ki_dt46: Option<i32>) -> i64 {
    match ki_dt46 {
        Some(k) => (mul_i32(e, k) + (1 << 30)) >> 31,
        None => mul_q32_wide((mul_i32(ki, e) + 1) >> 1, dt),
    }
}

/// round(x · dt / 2^32) for |x| < 2^62, dt a Q32 fraction: x = hi·2^32 + lo.
/// Two 32 × 32-bit products (|hi·dt| < 2^62, lo·dt < 2^64 − 2^32, so neither the
/// rounding add nor the final sum can overflow).
fn mul_q32_wide(x: i64, dt: u32) -> i64 {
    let hi = (x >> 32) as i32; // |hi| < 2^30
    let lo = x as u32;
    let lo_part = ((mul_u32(lo, dt) + (1 << 31)) >> 32) as i64;
    mul_i32_u32(hi, dt) + lo_part
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::{FusionParams, OrientationFilter};

    #[test]
    fn converges_from_a_wrong_tilt() {
        // The camera is level (accelerometer reads +g on z) but the filter starts
        // believing it is tilted 20° about x: start with a tilted accel sample.
        let mut f = Mahony::new(
            FusionParams {
                rest: None,
                ..Default::default()
            },
            MahonyParams {
                kp: I16F16::lit("2"),
                ki: I16F16::ZERO,
                ..Default::default()
            }
            .into(),
        );
        let tilt = 20f64.to_radians();
        f.update(&ImuSample::from_f64(
            0.0,
            [0.0; 3],
            Some([0.0, 9.81 * tilt.sin(), 9.81 * tilt.cos()]),
            None,
        ))
        .unwrap();
        for k in 1..=5000 {
            let s = ImuSample::from_f64(k as f64 * 1e-3, [0.0; 3], Some([0.0, 0.0, 9.81]), None);
            f.update(&s).unwrap();
        }
        // After 5 s = 10 time constants (1/k_p = 0.5 s) the tilt is e^-10 of 20°.
        let up = f.orientation().up_in_body().to_f64();
        let err = up[0].hypot(up[1]).asin().to_degrees();
        assert!(err < 0.01, "tilt error {err}°");
    }

    #[test]
    fn both_integral_increments_agree() {
        // The default k_i at 1 ms (one product) against the split product.
        let ki = MahonyParams::DEFAULT.ki.to_bits();
        let dt = crate::time::Duration::from_millis(1).to_secs_q32().unwrap();
        let k = ki_dt_q46(ki, dt);
        assert!(k.is_some());
        for e in [0, 1, -1, 12_345, -987_654, 1 << 29, -(1 << 30), 1 << 30] {
            let (a, b) = (
                integral_increment(ki, e, dt, k),
                integral_increment(ki, e, dt, None),
            );
            assert!((a - b).abs() <= 1, "e = {e}: {a} vs {b}");
        }
        // 10 ms: k_i·dt no longer fits, the split product is taken.
        assert_eq!(ki_dt_q46(ki, 42_949_673), None);
        assert_eq!(ki_dt_q46(i32::MAX, u32::MAX), None);
    }

    #[test]
    fn wide_multiply_rounds() {
        assert_eq!(mul_q32_wide(1 << 40, 1 << 31), 1 << 39);
        assert_eq!(mul_q32_wide(-(1 << 40), 1 << 31), -(1 << 39));
        assert_eq!(mul_q32_wide(3, 1 << 31), 2);
    }
}
