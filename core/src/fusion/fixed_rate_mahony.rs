//! Mahony's explicit complementary filter at one fixed sample period: the form for an IMU
//! read from its FIFO at a constant output data rate (ODR), on a Cortex-M4's DSP
//! instructions.
//!
//! The equations are those of [`Mahony`](super::Mahony) (ALGORITHMS.md § Mahony), and of
//! the `ahrs` crate's `Mahony::update_imu`: with the predicted up v = R(q)ᵀẑ,
//!
//! ```text
//! e   = â × v                                   (â = a/|a|)
//! b_I = clamp(b_I + k_i·dt·e, ±limit)
//! ω'  = ω + k_p·e + b_I
//! q  ← normalise(q + ½ q ⊗ (0, ω')·dt)          (first-order integration)
//! ```
//!
//! What differs from [`Mahony`](super::Mahony), which integrates the midpoint rate of
//! the actual interval through the exponential map with error feedback: dt is the
//! constant ODR period, the step is first order (the ODR is ≥ 128 Hz, so
//! |ω'|·dt/2 < 0.25 and the step's own error is |ω'dt|³/24 per sample), and every
//! product is one rounding 32 × 32 → high-32 multiply (SMMULR / SMMLAR on Armv7E-M), 51
//! of them per update (45 with k_i = 0, whose integral term the step skips): 120 and 104
//! instructions on a Cortex-M4F, 1,149 and 1,019 on a Cortex-M0 (docs/on-target.md,
//! `mahony_fixed_rate` and `mahony_fixed_rate_p`). The rounding is to nearest, and
//! every constant factor is odd so that no product meets a tie: the errors are unbiased
//! and do not drift (a truncating multiply loses half a unit per product, a steady
//! rotation of the order of 10⁻⁶ rad/s at 1 kHz).
//!
//! A Cortex-M0 forms each of these products from four 16 × 16-bit MULS
//! ([`mul_hi_round_halves`](crate::math::wide::mul_hi_round_halves)). Other forms there
//! give the same bits with fewer instructions: a square needs three MULS
//! ([`sqr_hi_round`](crate::math::wide::sqr_hi_round)), a factor that fits 16 bits two
//! ([`mul_hi_round_mostly_short`](crate::math::wide::mul_hi_round_mostly_short), tested
//! at run time: the renormalisation's −ε/2 and the integral's increment, both small in
//! steady flight), and factors that their formats keep within ±(2³¹ − 2¹⁷) come from
//! balanced halves with no carry word
//! ([`mul_hi_round_bounded`](crate::math::wide::mul_hi_round_bounded),
//! [`sqr_hi_round_bounded`](crate::math::wide::sqr_hi_round_bounded): q and p, below
//! 1.2 in Q30; h, below 0.39 in Q32; â', below 2⁻⁸ in Q37; v; y₀ and the Newton step's
//! terms; k_p·dt), or, for b_I, a factor at most 2³⁰ − 2¹⁷
//! ([`mul_hi_round_by_moderate`](crate::math::wide::mul_hi_round_by_moderate): the
//! constant limit·dt/2).
//!
//! The Q formats of the update (raw i32 bits; x_Qn means x·2ⁿ):
//!
//! | quantity | format | range | resolution |
//! |---|---|---|---|
//! | q (state) | Q30 | [−2, 2) | 9.3·10⁻¹⁰ |
//! | b_I (state) | Q31 fraction of `integral_limit` | [−limit, limit) | limit·4.7·10⁻¹⁰ |
//! | ω, ω·dt/2 | [`Rate`] Q25 rad/s → Q32 rad | ±64 rad/s → ±0.25 rad | 3·10⁻⁸ rad/s, 2.3·10⁻¹⁰ rad |
//! | a, n² = Σ a² / 2³² | [`Accel`] Q23 m/s², Q14 (m/s²)² | ±256 m/s² | 1.2·10⁻⁷ m/s² |
//! | y ≈ 1/√x, x ∈ [1, 4) | Q30 | (0.5, 1] | 9.3·10⁻¹⁰ |
//! | â' = k_p·(dt/2)·â | Q37 | ±2⁻⁷ | 7.3·10⁻¹² |
//! | v | Q27 | ±1 | 7.5·10⁻⁹ |
//! | k_p·e·dt/2 and the half-angle h | Q32 rad | ±0.5 | 2.3·10⁻¹⁰ rad |

