//! Set-up arithmetic of the VQF-class filter: the few transcendental functions the
//! coefficients need, as f64 series (the core has no libm), and the quantisation of every
//! coefficient to the fixed grid the sample path uses.
//!
//! This runs once, when the first interval fixes the nominal sample period; on a
//! Cortex-M0 it is a few hundred soft-float operations. The f64 reference computes the
//! same coefficients with `std` and rounds them to the same grids (see ALGORITHMS.md,
//! "VQF: coefficients"): the two agree to the last bit except in the astronomically
//! unlikely case that a value falls within an f64 rounding error of a grid midpoint.

use crate::math::wide::{mul_i32, mul_u32};

/// exp(x) for |x| ≤ 700 by halving the argument below 2⁻⁴ and a 14-term Taylor series,
/// then squaring back (relative error a few 10⁻¹⁶ for the arguments used here).
pub fn exp_f64(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    let mut r = x;
    let mut k = 0;
    while !(-0.0625..=0.0625).contains(&r) && k < 16 {
        r *= 0.5;
        k += 1;
    }
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut i = 1;
    while i < 14 {
        term *= r / i as f64;
        sum += term;
        i += 1;
    }
    while k > 0 {
        sum *= sum;
        k -= 1;
    }
    sum
}

/// tan(x) for 0 ≤ x < π/2 from the sine and cosine series (30 terms each, exact to
/// rounding for |x| ≤ 1.6).
pub fn tan_f64(x: f64) -> f64 {
    let x2 = x * x;
    let (mut s, mut c) = (x, 1.0);
    let (mut ts, mut tc) = (x, 1.0);
    let mut n = 1;
    while n < 30 {
        let k = (2 * n) as f64;
        ts *= -x2 / (k * (k + 1.0));
        tc *= -x2 / ((k - 1.0) * k);
        s += ts;
        c += tc;
        n += 1;
    }
    s / c
}

/// √2.
pub const SQRT2: f64 = core::f64::consts::SQRT_2;

/// Rounds `x · 2^frac` to the nearest integer (ties away from zero), saturating to i64.
pub fn quantise(x: f64, frac: u32) -> i64 {
    let s = x * (1u64 << frac) as f64;
    let r = if s >= 0.0 { s + 0.5 } else { s - 0.5 };
    if r.is_nan() {
        0
    } else if r >= i64::MAX as f64 {
        i64::MAX
    } else if r <= i64::MIN as f64 {
        i64::MIN
    } else {
        r as i64
    }
}

/// A positive coefficient as a 31-bit mantissa and a binary exponent: m / 2^e, with m in
/// [2³⁰, 2³¹) (block floating point: full relative precision however small it is, and a
/// product with a 64-bit state is one 64 × 32-bit multiplication).
///
/// It also keeps the 64-bit host's form of the same value, M / 2⁶⁴ with M = m·2^(64−e)
/// (< 2⁶³ for 32 ≤ e ≤ 64; 0 otherwise), formed once here instead of per product.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Coef {
    /// Mantissa.
    m: i32,
    /// Exponent: the value is m / 2^e.
    e: u32,
    /// m·2^(64−e) when 32 ≤ e ≤ 64, else 0 ([`Coef::scale_wide`]). Only on 64-bit
    /// hosts: a 32-bit target uses the split form and keeps its RAM.
    #[cfg(target_pointer_width = "64")]
    wide: i64,
    /// The rounding term of the wide form: 2⁶³ (e > 32), 0 (e = 32: the split form's floor).
    #[cfg(target_pointer_width = "64")]
    round: u64,
}

/// A [`Coef`] in the 64-bit host's form M / 2⁶⁴ (M = m·2^(64−e) < 2⁶³) with its rounding
/// term (2⁶³, or 0 for e = 32): [`Wide::scale`] is [`Coef::scale`] bit for bit.
#[cfg(target_pointer_width = "64")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wide {
    m: i64,
    round: u64,
}

#[cfg(target_pointer_width = "64")]
impl Wide {
    /// ⌊(a·M + round)/2⁶⁴⌋: one 64 × 64 → 128-bit multiply and an add with carry (no
    /// overflow: |a·M| < 2¹²⁶).
    #[inline(always)]
    pub fn scale(self, a: i64) -> i64 {
        ((a as i128 * self.m as i128 + self.round as i128) >> 64) as i64
    }
}

