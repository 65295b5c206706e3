//! Angles from vectors: a CORDIC `atan2` in Q30, exact to a few units of 2⁻³⁰ rad.
//!
//! CORDIC (Volder 1959) in vectoring mode rotates (x, y) onto the x axis by the
//! angles atan(2⁻ⁱ), using only shifts and adds: no multiplier, no table beyond the 31
//! angles, and a fixed cost — the right tool for a Cortex-M0 that has no FPU and a
//! one-cycle multiplier at best.
//!
//! [`atan2_q30_short`] (VQF's heading) stops after six steps and takes the small rest of
//! the angle from one division and a three-term series, to the same few units;
//! [`atan2_norm_q30`] also returns the vector's length from the same steps.

use super::q::mul_q30_round;
use super::recip::div_i64_small_quotient;
use super::wide::mul_u32;

/// atan(2⁻ⁱ) in Q30 rad, i = 0…31.
const ATAN_TABLE: [i64; 32] = [
    843_314_857,
    497_837_829,
    263_043_837,
    133_525_159,
    67_021_687,
    33_543_516,
    16_775_851,
    8_388_437,
    4_194_283,
    2_097_149,
    1_048_576,
    524_288,
    262_144,
    131_072,
    65_536,
    32_768,
    16_384,
    8_192,
    4_096,
    2_048,
    1_024,
    512,
    256,
    128,
    64,
    32,
    16,
    8,
    4,
    2,
    1,
    0,
];

/// π/2 in Q30 rad.
pub const HALF_PI_Q30: i64 = 1_686_629_713;

/// The CORDIC start of every atan2 form: (x, y) reduced to the right half-plane and
/// shifted left by `up`, with the angle of the reduction: (x, y, angle, up); `None` for
/// (0, 0).
#[inline(always)]
fn cordic_start(y: i32, x: i32) -> Option<(i64, i64, i64, u32)> {
    if x == 0 && y == 0 {
        return None;
    }
    // Reduce to the right half-plane: rotating by ±π/2 keeps CORDIC in its domain
    // (it converges for |angle| ≤ 1.74 rad).
    let (xs, ys, base) = if x >= 0 {
        (x as i64, y as i64, 0)
    } else if y >= 0 {
        (y as i64, -(x as i64), HALF_PI_Q30)
    } else {
        (-(y as i64), x as i64, -HALF_PI_Q30)
    };
    // Block floating point: shift so that the larger magnitude has its leading one at
    // bit 32. Small vectors keep their full angular resolution, and with the CORDIC gain
    // 1.65·√2 < 2^1.3 the values stay below 2^35 — far from the i64 bounds.
    let m = xs.unsigned_abs().max(ys.unsigned_abs());
    let up = 32 - (63 - m.leading_zeros() as i32); // ≥ 1: m ≤ 2^31
    Some((xs << up, ys << up, base, up as u32))
}

/// atan2(y, x) for raw values of any common format with |x|, |y| < 2³¹, as Q30 rad in
/// (−π, π] (i64 because π exceeds the Q30 range). atan2(0, 0) = 0.
///
/// The same angle, bit for bit, from either loop: [`atan2_q30_branchless`] on a 64-bit
/// host, where a mispredicted branch costs more than the few extra instructions (a
/// pipelined core), [`atan2_q30_plain`] on a Cortex-M, where the 64-bit masks cost more
/// instructions than the branches cost cycles.
#[inline]
pub fn atan2_q30(y: i32, x: i32) -> i64 {
    #[cfg(target_pointer_width = "64")]
    {
        atan2_q30_branchless(y, x)
    }
    #[cfg(not(target_pointer_width = "64"))]
    {
        atan2_q30_plain(y, x)
    }
}

/// [`atan2_q30`] by the textbook CORDIC loop, one branch on the sign of y per step.
pub fn atan2_q30_plain(y: i32, x: i32) -> i64 {
    let Some((xs, ys, base, _)) = cordic_start(y, x) else {
        return 0;
    };
    let mut s = (xs, ys, 0i64);
    let mut i = 0;
    while i < 32 {
        cordic_step_branching(&mut s, i);
        i += 1;
    }
    // The table's rounding can carry the sum a few units past ±π: clamp to (−π, π].
    (base + s.2).clamp(-PI_Q30 + 1, PI_Q30)
}

/// One textbook CORDIC step i on (x, y, z): rotate by ∓atan(2⁻ⁱ) towards y = 0, one
/// branch on the sign of y — [`atan2_q30_plain`]'s loop body.
#[inline(always)]
fn cordic_step_branching(s: &mut (i64, i64, i64), i: usize) {
    let (dx, dy) = (s.1 >> i, s.0 >> i);
    if s.1 > 0 {
        *s = (s.0 + dx, s.1 - dy, s.2 + ATAN_TABLE[i]);
    } else {
        *s = (s.0 - dx, s.1 + dy, s.2 - ATAN_TABLE[i]);
    }
}

