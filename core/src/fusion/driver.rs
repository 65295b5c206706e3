//! The shared filter driver: time, alignment, rest bias, and the integration step.
//!
//! The integration step (ALGORITHMS.md, "Gyro integration"):
//!
//! ```text
//! ω̄   = ((ω_{k−1} − b̂_{k−1}) + (ω_k − b̂_k))/2 + c_k    (c_k: the filter's correction)
//! δ    = ω̄ · dt / 2                          (half-angle vector, rad)
//! q_k  = normalise(q_{k−1} ⊗ exp(δ))         (then the filter's post-step, if any)
//! ```
//!
//! Fixed point: the midpoint of the two rates (exact: its floor in i32 plus the dropped
//! bit) plus the correction, times dt (Q32 s), is ω̄·dt in Q57, which is δ in Q58 — one
//! 32 × 32-bit product per axis. dt carries its rounding to Q32 to the next step (a
//! constant 1 ms is not a whole number of 2⁻³² s) and is converted only when the interval
//! changes. The step q_{k−1} ⊗ exp(δ) is taken by the filter's [`Integration`]:
//!
//! - [`Integration::StepQ36`] (gyro, Mahony, Madgwick, VQF): [`Quat::step_q58`], the product
//!   with the series [1 − θ²/2 + θ⁴/24, δ(1 − θ²/6)] and the one-Newton-step
//!   renormalisation fused into one scalar, error feedback on v (Q36) and on q (Q30);
//!   steps with θ > 2⁻⁵ rad take the general path below.
//! - [`Integration::ExpQ58`] (the default; the general path of the above): [`Quat::exp_q58`] (error feedback on its vector part)
//!   and the renormalised product.
//!
//! Either way the accumulated angle is exact to about one Q30 unit however many steps are
//! taken, even for a constant, noise-free rate whose rounding error would otherwise add up
//! with the same sign at every step (measured: 1·10⁻⁴ rad/s for 100 s at 1 kHz ends
//! 6·10⁻¹⁰ rad from the analytic angle, a test).

use crate::imu::ImuSample;
use crate::math::q::sat32_all;
use crate::math::wide::mul_i32_u32;
use crate::math::{Quat, Rate, Vec3};
use crate::time::{Duration, Instant};

use super::initial::initial_orientation;
use super::rest::{RestBias, RestParams};
use super::{FusionError, OrientationFilter, Update};

/// How the driver forms q_{k−1} ⊗ exp(δ) (both follow ALGORITHMS.md's equation; they
/// differ in rounding only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Integration {
    /// exp(δ) by [`Quat::exp_q58`] (Taylor series to 3·10⁻¹¹, its own renormalisation,
    /// error feedback on its vector part), then the renormalised Hamilton product: about
    /// 60 products of two i32.
    ExpQ58,
    /// [`Quat::step_q58`]: v = δ(1 − θ²/6) cut to Q36 with error feedback, one fused
    /// product and renormalisation with error feedback on the quaternion (about 30
    /// products); steps with θ = |δ| > 2⁻⁵ rad (62 rad/s at 1 kHz) take
    /// [`Integration::ExpQ58`]'s path.
    StepQ36,
}

/// What one filter adds to the strapdown integration.
pub trait Correction {
    /// The integration step this filter is run with (default [`Integration::ExpQ58`]).
    const INTEGRATION: Integration = Integration::ExpQ58;

    /// Rate correction c_k in Rate raw units (Q25), added to the midpoint rate; it may
    /// update the correction's own state (e.g. an integral term).
    /// `q` is q_{k−1}, `dt` the interval in Q32 seconds.
    fn rate_correction(&mut self, q: Quat, s: &ImuSample, dt: u32) -> [i64; 3] {
        let _ = (q, s, dt);
        [0; 3]
    }

    /// Adjusts the integrated orientation `q_pred` (= q_{k−1} ⊗ exp(δ)); `q_prev` is
    /// q_{k−1}.
    fn post_step(&mut self, q_prev: Quat, q_pred: Quat, s: &ImuSample, dt: u32) -> Quat {
        let _ = (q_prev, s, dt);
        q_pred
    }
}

/// No correction: pure gyro integration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NoCorrection;

impl Correction for NoCorrection {
    const INTEGRATION: Integration = Integration::StepQ36;
}

