//! Rest detection and the online gyro-bias estimate (ALGORITHMS.md, "Rest detection").
//!
//! A MEMS gyro's bias drifts with temperature; whenever the camera is still, the mean
//! gyro reading *is* the bias. Rest is declared when the gyro and the accelerometer
//! have both stayed close to their own low-pass values for `min_rest`:
//!
//! ```text
//! k = min(dt/τ_lp, 1);  ω_lp += k(ω − ω_lp);  a_lp += k(a − a_lp)
//! rest ⇔ |ω − ω_lp| < th_ω ∧ |a − a_lp| < th_a;   t_rest = rest ? t_rest + dt : 0
//! t_rest ≥ min_rest ⇒ b̂ += min(dt/τ_b, 1)(ω − b̂)
//! ```
//!
//! Fixed point: the low-pass states and b̂ carry 20 more fraction bits than the samples
//! (Rate Q25 → Q45, Accel Q23 → Q43). With k ≈ 10⁻³ an increment k·Δ would otherwise
//! vanish below one unit and stall the filter 1/(2k) units (15 µrad/s) from its input;
//! with the guard bits each increment is one 32 × 32-bit product of k and Δ rounded to
//! two sample units, so a state comes to within 2⁻²⁴ rad/s (6·10⁻⁸ rad/s) of a constant
//! input. The gains are computed once per interval length, b̂ is rounded to Rate only
//! when it is learned, and the accelerometer's deviation is only tested when the gyro's
//! says still (its low-pass is stepped either way).

use crate::imu::ImuSample;
use crate::math::q::sat32;
use crate::math::wide::{mul_i32, mul_u32};
use crate::math::{Rate, Vec3};
use crate::time::Duration;

/// Guard bits of the states.
const GUARD: u32 = 20;

/// Rest-detection parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RestParams {
    /// Low-pass time constant τ_lp (default 0.5 s).
    pub tau_lp: Duration,
    /// Gyro threshold th_ω, rad/s (default 9/256 = 0.03515625 ≈ 2 °/s).
    pub gyro_threshold: Rate,
    /// Accelerometer threshold th_a, m/s² (default 0.5) as [`crate::math::Accel`].
    pub accel_threshold: crate::math::Accel,
    /// Time at rest before the bias is learned (default 1.5 s).
    pub min_rest: Duration,
    /// Bias time constant τ_b (default 2 s).
    pub tau_bias: Duration,
}

impl RestParams {
    /// The defaults, evaluated at compile time (a run-time `lit` would link fixed's
    /// string parser: 31 KB of flash).
    pub const DEFAULT: Self = Self {
        tau_lp: Duration::from_millis(500),
        gyro_threshold: Rate::lit("0.03515625"),
        accel_threshold: crate::math::Accel::lit("0.5"),
        min_rest: Duration::from_millis(1500),
        tau_bias: Duration::from_millis(2000),
    };
}

impl Default for RestParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RestBias {
    /// Time at rest before the bias is learned ([`RestParams::min_rest`]).
    min_rest: Duration,
    /// The thresholds th_ω, th_a in their raw units (≥ 0; [`RestParams`] keeps only what
    /// the update reads, the time constants are in the gains below).
    th_w: u32,
    th_a: u32,
    /// 1/τ_lp and 1/τ_b in Q16 (s⁻¹): at most 1000 s⁻¹ (τ ≥ 1 ms), so below 2²⁶.
    inv_tau_lp: u32,
    inv_tau_b: u32,
    /// The interval the gains below were computed for (ns; 0: none yet).
    gain_dt: i64,
    /// k = min(dt/τ_lp, 1) and min(dt/τ_b, 1) in Q30 for `gain_dt`: a steady sample rate
    /// computes them once.
    k_lp: i64,
    k_b: i64,
    /// th_ω² and th_a² in their raw units squared (< 2⁶²), squared once here rather than
    /// in every [`below`] test.
    th_w2: u64,
    th_a2: u64,
    w_lp: [i64; 3],
    a_lp: Option<[i64; 3]>,
    bias: [i64; 3],
    /// b̂ rounded to Rate (what [`RestBias::bias`] returns), updated with `bias`.
    bias_rate: Vec3<Rate>,
    t_rest: Duration,
    started: bool,
}

