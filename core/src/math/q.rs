//! The Q formats of the core and the scalar primitives on their raw bits.
//!
//! | alias | type | range | resolution | holds |
//! |---|---|---|---|---|
//! | [`Q30`] | `I2F30` | [−2, 2) | 2⁻³⁰ ≈ 9.31·10⁻¹⁰ | unit-quaternion components, unit vectors, rotation-matrix entries, half-angle increments (rad), interpolation fractions |
//! | [`Rate`] | `I7F25` | [−64, 64) rad/s | 2⁻²⁵ ≈ 2.98·10⁻⁸ rad/s | angular velocity (±2000 °/s = ±34.9 rad/s fits with margin) |
//! | [`Accel`] | `I9F23` | [−256, 256) m/s² | 2⁻²³ ≈ 1.19·10⁻⁷ m/s² | specific force (±16 g = ±157 m/s² fits) |
//! | [`Gauss`] | `I12F20` | [−2048, 2048) µT | 2⁻²⁰ ≈ 9.5·10⁻⁷ µT | magnetic field |
//! | [`Secs`] | `U0F32` | [0, 1) s | 2⁻³² ≈ 2.3·10⁻¹⁰ s | a sample interval dt |
//!
//! Why these: a unit quaternion needs no integer bits, but products of near-unit values
//! may exceed 1 by a rounding step, so one integer bit plus sign (I2F30) is kept. The rate
//! format keeps 2× headroom over the largest gyro full-scale range while its resolution
//! (3·10⁻⁸ rad/s) is 35 000× finer than one count of a 16-bit gyro at ±2000 °/s. The
//! accelerometer and magnetometer formats do the same for ±16 g and the Earth's field.

use fixed::types::{I12F20, I2F30, I7F25, I9F23, U0F32};

use super::wide::{leading_zeros_u64, mul_i32, mul_u32};

/// Unit-range values, [−2, 2) with resolution 2⁻³⁰.
pub type Q30 = I2F30;
/// Angular velocity in rad/s, [−64, 64) with resolution 2⁻²⁵ rad/s.
pub type Rate = I7F25;
/// Specific force in m/s², [−256, 256) with resolution 2⁻²³ m/s².
pub type Accel = I9F23;
/// Magnetic field in µT, [−2048, 2048) with resolution 2⁻²⁰ µT.
pub type Gauss = I12F20;
/// A time interval in seconds, [0, 1) with resolution 2⁻³² s.
pub type Secs = U0F32;

/// Fraction bits of [`Q30`].
pub const Q30_FRAC: u32 = 30;
/// Fraction bits of [`Rate`].
pub const RATE_FRAC: u32 = 25;
/// Fraction bits of [`Accel`].
pub const ACCEL_FRAC: u32 = 23;
/// Fraction bits of [`Gauss`].
pub const GAUSS_FRAC: u32 = 20;
/// Fraction bits of [`Secs`].
pub const SECS_FRAC: u32 = 32;
/// 1.0 in Q30 raw bits.
pub const ONE_Q30: i64 = 1 << 30;

/// Shifts right by `s` (1 ≤ s ≤ 62) rounding to nearest (ties up).
///
/// The bias add saturates, so the result is exact for every input except within 2^(s−1)
/// of `i64::MAX`, where it is `i64::MAX >> s` — never a wrap.
#[inline(always)]
pub const fn round_shift(x: i64, s: u32) -> i64 {
    x.saturating_add(1 << (s - 1)) >> s
}

/// Shifts right by `s` (1 ≤ s ≤ 63) rounding to nearest (ties up), exact for every
/// input: ⌊(⌊x / 2^(s−1)⌋ + 1) / 2⌋ = ⌊(x + 2^(s−1)) / 2^s⌋, and the inner shift leaves
/// room for the + 1. The same value as [`round_shift`] except within 2^(s−1) of
/// `i64::MAX`, without its saturating add (cheaper where it runs per vertex).
#[inline(always)]
pub const fn shr_round(x: i64, s: u32) -> i64 {
    ((x >> (s - 1)) + 1) >> 1
}

/// Narrows to i32, saturating at the bounds.
#[inline(always)]
pub const fn sat32(x: i64) -> i32 {
    if x > i32::MAX as i64 {
        i32::MAX
    } else if x < i32::MIN as i64 {
        i32::MIN
    } else {
        x as i32
    }
}

