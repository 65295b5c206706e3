//! Exact 32 × 32 → 64-bit products, the widest multiply a Cortex-M executes natively.
//!
//! A Cortex-M3/M4 forms a 64-bit product of two 32-bit registers in one instruction
//! (SMULL/UMULL, or SMLAL/UMLAL with the accumulation); the compiler emits it whenever
//! both i64 operands are sign- (zero-) extended i32 (u32), which is what these helpers
//! spell out. Armv6-M (Cortex-M0/M0+) only has MULS, 32 × 32 → low 32 bits, and the
//! compiler's i64 product calls `__aeabi_lmul`, the general 64 × 64-bit routine. There the
//! helpers split each factor into 16-bit halves, a = a₁·2¹⁶ + a₀, and add the four partial
//! products, each of which MULS forms exactly:
//!
//! ```text
//! a·b = a₁b₁·2³² + (a₁b₀ + a₀b₁)·2¹⁶ + a₀b₀
//! ```
//!
//! Both forms return the same exact value; only the instruction count differs. The
//! `armv6m` cfg is set by core's build.rs from the target name (stable Rust exposes no
//! cfg for the Arm architecture version).

/// a · b exactly, for any i32 (|a·b| ≤ 2⁶²).
#[inline(always)]
pub const fn mul_i32(a: i32, b: i32) -> i64 {
    #[cfg(armv6m)]
    {
        mul_i32_halves(a, b)
    }
    #[cfg(not(armv6m))]
    {
        a as i64 * b as i64
    }
}

/// a · b exactly, for any u32 (a·b < 2⁶⁴).
#[inline(always)]
pub const fn mul_u32(a: u32, b: u32) -> u64 {
    #[cfg(armv6m)]
    {
        mul_u32_halves(a, b)
    }
    #[cfg(not(armv6m))]
    {
        a as u64 * b as u64
    }
}

/// a · b exactly for an i32 `a` and a u32 `b` (|a·b| < 2⁶³): b read as i32 is
/// b − 2³² when b ≥ 2³¹, so a·b = a·(b as i32) + a·2³² in that case.
#[inline(always)]
pub const fn mul_i32_u32(a: i32, b: u32) -> i64 {
    let p = mul_i32(a, b as i32);
    if b >> 31 != 0 {
        p + ((a as i64) << 32)
    } else {
        p
    }
}

/// a · b exactly for any i32, where `b` is often in [−2¹⁵, 2¹⁵) (a small correction such
/// as the step's α): on Armv6-M such a `b` takes two MULS instead of four (one
/// comparison picks the form), elsewhere one multiply.
#[inline(always)]
pub const fn mul_i32_short(a: i32, b: i32) -> i64 {
    #[cfg(armv6m)]
    {
        if (b as u32).wrapping_add(1 << 15) < 1 << 16 {
            mul_i32_by_i16(a, b)
        } else {
            mul_i32_halves(a, b)
        }
    }
    #[cfg(not(armv6m))]
    {
        a as i64 * b as i64
    }
}

/// a · b exactly for an i32 `a` and a `b` ≥ 0, where `b` is often below 2¹⁶ (θ²/6 of a
/// step, a gain below 1 in Q16): on Armv6-M such a `b` takes two MULS instead of four,
/// elsewhere one multiply.
#[inline(always)]
pub const fn mul_i32_small(a: i32, b: u32) -> i64 {
    #[cfg(armv6m)]
    {
        if b < 1 << 16 {
            mul_i32_by_u16(a, b)
        } else {
            mul_i32_u32(a, b)
        }
    }
    #[cfg(not(armv6m))]
    {
        a as i64 * b as i64
    }
}

/// a · b exactly for u32 `a` and `b`, where `b` is often below 2¹⁶ (a gain such as
/// Mahony's k_i in Q16): on Armv6-M such a `b` takes two MULS instead of four,
/// elsewhere one multiply.
#[inline(always)]
pub const fn mul_u32_small(a: u32, b: u32) -> u64 {
    #[cfg(armv6m)]
    {
        if b < 1 << 16 {
            // (a >> 16)·b and (a & 0xFFFF)·b are below 2³² each.
            ((((a >> 16) * b) as u64) << 16) + ((a & 0xFFFF) * b) as u64
        } else {
            mul_u32_halves(a, b)
        }
    }
    #[cfg(not(armv6m))]
    {
        a as u64 * b as u64
    }
}