use crate::imu::ImuSample;
use crate::math::{Accel, Quat, Rate, Vec3};
use crate::time::{Duration, Instant};

use super::initial::initial_orientation;
use super::mahony::MahonyParams;
use super::{FusionError, OrientationFilter, Update};

use crate::math::q::seed_packed;
use crate::math::wide::{
    leading_zeros, mul_hi_round as mulhr, mul_hi_round_bounded as mulhr_b,
    mul_hi_round_by_moderate as mulhr_m, mul_hi_round_mostly_short as mulhr_s, sqr_hi_round as sqr,
    sqr_hi_round_bounded as sqr_b, MODERATE_MAX,
};

/// 1/√x in Q30 for x = n/2³⁰ ∈ [1, 4) (n ≥ 2³⁰): the seed of
/// [`inv_sqrt_q60_once`](crate::math::q::inv_sqrt_q60_once), one packed word and one
/// 16-bit product ([`seed_packed`], relative error δ ≤ 1.4·10⁻⁴), and one Newton step
/// y = y₀ + y₀(1 − x y₀²)/2 in rounding 32-bit products, whose relative error is
/// (3/2)δ² ≤ 3·10⁻⁸ plus the step's rounding (the correction's gain is off by that
/// fraction at most). An n outside the range (no direction: the caller zeroes the
/// gain) takes a seed of its own without a branch.
#[inline(always)]
fn rsqrt(n: u32) -> i32 {
    // y₀ ≤ 2³⁰ (1/√x ≤ 1): it fits i32.
    let y0 = seed_packed(n.wrapping_sub(1 << 30)) as i32;
    // x·y₀² in Q25 as (x·y₀)·y₀ (x in Q29 = n/2, x·y₀ in Q27 < 4); ≈ 1. Not x·(y₀²):
    // knowing both factors non-negative, the compiler makes that product an unsigned
    // multiply-accumulate with its rounding constant (three instructions on the M4F,
    // where SMMULR is one), and on the M0 the two products cost no more.
    let u = mulhr_b(mulhr((n >> 1) as i32, y0), y0);
    // (1 − x y₀²)/2 in Q32 = (1 − x y₀²) in Q31; |·| < 3·10⁻⁴.
    y0 + mulhr_b(y0, ((1 << 25) - u) << 6)
}

/// The leading zeros of n² = |a|²/2³² as the update uses them: only their even part
/// (lz & 30, and lz >> 1) and whether they lie in 2..=23. On Armv6-M, which has no CLZ
/// and counts by halving the range ([`leading_zeros`], about 25 instructions), an n² in
/// [2²⁰, 2²²) — |a| ∈ [8, 16) m/s², every sample of hover and of moderate flight — takes
/// 10 after one test: its count is 11 or 10, whose even parts are both 10. Elsewhere the
/// count itself (one CLZ).
#[inline(always)]
fn accel_leading_zeros(n2: u32) -> u32 {
    if cfg!(armv6m) {
        accel_leading_zeros_hinted(n2)
    } else {
        leading_zeros(n2)
    }
}

/// [`accel_leading_zeros`]'s Armv6-M form (compiled everywhere, for the test).
#[inline(always)]
fn accel_leading_zeros_hinted(n2: u32) -> u32 {
    if (n2 >> 20).wrapping_sub(1) < 3 {
        10
    } else {
        leading_zeros(n2)
    }
}

/// Marks the branch that calls it as the rare one, so that the common path falls
/// through: no taken branch for a valid accelerometer reading (one instruction per
/// update on the Cortex-M4F). `core::hint::cold_path` is this hint from Rust 1.95 on;
/// the workspace builds from 1.93.
#[cold]
#[inline(always)]
fn rare() {}

/// The update's constants, formed once from the gains and the period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct Gains {
    /// dt·2³⁸: ω (Q25) × this / 2³² is ω·dt/2 in Q32.
    half_dt: i32,
    /// limit·dt·2³²: b_I (Q31 of the limit) × this / 2³² is b_I·dt/2 in Q32.
    limit_half_dt: i32,
    /// k_p·dt·2³²: y (Q30) × this / 2³² × 2⁸ is k_p·(dt/2)·y·2³⁹ (see [`FixedRateMahony::step`]).
    kp_dt: i32,
    /// k_i/(k_p·limit)·2³²: k_p·e·dt/2 (Q32) × this / 2³² is the increment k_i·dt·e of
    /// b_I in its Q31 fraction of the limit.
    ki_over_kp_limit: i32,
}