/// [`sat32`] of every component, with one range test for all of them: x + 2³¹ read
/// unsigned (wrapping) is below 2³² exactly when −2³¹ ≤ x < 2³¹, so the bitwise or of
/// those is below 2³² exactly when no component needs the clamp — the usual case, a few
/// instructions per component instead of two compares and selects. The same values.
#[inline(always)]
pub fn sat32_all<const N: usize>(x: [i64; N]) -> [i32; N] {
    let or = x
        .iter()
        .fold(0u64, |a, &v| a | v.wrapping_add(1 << 31) as u64);
    if or >> 32 == 0 {
        x.map(|v| v as i32)
    } else {
        x.map(sat32)
    }
}

/// `a · b` for raw values with `fa` and `fb` fraction bits, returned with `fo` fraction
/// bits (fa + fb − fo ≥ 1), rounded to nearest. The product of two i32 is at most 2⁶² in
/// magnitude, so it cannot overflow i64.
#[inline(always)]
pub const fn mul_raw(a: i32, b: i32, shift: u32) -> i64 {
    round_shift(a as i64 * b as i64, shift)
}

/// `a · b` of two Q30 raw values, Q30 result saturated to i32.
#[inline(always)]
pub const fn mul_q30(a: i32, b: i32) -> i32 {
    sat32(mul_raw(a, b, 30))
}

/// `a · b` of two Q30 raw values, Q30, rounded to nearest (ties up) and not saturated:
/// the exact product ([`mul_i32`], |a·b| ≤ 2⁶²) by [`shr_round`], so |result| ≤ 2³². For
/// products whose range the caller knows (one 32 × 32-bit multiply on a Cortex-M4, four
/// MULS on the M0, no saturation test).
#[inline(always)]
pub const fn mul_q30_round(a: i32, b: i32) -> i64 {
    shr_round(mul_i32(a, b), 30)
}

/// Converts a finite f64 to raw bits with `frac` fraction bits, rounding to nearest and
/// saturating at the i32 bounds; NaN maps to 0. For configuration, not the sample path.
pub fn f64_to_raw(x: f64, frac: u32) -> i32 {
    if x.is_nan() {
        return 0;
    }
    let scaled = x * (1u64 << frac) as f64;
    // Round half away from zero without `f64::round` (not in core).
    let r = if scaled >= 0.0 {
        scaled + 0.5
    } else {
        scaled - 0.5
    };
    if r >= i32::MAX as f64 {
        i32::MAX
    } else if r <= i32::MIN as f64 {
        i32::MIN
    } else {
        r as i32
    }
}

/// Raw bits with `frac` fraction bits as f64 (exact).
pub fn raw_to_f64(x: i32, frac: u32) -> f64 {
    x as f64 / (1u64 << frac) as f64
}

/// 1/√u at the cell edges u = 1 + i/8 (i = 0…24), u in [1, 4), in Q30: the seed of
/// [`inv_sqrt`] interpolates linearly between them. The chord of the convex 1/√u lies
/// above it by at most h²·f''/8 = 1.5·10⁻³ relative (h = 1/8, at u = 1).
const INV_SQRT_EDGES: [i64; 25] = [
    1_073_741_824,
    1_012_333_500,
    960_383_883,
    915_690_104,
    876_706_528,
    842_312_387,
    811_672_525,
    784_150_157,
    759_250_125,
    736_580_814,
    715_827_883,
    696_735_698,
    679_093_957,
    662_727_842,
    647_490_682,
    633_258_380,
    619_925_131,
    607_400_100,
    595_604_800,
    584_471_019,
    573_939_147,
    563_956_835,
    554_477_894,
    545_461_392,
    536_870_912,
];