impl Coef {
    /// The nearest coefficient to `x` > 0 (zero for x ≤ 0 or NaN): x is doubled until it
    /// reaches 2³⁰ (exact in f64), then rounded.
    pub fn from_f64(x: f64) -> Self {
        if x.is_nan() || x <= 0.0 {
            return Self::new(0, 32);
        }
        let mut y = x;
        let mut e = 0u32;
        while y < 1_073_741_824.0 && e < 62 {
            y *= 2.0;
            e += 1;
        }
        let mut m = (y + 0.5) as i64;
        if m >= 1 << 31 {
            m >>= 1;
            e = e.saturating_sub(1);
        }
        Self::new(m as i32, e)
    }

    /// The coefficient m / 2^e (0 ≤ m < 2³¹) with its wide form.
    const fn new(m: i32, e: u32) -> Self {
        #[cfg(target_pointer_width = "64")]
        {
            let wide = if m > 0 && 32 <= e && e <= 64 {
                (m as i64) << (64 - e)
            } else {
                0
            };
            let round = if e == 32 { 0 } else { 1 << 63 };
            Self { m, e, wide, round }
        }
        #[cfg(not(target_pointer_width = "64"))]
        {
            Self { m, e }
        }
    }

    /// The mantissa m.
    pub const fn mantissa(self) -> i32 {
        self.m
    }

    /// The exponent e (the value is m / 2^e).
    pub const fn exponent(self) -> u32 {
        self.e
    }

    /// The value (exact).
    pub fn to_f64(self) -> f64 {
        self.m as f64 / (1u64 << self.e) as f64
    }

    /// round(a · m / 2^e) for |a| < 2⁶² (ties up; e = 32: ⌊a · m / 2³²⌋, e = 0: a · m
    /// saturated).
    ///
    /// Two forms of one value: on a 64-bit host one 64 × 64 → 128-bit multiply (a single
    /// instruction there), on a 32-bit target [`Coef::scale_split`] (two 32 × 32-bit
    /// products). A test checks that they agree bit for bit.
    #[inline(always)]
    pub fn scale(self, a: i64) -> i64 {
        #[cfg(target_pointer_width = "64")]
        {
            self.scale_wide(a)
        }
        #[cfg(not(target_pointer_width = "64"))]
        {
            self.scale_split(a)
        }
    }

    /// [`Coef::scale`] by one 128-bit product. With p = a·m the split form computes
    /// ⌊p/2³²⌋ for e = 32 and ⌊(⌊p/2³²⌋ + 2^(s−1))/2^s⌋ = ⌊(p + 2^(e−1))/2^e⌋ for
    /// s = e − 32 > 0 (the floor of a floor by a whole divisor is the floor of the
    /// quotient). For 32 ≤ e ≤ 64 (every coefficient in (2⁻³⁴, 2)) both are the high half
    /// of a·M + c with M = m·2^(64−e) and c = 0 (e = 32) or 2⁶³ (e > 32): one multiply and
    /// one add with carry. Other exponents take the split form.
    #[cfg(target_pointer_width = "64")]
    #[inline(always)]
    pub fn scale_wide(self, a: i64) -> i64 {
        match self.wide() {
            Some(w) => w.scale(a),
            None => Self::scale_other(self.m, self.e, a),
        }
    }

    /// The wide form M / 2⁶⁴ when the exponent allows it (32 ≤ e ≤ 64), so that a caller
    /// scaling many states by one coefficient tests the form once.
    #[cfg(target_pointer_width = "64")]
    #[inline(always)]
    pub fn wide(self) -> Option<Wide> {
        (self.wide != 0).then_some(Wide {
            m: self.wide,
            round: self.round,
        })
    }

    /// The split form out of line: the exponents it serves here (the pass-through
    /// filter's α = 2, coefficients below 2⁻³⁴) are rare, and inlined its set-up would be
    /// hoisted into every caller.
    #[cfg(target_pointer_width = "64")]
    #[cold]
    #[inline(never)]
    fn scale_other(m: i32, e: u32, a: i64) -> i64 {
        // Scalars, not `self`: a by-reference argument would be copied out in every caller.
        Self::new(m, e).scale_split(a)
    }