/// a · b for b ∈ [−2¹⁵, 2¹⁵) from a's 16-bit halves: |a₁b| ≤ 2³⁰ and |a₀b| < 2³¹ fit
/// i32, and a·b = a₁b·2¹⁶ + a₀b.
#[inline(always)]
pub const fn mul_i32_by_i16(a: i32, b: i32) -> i64 {
    let (a1, a0) = (a >> 16, a & 0xFFFF);
    (((a1 * b) as i64) << 16) + (a0 * b) as i64
}

/// a · b for b ∈ [0, 2¹⁶) from a's 16-bit halves: |a₁b| ≤ 2¹⁵(2¹⁶ − 1) < 2³¹ fits i32,
/// a₀b < 2³² fits u32, and a·b = a₁b·2¹⁶ + a₀b.
#[inline(always)]
pub const fn mul_i32_by_u16(a: i32, b: u32) -> i64 {
    let (a1, a0) = (a >> 16, (a & 0xFFFF) as u32);
    (((a1 * b as i32) as i64) << 16) + a0.wrapping_mul(b) as i64
}

/// The number of leading zero bits of `x` (32 for 0), as `u32::leading_zeros`. Armv6-M
/// has no CLZ instruction and the compiler calls `__clzsi2`, a branch-free routine of
/// about 35 instructions; there it is found by halving the range (five tests, about 20).
#[inline(always)]
pub const fn leading_zeros(x: u32) -> u32 {
    #[cfg(armv6m)]
    {
        leading_zeros_by_halving(x)
    }
    #[cfg(not(armv6m))]
    {
        x.leading_zeros()
    }
}

/// The number of leading zero bits of a u64 (64 for 0), as `u64::leading_zeros`; on
/// Armv6-M from the two halves by [`leading_zeros_by_halving`] (the compiler's form
/// calls `__clzsi2` for each).
#[inline(always)]
pub const fn leading_zeros_u64(x: u64) -> u32 {
    #[cfg(armv6m)]
    {
        let hi = (x >> 32) as u32;
        if hi != 0 {
            leading_zeros_by_halving(hi)
        } else {
            32 + leading_zeros_by_halving(x as u32)
        }
    }
    #[cfg(not(armv6m))]
    {
        x.leading_zeros()
    }
}

/// a · b exactly for an i32 `a` and an i64 `b` of at most 2³² in magnitude, when
/// |a·b| ≤ 2⁶² (Madgwick's gradient: a quaternion component times a difference of two
/// unit vectors' components, |b| ≤ 2 in Q30). b = 2·(b >> 1) + (b & 1) with b >> 1 in
/// the i32 range: one [`mul_i32`] and an add, where the i64 product is a call to
/// `__aeabi_lmul` on Armv6-M.
#[inline(always)]
pub const fn mul_i32_i33(a: i32, b: i64) -> i64 {
    #[cfg(armv6m)]
    {
        let odd = if b & 1 != 0 { a as i64 } else { 0 };
        2 * mul_i32(a, (b >> 1) as i32) + odd
    }
    #[cfg(not(armv6m))]
    {
        a as i64 * b
    }
}

/// x >> s (arithmetic) for 1 ≤ s ≤ 31 from x's 32-bit halves: the low half takes the
/// high half's bottom s bits, the high half shifts on its own — the same value as the
/// 64-bit shift, without the `__aeabi_lasr` call that a variable 64-bit shift is on
/// Armv6-M.
#[inline(always)]
pub const fn asr_lt32(x: i64, s: u32) -> i64 {
    let hi = (x >> 32) as i32;
    let lo = ((x as u32) >> s) | ((hi as u32) << (32 - s));
    (((hi >> s) as i64) << 32) | lo as i64
}