/// 1/√u at u = 1 + i/32 (i = 0…96), u in [1, 4], in Q30: the seed of
/// [`inv_sqrt_q60_once`], whose one Newton step needs a closer start than the 25-entry
/// [`INV_SQRT_EDGES`]: the chord over a cell of h = 1/32 lies above 1/√u by at most
/// h²·f''/8 = 9.2·10⁻⁵ relative (at u = 1), which the step takes to 1.3·10⁻⁸. 388 B of
/// flash.
const INV_SQRT_FINE: [u32; 97] = [
    1_073_741_824,
    1_057_347_856,
    1_041_682_578,
    1_026_693_558,
    1_012_333_500,
    998_559_613,
    985_333_074,
    972_618_566,
    960_383_883,
    948_599_586,
    937_238_702,
    926_276_469,
    915_690_104,
    905_458_609,
    895_562_589,
    885_984_104,
    876_706_528,
    867_714_429,
    858_993_459,
    850_530_263,
    842_312_387,
    834_328_203,
    826_566_842,
    819_018_128,
    811_672_525,
    804_521_086,
    797_555_404,
    790_767_575,
    784_150_157,
    777_696_137,
    771_398_898,
    765_252_196,
    759_250_125,
    753_387_102,
    747_657_839,
    742_057_327,
    736_580_814,
    731_223_792,
    725_981_977,
    720_851_298,
    715_827_883,
    710_908_045,
    706_088_274,
    701_365_222,
    696_735_698,
    692_196_655,
    687_745_184,
    683_378_504,
    679_093_957,
    674_889_000,
    670_761_200,
    666_708_225,
    662_727_842,
    658_817_909,
    654_976_372,
    651_201_261,
    647_490_682,
    643_842_818,
    640_255_922,
    636_728_315,
    633_258_380,
    629_844_563,
    626_485_368,
    623_179_354,
    619_925_131,
    616_721_362,
    613_566_757,
    610_460_069,
    607_400_100,
    604_385_689,
    601_415_717,
    598_489_102,
    595_604_800,
    592_761_802,
    589_959_130,
    587_195_840,
    584_471_019,
    581_783_781,
    579_133_272,
    576_518_662,
    573_939_147,
    571_393_950,
    568_882_316,
    566_403_514,
    563_956_835,
    561_541_591,
    559_157_115,
    556_802_759,
    554_477_894,
    552_181_909,
    549_914_212,
    547_674_226,
    545_461_392,
    543_275_165,
    541_115_017,
    538_980_433,
    536_870_912,
];

/// 1/√x for a positive value `x` given as raw bits with `frac` fraction bits
/// (0 ≤ frac ≤ 62), returned as a mantissa in Q30 in [0.5, 1] and a binary exponent e,
/// so that 1/√x = mantissa · 2^e. Returns `None` for x ≤ 0.
///
/// Method: write x = u · 4^k with u in [1, 4) (an even shift keeps √ exact), seed by
/// linear interpolation in a 25-entry table (no division), then three Newton steps
/// y ← y (3 − u y²)/2, each of which takes the relative error e to 1.5 e²:
/// 1.5·10⁻³ → 3.4·10⁻⁶ → 1.7·10⁻¹¹ → (rounding only); the third step costs three
/// multiplies and removes the bias that two leave in fixed point (measured: Madgwick,
/// which normalises twice per sample, agrees 2× better with its f64 twin).
pub fn inv_sqrt(x: i64, frac: u32) -> Option<(i32, i32)> {
    if x <= 0 {
        return None;
    }
    // Position of the leading one; bring u to Q30 in [2^30, 2^32), i.e. [1, 4).
    let msb = 63 - leading_zeros_u64(x as u64) as i32; // 0..=62

    // Shift so that msb lands on 30 or 31 with an even shift count.
    let mut shift = msb - 30;
    if shift & 1 != 0 {
        shift -= 1; // msb lands on 31
    }
    let u: i64 = if shift >= 0 {
        round_shift_or_id(x, shift as u32)
    } else {
        x << (-shift) as u32
    };
    let y = inv_sqrt_u(u);
    // x = u · 2^(shift − frac + 30)... in real terms: value(x) = u_real · 2^(shift+30−frac)
    // with u_real = u / 2^30, so 1/√x = (1/√u_real) · 2^(−(shift + 30 − frac)/2).
    let exp2 = shift + 30 - frac as i32; // even by construction when frac is even
    if exp2 & 1 == 0 {
        Some((sat32(y), -exp2 / 2))
    } else {
        // Odd exponent (odd `frac`): fold one factor 1/√2 into the mantissa.
        const INV_SQRT2_Q30: i64 = 759_250_125; // 2^30/√2
        let m = round_shift(y * INV_SQRT2_Q30, 30);
        Some((sat32(m), -(exp2 - 1) / 2))
    }
}