/// [`atan2_q30_plain`] bit for bit, with CORDIC steps that do not branch.
///
/// Each step of the plain loop branches on the sign of y, which follows the data: a
/// pipelined host mispredicts it about half the time (32 steps, two calls per 9D VQF
/// update). Here the direction is a mask t = (y − 1) >> 63 — 0 for y > 0 (the plain
/// loop's `if` branch), −1 for y ≤ 0; |y| < 2³⁶ cannot overflow — applied to each
/// increment as the conditional negation (v ⊕ t) − t, which is v for t = 0 and −v for
/// t = −1. The same additions in the same order, so the same result.
pub fn atan2_q30_branchless(y: i32, x: i32) -> i64 {
    let Some((mut xs, mut ys, base, _)) = cordic_start(y, x) else {
        return 0;
    };
    let mut z: i64 = 0;
    // The last step adds ±atan(2⁻³¹) = ±0 to z and changes only x and y, which nothing
    // reads afterwards: 31 steps give the same angle.
    let mut i = 0;
    while i < 31 {
        let (dx, dy) = (ys >> i, xs >> i);
        let t = (ys - 1) >> 63;
        xs += (dx ^ t) - t;
        ys -= (dy ^ t) - t;
        z += (ATAN_TABLE[i] ^ t) - t;
        i += 1;
    }
    (base + z).clamp(-PI_Q30 + 1, PI_Q30)
}

/// One branchless CORDIC step i on (x, y, z): [`atan2_q30_branchless`]'s loop body.
#[cfg(target_pointer_width = "64")]
#[inline(always)]
fn cordic_step(s: &mut (i64, i64, i64), i: usize) {
    let (dx, dy) = (s.1 >> i, s.0 >> i);
    let t = (s.1 - 1) >> 63;
    s.0 += (dx ^ t) - t;
    s.1 -= (dy ^ t) - t;
    s.2 += (ATAN_TABLE[i] ^ t) - t;
}

/// CORDIC steps of [`atan2_q30_short`] before its series.
const SHORT_STEPS: usize = 6;

/// round(2³⁰/3), round(2³⁰/5): the series' coefficients, Q30.
const INV3_Q30: i64 = 357_913_941;
const INV5_Q30: i64 = 214_748_365;

/// 1/K₆ in Q32, K₆ = Π_{i<6} √(1 + 2⁻²ⁱ) = 1.646492 the gain of six CORDIC steps
/// (round(2³²/K₆); below 2^31.3).
const INV_GAIN6_Q32: u32 = 2_608_555_990;

/// The six steps and the division of [`atan2_q30_short`]: (the angle, x after the steps,
/// u = tan² φ in Q30, the start's shift), `None` for (0, 0). See there for the ranges.
#[inline(always)]
fn short_steps(y: i32, x: i32) -> Option<(i64, i64, i32, u32)> {
    let (xs, ys, base, up) = cordic_start(y, x)?;
    let mut s = (xs, ys, 0i64);
    let mut i = 0;
    while i < SHORT_STEPS {
        #[cfg(target_pointer_width = "64")]
        cordic_step(&mut s, i);
        #[cfg(not(target_pointer_width = "64"))]
        cordic_step_branching(&mut s, i);
        i += 1;
    }
    // q = tan φ, Q30, truncated towards zero (|q| < 2^25.1). x > 2³²: the `max` changes
    // nothing and shows the divisor ≥ 1 (no zero or overflow path, no panic).
    let q = div_i64_small_quotient(s.1 << 30, s.0.max(1) as u64) as i32;
    // Every product is of Q30 factors whose result fits i32 (the ranges below).
    let m = |a: i32, b: i32| mul_q30_round(a, b) as i32;
    let u = m(q, q);
    // atan q = q − q·u·(1/3 − u/5): c < 2^28.5, t = u·c < 2^18.7, q·t < 2^43.8.
    let c = INV3_Q30 as i32 - m(u, INV5_Q30 as i32);
    let t = m(u, c);
    let phi = q as i64 - m(q, t) as i64;
    Some(((base + s.2 + phi).clamp(-PI_Q30 + 1, PI_Q30), s.0, u, up))
}