impl RestBias {
    /// A new estimator (bias zero).
    pub fn new(p: RestParams) -> Self {
        // 1/τ in Q16 from τ in ns: 2^16 · 10^9 / τ; τ ≥ 1 ms keeps it below 2^26.
        let inv = |d: Duration| {
            let n = d.nanos().max(1_000_000);
            ((65_536_000_000_000i64 + n / 2) / n) as u32
        };
        Self {
            min_rest: p.min_rest,
            th_w: p.gyro_threshold.to_bits().max(0) as u32,
            th_a: p.accel_threshold.to_bits().max(0) as u32,
            inv_tau_lp: inv(p.tau_lp),
            inv_tau_b: inv(p.tau_bias),
            gain_dt: 0,
            k_lp: 0,
            k_b: 0,
            th_w2: squared(p.gyro_threshold.to_bits()),
            th_a2: squared(p.accel_threshold.to_bits()),
            w_lp: [0; 3],
            a_lp: None,
            bias: [0; 3],
            bias_rate: Vec3::<Rate>::ZERO,
            t_rest: Duration::ZERO,
            started: false,
        }
    }

    /// Re-initialises the low-pass states from `s` (first sample, or after a gap);
    /// the bias estimate is kept.
    pub fn restart(&mut self, s: &ImuSample) {
        self.w_lp = s.gyro.to_bits().map(|v| (v as i64) << GUARD);
        self.a_lp = s.accel.map(|a| a.to_bits().map(|v| (v as i64) << GUARD));
        self.t_rest = Duration::ZERO;
        self.started = true;
    }

    /// Whether the last sample was part of a rest long enough to learn the bias.
    pub fn learning(&self) -> bool {
        self.t_rest >= self.min_rest
    }

    /// The bias estimate b̂ rounded to [`Rate`].
    pub fn bias(&self) -> Vec3<Rate> {
        self.bias_rate
    }

    /// Takes sample k (interval `dt`); returns b̂_k.
    pub fn update(&mut self, s: &ImuSample, dt: Duration) -> Vec3<Rate> {
        if !self.started {
            self.restart(s);
            return self.bias();
        }
        if dt.nanos() != self.gain_dt {
            // dt in Q32 s, rounded (dt < 1 s: the driver has checked it against max_dt).
            let dt_q = dt.to_secs_q32().unwrap_or(u32::MAX);
            self.k_lp = gain_q30(dt_q, self.inv_tau_lp);
            self.k_b = gain_q30(dt_q, self.inv_tau_b);
            self.gain_dt = dt.nanos();
        }
        let w = s.gyro.to_bits().map(|v| (v as i64) << GUARD);
        low_pass(&mut self.w_lp, w, self.k_lp);
        let gyro_still = below(w, self.w_lp, self.th_w, self.th_w2);
        let accel_still = match (s.accel, self.a_lp.as_mut()) {
            (Some(a), Some(lp)) => {
                let a = a.to_bits().map(|v| (v as i64) << GUARD);
                low_pass(lp, a, self.k_lp);
                // Only asked when the gyro is still (the state is updated either way).
                gyro_still && below(a, *lp, self.th_a, self.th_a2)
            }
            (Some(a), None) => {
                // The accelerometer appeared after the start: initialise its state.
                self.a_lp = Some(a.to_bits().map(|v| (v as i64) << GUARD));
                true
            }
            _ => true,
        };
        self.t_rest = if gyro_still && accel_still {
            self.t_rest + dt
        } else {
            Duration::ZERO
        };
        if self.learning() {
            low_pass(&mut self.bias, w, self.k_b);
            // |b̂| < 2^51 (see `low_pass`): the rounded value fits i32, sat32 only
            // documents it.
            self.bias_rate = Vec3::<Rate>::from_bits(
                self.bias.map(|b| sat32((b + (1 << (GUARD - 1))) >> GUARD)),
            );
        }
        self.bias_rate
    }
}

/// k = min(dt · (1/τ), 1) in Q30: Q32 × Q16 = Q48, >> 18; one 32 × 32-bit product
/// (dt < 2^32, 1/τ < 2^26).
fn gain_q30(dt_q: u32, inv_tau_q16: u32) -> i64 {
    (((mul_u32(dt_q, inv_tau_q16) + (1 << 17)) >> 18) as i64).min(1 << 30)
}