    /// [`Coef::scale`] as a split 64 × 32-bit product when e ≥ 32 (the bits of a·m below
    /// 2³² are dropped before the final rounding, which leaves it exact: see
    /// [`Coef::scale_wide`]), a 128-bit one otherwise.
    #[inline(always)]
    pub fn scale_split(self, a: i64) -> i64 {
        let m = self.m as i64;
        if self.e >= 32 {
            // a = hi·2^32 + lo: |hi| < 2^30 and 0 ≤ lo < 2^32, and 0 ≤ m < 2^31, so both
            // partial products are single 32 × 32-bit multiplies, |hi·m| < 2^61 and
            // lo·m < 2^63: a·m / 2^32 = hi·m + lo·m / 2^32, |x| < 2^62, and neither the
            // sum nor the rounding bias (< 2^62) can overflow.
            let hi = (a >> 32) as i32;
            let lo = a as u32;
            let mu = self.m.max(0) as u32;
            let x = mul_i32(hi, self.m) + (mul_u32(lo, mu) >> 32) as i64;
            let s = self.e - 32;
            if s == 0 {
                x
            } else if s < 32 {
                // 33 ≤ e ≤ 63, coefficients in [2⁻³³, 1/4) (b₀ and α of every low-pass
                // the defaults use): the bias and the shift on 32-bit halves — the
                // same values, where a variable 64-bit shift is a call of `__aeabi_llsl` /
                // `__aeabi_lasr` on Armv6-M and a conditional sequence on the M4
                // (measured, VQF per update: M4F 5,917 → 5,509, M0 17,380 → 16,850).
                crate::math::wide::asr_lt32(x + ((1u32 << (s - 1)) as i64), s)
            } else if s < 63 {
                (x + (1 << (s - 1))) >> s
            } else {
                0
            }
        } else if self.e == 0 {
            a.saturating_mul(m)
        } else {
            super::butterworth::round_i128(a as i128 * m as i128, self.e)
        }
    }
}

/// The second-order Butterworth low-pass of time constant `tau` (cut-off
/// f_c = √2/(2π τ), ω₀ = √2/τ) discretised by the prewarped bilinear transform for the
/// sample period `dt`, as the pair (b₀, α) of the difference form used by
/// [`super::butterworth::Butterworth`]: b₀ = K²/(1 + √2K + K²) and
/// α = a₁ + 2 = (4K² + 2√2K)/(1 + √2K + K²) with K = tan(ω₀ dt/2), both quantised to
/// 31-bit [`Coef`]s. A cut-off near or above Nyquist (ω₀ dt/2 ∉ (0, 1.5)) falls back to
/// b₀ = 1/4, α = 2: `y[n] = (x[n] + 2x[n−1] + x[n−2])/4`, the biquad's zeros without its
/// poles (the exact limit b₀ = 1, α = 4 has a pole on z = −1 that rings on any rounding).
pub fn butterworth(tau: f64, dt: f64) -> (Coef, Coef) {
    let half = SQRT2 / tau * dt / 2.0;
    if !(half > 0.0 && half < 1.5) {
        return (Coef::from_f64(0.25), Coef::from_f64(2.0));
    }
    let k = tan_f64(half);
    let norm = 1.0 / (1.0 + SQRT2 * k + k * k);
    let b0 = k * k * norm;
    let alpha = (4.0 * k * k + 2.0 * SQRT2 * k) * norm;
    (Coef::from_f64(b0), Coef::from_f64(alpha))
}

/// 1 − exp(−dt/τ) in Q30 (the gain of a first-order low-pass), 1 for τ ≤ 0.
pub fn first_order_gain_q30(tau: f64, dt: f64) -> i64 {
    if tau <= 0.0 {
        return 1 << 30;
    }
    quantise(1.0 - exp_f64(-dt / tau), 30)
}

/// The smallest whole number of samples of period `dt` that spans `t` (at least 1).
pub fn samples_for(t: f64, dt: f64) -> u32 {
    let n = t / dt;
    let whole = n as u32; // truncates; saturates for huge n
    let whole = if (whole as f64) < n - 1e-9 {
        whole.saturating_add(1)
    } else {
        whole
    };
    whole.max(1)
}