/// ⌊(p + 2^(s−1)) / 2^s⌋ (a right shift rounding to nearest, ties up) for |p| < 2⁶² and
/// 1 ≤ s ≤ 63, on 32-bit halves: for s ≥ 33 the bias only reaches the high half, and the
/// low half's bits below it cannot carry into the quotient (⌊(A + f)/2^j⌋ = ⌊A/2^j⌋
/// for a whole A and 0 ≤ f < 1), so it is the high half plus 2^(s−33) (below 2³¹: no
/// overflow) shifted by s − 32; s = 32 takes the high half of p + 2³¹; below, the bias
/// and [`asr_lt32`]. The same values as the 64-bit form, without its variable 64-bit
/// shifts (calls on Armv6-M, conditional sequences on the M4).
#[inline(always)]
pub const fn round_shr_halves(p: i64, s: u32) -> i64 {
    if s >= 33 {
        let hi = (p >> 32) as i32;
        ((hi + (1 << (s - 33))) >> (s - 32)) as i64
    } else if s == 32 {
        (p + (1 << 31)) >> 32
    } else {
        asr_lt32(p + ((1u32 << (s - 1)) as i64), s)
    }
}

/// [`leading_zeros`] by halving (the Armv6-M form; compiled everywhere so that the host
/// tests check it): each test shifts the leading one up by 16, 8, 4, 2, 1 if it lies
/// below that many bits from the top.
#[inline(always)]
pub const fn leading_zeros_by_halving(x: u32) -> u32 {
    if x == 0 {
        return 32;
    }
    let (mut x, mut n) = (x, 0);
    let mut k = 16;
    while k > 0 {
        if x >> (32 - k) == 0 {
            n += k;
            x <<= k;
        }
        k >>= 1;
    }
    n
}

/// round(a·b / 2³²), ties up: the high word of the product rounded to nearest (SMMULR on
/// Armv7E-M, one instruction). For every pair of i32 the result fits i32:
/// |a·b + 2³¹| / 2³² ≤ 2³⁰ + 1.
#[inline(always)]
pub const fn mul_hi_round(a: i32, b: i32) -> i32 {
    #[cfg(armv6m)]
    {
        mul_hi_round_halves(a, b)
    }
    #[cfg(not(armv6m))]
    {
        ((a as i64 * b as i64 + (1 << 31)) >> 32) as i32
    }
}

/// [`mul_hi_round`] from 16-bit halves (the Armv6-M form, exact; compiled everywhere so
/// that the host tests check it). With x = a₁b₀ and y = a₀b₁,
/// a·b + 2³¹ = (a₁b₁ + ⌊x/2¹⁶⌋ + ⌊y/2¹⁶⌋)·2³² + t·2¹⁶ + (a₀b₀ mod 2¹⁶) where
/// t = ⌊a₀b₀/2¹⁶⌋ + (x mod 2¹⁶) + (y mod 2¹⁶) + 2¹⁵ < 2¹⁸; the last term is below 2¹⁶,
/// so the rounded high word is a₁b₁ + ⌊x/2¹⁶⌋ + ⌊y/2¹⁶⌋ + ⌊t/2¹⁶⌋: four MULS, no 64-bit
/// add.
#[inline(always)]
pub const fn mul_hi_round_halves(a: i32, b: i32) -> i32 {
    let (a1, a0) = (a >> 16, a & 0xFFFF);
    let (b1, b0) = (b >> 16, b & 0xFFFF);
    // |x|, |y| ≤ 2¹⁵(2¹⁶ − 1) < 2³¹; a₀b₀ < 2³² as u32; |a₁b₁| ≤ 2³⁰.
    let x = a1 * b0;
    let y = a0 * b1;
    let low = (a0 as u32).wrapping_mul(b0 as u32);
    let t = (low >> 16) as i32 + (x & 0xFFFF) + (y & 0xFFFF) + (1 << 15);
    a1 * b1 + (x >> 16) + (y >> 16) + (t >> 16)
}

/// round(a² / 2³²), ties up: [`mul_hi_round`] of a with itself, which on Armv6-M needs
/// one partial product fewer ([`sqr_hi_round_halves`]).
#[inline(always)]
pub const fn sqr_hi_round(a: i32) -> i32 {
    #[cfg(armv6m)]
    {
        sqr_hi_round_halves(a)
    }
    #[cfg(not(armv6m))]
    {
        mul_hi_round(a, a)
    }
}

