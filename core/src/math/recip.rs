//! Reciprocals and divisions without a 64-bit division: for the per-vertex warp, and on
//! a Cortex-M for the projections, row times and interpolation fractions of the exact
//! solves and the smoother, and for the short atan2 of VQF's heading.
//!
//! A Cortex-M4 divides 32 by 32 bits in one instruction but has no 64-bit divide (the
//! compiler's `u64_div_rem` takes hundreds of instructions). For v > 0 let l be its
//! leading zeros and v_n = v · 2^l ∈ [2³¹, 2³²). A 32-bit division seeds
//!
//! ```text
//! s = ⌊(2³² − 1) / ⌊v_n / 2¹⁶⌋⌋ ≈ 2⁴⁸ / v_n          relative error ε < 2⁻¹⁴
//! r = s · (2 − v_n s / 2⁴⁸)                          Newton: relative error ε² < 2⁻²⁸
//! ```
//!
//! and one Newton step doubles its 16 correct bits. The result is a mantissa m with its
//! top bit set and a shift: 1/v ≈ m · 2^−shift, m ∈ [2³¹, 2³²), shift = 63 − l ∈ [32, 63],
//! relative error below 2⁻²⁸ (3.7·10⁻⁹; the Newton step only ever errs low).

use crate::math::wide::mul_u32;

/// The reciprocal of `v` as (m, shift) with 1/v ≈ m · 2^−shift (see the module docs);
/// `None` for v = 0.
#[inline(always)]
pub fn recip(v: u32) -> Option<(u32, u32)> {
    if v == 0 {
        return None;
    }
    let l = v.leading_zeros();
    let vn = v << l;
    // vn ≥ 2^31, so the divisor is in [2^15, 2^16) (never zero) and s in (2^16, 2^17].
    let s = u32::MAX / (vn >> 16);
    // e = vn·s ≈ 2^48 (< 2^49); t = 2^49 − e ≈ 2^48 (1 + ε) > 0 since ε < 2^-14.
    let e = mul_u32(vn, s);
    let t = (1u64 << 49).saturating_sub(e);
    // s·(t / 2^17) ≈ 2^79 / vn ∈ (2^47, 2^48): below 2^49, no overflow. t / 2^17 fits
    // u32: s ≥ (2^32 − 1)/⌊vn / 2^16⌋ − 1 ≥ 2^48/vn − 2, so e ≥ 2^48 − 2^33 and
    // t ≤ 2^48 + 2^33 < 2^49, t / 2^17 < 2^32. Both products are 32 × 32 → 64 bits
    // ([`mul_u32`]: UMULL on an M4, 16-bit halves instead of `__aeabi_lmul` on an M0).
    let r = mul_u32(s, (t >> 17) as u32);
    // m = r / 2^16 ∈ (2^31, 2^32): 1/v = 2^l / vn = r · 2^(l − 79) = m · 2^(l − 63).
    Some(((r >> 16) as u32, 63 - l))
}

/// `a / v` with `frac` more fraction bits than a has over v (a · 2^frac / v), through
/// [`recip`]; `None` when v ≤ 0. Saturates to the i64 range when the quotient is beyond
/// it (frac ≤ 31 keeps every quotient of an i32 by a positive i32 inside it).
#[inline(always)]
pub fn div_frac(a: i32, v: i32, frac: u32) -> Option<i64> {
    if v <= 0 {
        return None;
    }
    let (m, shift) = recip(v as u32)?;
    // |a·m| < 2^31 · 2^32 = 2^63; shift ≥ 32 > frac.
    let p = a as i64 * m as i64;
    Some(crate::math::q::round_shift(p, shift - frac.min(31)))
}

/// n / d truncated toward zero — Rust's `/` — for a divisor 0 < d < 2³² (d = 0 gives
/// 0 on a Cortex-M; the callers divide by positive values): one division on a 64-bit
/// host; on a 32-bit Cortex-M the long division [`div_u64_u32`] of |n| with the sign put
/// back — the same value (a quotient beyond 32 bits takes the plain division there).
#[inline(always)]
pub fn div_i64_u32(n: i64, d: u32) -> i64 {
    #[cfg(target_pointer_width = "64")]
    {
        n / d as i64
    }
    #[cfg(not(target_pointer_width = "64"))]
    {
        if d == 0 {
            return 0;
        }
        with_sign_of(n, div_u64_u32(n.unsigned_abs(), d))
    }
}