/// atan2(y, x) as Q30 rad in (−π, π] like [`atan2_q30`], to a few units of 2⁻³⁰ rad
/// (not bit for bit the same: a test bounds both against f64), for a fifth of its work:
/// six CORDIC steps, then the rest of the angle from one division and a short series.
///
/// After steps 0…n−1 the residual angle φ of (x, y) is at most S_n = Σ_{j≥n} atan(2⁻ʲ)
/// (each step takes |φ| to ||φ| − atan(2⁻ⁱ)| ≤ max(S_{i+1}, atan(2⁻ⁱ)) = S_{i+1}, the
/// CORDIC condition): S₆ = 0.031249 < 2⁻⁵. There atan(φ) of q = tan φ = y/x is
/// q − q³/3 + q⁵/5 with a remainder below |q|⁷/7 < 2⁻³⁵/7 (0.005 Q30 units). The errors
/// that remain: the six table entries' rounding (≤ 3 units), the quotient's truncation
/// (< 1) and the series' three roundings (≤ 1.5).
///
/// Ranges: the start leaves max(|x|, |y|) ∈ [2³², 2³³) with x ≥ 0; the steps' gain
/// K₆ < 1.65 keeps |x|, |y| < 1.65·√2·2³³ < 2^34.3, and with |φ| ≤ S₆ x is at least
/// 2³²·K₆·cos S₆ > 2³² (the divisor is positive) and |y| ≤ x tan S₆ < 2^29.3: y·2³⁰ <
/// 2^59.3 fits i64.
/// |q| < tan(S₆)·2³⁰ < 2^25.1, u = q² (Q30) < 2^20.2; every product below is of factors
/// under 2³¹ (`mul_i32`: one instruction on a Cortex-M4, four MULS on the M0). The
/// division is [`div_i64_small_quotient`]: one
/// instruction on a 64-bit host, the exact quotient from a 32-bit reciprocal on a
/// Cortex-M3/M4, the compiler's 64-bit division on Armv6-M — the same quotient, so the
/// same bits on every target.
pub fn atan2_q30_short(y: i32, x: i32) -> i64 {
    short_steps(y, x).map_or(0, |(angle, ..)| angle)
}

/// ([`atan2_q30_short`]`(y, x)`, |(x, y)|): the angle and the length in the units of x
/// and y, rounded, with a relative error below 2⁻²⁸ (0 for (0, 0)) — no square root.
///
/// The steps rotate without normalising: x after them is K₆·|(x, y)|·2^up·cos φ (the
/// start's shift `up`, the residual angle φ), so |(x, y)| = x·√(1 + q²)/(K₆·2^up) with
/// q = tan φ. √(1 + u) = 1 + u/2 − u²/8 with a remainder below u³/16 < 2⁻³³ for
/// u = q² < 2^−9.8. The factor f = (1/K₆)·√(1 + u) is Q32 below 2^31.3; x/8 < 2^31.3
/// (x < 2^34.3, and x ≥ 2³² loses at most 2⁻²⁹ of it), so (x/8)·f is one u32 × u32
/// product below 2^62.6, and the length its rounding shift by 29 + up ∈ [30, 61].
///
/// Inline on a 64-bit host (callgrind, VQF per 9D update: −25 instructions).
#[cfg_attr(target_pointer_width = "64", inline(always))]
pub fn atan2_norm_q30(y: i32, x: i32) -> (i64, i64) {
    // u = q² (Q30, < 2^20.2) from the steps' series.
    let Some((angle, xs, u, up)) = short_steps(y, x) else {
        return (0, 0);
    };
    // g = √(1 + u) in Q30 ∈ [2^30, 2^30.001]: 1 + u/2 − u²/8 (u² in Q30 below 2^10.4).
    let g = (1i64 << 30) + (u as i64 >> 1) - (mul_q30_round(u, u) >> 3);
    // f = (1/K₆)·g in Q32: a u32 × u32 product below 2^61.3, then below 2^31.3 (u32).
    let f = (mul_u32(INV_GAIN6_Q32, g as u32) + (1 << 29)) >> 30;
    let p = mul_u32((xs >> 3) as u32, f as u32);
    let s = 29 + up;
    (angle, ((p >> (s - 1)) + 1) as i64 >> 1)
}