/// What a gyro sample stands for (ALGORITHMS.md, "Gyro integration").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GyroSample {
    /// The rate at the sample's instant (DESIGN.md's convention): the interval is
    /// integrated with the midpoint of the two samples that bound it.
    #[default]
    Instant,
    /// The mean rate over the interval that ends at the sample's instant (sensors that
    /// average or decimate internally, and BROAD's recordings): the interval is
    /// integrated with the sample that ends it.
    IntervalMean,
}

/// Parameters shared by every filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FusionParams {
    /// Longest interval that is integrated; a longer one is a gap (default 0.1 s; at
    /// most 1 s, the range of the Q32 dt).
    pub max_dt: Duration,
    /// Rest detection and online bias (None: off).
    pub rest: Option<RestParams>,
    /// What a gyro sample stands for (default [`GyroSample::Instant`]).
    pub gyro_sample: GyroSample,
}

impl FusionParams {
    /// The defaults, with the online rest bias on or off.
    pub fn with_rest_bias(rest_bias: bool) -> Self {
        Self {
            rest: rest_bias.then(RestParams::default),
            ..Self::default()
        }
    }
}

impl Default for FusionParams {
    fn default() -> Self {
        Self {
            max_dt: Duration::from_millis(100),
            rest: Some(RestParams::default()),
            gyro_sample: GyroSample::Instant,
        }
    }
}

/// A filter: the shared driver plus one [`Correction`].
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Fusion<C> {
    q: Quat,
    last_t: Option<Instant>,
    last_rate: Vec3<Rate>,
    /// Error-feedback remainder of the integration step: [`Integration::ExpQ58`]'s of
    /// the exponential's vector part, Q58 (< 2^28), in the first three;
    /// [`Integration::StepQ36`]'s of q below Q30, in Q66 ([0, 2^36)). A step that takes
    /// the other path clears it first.
    residual: [i64; 4],
    /// Error-feedback remainder of v below Q36, in Q58 ([0, 2^22); [`Integration::StepQ36`]).
    v_residual: [i32; 3],
    /// The last step took the general path ([`Integration::StepQ36`] only).
    general: bool,
    /// Error-feedback remainder of dt, in Q62 s (< 2^30): a constant 1 ms is not a whole
    /// number of 2⁻³² s, and rounding it the same way at every step would bias the
    /// integrated angle by 7·10⁻⁸ relative.
    dt_residual: u64,
    /// The last integrated interval in ns (0: none yet) and in Q62 s.
    dt_nanos: i64,
    dt_q62: u64,
    rest: Option<RestBias>,
    max_dt: Duration,
    gyro_sample: GyroSample,
    correction: C,
}

impl<C: Correction> Fusion<C> {
    /// A filter with the given parameters.
    pub fn new(params: FusionParams, correction: C) -> Self {
        Self {
            q: Quat::IDENTITY,
            last_t: None,
            last_rate: Vec3::<Rate>::ZERO,
            residual: [0; 4],
            v_residual: [0; 3],
            general: false,
            dt_residual: 0,
            dt_nanos: 0,
            dt_q62: 0,
            rest: params.rest.map(RestBias::new),
            max_dt: params.max_dt,
            gyro_sample: params.gyro_sample,
            correction,
        }
    }

    /// The filter's correction state (for inspection).
    pub fn correction(&self) -> &C {
        &self.correction
    }

    /// The instant of the last accepted sample.
    pub fn time(&self) -> Option<Instant> {
        self.last_t
    }

    fn restart(&mut self, s: &ImuSample) {
        self.last_t = Some(s.t);
        self.clear_residuals();
        if let Some(r) = self.rest.as_mut() {
            r.restart(s);
        }
        self.last_rate = s.gyro.saturating_sub(self.gyro_bias());
    }

    fn clear_residuals(&mut self) {
        self.residual = [0; 4];
        self.v_residual = [0; 3];
        self.general = false;
    }

    /// q_{k−1} ⊗ exp(δ) for δ in Q58, by the filter's [`Integration`].
    fn integrate(&mut self, delta: [i64; 3]) -> Quat {
        if C::INTEGRATION == Integration::StepQ36 {
            if !self.general {
                if let Some(q) = self
                    .q
                    .step_q58(delta, &mut self.v_residual, &mut self.residual)
                {
                    return q;
                }
                // A large step (or a quaternion off the unit sphere): the general path,
                // which starts its own error feedback afresh.
                self.clear_residuals();
                self.general = true;
            } else {
                // Back from the general path: the series starts afresh too (its
                // remainders are tried on copies, the general path keeps its own if the
                // step is still too large).
                let (mut v, mut r) = ([0; 3], [0; 4]);
                if let Some(q) = self.q.step_q58(delta, &mut v, &mut r) {
                    (self.v_residual, self.residual, self.general) = (v, r, false);
                    return q;
                }
            }
        }
        let [r0, r1, r2, _] = &mut self.residual;
        let mut r = [*r0, *r1, *r2];
        let e = Quat::exp_q58(delta, &mut r);
        [*r0, *r1, *r2] = r;
        self.q.mul(e)
    }

