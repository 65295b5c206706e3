//! Angles from vectors: a CORDIC `atan2` in Q30, exact to a few units of 2⁻³⁰ rad.
//!
//! CORDIC (Volder 1959) in vectoring mode rotates (x, y) onto the x axis by the
//! angles atan(2⁻ⁱ), using only shifts and adds: no multiplier, no table beyond the 31
//! angles, and a fixed cost — the right tool for a Cortex-M0 that has no FPU and a
//! one-cycle multiplier at best.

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

/// The CORDIC start of both atan2 forms: (x, y) reduced to the right half-plane and
/// shifted, with the angle of the reduction; `None` for (0, 0).
#[inline(always)]
fn cordic_start(y: i32, x: i32) -> Option<(i64, i64, i64)> {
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
    Some((xs << up, ys << up, base))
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
    let Some((mut xs, mut ys, base)) = cordic_start(y, x) else {
        return 0;
    };
    let mut z: i64 = 0;
    let mut i = 0;
    while i < 32 {
        let (dx, dy) = (ys >> i, xs >> i);
        if ys > 0 {
            xs += dx;
            ys -= dy;
            z += ATAN_TABLE[i];
        } else {
            xs -= dx;
            ys += dy;
            z -= ATAN_TABLE[i];
        }
        i += 1;
    }
    // The table's rounding can carry the sum a few units past ±π: clamp to (−π, π].
    (base + z).clamp(-PI_Q30 + 1, PI_Q30)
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
    let Some((mut xs, mut ys, base)) = cordic_start(y, x) else {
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

/// The steps 0…30 of two CORDICs, interleaved and unrolled (`i` a literal in each).
#[cfg(target_pointer_width = "64")]
macro_rules! cordic_pair_steps {
    ($a:ident, $b:ident; $($i:literal)*) => {
        $(
            cordic_step(&mut $a, $i);
            cordic_step(&mut $b, $i);
        )*
    };
}

/// ([`atan2_q30`]`(ya, xa)`, [`atan2_q30`]`(yb, xb)`) bit for bit. On a 64-bit host
/// the two branchless CORDICs run side by side, unrolled: the same additions in the same
/// order as [`atan2_q30_branchless`] for each, without the loop's counter and table
/// index, and the two dependency chains (each step waits for the sign of the last y)
/// overlap on a pipelined core. Elsewhere two calls.
pub fn atan2_q30_pair(ya: i32, xa: i32, yb: i32, xb: i32) -> (i64, i64) {
    #[cfg(target_pointer_width = "64")]
    if let (Some((xsa, ysa, base_a)), Some((xsb, ysb, base_b))) =
        (cordic_start(ya, xa), cordic_start(yb, xb))
    {
        let (mut a, mut b) = ((xsa, ysa, 0i64), (xsb, ysb, 0i64));
        cordic_pair_steps!(a, b; 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23
            24 25 26 27 28 29 30);
        let wrap = |base: i64, z: i64| (base + z).clamp(-PI_Q30 + 1, PI_Q30);
        return (wrap(base_a, a.2), wrap(base_b, b.2));
    }
    (atan2_q30(ya, xa), atan2_q30(yb, xb))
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

    #[test]
    fn the_pair_is_two_atan2s() {
        let mut v = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            v ^= v << 13;
            v ^= v >> 7;
            v ^= v << 17;
            let k = (v % 31) as u32;
            ((v >> 32) as i32 >> k, v as i32 >> (30 - k.min(30)))
        };
        for k in 0..20_000 {
            let ((ya, xa), (yb, xb)) = (next(), next());
            // Zero vectors on either side now and then (the fallback).
            let (ya, xa) = if k % 97 == 0 { (0, 0) } else { (ya, xa) };
            let want = (atan2_q30_plain(ya, xa), atan2_q30_plain(yb, xb));
            assert_eq!(atan2_q30_pair(ya, xa, yb, xb), want, "{ya} {xa} {yb} {xb}");
        }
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