/// 1/√(u/2³⁰) in Q30 for u in [2³⁰, 2³²] (Q30, a value in [1, 4]): [`inv_sqrt`]'s seed
/// and its three Newton steps.
#[inline(always)]
fn inv_sqrt_u(u: i64) -> i64 {
    // After rounding u may reach exactly 2^32 (= 4.0); clamp just below to stay in range.
    let u = if u >= 4 << 30 { (4 << 30) - 1 } else { u };
    // Cell i = (u − 1)·8 and the position inside it (27 fraction bits).
    let off = u - ONE_Q30; // in [0, 3·2^30)
    let idx = ((off >> 27) as usize).min(23);
    let pos = off - ((idx as i64) << 27);
    let (lo, hi) = match (INV_SQRT_EDGES.get(idx), INV_SQRT_EDGES.get(idx + 1)) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (ONE_Q30, ONE_Q30), // unreachable: idx ≤ 23
    };
    // |hi − lo| < 2^26, pos < 2^27: both fit i32, the product is below 2^53.
    let mut y: i64 = lo + (mul_i32((hi - lo) as i32, pos as i32) >> 27);
    let three = 3 * ONE_Q30;
    let mut i = 0;
    while i < 3 {
        // y ≤ 1.03·2^30 and u < 2^32, all positive: y² >> 30 < 2^31, u·(y²>>30) < 2^63,
        // and 3 − u·y² ∈ (0, 2^32) since the seed is within 1.5·10⁻³ and each step only
        // shrinks the error — so every product is one u32 × u32 multiply and no rounding
        // add can overflow.
        let m = |a: i64, b: i64| mul_u32(a as u32, b as u32) as i64;
        let y2 = (m(y, y) + (1 << 29)) >> 30;
        let t = (m(u, y2) + (1 << 29)) >> 30;
        y = (m(y, three - t) + (1 << 30)) >> 31;
        i += 1;
    }
    y
}

/// [`inv_sqrt`]`(n, 60)` bit for bit for a sum of squares of block-normalised components,
/// n ∈ [2⁵⁸, 2⁶²] (a value in [1/4, 4]), as (y, s) with s = 30 − e ∈ {29, 30, 31}:
/// c/√n in Q30 is round(c·y / 2^s) — what [`scale_all_by`] forms from (y, e). In that
/// range inv_sqrt's even shift from the leading one is 28 (n < 2⁶⁰), 30 (n < 2⁶²) or 32
/// (n = 2⁶²), so it takes three comparisons instead of the general normalisation and the
/// parity fix-up of the exponent. `None` outside the range.
#[inline(always)]
pub(crate) fn inv_sqrt_sum60(n: i64) -> Option<(i32, u32)> {
    let (shift, s) = if n < 1 << 58 {
        return None;
    } else if n < 1 << 60 {
        (28, 29)
    } else if n < 1 << 62 {
        (30, 30)
    } else if n == 1 << 62 {
        (32, 31)
    } else {
        return None;
    };
    // inv_sqrt's rounded shift (n ≤ 2^62: the rounding add cannot overflow), a value in
    // [2^30, 2^32].
    let y = inv_sqrt_u((n + (1 << (shift - 1))) >> shift);
    // y fits i32 (inv_sqrt's `sat32` is the identity here): a Newton step
    // y(3 − u y²)/2 is at most 1/√u whatever y (the maximum of y(3 − u y²)/2 over y), and
    // 1/√u ≤ 1 for u ≥ 1 — so y ≤ 2³⁰ plus the steps' rounding (a few units).
    Some((y as i32, s))
}

/// The block-floating-point step of the normalisations: the components `c` scaled by
/// 2^(29 − msb(m)), m > 0 their largest magnitude, so that it lands in [2²⁹, 2³⁰]; a right
/// shift rounds to nearest (ties up) as [`round_shift`] does.
///
/// Below m = 2⁶² (every input but a corrupted one) the rounding add is plain: |c| ≤ m <
/// 2⁶² and the bias 2^(s−1) ≤ 2³², so it cannot overflow and equals `round_shift`'s
/// saturating add — the same values, two instructions a component instead of five.
#[inline(always)]
pub(crate) fn block_scale<const N: usize>(c: [i64; N], m: u64) -> [i64; N] {
    let msb = 63 - leading_zeros_u64(m) as i32;
    let s = msb - 29; // ≤ 34
    if s <= 0 {
        c.map(|c| c << (-s))
    } else if m < 1 << 62 {
        let bias = 1i64 << (s - 1);
        c.map(|c| (c + bias) >> s)
    } else {
        c.map(|c| round_shift(c, s as u32))
    }
}