/// Why a [`FixedRateMahony`] cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FixedRateError {
    /// The period is not in (0, 7.8125 ms): the ODR must be above 128 Hz (|ω|·dt/2 < 0.25
    /// for every rate the Q25 format holds, the first-order step's bound).
    Period,
    /// k_p·dt is not in (0, 2⁻⁷) (k_p > 0; at 1 kHz k_p < 7.8): the scaled direction
    /// k_p·(dt/2)·â must fit its Q37.
    Proportional,
    /// The integral limit is not in (0, 32) rad/s, or limit·dt is above (1 − 2⁻¹³)/4
    /// (its factor must be at most 2³⁰ − 2¹⁷ for the Cortex-M0's product).
    IntegralLimit,
    /// k_i is negative or not below k_p·limit/2 (the increment's factor k_i/(k_p·limit)
    /// must be below ½).
    Integral,
}

impl core::fmt::Display for FixedRateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Period => "the sample period must be in (0, 7.8125 ms): an ODR above 128 Hz",
            Self::Proportional => "k_p·dt must be in (0, 2^-7): k_p > 0 and, at 1 kHz, below 7.8",
            Self::IntegralLimit => {
                "the integral limit must be in (0, 32) rad/s, and limit·period at most 0.24997"
            }
            Self::Integral => "k_i must be ≥ 0 and below k_p·limit/2",
        })
    }
}

impl core::error::Error for FixedRateError {}

/// Mahony's filter at a fixed sample period. [`FixedRateMahony::step`] is the update of
/// one FIFO sample; the [`OrientationFilter`] impl adds the time handling of a logged
/// stream (the first sample aligns, an interval over `max_dt` holds).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FixedRateMahony {
    /// q = R_wc in Q30, kept normalised to within a rounding step.
    q: [i32; 4],
    /// b_I as a Q31 fraction of the limit: the saturating add is the clamp.
    integral: [i32; 3],
    k: Gains,
    /// The integral limit in [`Rate`] bits (Q25).
    limit: i32,
    max_dt: Duration,
    /// The previous sample's instant (None before the first sample).
    last: Option<Instant>,
}

impl FixedRateMahony {
    /// A filter with `p`'s gains at `period` (the ODR's period), starting at the identity.
    /// `max_dt` is the longest interval the [`OrientationFilter`] impl integrates as one
    /// period; a longer one holds the orientation.
    pub fn new(
        p: MahonyParams,
        period: Duration,
        max_dt: Duration,
    ) -> Result<Self, FixedRateError> {
        // dt in Q32 s; below 2⁻⁷ s so that dt·2³⁸ fits.
        let dt = match period.to_secs_q32() {
            Some(d) if d > 0 && d < 1 << 25 => d as i64,
            _ => return Err(FixedRateError::Period),
        };
        let kp = p.kp.to_bits() as i64; // Q16
        let ki = p.ki.to_bits() as i64; // Q16
        let lim = p.integral_limit.to_bits() as i64; // Q25

        // k_p·dt·2³² = kp_Q16·dt_Q32/2¹⁶ < 2²⁵ (k_p·dt < 2⁻⁷).
        let kp_dt = (kp * dt + (1 << 15)) >> 16;
        if kp <= 0 || kp_dt >= 1 << 25 || kp_dt == 0 {
            return Err(FixedRateError::Proportional);
        }
        // limit·dt·2³² = lim_Q25·dt_Q32/2²⁵ < 2³⁰ (limit < 32, dt < 2⁻⁷); below
        // MODERATE_MAX, the bound of its product on the M0 (limit·dt ≤ (1 − 2⁻¹³)/4),
        // which the odd constant below stays under (MODERATE_MAX is even).
        let limit_half_dt = (lim * dt + (1 << 24)) >> 25;
        if lim <= 0 || lim >= 32 << 25 || limit_half_dt >= MODERATE_MAX as i64 {
            return Err(FixedRateError::IntegralLimit);
        }
        // k_i/(k_p·limit)·2³² = ki_Q16·2³²·2²⁵/(kp_Q16·lim_Q25·2¹⁶)·2¹⁶… = ki·2⁵⁷/(kp·lim).
        let den = kp * lim; // < 2⁶²
        let ratio = ((ki as i128) << 57) / den as i128;
        if ki < 0 || ratio >= 1 << 31 {
            return Err(FixedRateError::Integral);
        }
        // Every constant is made odd (a change of at most 2⁻²⁴ of its value): then
        // round(x·K/2³²) never meets a tie (x·K ≡ 2³¹ mod 2³² needs x ≡ 2³¹ for an odd K,
        // and every x here is smaller). With an even K ties recur — for K = 2²⁹ (the
        // default k_i's factor) one increment in eight is a tie, rounded up — and their
        // half-unit bias, integrated into b_I, turns the heading: 135″ in 10 minutes.
        let odd = |v: i64| if v == 0 { 0 } else { (v | 1) as i32 };
        Ok(Self {
            q: Quat::IDENTITY.to_bits(),
            integral: [0; 3],
            k: Gains {
                half_dt: odd(dt << 6),
                limit_half_dt: odd(limit_half_dt),
                kp_dt: odd(kp_dt),
                ki_over_kp_limit: odd(ratio as i64),
            },
            limit: lim as i32,
            max_dt,
            last: None,
        })
    }