/// [`sqr_hi_round`] from 16-bit halves (the Armv6-M form, exact; compiled everywhere so
/// that the host tests check it): with x = a₁a₀ the two middle partial products of
/// [`mul_hi_round_halves`] are one, a² + 2³¹ = (a₁² + 2⌊x/2¹⁶⌋)·2³² + t·2¹⁶ +
/// (a₀² mod 2¹⁶) with t = ⌊a₀²/2¹⁶⌋ + 2(x mod 2¹⁶) + 2¹⁵ < 2¹⁸: three MULS.
#[inline(always)]
pub const fn sqr_hi_round_halves(a: i32) -> i32 {
    let (a1, a0) = (a >> 16, a & 0xFFFF);
    // |x| ≤ 2¹⁵(2¹⁶ − 1) < 2³¹; a₀² < 2³² as u32; a₁² ≤ 2³⁰.
    let x = a1 * a0;
    let low = (a0 as u32).wrapping_mul(a0 as u32);
    let t = (low >> 16) as i32 + ((x & 0xFFFF) << 1) + (1 << 15);
    a1 * a1 + ((x >> 16) << 1) + (t >> 16)
}

/// The largest magnitude of a factor of [`mul_hi_round_bounded`] and
/// [`sqr_hi_round_bounded`]: 2³¹ − 2¹⁷.
pub const BOUNDED_MAX: i32 = i32::MAX - (1 << 17) + 1;

/// [`mul_hi_round`] for factors within ±[`BOUNDED_MAX`]: the same value, and on Armv6-M
/// from balanced halves ([`mul_hi_round_balanced`]: four MULS and six more operations
/// where [`mul_hi_round_halves`] needs twelve). Outside the bound the value is
/// unspecified (no panic).
#[inline(always)]
pub const fn mul_hi_round_bounded(a: i32, b: i32) -> i32 {
    #[cfg(armv6m)]
    {
        mul_hi_round_balanced(a, b)
    }
    #[cfg(not(armv6m))]
    {
        mul_hi_round(a, b)
    }
}

/// [`mul_hi_round`] from balanced 16-bit halves (the Armv6-M form of
/// [`mul_hi_round_bounded`], exact for |a|, |b| ≤ [`BOUNDED_MAX`]; compiled everywhere
/// so that the host tests check it). With a₀ = a as i16 ∈ [−2¹⁵, 2¹⁵) and
/// a₁ = (a + 2¹⁵) >> 16, a = a₁2¹⁶ + a₀ (b alike) and
///
/// ```text
/// a·b + 2³¹ = a₁b₁·2³² + S·2¹⁶ + a₀b₀ + 2³¹,   S = a₁b₀ + a₀b₁
///           = a₁b₁·2³² + (S + ⌊a₀b₀/2¹⁶⌋ + 2¹⁵)·2¹⁶ + (a₀b₀ mod 2¹⁶)
/// ```
///
/// so the rounded high word is a₁b₁ + ⌊(S + ⌊a₀b₀/2¹⁶⌋ + 2¹⁵)/2¹⁶⌋: the middle partial
/// products are added whole, with no carry word. The bound keeps everything in i32:
/// |a₁| ≤ 2¹⁵ − 2, |a₀| ≤ 2¹⁵, so |S| < 2³¹ − 2¹⁷, |a₀b₀| ≤ 2³⁰, and the sum before the
/// last shift is below 2³¹. The arithmetic wraps, so a factor beyond the bound gives a
/// wrong value, never a panic.
#[inline(always)]
pub const fn mul_hi_round_balanced(a: i32, b: i32) -> i32 {
    let (a0, b0) = (a as i16 as i32, b as i16 as i32);
    let (a1, b1) = (a.wrapping_add(1 << 15) >> 16, b.wrapping_add(1 << 15) >> 16);
    hi_round_of_halves(a1, a0, b1, b0)
}