/// π in Q30 rad (rounded).
pub const PI_Q30: i64 = 3_373_259_426;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_atan_of_powers_of_two() {
        for (i, &a) in ATAN_TABLE.iter().enumerate() {
            let want = (2f64.powi(-(i as i32))).atan() * (1u64 << 30) as f64;
            assert!((a as f64 - want).abs() <= 0.5, "entry {i}");
        }
    }

    #[test]
    fn the_branchless_atan2_is_the_plain_one() {
        let mut v = 0x9e37_79b9_7f4a_7c15u64;
        let mut cases = vec![(0, 0), (0, 5), (5, 0), (-5, 0), (0, -5), (1, 1), (-1, -1)];
        cases.extend([
            (i32::MAX, i32::MIN),
            (i32::MIN, i32::MIN),
            (i32::MIN, 0),
            (7, i32::MAX),
        ]);
        for _ in 0..20_000 {
            v ^= v << 13;
            v ^= v >> 7;
            v ^= v << 17;
            let (a, b) = ((v >> 32) as i32, v as i32);
            let k = (v % 31) as u32;
            cases.push((a >> k, b >> (30 - k.min(30))));
        }
        for (y, x) in cases {
            assert_eq!(
                atan2_q30_branchless(y, x),
                atan2_q30_plain(y, x),
                "atan2({y}, {x})"
            );
        }
    }

    /// Edge cases and 400 000 pseudo-random (y, x) of every magnitude (xorshift).
    fn short_cases(mut v: u64) -> Vec<(i32, i32)> {
        let mut cases = vec![(0, 0), (0, 5), (5, 0), (-5, 0), (0, -5), (1, 1), (-1, -1)];
        cases.extend([
            (3, 4),
            (i32::MAX, i32::MIN),
            (i32::MIN, i32::MIN),
            (i32::MIN, 0),
            (0, i32::MIN),
            (i32::MAX, i32::MAX),
            (7, i32::MAX),
            (-1, i32::MIN),
            (1, i32::MIN),
        ]);
        for _ in 0..200_000 {
            v ^= v << 13;
            v ^= v >> 7;
            v ^= v << 17;
            let (a, b) = ((v >> 32) as i32, v as i32);
            let k = (v % 31) as u32;
            cases.push((a >> k, b >> (30 - k.min(30))));
            cases.push((a >> k, b >> k));
        }
        cases
    }

    #[test]
    fn the_short_atan2_is_within_a_few_units_of_f64_and_of_cordic() {
        let s = (1u64 << 30) as f64;
        let cases = short_cases(0x2545_f491_4f6c_dd1d);
        let (mut worst, mut worst_cordic) = (0f64, 0i64);
        for (y, x) in cases {
            let got = atan2_q30_short(y, x);
            let want = (y as f64).atan2(x as f64);
            // ±π are the same angle: compare on the circle.
            let mut d = got as f64 / s - want;
            if d > core::f64::consts::PI {
                d -= 2.0 * core::f64::consts::PI;
            } else if d < -core::f64::consts::PI {
                d += 2.0 * core::f64::consts::PI;
            }
            worst = worst.max(d.abs());
            worst_cordic = worst_cordic.max((got - atan2_q30(y, x)).abs());
            assert!((-PI_Q30 + 1..=PI_Q30).contains(&got), "atan2({y}, {x})");
        }
        assert!(worst * s < 4.0, "worst {} units", worst * s);
        assert!(
            worst_cordic <= 6,
            "worst against CORDIC {worst_cordic} units"
        );
        assert_eq!(atan2_q30_short(0, 0), 0);
        assert_eq!(atan2_q30_short(0, 5), 0);
    }

    #[test]
    fn the_norm_is_the_length_to_its_rounding() {
        let cases = short_cases(0x6a09_e667_f3bc_c909);
        for (y, x) in cases {
            let (angle, norm) = atan2_norm_q30(y, x);
            assert_eq!(angle, atan2_q30_short(y, x));
            if (y, x) == (0, 0) {
                assert_eq!(norm, 0);
                continue;
            }
            let want = (y as f64).hypot(x as f64);
            let err = (norm as f64 - want).abs();
            assert!(
                err <= 0.5 + want * 2f64.powi(-28),
                "|({x}, {y})|: {norm} vs {want}"
            );
        }
        assert_eq!(atan2_norm_q30(0, 0), (0, 0));
    }

    #[test]
    fn atan2_matches_f64_all_quadrants() {
        let s = (1u64 << 30) as f64;
        let mut worst: f64 = 0.0;
        for k in 0..720 {
            let ang = (k as f64) * core::f64::consts::PI / 360.0 - core::f64::consts::PI + 1e-3;
            for r in [1e-4, 0.3, 1.0, 1.9] {
                let (x, y) = ((ang.cos() * r * s) as i32, (ang.sin() * r * s) as i32);
                let want = (y as f64).atan2(x as f64);
                let got = atan2_q30(y, x) as f64 / s;
                worst = worst.max((got - want).abs());
            }
        }
        // 32 iterations leave a residual angle of ~2^-31 and the table's rounding adds
        // up to 16·2^-31: a few 1e-9 rad at every radius, thanks to the pre-shift.
        assert!(worst < 1e-8, "worst {worst}");
        assert_eq!(atan2_q30(0, 0), 0);
        assert_eq!(atan2_q30(0, 5), 0);
    }
}
