//! The gyro-bias estimate: a three-state Kalman filter with sequential scalar updates.
//!
//! State b̂ (rad/s, sensor axes) with covariance P. Everything is normalised by the
//! initial variance P₀ = σ₀², so the filter runs on the dimensionless p = P/P₀, process
//! noise v = V/P₀ and measurement noises w = W/P₀ (ALGORITHMS.md, "VQF: bias"):
//!
//! ```text
//! p ← p + v I;  p_ii ← min(p_ii, 1)                          (every sample)
//! per measurement row (h, z, w):  g = p h;  s = hᵀg + w;  k = g/s
//!                                 b̂ ← b̂ + k (z − hᵀb̂);  p ← p − k gᵀ
//! b̂ ← clamp(b̂, ±b_clip)
//! ```
//!
//! Sequential scalar updates equal the matrix update with a diagonal W, and need one
//! reciprocal per row instead of a 3×3 inverse.
//!
//! Fixed point, 64-bit products only (a 32-bit MCU multiplies them in one or two
//! instructions): b̂ in Rate Q25 with 20 guard bits (Q45), p in Q30 as i32 — its entries
//! stay within ±1 (the diagonal is capped at 1 and p is positive semi-definite), so every
//! p·h and k·g is an i32 × i32 product; h, g and the gains k in Q30 as i32 (|k| clamped
//! to 2, far above any gain of a unit row); b̂ and the innovation are multiplied by Q30
//! values with a split 64 × 32 product. The reciprocal 1/s is formed once per row to 31 significant
//! bits by one u64 division of the normalised s.

#[cfg(not(target_pointer_width = "64"))]
use crate::math::wide::mul_i32_u32;
use crate::math::wide::{leading_zeros_u64, mul_i32, mul_u32};

/// Fraction bits of b̂ (Rate Q25 + 20 guard bits).
pub const BIAS_FRAC: u32 = 45;
/// Fraction bits of p, v and w.
pub const P_FRAC: u32 = 30;
const ONE_P: i32 = 1 << P_FRAC;

/// round(a · b / 2^30) for |a| < 2^62 and a Q30 factor |b| < 2^31: a = hi·2^30 + lo,
/// so a·b/2^30 = hi·b + lo·b/2^30 with hi·b < 2^63 and lo·b < 2^61.
///
/// The saturating form for any state. The sample path does not come here: its operands
/// are far below the bounds (b̂ is clipped to 2^40, innovations are below 2^61 unless a
/// measurement saturated), and [`BiasKf::project`] and the gain products check that
/// once and take the unchecked `mul_q30_in_range` instead.
pub fn mul_q30(a: i64, b: i64) -> i64 {
    let hi = a >> 30;
    let lo = (a & ((1 << 30) - 1)) as i32;
    let b32 = b.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    // |lo·b| < 2^61: the rounding add is safe.
    hi.saturating_mul(b)
        .saturating_add((mul_i32(lo, b32) + (1 << 29)) >> 30)
}

/// 2⁶²/t for t in [2³¹, 2³²) (that is 2³⁰/τ with τ = t/2³² in [½, 1)), by Newton's
/// iteration x ← x(2 − τx) from the linear guess x₀ = 2.9142 − 2τ (relative error
/// < 6 %, squared by each step: 3.6·10⁻³, 1.3·10⁻⁵, 1.7·10⁻¹⁰). Only 32 × 32-bit
/// products: a Cortex-M has no 64-bit divide, and the library one costs ~300
/// instructions.
pub fn recip_q30(t: u64) -> u64 {
    recip_q30_in_range(t.clamp(1 << 31, (1 << 32) - 1) as u32)
}

/// [`recip_q30`] for a t already in [2³¹, 2³²) (τ in Q32), without the clamp.
#[inline(always)]
fn recip_q30_in_range(t: u32) -> u64 {
    let t = t as u64;
    // x₀ = 2.9142 − 2τ in Q30: 2.9142·2^30 = 3_129_091_719.
    let mut x = 3_129_091_719u64 - (t >> 1);
    for _ in 0..3 {
        // τx: Q32 × Q30 = Q62 → Q30 (< 2^31: τx ≈ 1); 2 − τx in Q30. t, x and e are
        // below 2^32, so each product is one u32 × u32 multiply.
        let tx = mul_u32(t as u32, x as u32) >> 32;
        let e = (2u64 << 30).saturating_sub(tx);
        x = mul_u32(x as u32, e as u32) >> 30;
    }
    x
}