/// a₁b₁ + ⌊(a₁b₀ + a₀b₁ + ⌊a₀b₀/2¹⁶⌋ + 2¹⁵)/2¹⁶⌋, the rounded high word of
/// (a₁2¹⁶ + a₀)(b₁2¹⁶ + b₀), for halves whose middle sum stays within i32
/// ([`mul_hi_round_balanced`], [`mul_hi_round_mixed`]: each split bounds it).
#[inline(always)]
const fn hi_round_of_halves(a1: i32, a0: i32, b1: i32, b0: i32) -> i32 {
    let s = (a1.wrapping_mul(b0)).wrapping_add(a0.wrapping_mul(b1));
    let t = s
        .wrapping_add(a0.wrapping_mul(b0) >> 16)
        .wrapping_add(1 << 15);
    a1.wrapping_mul(b1).wrapping_add(t >> 16)
}

/// The largest magnitude of the second factor of [`mul_hi_round_by_moderate`]:
/// 2³⁰ − 2¹⁷.
pub const MODERATE_MAX: i32 = (1 << 30) - (1 << 17);

/// [`mul_hi_round`] for any a and |b| ≤ [`MODERATE_MAX`]: the same value, and on
/// Armv6-M from a's unsigned and b's balanced halves ([`mul_hi_round_mixed`]: four MULS
/// and six more operations). Beyond the bound the value is unspecified (no panic).
#[inline(always)]
pub const fn mul_hi_round_by_moderate(a: i32, b: i32) -> i32 {
    #[cfg(armv6m)]
    {
        mul_hi_round_mixed(a, b)
    }
    #[cfg(not(armv6m))]
    {
        mul_hi_round(a, b)
    }
}

/// [`mul_hi_round_by_moderate`]'s Armv6-M form (exact for any a and
/// |b| ≤ [`MODERATE_MAX`]; compiled everywhere so that the host tests check it): a =
/// a₁2¹⁶ + a₀ with a₀ = a & 0xFFFF ∈ [0, 2¹⁶), b as in [`mul_hi_round_balanced`], and
/// the same sum: a₁b₁ + ⌊(a₁b₀ + a₀b₁ + ⌊a₀b₀/2¹⁶⌋ + 2¹⁵)/2¹⁶⌋. Here |a₁b₀| ≤ 2³⁰,
/// |b₁| < 2¹⁴ makes |a₀b₁| < 2³⁰ − 2¹⁶, and |a₀b₀| < 2³¹, so the sum stays below 2³¹.
#[inline(always)]
pub const fn mul_hi_round_mixed(a: i32, b: i32) -> i32 {
    let (a1, a0) = (a >> 16, a & 0xFFFF);
    let (b1, b0) = (b.wrapping_add(1 << 15) >> 16, b as i16 as i32);
    hi_round_of_halves(a1, a0, b1, b0)
}

/// [`sqr_hi_round`] for |a| ≤ [`BOUNDED_MAX`]: the same value, and on Armv6-M from
/// balanced halves ([`sqr_hi_round_balanced`]: three MULS).
#[inline(always)]
pub const fn sqr_hi_round_bounded(a: i32) -> i32 {
    #[cfg(armv6m)]
    {
        sqr_hi_round_balanced(a)
    }
    #[cfg(not(armv6m))]
    {
        mul_hi_round(a, a)
    }
}

/// [`mul_hi_round_balanced`] of a with itself: S = 2a₁a₀, three MULS (exact for
/// |a| ≤ [`BOUNDED_MAX`]; compiled everywhere so that the host tests check it).
#[inline(always)]
pub const fn sqr_hi_round_balanced(a: i32) -> i32 {
    let a0 = a as i16 as i32;
    let a1 = a.wrapping_add(1 << 15) >> 16;
    let t = (a1.wrapping_mul(a0) << 1)
        .wrapping_add(a0.wrapping_mul(a0) >> 16)
        .wrapping_add(1 << 15);
    a1.wrapping_mul(a1).wrapping_add(t >> 16)
}