/// The quotient of |n| by a positive divisor, `q`, with n's sign put back: n / d
/// truncated toward zero, as Rust's `/` (the 32-bit targets' signed divisions; compiled
/// everywhere, so that the host's tests check the same form).
#[cfg_attr(target_pointer_width = "64", allow(dead_code))]
#[inline(always)]
fn with_sign_of(n: i64, q: u64) -> i64 {
    let q = q as i64;
    if n < 0 {
        q.wrapping_neg()
    } else {
        q
    }
}

/// ⌊n / d⌋ exactly for a 32-bit divisor, without a 64-bit division where the quotient
/// fits 32 bits (n < d·2³², i.e. ⌊n / 2³²⌋ < d): the long division of Hacker's Delight
/// (Warren, § 9-4 "divlu"), two 16-bit quotient digits, each from one 32 / 16-bit
/// hardware division of the normalised divisor and at most two corrections. A Cortex-M4
/// divides 32 bits in one instruction (UDIV); `u64 / u64` there is a call of the
/// compiler's `u64_div_rem`, ~270 instructions. Larger quotients take the plain
/// division (the same value); d = 0 gives u64::MAX (callers divide by positive values).
///
/// Per digit: with the divisor normalised (v ∈ [2³¹, 2³²), its halves v₁, v₀) and the
/// remainder's top 32 bits u, the estimate q̂ = ⌊u / v₁⌋ is at most two above the digit
/// (Knuth's Theorem 4.3.1B); q̂ is lowered while q̂ ≥ 2¹⁶ or q̂·v₀ > r̂·2¹⁶ + u_next
/// (r̂ = u − q̂v₁, stopping once r̂ ≥ 2¹⁶, where the test can no longer fail).
pub fn div_u64_u32(n: u64, d: u32) -> u64 {
    if d == 0 {
        return u64::MAX;
    }
    let (u1, u0) = ((n >> 32) as u32, n as u32);
    if u1 >= d {
        return n / d as u64;
    }
    const B: u32 = 1 << 16;
    let s = d.leading_zeros();
    let v = d << s;
    let (v1, v0) = (v >> 16, v & 0xFFFF);
    // The dividend shifted by s: u1 < d keeps its top 32 bits below v (no overflow).
    let un32 = if s == 0 {
        u1
    } else {
        (u1 << s) | (u0 >> (32 - s))
    };
    let un10 = u0 << s;
    let (un1, un0) = (un10 >> 16, un10 & 0xFFFF);
    // One quotient digit of (u·2¹⁶ + next) / v for u < v: (digit, u·2¹⁶ + next − digit·v).
    let digit = |u: u32, next: u32| {
        let mut q = u / v1; // v1 ≥ 2^15: never zero
        let mut r = u - q * v1;
        while q >= B || q * v0 > (r << 16) + next {
            q -= 1;
            r += v1;
            if r >= B {
                break;
            }
        }
        // The new remainder is below v: the wrapping arithmetic is exact modulo 2³².
        (
            q,
            (u << 16).wrapping_add(next).wrapping_sub(q.wrapping_mul(v)),
        )
    };
    let (q1, un21) = digit(un32, un1);
    let (q0, _) = digit(un21, un0);
    ((q1 << 16) | q0) as u64
}

/// n / d truncated toward zero — Rust's `/` — for 2³² ≤ d < 2⁶³ and |n / d| ≤ 2²⁷ (the
/// short atan2's q = tan φ). One division on a 64-bit host; on a Cortex-M3/M4 the
/// magnitude's [`div_u64_small_quotient`] with the sign put back (the compiler's 64-bit
/// division took ~270 instructions per call there: `firmware/bench.sh`'s vqf_9d 7,412 →
/// 7,078 per update); on Armv6-M the plain division, since without UDIV the reciprocal's
/// seed is a call itself (measured 21,326 → 21,442 there). The same value everywhere.
#[inline(always)]
pub fn div_i64_small_quotient(n: i64, d: u64) -> i64 {
    #[cfg(any(target_pointer_width = "64", armv6m))]
    {
        n / (d as i64).max(1)
    }
    #[cfg(all(not(target_pointer_width = "64"), not(armv6m)))]
    {
        with_sign_of(n, div_u64_small_quotient(n.unsigned_abs(), d))
    }
}