/// Normalises raw components `c` (|c| ≤ 2³⁰, at least one of them ≥ 2²⁹ in magnitude)
/// by their sum of squares `n`: [`scale_all_by`] with [`inv_sqrt`]`(n, 60)`, bit for
/// bit, by [`inv_sqrt_sum60`]. No clamp: y is 1/√(n/2⁶⁰) to a few 10⁻⁹ relative and
/// |c| ≤ √n, so each |c·y/2^s| ≤ 2³⁰(1 + 10⁻⁸) + 1 fits i32 (and |c·y| < 2⁶² the
/// rounding add).
#[inline(always)]
pub(crate) fn normalize_by_sum60<const N: usize>(c: [i64; N], n: i64) -> Option<[i32; N]> {
    let (y, s) = inv_sqrt_sum60(n)?;
    Some(c.map(|c| ((mul_i32(c as i32, y) + (1 << (s - 1))) >> s) as i32))
}

/// 1/√(n/2⁶⁰) for n in [2⁵⁸, 2⁶²) (a sum of squares of block-normalised components, a
/// value in [1/4, 4)), as (y, s): y in Q30 and s ∈ {29, 30} such that (c·y) >> s is
/// c/√n in Q30 for every raw c. The sample path's form of [`inv_sqrt`]: the range is
/// known, so the even normalisation is one comparison, everything else is u32 with
/// 32 × 32-bit products, and two Newton steps follow the seed (relative error
/// 1.5·10⁻³ → 3.4·10⁻⁶ → 1.7·10⁻¹¹, then the Q30 rounding of the steps: measured below
/// 4·10⁻⁹). `None` outside the range.
#[inline]
pub fn inv_sqrt_q60(n: u64) -> Option<(i32, u32)> {
    inv_sqrt_q60_steps::<2>(n, seed_coarse)
}

/// [`inv_sqrt_q60`] with one Newton step instead of two, from a finer seed (97 entries,
/// 1/√u at u = 1 + i/32): relative error at most 1.3·10⁻⁸ before the Q30 rounding of the
/// step (1.5·e² of the seed's 9.2·10⁻⁵; measured below 2·10⁻⁸), three products fewer.
/// For a scale whose size hardly matters: Mahony's accelerometer direction, whose cross
/// product with the predicted up then differs from the exact one by that fraction, a
/// gain k_p changed by as much.
#[inline]
pub fn inv_sqrt_q60_once(n: u64) -> Option<(i32, u32)> {
    inv_sqrt_q60_steps::<1>(n, seed_fine)
}

/// The seed of [`inv_sqrt_q60_once`] in the 97-entry [`INV_SQRT_FINE`] for off = u − 1
/// (Q30, [0, 3·2^30)): 1/√u in Q30 to 9.2·10⁻⁵ relative, by linear interpolation;
/// `None` for off ≥ 3·2^30.
#[inline(always)]
fn seed_fine(off: u32) -> Option<u32> {
    // Cell (u − 1)·32 < 96, the position in 25 bits.
    let idx = (off >> 25) as usize;
    let pos = (off & ((1 << 25) - 1)) as i32;
    let (Some(&lo), Some(&hi)) = (INV_SQRT_FINE.get(idx), INV_SQRT_FINE.get(idx + 1)) else {
        return None;
    };
    // |hi − lo| < 2^24, pos < 2^25: the product < 2^49.
    Some((lo as i64 + (mul_i32(hi as i32 - lo as i32, pos) >> 25)) as u32)
}

/// [`INV_SQRT_FINE`]'s cells packed one to a word for [`seed_packed`]: cell i (left knot
/// l, right knot r, Q30) holds W = K + d with the slope d = ⌊(r − l)/2⁹⌋ (−2¹⁵ ≤ d ≤ 0,
/// as 1/√u falls) and K, a multiple of 2¹⁶, the nearest to l − d: the low half of W is
/// then d as an i16, and W + d·p = K + d(p + 1) ≈ l + d·p is the chord at the position
/// p/2⁹ of the cell. Formed from the table at compile time; 128 words so that every
/// off >> 25 of a u32 has one (cells 96–127, beyond u = 4, hold the knot of u = 4 and no
/// slope). 512 B of flash.
const INV_SQRT_PACKED: [u32; 128] = {
    let mut w = [0u32; 128];
    let mut i = 0;
    while i < 128 {
        let (l, r) = if i < 96 {
            (INV_SQRT_FINE[i] as i64, INV_SQRT_FINE[i + 1] as i64)
        } else {
            (INV_SQRT_FINE[96] as i64, INV_SQRT_FINE[96] as i64)
        };
        let d = (r - l) >> 9;
        assert!(d >= i16::MIN as i64 && d <= 0);
        let k = ((l - d + (1 << 15)) >> 16) << 16;
        w[i] = (k + d) as u32;
        i += 1;
    }
    w
};