    /// δ = ((a + b)/2 + c) · dt / 2 with 28 extra fraction bits (Q58), exact: `a` and `b`
    /// are ω_{k−1} − b̂_{k−1} and ω_k − b̂_k, `c` the correction, all in Rate raw units.
    fn half_angle_q58(a: [i32; 3], b: [i32; 3], c: [i64; 3], dt: u32) -> [i64; 3] {
        // (a + b)/2 = ⌊(a + b)/2⌋ + odd/2 without overflow: (a & b) + ((a ^ b) >> 1)
        // is the floor, (a ^ b) & 1 the dropped bit. The midpoint plus the correction,
        // saturated to i32, is a Rate raw value h; then δ = h·dt/2 + odd·dt/4, that
        // is h·dt + odd·dt/2 in Q58 (Rate Q25 × Q32 s = Q57 of ω̄·dt, δ's Q58): one
        // 32 × 32-bit product (|·| < 2^63).
        let h: [i32; 3] = sat32_all(core::array::from_fn(|i| {
            let (x, y) = (a[i], b[i]);
            ((x & y) + ((x ^ y) >> 1)) as i64 + c[i]
        }));
        core::array::from_fn(|i| {
            let (x, y, h) = (a[i], b[i], h[i]);
            let odd = if (x ^ y) & 1 != 0 {
                (dt >> 1) as i64
            } else {
                0
            };
            mul_i32_u32(h, dt) + odd
        })
    }
}

impl<C: Correction> OrientationFilter for Fusion<C> {
    fn update(&mut self, s: &ImuSample) -> Result<Update, FusionError> {
        let Some(last_t) = self.last_t else {
            self.q = initial_orientation(s.accel);
            self.restart(s);
            return Ok(Update::Initialised);
        };
        if s.t <= last_t {
            return Err(FusionError::NonIncreasingTime);
        }
        let dt = s.t - last_t;
        // The interval in Q62 s: converted (and checked against max_dt) when it differs
        // from the last one, a steady sample rate converts it once.
        let d = if dt.nanos() == self.dt_nanos {
            self.dt_q62
        } else {
            match dt.to_secs_q62() {
                Some(d) if dt <= self.max_dt => {
                    self.dt_nanos = dt.nanos();
                    self.dt_q62 = d;
                    d
                }
                _ => {
                    self.restart(s);
                    return Ok(Update::Gap);
                }
            }
        };
        // dt < 1 s: d < 2^62, plus a remainder < 2^30 — no overflow, and the quotient
        // fits u32 (it is below 2^32).
        let total = d + self.dt_residual;
        let dt_q = (total >> 30).min(u32::MAX as u64);
        self.dt_residual = total - (dt_q << 30);
        let dt_q = dt_q as u32;
        // Without the rest bias the rate is the sample's (ω − 0 saturates nowhere).
        let rate = match self.rest.as_mut() {
            Some(r) => s.gyro.saturating_sub(r.update(s, dt)),
            None => s.gyro,
        };
        let c = self.correction.rate_correction(self.q, s, dt_q);
        let b = rate.to_bits();
        let a = match self.gyro_sample {
            GyroSample::Instant => self.last_rate.to_bits(),
            GyroSample::IntervalMean => b,
        };
        let delta = Self::half_angle_q58(a, b, c, dt_q);
        let q_pred = self.integrate(delta);
        self.q = self.correction.post_step(self.q, q_pred, s, dt_q);
        self.last_t = Some(s.t);
        self.last_rate = rate;
        Ok(Update::Integrated)
    }

    fn orientation(&self) -> Quat {
        self.q
    }