/// round(a · h / 2^30) = ⌊(a·h + 2²⁹)/2³⁰⌋ for |a| < 2⁶¹ and an i32 `h`: exactly
/// [`mul_q30`] there (its fast path, where nothing saturates), without the checks. On a
/// 64-bit host one 128-bit product; elsewhere the split form of [`mul_q30`].
#[inline(always)]
pub(crate) fn mul_q30_in_range(a: i64, h: i32) -> i64 {
    #[cfg(target_pointer_width = "64")]
    {
        ((a as i128 * h as i128 + (1 << 29)) >> 30) as i64
    }
    #[cfg(not(target_pointer_width = "64"))]
    {
        // a = hi·2^30 + lo with |hi| < 2^31: |hi·h| ≤ 2^62, 0 ≤ lo·h + 2^29 < 2^62.
        let hi = (a >> 30) as i32;
        let lo = (a & ((1 << 30) - 1)) as i32;
        mul_i32(hi, h) + ((mul_i32(lo, h) + (1 << 29)) >> 30)
    }
}

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BiasKf {
    /// b̂, Q45 rad/s.
    pub b: [i64; 3],
    /// p (symmetric), Q30, entries within ±1 (so i32, and p·h an i32 × i32 product).
    pub p: [[i32; 3]; 3],
}

impl Default for BiasKf {
    fn default() -> Self {
        Self::new()
    }
}

impl BiasKf {
    /// b̂ = 0, p = I (the initial uncertainty σ₀ on each axis).
    pub const fn new() -> Self {
        Self {
            b: [0; 3],
            p: [[ONE_P, 0, 0], [0, ONE_P, 0], [0, 0, ONE_P]],
        }
    }

    /// The prediction: p += v I, diagonal capped at 1.
    pub fn predict(&mut self, v: i64) {
        for i in 0..3 {
            self.p[i][i] = (self.p[i][i] as i64).saturating_add(v).min(ONE_P as i64) as i32;
        }
    }

    /// hᵀ b̂ in Q45 for a Q30 row `h`.
    pub fn project(&self, h: [i32; 3]) -> i64 {
        // −2^59 ≤ b̂_i < 2^59 (always, but for a corrupted state: the clip is below
        // 2^51): each term is at most 2^59·2^31/2^30 = 2^60 and their sum below 2^62, so
        // the saturating sum of the general form is three plain adds — the same value.
        // One range test of all three: b̂_i + 2^59 read unsigned is below 2^60 exactly
        // inside, so the bitwise or of the three is too.
        let [b0, b1, b2] = self.b.map(|b| b.wrapping_add(1 << 59) as u64);
        if (b0 | b1 | b2) < 1 << 60 {
            mul_q30_in_range(self.b[0], h[0])
                + mul_q30_in_range(self.b[1], h[1])
                + mul_q30_in_range(self.b[2], h[2])
        } else {
            (0..3).fold(0i64, |acc, i| {
                acc.saturating_add(mul_q30(self.b[i], h[i] as i64))
            })
        }
    }

    /// The measurement of axis `i` alone (h = e_i): the general update with the products
    /// by one and zero left out — bit for bit the same result.
    pub fn update_axis(&mut self, i: usize, z: i64, w: i64) {
        let g = [self.p[0][i], self.p[1][i], self.p[2][i]];
        let s = (g[i] as i64).saturating_add(w);
        self.apply(g, s, z.saturating_sub(self.b[i]));
    }

    /// One scalar measurement z = hᵀ b + noise of variance w·P₀: h in Q30, z in Q45,
    /// w in Q30 (> 0).
    pub fn update(&mut self, h: [i32; 3], z: i64, w: i64) {
        let (g, s) = self.gain_terms(h, w);
        let r = z.saturating_sub(self.project(h));
        self.apply(g, s, r);
    }

    /// A row whose measurement is the current estimate (z = hᵀb̂, innovation zero): only
    /// the covariance update p −= k gᵀ — bit for bit [`BiasKf::update`] with that z,
    /// without forming hᵀb̂ twice.
    pub fn update_covariance(&mut self, h: [i32; 3], w: i64) {
        let (g, s) = self.gain_terms(h, w);
        self.apply(g, s, 0);
    }