/// The largest power of two D = 2^k, k ≤ 8, of samples of period `dt` that spans at most
/// `t` (with a 10⁻⁹ tolerance; k = 0 when even two samples exceed it): returns k.
pub fn block_shift(t: f64, dt: f64) -> u32 {
    let n = t / dt + 1e-9;
    let mut k = 0;
    while k < 8 && ((2u32 << k) as f64) <= n {
        k += 1;
    }
    k
}

/// The nominal sample period from a measured interval in Q32 seconds: rounded to a
/// whole microsecond, so that the reference (which sees the interval as an f64 of the
/// recording's timestamps) derives the same value.
pub fn nominal_period(dt_q32: u32) -> f64 {
    let us = dt_q32 as f64 / 4_294_967_296.0 * 1e6;
    let r = (us + 0.5) as u64;
    r.max(1) as f64 / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_shift_is_the_largest_power_of_two_within_the_period() {
        assert_eq!(block_shift(0.032, 0.0035), 3); // 8 × 3.5 ms = 28 ms
        assert_eq!(block_shift(0.032, 0.001), 5); // exactly 32 ms
        assert_eq!(block_shift(0.032, 0.000125), 8); // capped at 256
        assert_eq!(block_shift(0.0, 0.001), 0);
        assert_eq!(block_shift(0.0019, 0.001), 0);
        assert_eq!(block_shift(0.002, 0.001), 1);
        assert_eq!(block_shift(f64::NAN, 0.001), 0);
    }

    #[test]
    fn series_match_std() {
        for x in [-8.0, -3.0, -1.0, -1e-3, 0.0, 1e-6, 0.3, 2.0] {
            let (a, b) = (exp_f64(x), x.exp());
            assert!(((a - b) / b).abs() < 1e-14, "exp {x}: {a} {b}");
        }
        for x in [1e-7, 1e-3, 0.1, 0.7, 1.2, 1.5] {
            let (a, b) = (tan_f64(x), x.tan());
            assert!(((a - b) / b).abs() < 1e-14, "tan {x}: {a} {b}");
        }
    }

    #[cfg(target_pointer_width = "64")]
    #[test]
    fn the_wide_product_is_the_split_one() {
        // Coefficients across every exponent the sample path meets (and both sides of
        // the wide form's range), states up to the filter's bound 2^55 and beyond.
        let coefs = [
            1e-12, 3e-11, 1e-9, 2.5e-6, 1.2e-4, 0.0123, 0.25, 0.49, 0.9999, 1.0, 1.5, 2.0, 3.0,
        ];
        let mut states = vec![0i64, 1, -1, 12_345, -987_654_321, (1 << 55) - 7, -(1 << 55)];
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..2000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            states.push((x as i64) >> (2 + (x % 40)));
        }
        for &c in &coefs {
            let k = Coef::from_f64(c);
            for &a in &states {
                assert_eq!(k.scale_wide(a), k.scale_split(a), "{c} · {a}");
            }
        }
    }

    #[test]
    fn butterworth_coefficients_match_the_bilinear_design() {
        let dt = 0.0035;
        let (b0, alpha) = butterworth(3.0, dt);
        let k = (SQRT2 / 3.0 * dt / 2.0).tan();
        let norm = 1.0 / (1.0 + SQRT2 * k + k * k);
        let a1 = 2.0 * (k * k - 1.0) * norm;
        assert!((b0.to_f64() / (k * k * norm) - 1.0).abs() < 1e-9);
        assert!((alpha.to_f64() / (a1 + 2.0) - 1.0).abs() < 1e-9);
        assert!((1 << 30..1 << 31).contains(&(b0.mantissa() as i64)));
        // The product: exact to rounding for a big state.
        let a = -(3i64 << 50) + 987_654_321;
        let want = (a as f64 * b0.to_f64()).round();
        assert!((b0.scale(a) as f64 - want).abs() <= 1.0);
        assert_eq!(samples_for(1.5, 0.0035), 429);
        assert_eq!(samples_for(1.5, 0.5), 3);
        assert_eq!(nominal_period(15_032_385), 0.0035); // 3.5 ms in Q32
    }
}