/// [`mul_hi_round`] for a second factor that is usually small: the same value for every
/// pair, and on Armv6-M two MULS instead of four when |b| ≤ 2¹⁵
/// ([`mul_hi_round_by_short`]); for a correction that is tiny in steady flight.
#[inline(always)]
pub const fn mul_hi_round_mostly_short(a: i32, b: i32) -> i32 {
    #[cfg(armv6m)]
    {
        if b as i16 as i32 == b {
            mul_hi_round_by_short(a, b as i16)
        } else {
            mul_hi_round_halves(a, b)
        }
    }
    #[cfg(not(armv6m))]
    {
        mul_hi_round(a, b)
    }
}

/// [`mul_hi_round`] for a 16-bit b from a's halves (the Armv6-M form, exact; compiled
/// everywhere so that the host tests check it): with X = a₁b and Y = a₀b (|X| ≤ 2³⁰,
/// |Y| < 2³¹), a·b + 2³¹ = (X + ⌊Y/2¹⁶⌋ + 2¹⁵)·2¹⁶ + (Y mod 2¹⁶), and the last term is
/// below 2¹⁶, so the rounded high word is (X + ⌊Y/2¹⁶⌋ + 2¹⁵) >> 16: two MULS.
#[inline(always)]
pub const fn mul_hi_round_by_short(a: i32, b: i16) -> i32 {
    let (a1, a0, b) = (a >> 16, a & 0xFFFF, b as i32);
    (a1 * b + ((a0 * b) >> 16) + (1 << 15)) >> 16
}

/// [`mul_i32`] from 16-bit halves (the Armv6-M form; compiled everywhere so that the
/// host tests check it).
#[inline(always)]
pub const fn mul_i32_halves(a: i32, b: i32) -> i64 {
    // a₁ = a >> 16 ∈ [−2¹⁵, 2¹⁵), a₀ = a & 0xFFFF ∈ [0, 2¹⁶): a₀b₀ < 2³² fits u32;
    // |a₁b₀|, |a₀b₁| ≤ 2¹⁵(2¹⁶ − 1) < 2³¹ and |a₁b₁| ≤ 2³⁰ fit i32.
    let (a1, a0) = (a >> 16, a & 0xFFFF);
    let (b1, b0) = (b >> 16, b & 0xFFFF);
    let low = (a0 as u32).wrapping_mul(b0 as u32) as i64;
    let mid = (a1 * b0) as i64 + (a0 * b1) as i64;
    (((a1 * b1) as i64) << 32) + (mid << 16) + low
}