/// x += k (target − x), k in Q30 in [0, 1].
///
/// Bounds that make plain arithmetic exact: every target is a raw i32 with GUARD = 20
/// bits appended, so |target| < 2^51; x starts at a target (or 0) and each step moves it
/// a fraction k ≤ 1 of the way to the next one, so it stays inside their range and
/// |target − x| < 2^52 — no saturation is needed anywhere.
///
/// One 32 × 32-bit product per component: the difference (|·| < 2^52) is rounded to 22
/// bits fewer (a rate's Q45 to Q23: |·| < 2^30 + 1) and k·Δ formed from that, then
/// carried back to the state's format. A constant target is so approached to within two
/// sample units (2⁻²⁴ rad/s = 6·10⁻⁸ rad/s, 2.4·10⁻⁷ m/s²), where a split product of the
/// whole difference would cost two; with a noisy input the rounding averages out.
fn low_pass(x: &mut [i64; 3], target: [i64; 3], k: i64) {
    let k = k as i32;
    for i in 0..3 {
        // |target − x| < 2^52: rounded and shifted by 22 it fits i32.
        let d = ((target[i] - x[i] + (1 << 21)) >> 22) as i32;
        // d (state >> 22) × k (Q30) is the increment with 30 − 22 = 8 extra bits
        // (|·| < 2^61): rounded >> 8.
        x[i] += (mul_i32(d, k) + (1 << 7)) >> 8;
    }
}

/// A threshold's square for [`below`] (negative counts as 0): th < 2³¹, so th² < 2⁶² is
/// one 32 × 32-bit product.
fn squared(threshold: i32) -> u64 {
    let th = threshold.max(0) as u32;
    mul_u32(th, th)
}

/// |a − b| < th (Euclidean), with a, b in guarded units (|a − b| < 2^52, see
/// [`low_pass`]), th ≥ 0 in the unguarded format's raw bits and `th2` its [`squared`].
fn below(a: [i64; 3], b: [i64; 3], th: u32, th2: u64) -> bool {
    // Any component at or above the threshold decides alone (tested as each is formed:
    // in motion the first usually does); otherwise each is below th < 2^31, its square
    // one 32 × 32-bit product below 2^62, and three sum in u64.
    let mut d = [0u64; 3];
    for i in 0..3 {
        d[i] = ((a[i] - b[i]) >> GUARD).unsigned_abs();
        if d[i] >= th as u64 {
            return false;
        }
    }
    let sq = |v: u64| mul_u32(v as u32, v as u32);
    sq(d[0]) + sq(d[1]) + sq(d[2]) < th2
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, g: [f64; 3]) -> ImuSample {
        ImuSample::from_f64(t, g, Some([0.0, 0.0, 9.81]), None)
    }

    #[test]
    fn learns_a_constant_bias_at_rest() {
        let mut r = RestBias::new(RestParams::default());
        let bias = [0.01, -0.02, 0.005];
        let dt = Duration::from_millis(1);
        r.restart(&sample(0.0, bias));
        // Learning starts after 1.5 s; 18.5 s more are 9 time constants τ_b = 2 s.
        for k in 1..20_000 {
            // A little deterministic "noise" around the bias.
            let n = ((k * 7919) % 13) as f64 * 1e-4 - 6e-4;
            let g = [bias[0] + n, bias[1] - n, bias[2] + 0.5 * n];
            r.update(&sample(k as f64 * 1e-3, g), dt);
        }
        let b = r.bias().to_f64();
        for i in 0..3 {
            assert!((b[i] - bias[i]).abs() < 1e-4, "{b:?}");
        }
        assert!(r.learning());
    }

    #[test]
    fn does_not_learn_while_moving() {
        let mut r = RestBias::new(RestParams::default());
        let dt = Duration::from_millis(1);
        r.restart(&sample(0.0, [0.0; 3]));
        for k in 1..8000 {
            let t = k as f64 * 1e-3;
            let g = [
                0.5 * (2.0 * core::f64::consts::PI * 3.0 * t).sin(),
                0.0,
                0.0,
            ];
            r.update(&sample(t, g), dt);
            assert!(!r.learning(), "learned at t={t}");
        }
        assert_eq!(r.bias().to_f64(), [0.0; 3]);
    }

    #[test]
    fn low_pass_step_is_exact_to_two_sample_units() {
        for &(x0, t, k) in &[
            (0i64, (1i64 << 51) - 1, 1i64 << 30),
            (-(1i64 << 51), (1i64 << 51) - 1, 3),
            (12_345 << GUARD, -(987_654 << GUARD), 1 << 29),
            (5 << GUARD, 5 << GUARD, 2_147_484),
        ] {
            let mut x = [x0; 3];
            low_pass(&mut x, [t; 3], k);
            let want = x0 as f64 + (t - x0) as f64 * k as f64 / 2f64.powi(30);
            assert!(
                (x[0] as f64 - want).abs() <= (1 << GUARD) as f64,
                "{x0} {t} {k}"
            );
        }
    }
}