    /// Sets the orientation (the integral term is kept).
    pub fn set_orientation(&mut self, q: Quat) {
        self.q = q.to_bits();
    }

    /// The integral term b_I (rad/s), rounded to [`Rate`].
    pub fn integral(&self) -> Vec3<Rate> {
        // b_I·limit: Q31 × Q25 → Q25 by >> 31, rounded; |·| ≤ limit < 32.
        Vec3::<Rate>::from_bits(
            self.integral
                .map(|b| ((b as i64 * self.limit as i64 + (1 << 30)) >> 31) as i32),
        )
    }

    /// One sample of the FIFO: gyro ω (rad/s) and specific force a (m/s²), camera axes.
    /// A specific force outside [0.125, 256) m/s² (free fall, or a saturated sensor) gives
    /// no direction: the integral term still applies, the gyro is integrated.
    #[inline]
    pub fn step(&mut self, gyro: &Vec3<Rate>, accel: &Vec3<Accel>) {
        // The terms are formed in the order that keeps the fewest values live (the
        // Cortex-M4F has 13 registers free, r7 being the frame pointer, and q, the
        // pointers and the partial products fill them): â', then v from q one component
        // at a time into the cross product, then the integral (which needs k_p·e·dt/2
        // alone), then the gyro. Every sum is exact, so the order does not change the
        // bits.
        let [ax, ay, az] = accel.to_bits();
        // n² = |a|²/2³² in Q14; each term ≤ 2³⁰, the sum < 2³² as u32.
        let n2 = (sqr(ax) as u32)
            .wrapping_add(sqr(ay) as u32)
            .wrapping_add(sqr(az) as u32);
        // n² ∈ [2⁸, 2³⁰) ⇔ |a| ∈ [0.125, 256) m/s² ⇔ 2 ≤ clz ≤ 23. Without a direction
        // â' is zero, which zeroes the correction and the increment below.
        let lz = accel_leading_zeros(n2);
        let a = if lz.wrapping_sub(2) < 22 {
            // x = n²·2^s/2³⁰ ∈ [1, 4) with s even; |a|·2^k has length √x·2³⁰,
            // k = s/2 − 1 = (clz − 2)/2 ∈ [0, 10] (< 2³¹ per component: a component of
            // 2^(32 − s/2) would make n²·2^s ≥ 2³²).
            let y = rsqrt(n2 << (lz & 30));
            // k_p·(dt/2)·y·2³⁹: < 2³¹ because k_p·dt < 2⁻⁷ and y ≤ 1.
            let yk = mulhr_b(y, self.k.kp_dt) << 8;
            let sh = (lz - 2) >> 1;
            // â' = k_p·(dt/2)·â in Q37.
            [
                mulhr(ax << sh, yk),
                mulhr(ay << sh, yk),
                mulhr(az << sh, yk),
            ]
        } else {
            rare();
            [0; 3]
        };
        let [q0, q1, q2, q3] = self.q;
        // v = R(q)ᵀẑ in Q27 (Q30 × Q30 → Q28 of the half): 2(q1q3 − q0q2),
        // 2(q0q1 + q2q3), 1 − 2(q1² + q2²) (q unit); k_p·e·dt/2 = â' × v in Q32
        // (Q37 × Q27 / 2³²; |·| < 2⁻⁷), its terms added as each v_j is formed.
        let v2 = (1 << 27) - (sqr_b(q1) + sqr_b(q2));
        let mut hc0 = mulhr_b(a[1], v2);
        let mut hc1 = -mulhr_b(a[0], v2);
        let v1 = mulhr_b(q0, q1) + mulhr_b(q2, q3);
        hc0 -= mulhr_b(a[2], v1);
        let mut hc2 = mulhr_b(a[0], v1);
        let v0 = mulhr_b(q1, q3) - mulhr_b(q0, q2);
        hc1 += mulhr_b(a[2], v0);
        hc2 -= mulhr_b(a[1], v0);
        // h = ω'·dt/2 = k_p·e·dt/2 + b_I·dt/2 + ω·dt/2 in Q32: each term is bounded
        // (2⁻⁷, 0.125, 0.25), so the sum is within ±0.39.
        let [mut h0, mut h1, mut h2] = [hc0, hc1, hc2];
        // b_I += k_i·dt·e, clamped to ±limit by the saturation of its Q31. With k_i = 0
        // b_I stays zero and its terms are skipped (the same bits). The increment's
        // factor k_p·e·dt/2 is below 2¹⁵ raw for |e| < 0.03 rad at the default k_p: a
        // 16-bit factor in steady flight.
        if self.k.ki_over_kp_limit != 0 {
            let [b0, b1, b2] = self.integral;
            let b = [
                b0.saturating_add(mulhr_s(self.k.ki_over_kp_limit, hc0)),
                b1.saturating_add(mulhr_s(self.k.ki_over_kp_limit, hc1)),
                b2.saturating_add(mulhr_s(self.k.ki_over_kp_limit, hc2)),
            ];
            self.integral = b;
            h0 += mulhr_m(b[0], self.k.limit_half_dt);
            h1 += mulhr_m(b[1], self.k.limit_half_dt);
            h2 += mulhr_m(b[2], self.k.limit_half_dt);
        }
        let w = gyro.to_bits();
        h0 += mulhr(w[0], self.k.half_dt);
        h1 += mulhr(w[1], self.k.half_dt);
        h2 += mulhr(w[2], self.k.half_dt);
        // q + q ⊗ (0, h): Q30 × Q32 / 2³² = Q30; |p| ≤ |q|·√(1 + |h|²) < 1.2.
        let p = [
            q0 - mulhr_b(q1, h0) - mulhr_b(q2, h1) - mulhr_b(q3, h2),
            q1 + mulhr_b(q0, h0) + mulhr_b(q2, h2) - mulhr_b(q3, h1),
            q2 + mulhr_b(q0, h1) - mulhr_b(q1, h2) + mulhr_b(q3, h0),
            q3 + mulhr_b(q0, h2) + mulhr_b(q1, h1) - mulhr_b(q2, h0),
        ];
        // |p|² = 1 + ε in Q28; p·(1 − ε/2) is |p|⁻¹·p to O(ε²), and n(3 − n)²/4 ≤ 1 for
        // every n, so |q| never grows. −ε/2 in Q32 = (1 − |p|²)·2³¹.
        let [p0, p1, p2, p3] = p;
        let n = sqr_b(p0) + sqr_b(p1) + sqr_b(p2) + sqr_b(p3);
        // |ε/2| < 2⁻¹⁷ (|h| < 3.9·10⁻³, |ω'| < 7.8 rad/s at 1 kHz) makes m a 16-bit
        // factor: half the partial products on a Cortex-M0, the same value.
        let m = ((1 << 28) - n) << 3;
        self.q = [
            p0 + mulhr_s(p0, m),
            p1 + mulhr_s(p1, m),
            p2 + mulhr_s(p2, m),
            p3 + mulhr_s(p3, m),
        ];
    }
}