/// 1/√u in Q30 for off = u − 1 (Q30, u ∈ [1, 4)) from one word of [`INV_SQRT_PACKED`]
/// and one multiply-accumulate of 16-bit factors (SMLABB on Armv7E-M, one MULS on
/// Armv6-M): [`seed_fine`]'s chord with its knot rounded to 2⁻¹⁴ and its position to
/// 2⁻⁹ of a cell, within 6.5·10⁻⁵ of the chord and 1.4·10⁻⁴ of 1/√u (measured; the
/// chord's own 9.2·10⁻⁵), for a Newton step that takes it to 3·10⁻⁸. Total and
/// branch-free: an off ≥ 3·2³⁰ gives 1/2. For a scale known to 10⁻⁴: the fixed-rate
/// Mahony's gain.
#[inline(always)]
pub(crate) fn seed_packed(off: u32) -> u32 {
    // off >> 25 < 128: no bounds check.
    let w = INV_SQRT_PACKED[(off >> 25) as usize] as i32;
    // W + d·p with p the position in the cell to 9 bits: |d·p| < 2²⁴, W + d·p ≤ 2³⁰.
    let pos = ((off >> 16) & 511) as i32;
    (w + (w as i16 as i32) * pos) as u32
}

/// The seed of [`inv_sqrt_q60`] in the 25-entry [`INV_SQRT_EDGES`] for off = u − 1
/// (Q30, [0, 3·2^30)).
#[inline(always)]
fn seed_coarse(off: u32) -> Option<u32> {
    // Cell (u − 1)·8 < 24, the position in 27 bits.
    let idx = (off >> 27) as usize;
    let pos = (off & ((1 << 27) - 1)) as i32;
    let (Some(&lo), Some(&hi)) = (INV_SQRT_EDGES.get(idx), INV_SQRT_EDGES.get(idx + 1)) else {
        return None; // unreachable: idx ≤ 23
    };
    // |hi − lo| < 2^26, pos < 2^27: the product < 2^53.
    Some((lo + (mul_i32((hi - lo) as i32, pos) >> 27)) as u32)
}

/// The shared body of [`inv_sqrt_q60`] and [`inv_sqrt_q60_once`]: the even
/// normalisation, the seed for off = u − 1, `STEPS` Newton steps.
#[inline(always)]
fn inv_sqrt_q60_steps<const STEPS: u32>(
    n: u64,
    seed: impl Fn(u32) -> Option<u32>,
) -> Option<(i32, u32)> {
    if !(1 << 58..1 << 62).contains(&n) {
        return None;
    }
    // u = n/2^60 (·4 when below 1) in Q30: [2^30, 2^32), the bits below Q30 dropped
    // (2⁻³⁰ relative at most).
    let (u, s) = if n < 1 << 60 {
        ((n >> 28) as u32, 29)
    } else {
        ((n >> 30) as u32, 30)
    };
    let mut y = seed(u - (1 << 30))?; // [0, 3·2^30)
    for _ in 0..STEPS {
        // As in `inv_sqrt`: y ≤ 1.03·2^30, u < 2^32, every factor positive and below
        // 2^32, 3 − u·y² in (0, 2^32): u32 products, no overflow.
        let y2 = ((mul_u32(y, y) + (1 << 29)) >> 30) as u32;
        let t = ((mul_u32(u, y2) + (1 << 29)) >> 30) as u32;
        y = ((mul_u32(y, (3 << 30) - t) + (1 << 30)) >> 31) as u32;
    }
    Some((y as i32, s))
}

#[inline(always)]
const fn round_shift_or_id(x: i64, s: u32) -> i64 {
    if s == 0 {
        x
    } else {
        round_shift(x, s)
    }
}