/// [`mul_u32`] from 16-bit halves (the Armv6-M form).
#[inline(always)]
pub const fn mul_u32_halves(a: u32, b: u32) -> u64 {
    // Every partial product of 16-bit halves is below 2³²; the middle sum of two is
    // below 2³³, so it is added in u64.
    let (a1, a0) = (a >> 16, a & 0xFFFF);
    let (b1, b0) = (b >> 16, b & 0xFFFF);
    let mid = (a1 * b0) as u64 + (a0 * b1) as u64;
    (((a1 * b1) as u64) << 32) + (mid << 16) + (a0 * b0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// round(a·b/2³²) in i64: the reference of every form.
    fn exact(a: i32, b: i32) -> i32 {
        ((a as i64 * b as i64 + (1 << 31)) >> 32) as i32
    }

    /// `n` states of a 64-bit LCG: pseudo-random pairs as their high and low words.
    fn lcg(n: usize) -> impl Iterator<Item = u64> {
        core::iter::successors(Some(0x9E37_79B9_7F4A_7C15u64), |s| {
            Some(
                s.wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407),
            )
        })
        .skip(1)
        .take(n)
    }

    #[test]
    fn the_rounded_high_word_from_halves_is_exact() {
        // Against the i64 form over the extremes and 10⁶ pseudo-random pairs.
        let edges = [
            0,
            1,
            -1,
            0xFFFF,
            -0x10000,
            0x7FFF_FFFF,
            i32::MIN,
            1 << 31 >> 1,
            12_345_678,
        ];
        for &a in &edges {
            for &b in &edges {
                assert_eq!(mul_hi_round_halves(a, b), exact(a, b), "{a} × {b}");
            }
        }
        for s in lcg(1_000_000) {
            let (a, b) = ((s >> 32) as i32, s as i32);
            assert_eq!(mul_hi_round_halves(a, b), exact(a, b), "{a} × {b}");
            assert_eq!(mul_hi_round(a, b), exact(a, b));
            assert_eq!(sqr_hi_round_halves(a), exact(a, a), "{a}²");
            assert_eq!(sqr_hi_round(b), exact(b, b));
            assert_eq!(
                mul_hi_round_by_short(a, b as i16),
                exact(a, b as i16 as i32)
            );
            assert_eq!(mul_hi_round_mostly_short(a, b), exact(a, b));
            let small = (b >> 17) as i16 as i32;
            assert_eq!(mul_hi_round_mostly_short(a, small), exact(a, small));
        }
        for &a in &edges {
            assert_eq!(sqr_hi_round_halves(a), exact(a, a), "{a}²");
            for b in [i16::MIN, -1, 0, 1, i16::MAX] {
                assert_eq!(mul_hi_round_by_short(a, b), exact(a, b as i32));
            }
        }
    }

    #[test]
    fn the_rounded_high_word_from_balanced_halves_is_exact_within_the_bound() {
        // Against the i64 form: the bound's edges and the halves' edges around them, and
        // 10⁶ pseudo-random pairs scaled into the bound.
        let m = BOUNDED_MAX;
        let mut edges = vec![
            0, 1, -1, 0x7FFF, 0x8000, -0x8000, 0xFFFF, -0x10000, 12_345_678,
        ];
        for e in [m, 1 << 30, (1 << 30) + (1 << 15), 0x7FFE_8000, 0x7FFE_7FFF] {
            for d in [0, 1, 2, 0x7FFF, 0x8000, 0x8001, 0xFFFF] {
                if e - d <= m {
                    edges.extend([e - d, -(e - d)]);
                }
            }
        }
        edges.push(-m);
        for &a in &edges {
            assert!(a.abs() <= m);
            assert_eq!(sqr_hi_round_balanced(a), exact(a, a), "{a}²");
            assert_eq!(sqr_hi_round_bounded(a), exact(a, a), "{a}²");
            for &b in &edges {
                assert_eq!(mul_hi_round_balanced(a, b), exact(a, b), "{a} × {b}");
                assert_eq!(mul_hi_round_bounded(a, b), exact(a, b), "{a} × {b}");
            }
        }
        for s in lcg(1_000_000) {
            // Into [−m, m]: the top bits scaled by m/2³¹ < 1.
            let fit = |v: i32| ((v as i64 * m as i64) >> 31) as i32;
            let (a, b) = (fit((s >> 32) as i32), fit(s as i32));
            assert_eq!(mul_hi_round_balanced(a, b), exact(a, b), "{a} × {b}");
            assert_eq!(sqr_hi_round_balanced(a), exact(a, a), "{a}²");
            // Small factors too (most of the update's are far inside the bound).
            let (c, d) = (a >> 9, b >> 17);
            assert_eq!(mul_hi_round_balanced(c, d), exact(c, d), "{c} × {d}");
            assert_eq!(sqr_hi_round_balanced(d), exact(d, d), "{d}²");
            // Any first factor, a moderate second one.
            let (e, f) = (
                (s >> 32) as i32,
                ((s as i32 as i64 * MODERATE_MAX as i64) >> 31) as i32,
            );
            assert!(f.abs() <= MODERATE_MAX);
            assert_eq!(mul_hi_round_mixed(e, f), exact(e, f), "{e} × {f}");
            assert_eq!(mul_hi_round_by_moderate(e, f), exact(e, f), "{e} × {f}");
        }
        let any = [
            i32::MIN,
            i32::MIN + 1,
            -0x8000,
            -1,
            0,
            1,
            0x7FFF,
            0xFFFF,
            i32::MAX,
        ];
        let moderate = [
            -MODERATE_MAX,
            -(1 << 29) - 0x8000,
            -1,
            0,
            1,
            0x7FFF,
            0x8000,
            MODERATE_MAX,
        ];
        for a in any {
            for b in moderate {
                assert_eq!(mul_hi_round_mixed(a, b), exact(a, b), "{a} × {b}");
            }
        }
    }

    #[test]
    fn leading_zeros_by_halving_is_exact() {
        for k in 0..32 {
            for x in [1u32 << k, (1u32 << k) | 1, (1u32 << k).wrapping_mul(3) | 5] {
                assert_eq!(leading_zeros_by_halving(x), x.leading_zeros(), "{x:#x}");
            }
        }
        assert_eq!(leading_zeros_by_halving(0), 32);
        assert_eq!(leading_zeros_by_halving(u32::MAX), 0);
        assert_eq!(leading_zeros(12_345), 12_345u32.leading_zeros());
        for x in [0u64, 1, 1 << 31, 1 << 32, (1 << 32) + 7, 1 << 62, u64::MAX] {
            assert_eq!(leading_zeros_u64(x), x.leading_zeros(), "{x:#x}");
        }
    }

    #[test]
    fn the_split_shift_is_the_64_bit_one() {
        for x in [
            i64::MIN,
            -(1 << 40) - 3,
            -7,
            -1,
            0,
            1,
            12_345,
            (1 << 50) + 99,
            i64::MAX,
        ] {
            for s in 1..32 {
                assert_eq!(asr_lt32(x, s), x >> s, "{x} >> {s}");
            }
        }
    }

    #[test]
    fn the_split_rounding_shift_is_the_64_bit_one() {
        for p in [
            -(1i64 << 62) + 1,
            -(1 << 40) - 3,
            -7,
            -1,
            0,
            1,
            12_345,
            (1 << 50) + 99,
            (1 << 62) - 1,
        ] {
            for s in 1..64 {
                let want = if s == 63 {
                    (p + (1 << 62)) >> 63
                } else {
                    (p + (1 << (s - 1))) >> s
                };
                assert_eq!(round_shr_halves(p, s), want, "{p} >> {s}");
            }
        }
    }

    #[test]
    fn the_i33_product_is_exact() {
        for a in [i32::MIN, -(1 << 30), -3, 0, 1, 1 << 30, i32::MAX] {
            for b in [
                -(1i64 << 31) - 1,
                -(1 << 31),
                -7,
                -1,
                0,
                1,
                5,
                1 << 31,
                (1 << 31) + 1,
            ] {
                let want = a as i64 * b;
                let odd = if b & 1 != 0 { a as i64 } else { 0 };
                assert_eq!(2 * mul_i32_halves(a, (b >> 1) as i32) + odd, want);
                assert_eq!(mul_i32_i33(a, b), want);
            }
        }
    }

    #[test]
    fn products_are_exact_at_the_extremes() {
        let vals = [
            i32::MIN,
            i32::MIN + 1,
            -65_537,
            -65_536,
            -1,
            0,
            1,
            65_535,
            65_536,
            1 << 30,
            i32::MAX,
        ];
        for &a in &vals {
            for &b in &vals {
                let want = a as i128 * b as i128;
                assert_eq!(mul_i32(a, b) as i128, want, "{a}·{b}");
                assert_eq!(mul_i32_halves(a, b) as i128, want, "{a}·{b}");
                let (ua, ub) = (a as u32, b as u32);
                let want = ua as u128 * ub as u128;
                assert_eq!(mul_u32(ua, ub) as u128, want);
                assert_eq!(mul_u32_halves(ua, ub) as u128, want);
                assert_eq!(mul_i32_u32(a, ub) as i128, a as i128 * ub as i128);
                assert_eq!(mul_i32_short(a, b) as i128, a as i128 * b as i128);
                if b >= 0 {
                    assert_eq!(mul_i32_small(a, ub) as i128, a as i128 * b as i128);
                }
                assert_eq!(mul_u32_small(ua, ub) as u128, ua as u128 * ub as u128);
                for u in [0u32, 1, 512, 65_535] {
                    assert_eq!(mul_u32_small(ua, u) as u128, ua as u128 * u as u128);
                }
                for s in [-(1 << 15), -1, 0, 1, 12_345, (1 << 15) - 1] {
                    assert_eq!(mul_i32_by_i16(a, s) as i128, a as i128 * s as i128);
                }
                for u in [0u32, 1, 32_768, 65_535] {
                    assert_eq!(mul_i32_by_u16(a, u) as i128, a as i128 * u as i128);
                }
            }
        }
    }
}