impl OrientationFilter for FixedRateMahony {
    /// The first sample aligns the orientation with its accelerometer reading; every later
    /// one is one [`FixedRateMahony::step`] of the period (a FIFO's samples are one period
    /// apart by construction; the timestamps only order them), except after an interval
    /// over `max_dt`, where the orientation is held. Without an accelerometer reading the
    /// gyro alone is integrated.
    fn update(&mut self, s: &ImuSample) -> Result<Update, FusionError> {
        let Some(last) = self.last else {
            self.q = initial_orientation(s.accel).to_bits();
            self.last = Some(s.t);
            return Ok(Update::Initialised);
        };
        if s.t <= last {
            return Err(FusionError::NonIncreasingTime);
        }
        self.last = Some(s.t);
        if s.t - last > self.max_dt {
            return Ok(Update::Gap);
        }
        let none = Vec3::<Accel>::from_bits([0; 3]);
        self.step(&s.gyro, s.accel.as_ref().unwrap_or(&none));
        Ok(Update::Integrated)
    }

    fn orientation(&self) -> Quat {
        // Normalised to within a rounding step by every update; the general normalisation
        // here keeps the returned value a unit quaternion whatever the state.
        Quat::from_bits(self.q).unwrap_or(Quat::IDENTITY)
    }