    fn gyro_bias(&self) -> Vec3<Rate> {
        self.rest.as_ref().map_or(Vec3::<Rate>::ZERO, |r| r.bias())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_constant(rate: [f64; 3], n: usize, dt_s: f64) -> Quat {
        let mut f = Fusion::new(
            FusionParams {
                rest: None,
                ..Default::default()
            },
            NoCorrection,
        );
        for k in 0..=n {
            let s = ImuSample::from_f64(k as f64 * dt_s, rate, None, None);
            f.update(&s).unwrap();
        }
        f.orientation()
    }

    #[test]
    fn constant_rate_integrates_to_the_analytic_angle() {
        // 1 rad/s about z for 10 s at 1 kHz: 10 rad, i.e. 10 − 2π·1 = 3.7168 rad.
        let q = run_constant([0.0, 0.0, 1.0], 10_000, 1e-3).to_f64();
        let want = [(5.0f64).cos(), 0.0, 0.0, (5.0f64).sin()];
        let err = (0..4).map(|i| (q[i] - want[i]).abs()).fold(0.0, f64::max);
        let err2 = (0..4).map(|i| (q[i] + want[i]).abs()).fold(0.0, f64::max);
        // The rate 1 rad/s is exact in Q25 and 1 ms is exact to 2^-32 s·10^-10; error
        // feedback keeps the angle exact to ~1e-9 rad after 10 000 steps (measured
        // 1.3·10⁻⁹ with Integration::StepQ36).
        assert!(err.min(err2) < 4e-9, "{q:?}");
    }

    #[test]
    fn steps_beyond_the_series_window_take_the_general_path() {
        // At 500 Hz: 10 rad/s (θ = 0.01, inside 2^-5) and 40 rad/s (θ = 0.04, outside),
        // 1 s each; then both interleaved in runs of 7 samples.
        for (rate, want_half) in [(10.0, 5.0f64), (40.0, 20.0)] {
            let q = run_constant([0.0, 0.0, rate], 500, 2e-3).to_f64();
            let want = [want_half.cos(), 0.0, 0.0, want_half.sin()];
            let err = (0..4).map(|i| (q[i] - want[i]).abs()).fold(0.0, f64::max);
            let err2 = (0..4).map(|i| (q[i] + want[i]).abs()).fold(0.0, f64::max);
            // Measured: 2.3·10⁻⁹ (series) and 3.2·10⁻⁹ (general path, its error
            // feedback kept from step to step).
            assert!(err.min(err2) < 1e-8, "{rate} rad/s: {q:?}");
        }
        let mut f = Fusion::new(
            FusionParams {
                rest: None,
                ..Default::default()
            },
            NoCorrection,
        );
        for k in 0..=2000 {
            let w = if (k / 7) % 2 == 0 { 10.0 } else { 40.0 };
            f.update(&ImuSample::from_f64(
                k as f64 * 1e-3,
                [w, 0.0, 0.0],
                None,
                None,
            ))
            .unwrap();
        }
        let n: f64 = f.orientation().to_f64().iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-8, "|q|² = {n}");
    }

    #[test]
    fn error_feedback_removes_the_systematic_rounding() {
        // A slow, noise-free rate whose per-step increment is not a whole Q30 unit:
        // 1e-4 rad/s at 1 kHz is 53.687 Q30 units of half angle per step.
        let n = 100_000;
        let q = run_constant([1e-4, 0.0, 0.0], n, 1e-3);
        let w_q25 = Vec3::<Rate>::from_f64([1e-4, 0.0, 0.0]).to_f64()[0];
        let want = w_q25 * (n as f64) * 1e-3 / 2.0; // half angle
        let got = q.to_f64()[1].asin();
        // Measured 6·10⁻¹⁰ rad after 100 s (the half angle 5·10⁻³ rad): below one Q30
        // unit. Without the error feedback of Integration::StepQ36's v (Q36) and q (Q30)
        // the per-step increment (53.7 Q30 units of half angle) would be rounded alike at
        // every step, an error of up to 0.5/53.7 of the angle.
        assert!((got - want).abs() < 4e-9, "{got} vs {want}");
    }

    #[test]
    fn rejects_old_samples_and_holds_through_gaps() {
        let mut f = Fusion::new(FusionParams::default(), NoCorrection);
        let s = |t: f64| ImuSample::from_f64(t, [0.0, 0.0, 1.0], None, None);
        assert_eq!(f.update(&s(0.0)), Ok(Update::Initialised));
        assert_eq!(f.update(&s(0.001)), Ok(Update::Integrated));
        assert_eq!(f.update(&s(0.001)), Err(FusionError::NonIncreasingTime));
        assert_eq!(f.update(&s(0.0005)), Err(FusionError::NonIncreasingTime));
        let q = f.orientation();
        assert_eq!(f.update(&s(0.5)), Ok(Update::Gap));
        assert_eq!(f.orientation(), q);
        assert_eq!(f.update(&s(0.501)), Ok(Update::Integrated));
    }
}