    /// g = p h (Q30) and s = hᵀg + w (Q30) of a row `h`.
    fn gain_terms(&self, h: [i32; 3], w: i64) -> ([i32; 3], i64) {
        // g = p h: Q30 · Q30 → Q30; each product < 2^61. |g| ≤ ‖p‖·|h| stays below 2 for a
        // valid p and a unit row; the clamp keeps it an i32 whatever the state.
        let mut g = [0i32; 3];
        for (gi, row) in g.iter_mut().zip(&self.p) {
            let s = mul_i32(row[0], h[0]) + mul_i32(row[1], h[1]) + mul_i32(row[2], h[2]);
            *gi = ((s + (1 << 29)) >> 30).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        }
        let hg = mul_i32(g[0], h[0]) + mul_i32(g[1], h[1]) + mul_i32(g[2], h[2]);
        (g, ((hg + (1 << 29)) >> 30).saturating_add(w))
    }

    /// The gain k = g/s, then b̂ += k r and p −= k gᵀ.
    fn apply(&mut self, g: [i32; 3], s: i64, r: i64) {
        if s <= 0 {
            return;
        }
        // 1/s to 31 bits: with lz leading zeros, top = s·2^(lz−32) ∈ [2^31, 2^32) and
        // m = 2^62/top = 2^(94−lz)/s ∈ (2^30, 2^31], so g/s in Q30 is g·m / 2^(64−lz).
        // lz in 1 ..= 63 (`leading_zeros_u64`: u64::leading_zeros, without the `__clzsi2`
        // calls on Armv6-M). s·2^lz has its leading one at bit 63 (no bit lost), so its
        // high half is ⌊s·2^(lz−32)⌋ — the left shift for lz ≥ 32, the floored right one
        // below — and in [2^31, 2^32), where `recip_q30`'s clamp leaves it unchanged.
        let lz = leading_zeros_u64(s as u64);
        let top = (((s as u64) << lz) >> 32) as u32;
        let m = recip_q30_in_range(top) as i64; // ≤ 2^31
        let shift = 64 - lz; // 1 ..= 63
        let mut q = [0i64; 3];
        for (qi, &gi) in q.iter_mut().zip(&g) {
            // m ≤ 2^31: |g·m| < 2^62. On a 64-bit host one i64 product (m fits i64),
            // elsewhere the 32 × 32-bit one.
            #[cfg(target_pointer_width = "64")]
            let p = gi as i64 * m;
            #[cfg(not(target_pointer_width = "64"))]
            let p = mul_i32_u32(gi, m as u32);
            // (For shift = 63 the rounded quotient of |p| < 2^62 is 0 as well.)
            #[cfg(target_pointer_width = "64")]
            let v = if shift >= 63 {
                0
            } else {
                (p + (1 << (shift - 1))) >> shift
            };
            // On 32-bit targets the same value on 32-bit halves (no variable 64-bit shift).
            #[cfg(not(target_pointer_width = "64"))]
            let v = crate::math::wide::round_shr_halves(p, shift);
            *qi = v;
        }
        // Gains of unit rows are below 1; ±2 bounds any state: k = clamp(q, −2^31,
        // 2^31 − 1). Each q + 2^31 read unsigned is below 2^32 exactly when q is within
        // those bounds, so one test of their bitwise or tells that no clamp bites.
        let k = if ((q[0] + (1 << 31)) | (q[1] + (1 << 31)) | (q[2] + (1 << 31))) as u64 >> 32 == 0
        {
            q.map(|v| v as i32)
        } else {
            q.map(|v| v.clamp(-(2 << 29) * 2, (2 << 29) * 2 - 1) as i32)
        };
        if r != 0 {
            // The innovation is far below 2^61 unless a measurement saturated.
            let fits = r.unsigned_abs() < 1 << 61;
            for i in 0..3 {
                let d = if fits {
                    mul_q30_in_range(r, k[i])
                } else {
                    mul_q30(r, k[i] as i64)
                };
                self.b[i] = self.b[i].saturating_add(d);
            }
        }
        // p −= k gᵀ on the upper triangle (p stays symmetric), each entry clamped to ±1.
        // |k|, |g| < 2^31: each product < 2^62, the rounded d and p − d below 2^33.
        let e =
            |i: usize, j: usize| self.p[i][j] as i64 - ((mul_i32(k[i], g[j]) + (1 << 29)) >> 30);
        let v = [e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2)];
        // v + 2^30 read unsigned is below 2^31 exactly when −1 ≤ v < 1 (Q30): one test of
        // the six or'ed tells that no clamp bites (v = 1 itself takes the clamp, which
        // leaves it unchanged).
        let or = v.iter().fold(0i64, |a, &x| a | (x + ONE_P as i64));
        let v = if (or as u64) < 1 << 31 {
            v.map(|x| x as i32)
        } else {
            v.map(|x| x.clamp(-(ONE_P as i64), ONE_P as i64) as i32)
        };
        self.p = [[v[0], v[1], v[2]], [v[1], v[3], v[4]], [v[2], v[4], v[5]]];
    }

    /// Clamps each component of b̂ to ±`clip` (Q45, ≥ 0).
    pub fn clamp(&mut self, clip: i64) {
        // b + clip read unsigned (wrapping) is at most 2·clip exactly when −clip ≤ b ≤
        // clip (for 0 ≤ clip < 2^62): one test of the three, the clamps only outside —
        // the same values as clamping each.
        let inside = |b: i64| b.wrapping_add(clip) as u64 <= 2 * clip as u64;
        if (0..1 << 62).contains(&clip) && self.b.iter().all(|&b| inside(b)) {
            return;
        }
        for b in &mut self.b {
            *b = (*b).clamp(-clip, clip);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_update_matches_the_kalman_equations() {
        let mut kf = BiasKf::new();
        let h = [1i32 << 30, 0, 0];
        let z = (0.01 * 2f64.powi(45)) as i64;
        // w = 1: gain 1/2, p halves.
        kf.update(h, z, ONE_P as i64);
        let b = kf.b[0] as f64 / 2f64.powi(45);
        assert!((b - 0.005).abs() < 1e-11, "{b}");
        assert!((kf.p[0][0] as f64 / ONE_P as f64 - 0.5).abs() < 1e-8);
        assert_eq!(kf.p[1][1], ONE_P);
        // An oblique row couples the axes symmetrically.
        let c = (0.6 * 2f64.powi(30)) as i32;
        let d = (0.8 * 2f64.powi(30)) as i32;
        kf.update([0, c, d], 0, ONE_P as i64 / 4);
        assert_eq!(kf.p[1][2], kf.p[2][1]);
        assert!(kf.p[1][2] < 0);
        // The axis form is the general form with h = e_i.
        let mut a = kf;
        let mut g = kf;
        a.update_axis(2, 12345678, ONE_P as i64 / 3);
        g.update([0, 0, 1 << 30], 12345678, ONE_P as i64 / 3);
        assert_eq!(a, g);
        // A row measuring the estimate itself changes p only, as the general form does.
        let h = [c, 0, d];
        let (mut u, mut v) = (a, a);
        u.update(h, a.project(h), ONE_P as i64 / 2);
        v.update_covariance(h, ONE_P as i64 / 2);
        assert_eq!(u, v);
        assert_eq!(u.b, a.b);
        assert_ne!(u.p, a.p);
    }

    #[test]
    fn reciprocal_is_good_to_31_bits() {
        for t in [
            1u64 << 31,
            3 << 30,
            0xFFFF_FFFF,
            2_500_000_000,
            2_147_483_649,
        ] {
            let want = 2f64.powi(62) / t as f64;
            let got = recip_q30(t) as f64;
            assert!(((got - want) / want).abs() < 4e-9, "{t}: {got} vs {want}");
        }
    }

    #[test]
    fn split_multiply_is_exact_to_rounding() {
        for &(a, b) in &[
            (1i64 << 61, 1i64 << 30),
            (-(1i64 << 61) + 12345, 3),
            (987654321, -(1 << 29)),
        ] {
            let want = ((a as i128 * b as i128) as f64 / 2f64.powi(30)).round() as i64;
            assert!((mul_q30(a, b) - want).abs() <= 1);
        }
        // The unchecked form is the checked one wherever it is used (|a| < 2^61).
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let a = (x as i64) >> (3 + x % 50);
            let h = (x >> 17) as i32 >> (x % 13);
            assert_eq!(mul_q30_in_range(a, h), mul_q30(a, h as i64), "{a} · {h}");
        }
    }
}