/// ⌊n / d⌋ exactly for d ≥ 2³² and a quotient of at most 2²⁷ (n < (d + 1)·2²⁷), without
/// a 64-bit division: the short atan2's q = tan φ (`trig::atan2_q30_short`) on a
/// Cortex-M3/M4, where `u64 / u64` is a call of the compiler's `u64_div_rem` (about 270
/// instructions per call on an M4, measured in `firmware/bench.sh`'s 9D VQF; on Armv6-M,
/// without UDIV, [`recip`]'s seed is a call too and this is no faster). Outside those
/// ranges it is the plain division (the same value, slowly).
///
/// With l = leading zeros of d (1 … 31) the top 32 bits d_n = ⌊d·2^l / 2³²⌋ ∈ [2³¹, 2³²)
/// have the reciprocal m·2⁻⁶³ ([`recip`]; relative error below 2⁻²⁸, low), so
///
/// ```text
/// q̃ = ⌊⌊n·m / 2³²⌋ / 2^(63 − l)⌋ ≈ n / (d_n·2^(32 − l))     (n·m as n_hi·m + ⌊n_lo·m / 2³²⌋)
/// ```
///
/// errs high by less than (q + 1)·2⁻³¹ + 1 (d_n·2^(32−l) ≤ d < (d_n + 1)·2^(32−l)) and
/// low by less than q·2⁻²⁸ + 1 + 2⁻³² ≤ 1.5 (the reciprocal and the floors), so
/// q̃ ∈ [q − 1, q + 1]; the exact remainder n − q̃·d (q̃·d ≤ n + d < 2⁶⁴, u64) moves it by
/// one per step — the loops allow two steps down and three up.
pub fn div_u64_small_quotient(n: u64, d: u64) -> u64 {
    if d >> 32 == 0 || d >> 63 != 0 || n >> 27 >= d {
        return n / d.max(1);
    }
    let l = d.leading_zeros(); // 1 ..= 31
    let dn = ((d << l) >> 32) as u32; // ≥ 2^31
    let Some((m, _)) = recip(dn) else {
        return n / d; // unreachable: dn ≥ 2^31
    };
    // n·m / 2^32 = n_hi·m + n_lo·m / 2^32 (n_hi < 2^32: the sum is below 2^64 + 2^32 / 2^32).
    let (n_hi, n_lo) = ((n >> 32) as u32, n as u32);
    let nm = mul_u32(n_hi, m).wrapping_add(mul_u32(n_lo, m) >> 32);
    let mut q = nm >> (63 - l);
    // q̃·d with d = d_hi·2^32 + d_lo: q̃ ≤ 2^27 + 1 and d < 2^63, so q̃·d ≤ n + d < 2^64.
    let (d_hi, d_lo) = ((d >> 32) as u32, d as u32);
    let times_d = |q: u64| mul_u32(q as u32, d_lo).wrapping_add(q.wrapping_mul(d_hi as u64) << 32);
    let mut p = times_d(q);
    // q̃ ∈ [q − 1, q + 1] (above): the loops allow two steps down and three up, a margin.
    // Fixed step counts and wrapping steps (which the ranges keep exact) leave no path
    // that could panic, and a test checks the quotient against `/`.
    for _ in 0..2 {
        if p > n {
            q = q.wrapping_sub(1);
            p = p.wrapping_sub(d);
        }
    }
    for _ in 0..3 {
        if n.wrapping_sub(p) >= d {
            q = q.wrapping_add(1);
            p = p.wrapping_add(d);
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reciprocals_are_accurate_over_the_whole_range() {
        let mut worst = 0.0f64;
        let mut v: u64 = 1;
        while v <= u32::MAX as u64 {
            for dv in [0u64, 1, 3, 7] {
                let x = (v + dv).min(u32::MAX as u64) as u32;
                let (m, s) = recip(x).unwrap();
                assert!(m >= 1 << 31, "{x}: {m}");
                let got = m as f64 / 2f64.powi(s as i32);
                let rel = (got * x as f64 - 1.0).abs();
                worst = worst.max(rel);
            }
            v = v * 5 / 4 + 1;
        }
        assert!(worst < 4e-9, "{worst}");
        assert_eq!(recip(0), None);
    }

    #[test]
    fn quotients_match_the_division() {
        for (a, v, f) in [
            (1 << 20, 3, 10),
            (-123_456_789, 987_654, 30),
            (i32::MAX, 1, 31),
            (7, i32::MAX, 30),
        ] {
            let got = div_frac(a, v, f).unwrap();
            let want = ((a as i128) << f) as f64 / v as f64;
            assert!(
                (got as f64 - want).abs() <= want.abs() * 4e-9 + 1.0,
                "{a} {v} {f}"
            );
        }
        assert_eq!(div_frac(5, 0, 3), None);
        assert_eq!(div_frac(5, -2, 3), None);
    }

    /// Marsaglia's xorshift64 from `seed` (≠ 0): the tests' reproducible operands.
    fn xorshift(mut v: u64) -> impl FnMut() -> u64 {
        move || {
            v ^= v << 13;
            v ^= v >> 7;
            v ^= v << 17;
            v
        }
    }

    #[test]
    fn long_division_by_32_bits_is_exact() {
        let mut next = xorshift(0x9e37_79b9_7f4a_7c15);
        let mut cases = vec![
            (0u64, 1u32),
            (u64::MAX, 1),
            (u64::MAX, u32::MAX),
            ((u32::MAX as u64) << 32, u32::MAX),
            (((u32::MAX as u64) << 32) - 1, u32::MAX),
            (1 << 62, 1 << 31),
            ((1 << 62) + (1 << 31) - 1, (1 << 31) + 1),
            (12345, 0),
        ];
        for _ in 0..300_000 {
            let bits = 1 + (next() % 32) as u32;
            let d = ((next() >> (64 - bits)) as u32) | (1 << (bits - 1));
            let n = next() >> (next() % 64);
            cases.push((n, d));
            // Quotients near 2^32 (the digit corrections) and exact multiples.
            let q = next() >> 32;
            cases.push((q * d as u64, d));
            cases.push((q * d as u64 + (d as u64 - 1), d));
        }
        for (n, d) in cases {
            let want = if d == 0 { u64::MAX } else { n / d as u64 };
            assert_eq!(div_u64_u32(n, d), want, "{n} / {d}");
        }
    }

    #[test]
    fn signed_division_by_32_bits_truncates_as_rust_does() {
        // The Cortex-M form of `div_i64_u32` (the magnitude's long division, the sign
        // put back) against `/`.
        let form = |n: i64, d: u32| with_sign_of(n, div_u64_u32(n.unsigned_abs(), d));
        let mut next = xorshift(0x0123_4567_89ab_cdef);
        for _ in 0..200_000 {
            let v = next();
            let n = (v as i64) >> (v % 62);
            let d = ((next() >> (32 + v % 32)) as u32).max(1);
            for n in [n, -n] {
                assert_eq!(form(n, d), n / d as i64, "{n} / {d}");
                assert_eq!(div_i64_u32(n, d), n / d as i64);
            }
        }
        assert_eq!(form(i64::MIN, 1), i64::MIN);
        assert_eq!(form(-7, 2), -3);
    }

    #[test]
    fn small_quotients_are_exact() {
        // Random divisors over [2^32, 2^63) and numerators up to the quotient bound 2^27,
        // plus the edges: every quotient equals the division's.
        let mut next = xorshift(0x2545_f491_4f6c_dd1d);
        let mut cases = vec![
            (0, 1 << 32),
            ((1 << 32) - 1, 1 << 32),
            (1 << 32, 1 << 32),
            ((1 << 59) - 1, 1 << 32),
            ((1 << 59) + (1 << 32) - 1, 1 << 32),
            (u64::MAX >> 1, (1 << 63) - 1),
            (123, 5),
            (u64::MAX, 1 << 32),
            (u64::MAX, 1 << 63),
        ];
        for _ in 0..300_000 {
            let bits = 32 + (next() % 31) as u32;
            let d = (next() >> (64 - bits)) | (1 << (bits - 1));
            let q = next() % ((1 << 27) + 1);
            let r = next() % d;
            if let Some(n) = q.checked_mul(d).and_then(|p| p.checked_add(r)) {
                cases.push((n, d));
                cases.push((q * d, d));
                cases.push((n, d | (d >> 1)));
            }
        }
        for (n, d) in cases {
            assert_eq!(div_u64_small_quotient(n, d), n / d, "{n} / {d}");
            // `div_i64_small_quotient`'s Cortex-M3/M4 form (the magnitude's quotient, the
            // sign put back) against `/` on i64, and the host form itself.
            if let (Ok(n), Ok(di)) = (i64::try_from(n), i64::try_from(d)) {
                for n in [n, -n] {
                    let form = with_sign_of(n, div_u64_small_quotient(n.unsigned_abs(), d));
                    assert_eq!(form, n / di, "{n} / {d}");
                    assert_eq!(div_i64_small_quotient(n, d), n / di);
                }
            }
        }
    }
}