/// [`scale_by`] of every component by one `m · 2^e` known to need a right shift
/// 30 − e ∈ [1, 62] — the tail of a block-floating-point normalisation, whose sum of
/// squares is a value in [1/4, 4], so 1/√ ∈ [1/2, 2]: the shift is formed once and each
/// component is one 32 × 32-bit product and a rounding shift. The components are raw
/// values of at most 2³⁰ in magnitude (|c·m| < 2⁶¹: the rounding add is safe).
#[cfg(test)]
#[inline(always)]
pub(crate) fn scale_all_by<const N: usize>(c: [i64; N], m: i32, e: i32) -> [i32; N] {
    let s = (30 - e).clamp(1, 62) as u32;
    c.map(|c| sat32((mul_i32(c as i32, m) + (1 << (s - 1))) >> s))
}

/// Scales raw `v` by `m · 2^e` (m in Q30, as returned by [`inv_sqrt`]), rounding to
/// nearest and saturating to i32. |v·m| < 2⁶² always, so the product is exact in i64.
#[inline]
pub fn scale_by(v: i32, m: i32, e: i32) -> i32 {
    let p = mul_i32(v, m);
    let s = 30 - e;
    if s >= 63 {
        0
    } else if s > 0 {
        // |p| < 2^62 and the rounding bias ≤ 2^61: the add cannot overflow.
        sat32((p + (1 << (s - 1))) >> s)
    } else if s == 0 {
        sat32(p)
    } else {
        // A left shift: saturate instead of letting bits fall off the top.
        let l = (-s) as u32;
        if l >= 32 {
            if p > 0 {
                i32::MAX
            } else if p < 0 {
                i32::MIN
            } else {
                0
            }
        } else {
            sat32(p.saturating_mul(1i64 << l))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_table_is_inverse_sqrt_at_the_cell_edges() {
        for (i, &s) in INV_SQRT_EDGES.iter().enumerate() {
            let u = 1.0 + i as f64 / 8.0;
            let want = (1.0 / u.sqrt()) * (1u64 << 30) as f64;
            assert!((s as f64 - want).abs() <= 0.5, "entry {i}: {s} vs {want}");
        }
    }

    #[test]
    fn fine_seed_table_is_inverse_sqrt_at_the_cell_edges() {
        for (i, &s) in INV_SQRT_FINE.iter().enumerate() {
            let u = 1.0 + i as f64 / 32.0;
            let want = (1.0 / u.sqrt()) * (1u64 << 30) as f64;
            assert!((s as f64 - want).abs() <= 0.5, "entry {i}: {s} vs {want}");
        }
    }

    #[test]
    fn the_packed_seed_is_the_chord_to_seven_parts_in_a_hundred_thousand() {
        // Against the exact chord and against 1/√u, over 3·10⁵ points of [1, 4), and
        // total beyond it.
        let (mut off_chord, mut off_root) = (0f64, 0f64);
        for k in 0..300_000u64 {
            let off = (k * ((3u64 << 30) / 300_000)) as u32;
            let u = 1.0 + off as f64 / (1u64 << 30) as f64;
            let packed = seed_packed(off) as f64;
            let chord = seed_fine(off).unwrap() as f64;
            off_chord = off_chord.max((packed - chord).abs() / chord);
            off_root = off_root.max((packed / (1u64 << 30) as f64 * u.sqrt() - 1.0).abs());
        }
        assert!(
            off_chord < 6.5e-5 && off_chord > 1e-6,
            "from the chord {off_chord}"
        );
        assert!(off_root < 1.4e-4, "from 1/√u {off_root}");
        for off in [3 << 30, u32::MAX, (3 << 30) + 12345] {
            assert_eq!(seed_packed(off), 1 << 29);
        }
    }

    #[test]
    fn inv_sqrt_matches_f64_over_many_decades() {
        for frac in [0u32, 20, 23, 25, 30, 31, 60] {
            let mut x: i64 = 1;
            while x < i64::MAX / 3 {
                for k in [x, x + x / 3, x * 2 + 1] {
                    let (m, e) = inv_sqrt(k, frac).unwrap();
                    let got = m as f64 / (1u64 << 30) as f64 * 2f64.powi(e);
                    let real = k as f64 / 2f64.powi(frac as i32);
                    let want = 1.0 / real.sqrt();
                    // Relative error: Q30 rounding of the mantissa, plus the rounding of
                    // the input to 32 significant bits when it is shifted down.
                    assert!(
                        ((got - want) / want).abs() < 4e-9,
                        "x={k} frac={frac}: {got} vs {want}"
                    );
                }
                x = x.saturating_mul(7);
            }
        }
        assert_eq!(inv_sqrt(0, 30), None);
        assert_eq!(inv_sqrt(-5, 30), None);
    }

    #[test]
    fn the_sum_form_is_inv_sqrt_bit_for_bit() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut ns = vec![
            1i64 << 58,
            (1 << 58) + 1,
            (1 << 60) - 1,
            1 << 60,
            (1 << 62) - 1,
            1 << 62,
        ];
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            ns.push((1 << 58) + (x % (15 << 58)) as i64);
        }
        for &n in &ns {
            let (m, e) = inv_sqrt(n, 60).unwrap();
            assert_eq!(inv_sqrt_sum60(n), Some((m, (30 - e) as u32)), "{n}");
            // Components of at most √n (and 2^30), as the callers' are.
            let r = |d: i64| (n / d).isqrt();
            let c = [r(4), -r(4) + 12_345, -r(2)];
            assert_eq!(normalize_by_sum60(c, n), Some(scale_all_by(c, m, e)), "{n}");
        }
        assert_eq!(inv_sqrt_sum60((1 << 58) - 1), None);
        assert_eq!(inv_sqrt_sum60((1 << 62) + 1), None);
    }

    #[test]
    fn inv_sqrt_q60_over_its_range() {
        // The largest relative error of `f` over [2^58, 2^62).
        let worst = |f: fn(u64) -> Option<(i32, u32)>| {
            let mut worst = 0.0f64;
            let mut n: u64 = 1 << 58;
            while n < 1 << 62 {
                let (y, s) = f(n).unwrap();
                // (c·y) >> s = c/√n for c = 2^30 (any raw c scales alike).
                let got = y as f64 * 2f64.powi(30 - s as i32);
                let want = 2f64.powi(30) * 2f64.powi(30) / (n as f64).sqrt();
                worst = worst.max(((got - want) / want).abs());
                n += n / 997 + 12_345;
            }
            worst
        };
        let two = worst(inv_sqrt_q60);
        assert!(two < 4e-9, "{two}");
        // One step from the fine seed: within 1.3·10⁻⁸ plus rounding.
        let once = worst(inv_sqrt_q60_once);
        assert!(once < 2e-8, "{once}");
        assert_eq!(inv_sqrt_q60_once(1 << 62), None);
        assert_eq!(inv_sqrt_q60((1 << 58) - 1), None);
        assert_eq!(inv_sqrt_q60(1 << 62), None);
    }

    #[test]
    fn sat32_all_is_sat32_of_each() {
        let v = [
            i64::MIN,
            i64::MIN + 1,
            -(1 << 31) - 1,
            -(1 << 31),
            -1,
            0,
            (1 << 31) - 1,
            1 << 31,
            (1 << 32) - (1 << 31),
            i64::MAX,
        ];
        for &a in &v {
            for &b in &v {
                assert_eq!(sat32_all([a, b]), [sat32(a), sat32(b)], "{a} {b}");
            }
        }
    }

    #[test]
    fn round_shift_rounds_to_nearest_and_never_wraps() {
        assert_eq!(round_shift(5, 1), 3);
        assert_eq!(round_shift(-5, 1), -2);
        assert_eq!(round_shift(7, 2), 2);
        assert_eq!(round_shift(i64::MAX, 1), i64::MAX >> 1);
        assert_eq!(sat32(1 << 40), i32::MAX);
        assert_eq!(sat32(-(1 << 40)), i32::MIN);
    }

    #[test]
    fn f64_conversion_rounds_and_saturates() {
        assert_eq!(f64_to_raw(1.0, 30), 1 << 30);
        assert_eq!(f64_to_raw(-0.5, 30), -(1 << 29));
        assert_eq!(f64_to_raw(3.0, 30), i32::MAX);
        assert_eq!(f64_to_raw(f64::NAN, 30), 0);
        assert_eq!(f64_to_raw(f64::NEG_INFINITY, 30), i32::MIN);
        assert_eq!(raw_to_f64(1 << 29, 30), 0.5);
    }
}