    /// No rest detector: zero (the integral term is [`FixedRateMahony::integral`]).
    fn gyro_bias(&self) -> Vec3<Rate> {
        Vec3::<Rate>::from_bits([0; 3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::wide::BOUNDED_MAX;
    use fixed::types::I16F16;

    fn filter(kp: &str, ki: &str) -> FixedRateMahony {
        let p = MahonyParams {
            kp: I16F16::from_str(kp).unwrap(),
            ki: I16F16::from_str(ki).unwrap(),
            ..MahonyParams::DEFAULT
        };
        FixedRateMahony::new(p, Duration::from_millis(1), Duration::from_millis(100)).unwrap()
    }

    #[test]
    fn the_seed_table_and_one_newton_step_give_the_inverse_root() {
        // Over x ∈ [1, 4): the relative error of y is (3/2)(9.2·10⁻⁵)² ≈ 1.3·10⁻⁸ plus
        // the rounding of the step's Q25 and Q30.
        let mut worst = 0f64;
        for k in 0..100_000u64 {
            let n = (1u64 << 30) + k * ((3u64 << 30) / 100_000);
            let x = n as f64 / (1u64 << 30) as f64;
            let y = rsqrt(n as u32) as f64 / (1u64 << 30) as f64;
            worst = worst.max((y * x.sqrt() - 1.0).abs());
        }
        assert!(worst < 1e-7 && worst > 1e-10, "worst {worst}");
    }

    #[test]
    fn the_factors_of_the_bounded_products_stay_within_their_bounds_at_the_extremes() {
        // The largest constants `new` accepts: 128 Hz (7.812 ms), k_p·dt just below 2⁻⁷,
        // the integral limit at limit·dt's bound, k_i at its own; and the largest inputs:
        // a Q25 rate of 64 rad/s on every axis, b_I saturated.
        let dt = Duration::from_micros(7812);
        let p = MahonyParams {
            kp: I16F16::from_num(0.99 / 128.0 / 0.007812),
            ki: I16F16::from_num(0.49 * 0.99 / 128.0 / 0.007812 * 31.99),
            integral_limit: Rate::from_num(31.99),
        };
        let f = FixedRateMahony::new(p, dt, Duration::from_millis(100)).unwrap();
        let k = f.k;
        assert!(k.limit_half_dt <= MODERATE_MAX, "{}", k.limit_half_dt);
        // h = k_p·e·dt/2 + ω·dt/2 + b_I·dt/2, each term at its largest: |â' × v| < 2²⁵.
        let h = (1i64 << 25)
            + mulhr(i32::MAX, k.half_dt) as i64
            + mulhr_m(i32::MAX, k.limit_half_dt) as i64;
        assert!(h <= BOUNDED_MAX as i64, "h {h}");
        // â' = a·2^sh times yk = k_p·(dt/2)·y·2³⁹ with y = 1/√x and |a·2^sh| = √x·2³⁰:
        // k_p·(dt/2)·â in Q37, below 2²⁹ (y is above 1/√x by at most 3·10⁻⁸), at x = 1
        // and at x → 4 alike.
        for (a, y) in [(1 << 30, 1 << 30), (i32::MAX, 1 << 29)] {
            let yk = mulhr_b(y, k.kp_dt) << 8;
            let a_scaled = mulhr(a, yk);
            assert!(a_scaled.abs() <= (1 << 29) + 64, "â' {a_scaled}");
        }
        // p = q + q ⊗ (0, h) for a unit q: |p| ≤ √(1 + |h|²) in Q30.
        let hf = h as f64 / 2f64.powi(32);
        assert!((1.0 + 3.0 * hf * hf).sqrt() * 2f64.powi(30) < BOUNDED_MAX as f64);
    }

    #[test]
    fn the_hinted_leading_zeros_agree_in_what_the_update_uses() {
        // The even part, the half and the validity range of the count, for every n² at
        // the edges of the hinted range and a sweep over all magnitudes.
        let edges = [
            0,
            1,
            (1 << 20) - 1,
            1 << 20,
            (1 << 21) - 1,
            1 << 21,
            (1 << 22) - 1,
        ];
        let sweep =
            (0..32).flat_map(|k| [1u32 << k, (1u32 << k) | ((1 << k) - 1), (3u32 << k) >> 1]);
        for n2 in edges.into_iter().chain(sweep).chain([1 << 22, u32::MAX]) {
            let (a, b) = (accel_leading_zeros_hinted(n2), n2.leading_zeros());
            assert_eq!(a & 30, b & 30, "{n2}");
            assert_eq!(a >> 1, b >> 1, "{n2}");
            assert_eq!(a.wrapping_sub(2) < 22, b.wrapping_sub(2) < 22, "{n2}");
        }
        // The hint holds exactly |a| ∈ [8, 16) m/s².
        for (a, hinted) in [
            (7.99, false),
            (8.01, true),
            (9.81, true),
            (15.99, true),
            (16.01, false),
        ] {
            let n2 = (a * a * (1u64 << 14) as f64) as u32;
            assert_eq!((n2 >> 20).wrapping_sub(1) < 3, hinted, "{a}");
        }
    }

    #[test]
    fn converges_from_a_wrong_tilt_at_the_rate_of_kp() {
        let mut f = filter("2", "0");
        let tilt = 20f64.to_radians();
        f.set_orientation(
            Quat::from_f64([(tilt / 2.0).cos(), (tilt / 2.0).sin(), 0.0, 0.0]).unwrap(),
        );
        let g = Vec3::<Rate>::from_bits([0; 3]);
        let a = Vec3::<Accel>::from_f64([0.0, 0.0, 9.81]);
        let err = |f: &FixedRateMahony| {
            let q = f.orientation().to_f64();
            // The tilt of the camera's z from the world's: 2·asin(|(x, y)| of the half-angle).
            2.0 * q[1].hypot(q[2]).asin()
        };
        for _ in 0..500 {
            f.step(&g, &a);
        }
        // After 0.5 s = one time constant 1/k_p: e⁻¹ of the tilt, to the small-angle
        // non-linearity of e = sin θ (a slower start from 20°).
        let r = err(&f) / tilt;
        assert!((0.33..0.40).contains(&r), "left {r}");
        for _ in 0..4500 {
            f.step(&g, &a);
        }
        assert!(
            err(&f).to_degrees() < 1e-3,
            "tilt {}°",
            err(&f).to_degrees()
        );
    }

    #[test]
    fn the_integral_learns_a_gyro_bias_and_stops_at_its_limit() {
        // A 0.02 rad/s bias on x while level: b_I → −bias (the tilt it causes is seen).
        // k_p = 1, k_i = 0.06: the loop's slow pole is at 0.5 − √(0.25 − 0.06) = 0.064/s,
        // so 120 s leave e⁻⁷·⁷ of the bias.
        let mut f = filter("1", "0.06");
        let g = Vec3::<Rate>::from_f64([0.02, 0.0, 0.0]);
        let a = Vec3::<Accel>::from_f64([0.0, 0.0, 9.81]);
        for _ in 0..120_000 {
            f.step(&g, &a);
        }
        let b = f.integral().to_f64();
        assert!((b[0] + 0.02).abs() < 2e-4 && b[1].abs() < 2e-4, "{b:?}");
        // A bias beyond the 0.125 rad/s limit: b_I stops at −0.125.
        let g = Vec3::<Rate>::from_f64([0.5, 0.0, 0.0]);
        for _ in 0..60_000 {
            f.step(&g, &a);
        }
        let b = f.integral().to_f64();
        assert!((b[0] + 0.125).abs() < 1e-8, "{b:?}");
    }

    #[test]
    fn without_a_direction_the_gyro_alone_is_integrated() {
        // 1 rad/s about z for 1 s with no accelerometer, in free fall (0.05 m/s²) and
        // beyond 256 m/s² (283): 1 rad of yaw.
        for a in [[0.0; 3], [0.0, 0.0, 0.05], [200.0, 200.0, 0.0]] {
            let mut f = filter("0.5", "0");
            let g = Vec3::<Rate>::from_f64([0.0, 0.0, 1.0]);
            let a = Vec3::<Accel>::from_f64(a);
            for _ in 0..1000 {
                f.step(&g, &a);
            }
            let q = f.orientation().to_f64();
            let yaw = 2.0 * q[3].atan2(q[0]);
            // First order: tan(|h|) per step → 1000·atan(5·10⁻⁴)·2 = 1 − 8·10⁻⁸.
            assert!((yaw - 1.0).abs() < 1e-6, "yaw {yaw}");
        }
    }

    #[test]
    fn extreme_inputs_keep_a_unit_quaternion() {
        let mut f = filter("7", "0.4");
        let g = Vec3::<Rate>::from_bits([i32::MAX, i32::MIN, i32::MAX]);
        for a in [[i32::MAX; 3], [i32::MIN; 3], [0, 0, i32::MIN], [1, -1, 1]] {
            for _ in 0..1000 {
                f.step(&g, &Vec3::<Accel>::from_bits(a));
                let n: f64 =
                    f.q.iter()
                        .map(|&c| (c as f64 / (1u64 << 30) as f64).powi(2))
                        .sum();
                assert!((0.8..=1.0 + 1e-8).contains(&n), "|q|² {n}");
            }
        }
    }

    #[test]
    fn bad_gains_and_periods_are_refused() {
        let with = |kp: &str, ki: &str, limit: f64| MahonyParams {
            kp: I16F16::from_str(kp).unwrap(),
            ki: I16F16::from_str(ki).unwrap(),
            integral_limit: Rate::from_num(limit),
        };
        // (k_p, k_i, limit, period ms, verdict); k_p·limit/2 = 0.03125 for k_p = 0.5 and
        // the default limit 0.125.
        let cases = [
            (
                with("0.5", "0.0078125", 0.125),
                8,
                Err(FixedRateError::Period),
            ),
            (
                with("0.5", "0.0078125", 0.125),
                0,
                Err(FixedRateError::Period),
            ),
            (with("0", "0", 0.125), 1, Err(FixedRateError::Proportional)),
            (with("8", "0", 0.125), 1, Err(FixedRateError::Proportional)),
            (with("7.5", "0", 0.125), 1, Ok(())),
            (with("0.5", "0.031", 0.125), 1, Ok(())),
            (
                with("0.5", "0.0313", 0.125),
                1,
                Err(FixedRateError::Integral),
            ),
            (
                with("0.5", "-0.01", 0.125),
                1,
                Err(FixedRateError::Integral),
            ),
            (
                with("0.5", "0", 32.0),
                1,
                Err(FixedRateError::IntegralLimit),
            ),
        ];
        // limit·dt at the product's bound: 31.99 rad/s · 7.812 ms = 0.24991 is taken,
        // 31.999 rad/s · 7.812 ms = 0.249976 is not.
        let near = |limit: f64, us: i64| {
            let p = MahonyParams {
                integral_limit: Rate::from_num(limit),
                ..MahonyParams::DEFAULT
            };
            FixedRateMahony::new(p, Duration::from_micros(us), Duration::from_millis(100))
                .map(|_| ())
        };
        assert_eq!(near(31.99, 7812), Ok(()));
        assert_eq!(near(31.999, 7812), Err(FixedRateError::IntegralLimit));
        for (p, ms, verdict) in cases {
            let f = FixedRateMahony::new(p, Duration::from_millis(ms), Duration::from_millis(100));
            assert_eq!(f.map(|_| ()), verdict, "{p:?} at {ms} ms");
        }
    }

    #[test]
    fn a_stream_aligns_then_steps_and_holds_over_gaps() {
        let mut f = filter("0.5", "0");
        let s = |t_us: i64, wz: f64| ImuSample {
            t: Instant::from_micros(t_us),
            gyro: Vec3::<Rate>::from_f64([0.0, 0.0, wz]),
            accel: Some(Vec3::<Accel>::from_f64([0.0, 9.81, 0.0])),
            mag: None,
        };
        assert_eq!(f.update(&s(0, 0.0)), Ok(Update::Initialised));
        // Aligned: the measured up (camera y) is the world's z.
        let up = f.orientation().rotate(
            Vec3::<Accel>::from_f64([0.0, 1.0, 0.0])
                .normalize()
                .unwrap(),
        );
        assert!((up.to_f64()[2] - 1.0).abs() < 1e-8);
        assert_eq!(f.update(&s(0, 0.0)), Err(FusionError::NonIncreasingTime));
        assert_eq!(f.update(&s(1000, 1.0)), Ok(Update::Integrated));
        let q = f.orientation();
        assert_eq!(f.update(&s(200_000, 1.0)), Ok(Update::Gap));
        assert_eq!(f.orientation(), q);
    }
}
