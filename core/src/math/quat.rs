//! Unit quaternions in Q30.
//!
//! A [`Quat`] is a Hamilton quaternion q = [w, x, y, z] of unit norm that represents a
//! rotation: for an orientation, R_wc (camera to world), v_w = q ⊗ [0, v_c] ⊗ q*.
//! Components are [`Q30`] (range [−2, 2), resolution 2⁻³⁰). Every constructor and
//! operation returns a quaternion whose norm is 1 within a few units of 2⁻³⁰; that
//! invariant is what makes the i64 sums below overflow-free (each product of two
//! components is ≤ (1 + 2⁻²⁰)² · 2⁶⁰, four of them < 2⁶³).

use fixed::types::extra::LeEqU32;
use fixed::FixedI32;

use super::mat3::Mat3;
use super::q::{mul_q30_round, round_shift, sat32, sat32_all, shr_round, ONE_Q30, Q30};
use super::trig::atan2_q30;
use super::vec3::Vec3;
use super::wide::{mul_i32, mul_u32};

/// A unit quaternion [w, x, y, z] in Q30.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Quat {
    w: i32,
    x: i32,
    y: i32,
    z: i32,
}

/// Reciprocals 2³⁰/n of the Taylor denominators used below.
const INV2: i64 = 536_870_912;
const INV12: i64 = 89_478_485;
const INV30: i64 = 35_791_394;
const INV56: i64 = 19_173_961;
const INV90: i64 = 11_930_465;
const INV6: i64 = 178_956_971;
const INV20: i64 = 53_687_091;
const INV42: i64 = 25_565_282;
const INV72: i64 = 14_913_081;
const THREE_40: i64 = 80_530_637;

/// θ² below which two Taylor terms are exact to 2⁻⁴⁴ (θ < 2⁻⁷ rad): 2⁻¹⁴ in Q30.
const SMALL_T: i64 = 1 << 16;
/// θ² above which the exponential halves its argument first (θ > 0.5 rad): 0.25 in Q30.
const LARGE_T: i64 = 1 << 28;

impl Default for Quat {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Quat {
    /// The identity rotation.
    pub const IDENTITY: Self = Self {
        w: 1 << 30,
        x: 0,
        y: 0,
        z: 0,
    };

    /// The half turn about x, [0, 1, 0, 0] (what `from_bits([0, 1 << 30, 0, 0])` returns).
    pub const HALF_TURN_X: Self = Self {
        w: 0,
        x: 1 << 30,
        y: 0,
        z: 0,
    };

    /// From raw Q30 bits [w, x, y, z] of any non-zero quaternion: normalised here.
    /// `None` for the zero quaternion.
    pub fn from_bits(b: [i32; 4]) -> Option<Self> {
        Self::normalize_raw(b.map(|v| v as i64))
    }

    /// From f64 components [w, x, y, z] of any non-zero, finite quaternion: normalised.
    pub fn from_f64(q: [f64; 4]) -> Option<Self> {
        if q.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let m = q.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if m == 0.0 {
            return None;
        }
        // Scale into (−1, 1] first so that any finite input converts without saturating.
        let s = q.map(|v| super::q::f64_to_raw(v / m, 30));
        Self::from_bits(s)
    }

    /// Raw Q30 bits [w, x, y, z].
    pub const fn to_bits(self) -> [i32; 4] {
        [self.w, self.x, self.y, self.z]
    }

    /// Components [w, x, y, z] as f64 (exact).
    pub fn to_f64(self) -> [f64; 4] {
        self.to_bits().map(|v| super::q::raw_to_f64(v, 30))
    }

    /// Scalar part w.
    pub fn w(self) -> Q30 {
        Q30::from_bits(self.w)
    }

    /// Vector part [x, y, z].
    pub fn vector(self) -> Vec3<Q30> {
        Vec3::<Q30>::from_bits([self.x, self.y, self.z])
    }

    /// The conjugate (the inverse rotation).
    pub const fn conj(self) -> Self {
        // −x cannot overflow: |x| ≤ 2^30 + small by the unit-norm invariant.
        Self {
            w: self.w,
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// −q, the same rotation.
    pub const fn neg(self) -> Self {
        Self {
            w: -self.w,
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// The Hamilton product self ⊗ o, renormalised (also `self * o`).
    #[allow(clippy::should_implement_trait)] // it is implemented too; the method needs no import
    pub fn mul(self, o: Self) -> Self {
        Self::renormalize_raw(self.mul_unnormalized(o))
    }

    /// The Hamilton product self ⊗ o without the renormalisation: for unit factors its
    /// norm is 1 to the rounding of its four components (||q|² − 1| below a few units of
    /// 2⁻³⁰, as after a renormalisation), which a caller may take where the result is not
    /// kept: a rotation by it is off by (|q|² − 1)(R v − v), below 2⁻²⁶|v| — well under
    /// the Q30 rounding of a rotated unit vector's components, and ~1 unit of a Q23
    /// specific force — or a state that the next integration step renormalises.
    ///
    /// For unit factors each component is within 1 + 2⁻¹⁹ (|p ⊗ q| = |p||q|) and fits
    /// i32; `sat32_all` keeps the conversion total for any operands.
    #[inline]
    pub fn mul_unrenormalized(self, o: Self) -> Self {
        let [w, x, y, z] = super::q::sat32_all(self.mul_unnormalized(o));
        Self { w, x, y, z }
    }

    /// The Hamilton product as raw Q30 components in i64, before renormalisation: each
    /// component is a sum of four Q60 products (< 2⁶² by the unit-norm invariant),
    /// rounded once.
    ///
    /// Every product is of two i32 (one SMULL/SMLAL on a Cortex-M4) and the sums and the
    /// rounding bias are plain adds: by the invariant (|component| ≤ 1 + 2⁻²⁰) the four
    /// products sum to below 4.0001·2⁶⁰ < 2⁶³, so nothing can overflow, and the
    /// saturating forms would only cost instructions.
    #[inline(always)]
    pub(crate) fn mul_unnormalized(self, o: Self) -> [i64; 4] {
        let (a, b) = (self.to_bits(), o.to_bits());
        let p = |i: usize, j: usize| mul_i32(a[i], b[j]);
        let r = |v: i64| (v + (1 << 29)) >> 30;
        [
            r(p(0, 0) - p(1, 1) - p(2, 2) - p(3, 3)),
            r(p(0, 1) + p(1, 0) + p(2, 3) - p(3, 2)),
            r(p(0, 2) - p(1, 3) + p(2, 0) + p(3, 1)),
            r(p(0, 3) + p(1, 2) - p(2, 1) + p(3, 0)),
        ]
    }

    /// Rotates a vector of any Q format: q ⊗ [0, v] ⊗ q*, saturating at the format range.
    ///
    /// Uses v' = v + w t + u × t with t = 2 u × v (u the vector part): 15 products
    /// instead of the 24 of the two Hamilton products.
    ///
    /// Inline on a 64-bit host (callgrind, VQF per 6D update: −45 instructions); a call
    /// on a Cortex-M, where every inlined copy would cost flash.
    #[cfg_attr(target_pointer_width = "64", inline(always))]
    pub fn rotate<F: LeEqU32>(self, v: Vec3<FixedI32<F>>) -> Vec3<FixedI32<F>> {
        let u = [self.x, self.y, self.z];
        let w = self.w;
        let b = v.to_bits();
        // |u| ≤ 1, |b| < 2^31: products < 2^61, their difference and the rounding bias
        // below 2^62 (plain arithmetic).
        let r29 = |p: i64| (p + (1 << 28)) >> 29;
        let t = [
            r29(mul_i32(u[1], b[2]) - mul_i32(u[2], b[1])),
            r29(mul_i32(u[2], b[0]) - mul_i32(u[0], b[2])),
            r29(mul_i32(u[0], b[1]) - mul_i32(u[1], b[0])),
        ];
        // |t| ≤ 2|v| < 2^32. When t fits i32 (every vector of less than half its format's
        // range: unit vectors, specific force, rates) the second products are 32 × 32
        // bits too; otherwise they are formed in i64 (< 2^62 with a Q30 factor).
        let fits = t.iter().all(|&c| c == c as i32 as i64);
        let p = |a: i32, c: i64| {
            if fits {
                mul_i32(a, c as i32)
            } else {
                a as i64 * c
            }
        };
        let r30 = |x: i64| (x + (1 << 29)) >> 30;
        let bb = b.map(|c| c as i64);
        let r = [
            bb[0] + r30(p(w, t[0]) + p(u[1], t[2]) - p(u[2], t[1])),
            bb[1] + r30(p(w, t[1]) + p(u[2], t[0]) - p(u[0], t[2])),
            bb[2] + r30(p(w, t[2]) + p(u[0], t[1]) - p(u[1], t[0])),
        ];
        Vec3::from_bits(sat32_all(r))
    }

    /// The rotation matrix R(q) in Q30.
    pub fn to_mat3(self) -> Mat3 {
        let [w, x, y, z] = self.to_bits();
        let m = mul_i32;
        // Entries: 1 − 2(a² + b²) or 2(ab ± cd); products in Q60 (sums of two < 2^62 by
        // the unit norm), shifted by 29 for the 2. No clamp (as in `up_in_body`):
        // 2|ab ± cd| ≤ |q|² and 0 ≤ 2(a² + b²) ≤ 2|q|², with |q|² ≤ 1 + 2⁻¹⁶ (every
        // operation keeps it within a few units of 2⁻³⁰ of 1), so every entry is within
        // [−1 − 2⁻¹⁵, 1 + 2⁻¹⁶] (Q30) and fits i32.
        let d = |p: i64| ((p + (1 << 28)) >> 29) as i32;
        let one = |p: i64| (ONE_Q30 - ((p + (1 << 28)) >> 29)) as i32;
        Mat3::from_bits([
            [
                one(m(y, y) + m(z, z)),
                d(m(x, y) - m(w, z)),
                d(m(x, z) + m(w, y)),
            ],
            [
                d(m(x, y) + m(w, z)),
                one(m(x, x) + m(z, z)),
                d(m(y, z) - m(w, x)),
            ],
            [
                d(m(x, z) - m(w, y)),
                d(m(y, z) + m(w, x)),
                one(m(x, x) + m(y, y)),
            ],
        ])
    }

    /// R(q)ᵀ ẑ: the world's up direction seen in the rotated (camera) frame, the third
    /// row of R(q) — what an accelerometer at rest measures, normalised.
    #[inline]
    pub fn up_in_body(self) -> Vec3<Q30> {
        let [w, x, y, z] = self.to_bits();
        // Sums of two products of near-unit components (< 2^62): plain adds. No clamp:
        // 2|xz − wy|, 2|yz + wx| ≤ |q|² and 2(x² + y²) ≤ 2|q|², with |q|² ≤ 1 + 2⁻¹⁶
        // (every operation keeps it within a few units of 2⁻³⁰ of 1), so each entry is
        // within [−1 − 2⁻¹⁵, 1 + 2⁻¹⁶] (Q30) and fits i32; 2(x² + y²) itself may reach
        // 2 and is subtracted in i64.
        let r = |p: i64| (p + (1 << 28)) >> 29;
        Vec3::from_bits([
            r(mul_i32(x, z) - mul_i32(w, y)) as i32,
            r(mul_i32(y, z) + mul_i32(w, x)) as i32,
            (ONE_Q30 - r(mul_i32(x, x) + mul_i32(y, y))) as i32,
        ])
    }

    /// exp(δ) of a half-angle vector δ (rad, Q30): the rotation by 2|δ| about δ/|δ|,
    /// [cos|δ|, sin|δ| δ/|δ|].
    ///
    /// Taylor series in θ² = |δ|² (Horner, reciprocal constants, no division): two terms
    /// for θ < 2⁻⁷ (error < 2⁻⁴⁴), five for θ ≤ 0.5 (error < 3·10⁻¹¹). Larger arguments
    /// are halved until θ ≤ 0.5 and the result squared back: exp(δ) = exp(δ/2)².
    pub fn exp(delta: Vec3<Q30>) -> Self {
        let mut d = delta.to_bits().map(|v| v as i64);
        let mut halvings = 0;
        let mut t = theta2_q30(d);
        while t > LARGE_T && halvings < 4 {
            d = d.map(|v| v >> 1);
            t = theta2_q30(d);
            halvings += 1;
        }
        let (c, s) = cos_sinc(t);
        let m = |a: i64, b: i64| round_shift(a * b, 30);
        let mut q = Self::renormalize_raw([c, m(s, d[0]), m(s, d[1]), m(s, d[2])]);
        while halvings > 0 {
            // For a pure rotation, q² = [w² − |v|², 2 w v].
            let [w, x, y, z] = q.to_bits().map(|v| v as i64);
            q = Self::renormalize_raw([
                round_shift(w * w - x * x - y * y - z * z, 30),
                round_shift(w * x, 29),
                round_shift(w * y, 29),
                round_shift(w * z, 29),
            ]);
            halvings -= 1;
        }
        q
    }

    /// exp(δ) for a half-angle vector given with 28 extra fraction bits (Q58) — the
    /// integrator's exact product ω·dt — with error feedback on the vector part.
    ///
    /// The vector part sin|δ|·δ/|δ| is formed at Q58 and rounded down to Q30; the bits
    /// that fall off are returned in `residual` and added at the next call. A constant
    /// rate therefore accumulates its exact angle: without this, the sinc factor
    /// 1 − θ²/6 (a fraction of one unit per step at 1 kHz) would be rounded away the
    /// same way at every step. Angles above 0.5 rad (gaps, extreme rates) take the plain
    /// [`Quat::exp`] and clear the residual.
    pub fn exp_q58(delta: [i64; 3], residual: &mut [i64; 3]) -> Self {
        let d30 = delta.map(|v| sat32(v >> 28));
        let t = theta2_q30(d30.map(i64::from));
        if t > LARGE_T {
            *residual = [0; 3];
            return Self::exp(Vec3::from_bits(d30));
        }
        let (c, s) = cos_sinc(t);
        let s = s as i32;
        let mut v = [0i32; 3];
        for i in 0..3 {
            // δ·s at Q58: integer part (Q30) · s (Q30) = Q60 → >> 2, plus the 28-bit
            // fraction · s (< 2^58) >> 30. θ ≤ 0.5 here, so |d30| ≤ 2^29 and
            // 0 ≤ δ − d30·2^28 < 2^28: both products are of two i32, the sum with the
            // remainder (< 2^28) is below 2^58, and the bits above Q30 (|·| ≤ 2^29) fit
            // i32.
            let hi = mul_i32(d30[i], s) >> 2;
            let lo = mul_i32((delta[i] as i32) & ((1 << 28) - 1), s) >> 30;
            let acc = hi + lo + residual[i];
            let bits = acc >> 28;
            residual[i] = acc - (bits << 28);
            v[i] = bits as i32;
        }
        // Renormalised on its own although the caller's product is renormalised too:
        // measured against the f64 reference (tests/fixed_vs_reference.rs, 10 min of
        // hover), leaving it to the product alone made the gyro and Mahony orientations
        // agree 10–25× worse (0.2″ → 2.1″, 0.1″ → 3.1″), so the ~100 instructions stay.
        Self::renormalize_raw([c, v[0] as i64, v[1] as i64, v[2] as i64])
    }

    /// One integration step q ⊗ exp(δ) for a small half-angle vector δ given in Q58 (the
    /// integrator's exact product ω·dt, as for [`Quat::exp_q58`]), renormalised, with
    /// error feedback — without forming exp(δ) or calling a normalisation:
    ///
    /// ```text
    /// θ² = |δ|²,  v = δ (1 − θ²/6),  α = −θ²/2 + θ⁴/24 − (|q|² − 1)/2
    /// q' = q + α q + q ⊗ [0, v]          (= q ⊗ [1 + α, v])
    /// ```
    ///
    /// [1 − θ²/2 + θ⁴/24, δ(1 − θ²/6)] is exp(δ) to its first neglected terms: its norm
    /// is 1 + O(θ⁶) and the angle it turns is short by θ⁵/60 (full angle), below 2⁻³¹ rad
    /// at the window's edge θ = 2⁻⁵ and 2·10⁻¹⁵ rad at θ = 2.5·10⁻³ (5 rad/s at 1 kHz).
    /// The term −(|q|² − 1)/2 is the one Newton step of the renormalisation
    /// q·(3 − |q|²)/2 folded into the same scalar, so the product and the
    /// renormalisation are one set of 16 + 4 products of two i32 (SMULL/SMLAL on a
    /// Cortex-M4).
    ///
    /// Fixed point, with two error feedbacks:
    /// - v is formed in Q58 (δ + `residual_v` − δ·θ²/6) and cut to Q36 (i32, resolution
    ///   2⁻³⁶ ≈ 1.5·10⁻¹¹ rad, |v| < 2⁻⁵); the bits below go back into `residual_v`
    ///   ([0, 2²²)). At 1 rad/s and 1 kHz the sinc term δθ²/6 is 1.4 Q36 units: rounded
    ///   alike at every step it would shorten the angle by 6·10⁻¹² rad per step.
    /// - each new component is q_i + Σ (Q30 × Q36 = Q66 products), cut at Q30 by a floor
    ///   shift; the bits below ([0, 2³⁶)) go into `residual_q`, so the increments add up
    ///   exactly to one Q30 unit however many steps are taken (a slow constant rate would
    ///   otherwise lose the same fraction of a unit at every step).
    ///
    /// `None` (nothing changed) when θ > 2⁻⁵ rad (62 rad/s at 1 kHz) or
    /// ||q|² − 1| ≥ 2⁻¹⁶: the caller takes the general [`Quat::exp_q58`] path.
    ///
    /// Inline on a 64-bit host (callgrind, VQF per 6D update: −19 instructions).
    #[cfg_attr(target_pointer_width = "64", inline(always))]
    #[cfg_attr(not(target_pointer_width = "64"), inline)]
    pub fn step_q58(
        self,
        delta: [i64; 3],
        residual_v: &mut [i32; 3],
        residual_q: &mut [i64; 4],
    ) -> Option<Self> {
        // 2^32/6 rounded: t/6 = (t · INV6_Q32) >> 32.
        const INV6_Q32: i32 = 715_827_883;
        // δ + remainder in Q58 (|δ| < 2^62 from the clamped rate sum, remainder < 2^22).
        let acc: [i64; 3] = core::array::from_fn(|i| delta[i] + residual_v[i] as i64);
        if acc.iter().any(|&a| (a >> 22) != (a >> 22) as i32 as i64) {
            return None; // a component ≥ 2^-5 rad
        }
        // δ in Q36.
        let d = acc.map(|a| (a >> 22) as i32);
        // θ² in Q72: three squares ≤ 2^62 each, summed in u64 (< 2^64).
        let sq = |c: i32| mul_u32(c.unsigned_abs(), c.unsigned_abs());
        let t72 = sq(d[0]) + sq(d[1]) + sq(d[2]);
        if t72 > 1 << 62 {
            return None; // θ > 2^-5
        }
        let t = (t72 >> 36) as i32; // θ² ≤ 2^-10: ≤ 2^26 in Q36
        let q = self.to_bits();
        // |q|² − 1 in Q60: four squares of near-unit i32 (< 2^61 each, sum < 2^63).
        let n =
            mul_i32(q[0], q[0]) + mul_i32(q[1], q[1]) + mul_i32(q[2], q[2]) + mul_i32(q[3], q[3])
                - (1 << 60);
        if n.unsigned_abs() >= 1 << 44 {
            return None;
        }
        // θ²/6, Q36 (< 2^24).
        let t6 = (mul_i32(t, INV6_Q32) >> 32) as i32;
        // v = δ − δ·θ²/6 in Q58: d·t6 is Q72 (< 2^55), >> 14 to Q58; |v58| < 2^53.
        let mut v = [0i32; 3];
        for i in 0..3 {
            let v58 = acc[i] - (mul_i32(d[i], t6) >> 14);
            let bits = v58 >> 22; // |·| ≤ |δ| < 2^31
            residual_v[i] = (v58 - (bits << 22)) as i32;
            v[i] = bits as i32;
        }
        // α in Q36: θ²/2 = t/2; θ⁴/24 = t·(t/6)/4 (Q72 → Q36 is >> 36, /4 is >> 2);
        // (|q|² − 1)/2: Q60 → Q36 is >> 24, /2 is >> 25. |α| < 2^25 + 2^19.
        let alpha = -(t >> 1) + ((mul_i32(t, t6) + (1 << 37)) >> 38) as i32
            - ((n + (1 << 24)) >> 25) as i32;
        // q ⊗ [0, v] and α q in Q66: |q| ≈ 1, |v| ≤ θ ≤ 2^-5 → each sum of three
        // products below 2^61, α q below 2^56, the remainder below 2^36: < 2^62, plain
        // adds.
        let p = |i: usize, j: usize| mul_i32(q[i], v[j]);
        let inc = [
            mul_i32(alpha, q[0]) - p(1, 0) - p(2, 1) - p(3, 2),
            mul_i32(alpha, q[1]) + p(0, 0) + p(2, 2) - p(3, 1),
            mul_i32(alpha, q[2]) + p(0, 1) - p(1, 2) + p(3, 0),
            mul_i32(alpha, q[3]) + p(0, 2) + p(1, 1) - p(2, 0),
        ];
        let mut r = [0i32; 4];
        for i in 0..4 {
            let acc = inc[i] + residual_q[i];
            let bits = acc >> 36; // |·| < 2^26
            residual_q[i] = acc - (bits << 36);
            // |q_i| ≤ 2^30 + 2^14 and |bits| < 2^26: no overflow.
            r[i] = q[i] + bits as i32;
        }
        Some(Self {
            w: r[0],
            x: r[1],
            y: r[2],
            z: r[3],
        })
    }

    /// log(q): the half-angle vector δ (rad, Q30) with exp(δ) = ±q, taken on the
    /// hemisphere w ≥ 0 so that |δ| ≤ π/2 (the shortest rotation).
    pub fn log(self) -> Vec3<Q30> {
        self.log_with::<false>()
    }

    /// [`Quat::log`] of a rotation about a horizontal axis (z = 0, as
    /// [`Quat::renormalize_raw_horizontal`] makes it): bit for bit `log` there. On a
    /// 64-bit host inline, with the products of z (zero) left out (callgrind, VQF per 6D
    /// update: −31 instructions); on a Cortex-M the call of `log`, which keeps one copy
    /// of its code in flash.
    #[inline(always)]
    pub fn log_horizontal(self) -> Vec3<Q30> {
        #[cfg(target_pointer_width = "64")]
        {
            self.log_with::<true>()
        }
        #[cfg(not(target_pointer_width = "64"))]
        {
            self.log()
        }
    }

    /// [`Quat::log`]; with `HORIZONTAL` z is taken as 0.
    #[inline(always)]
    fn log_with<const HORIZONTAL: bool>(self) -> Vec3<Q30> {
        let q = if self.w < 0 { self.neg() } else { self };
        let z = if HORIZONTAL { 0 } else { q.z as i64 };
        let v = [q.x as i64, q.y as i64, z];
        // sin²(θ) in Q30 (θ the half angle).
        let s2 = theta2_q30(v);
        // Every product below is of factors under 2^32 (s² ≤ 4·2^30, the ratio θ/|v| ≤
        // π/2 in Q30, components below 2^31): far from i64::MAX, where the exact
        // `shr_round` is `round_shift` without its saturating add. Where both factors fit
        // i32, `mul_q30_round` is the same product in 32 × 32 bits (one instruction on a
        // Cortex-M4, four MULS on the M0 instead of `__aeabi_lmul`).
        let m = |a: i64, b: i64| shr_round(a * b, 30);
        let ratio = if s2 < SMALL_T {
            // asin(s)/s = 1 + s²/6 + 3 s⁴/40 + …, next term < 2⁻⁴³. s² < 2^16 here, INV6
            // and THREE_40 below 2^28, s⁴ below 2^2 (Q30): every factor fits i32.
            let t = s2 as i32;
            ONE_Q30
                + mul_q30_round(t, INV6 as i32)
                + mul_q30_round(mul_q30_round(t, t) as i32, THREE_40 as i32)
        } else {
            // |v| = √(s²) (Q30 from the Q60 sum); θ = atan2(|v|, w); ratio θ/|v|.
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                .unsigned_abs()
                .isqrt() as i64;
            let theta = atan2_q30(sat32(s), q.w);
            if s == 0 {
                ONE_Q30
            } else {
                (theta << 30) / s
            }
        };
        // ratio ≤ π/2 in Q30 for a unit quaternion (θ/sin θ on [0, π/2]): the i32 product;
        // the i64 one only for a ratio beyond i32 (the same values either way).
        let r = if ratio == ratio as i32 as i64 {
            v.map(|c| mul_q30_round(c as i32, ratio as i32))
        } else {
            v.map(|c| m(c, ratio))
        };
        Vec3::from_bits(sat32_all(r))
    }

    /// Spherical linear interpolation q0 → q1 by f in [0, 1] (Q30; clamped), along the
    /// shortest arc: q0 ⊗ exp(f · log(q0* ⊗ q1)).
    pub fn slerp(self, o: Self, f: Q30) -> Self {
        let f = f.to_bits().clamp(0, 1 << 30) as i64;
        let d = self.conj().mul(o).log().to_bits().map(|v| v as i64);
        let step = d.map(|v| sat32(round_shift(v * f, 30)));
        self.mul(Self::exp(Vec3::from_bits(step)))
    }

    /// Normalised linear interpolation along the shortest arc:
    /// normalise((1 − f) q0 + f (±q1)), f in [0, 1] (Q30; clamped).
    pub fn nlerp(self, o: Self, f: Q30) -> Self {
        let f = f.to_bits().clamp(0, 1 << 30) as i64;
        let a = self.to_bits().map(|v| v as i64);
        let b0 = o.to_bits().map(|v| v as i64);
        let dot: i64 = (0..4).map(|i| (a[i] * b0[i]) >> 30).sum();
        let b = if dot < 0 { b0.map(|v| -v) } else { b0 };
        let mut r = [0i64; 4];
        for i in 0..4 {
            r[i] = round_shift(a[i] * (ONE_Q30 - f) + b[i] * f, 30);
        }
        // (1−f) q0 + f q1 on the same hemisphere has norm ≥ 1/√2: never zero.
        Self::normalize_raw(r).unwrap_or(self)
    }

    /// Normalises a quaternion of raw Q30 components given in i64 (any magnitude).
    ///
    /// Block floating point as in [`Vec3::normalize`]: exact direction for tiny or large
    /// inputs. `None` for zero.
    pub fn normalize_raw(q: [i64; 4]) -> Option<Self> {
        let m = q.iter().fold(0u64, |a, v| a.max(v.unsigned_abs()));
        if m == 0 {
            return None;
        }
        let b = super::q::block_scale(q, m);
        // |b| ≤ 2^30: Σb² ≤ 2^62, four 32 × 32-bit squares.
        let sq = |c: i64| mul_i32(c as i32, c as i32);
        let n = sq(b[0]) + sq(b[1]) + sq(b[2]) + sq(b[3]);
        // Σb² ∈ [2^58, 2^62] is a value in [1/4, 4].
        let r = super::q::normalize_by_sum60(b, n)?;
        Some(Self {
            w: r[0],
            x: r[1],
            y: r[2],
            z: r[3],
        })
    }

    /// Renormalises a near-unit quaternion (raw Q30 in i64): one Newton step
    /// r = (3 − |q|²)/2 when ||q|² − 1| < 2⁻¹⁶ (error (3/8)(|q|² − 1)² < 2⁻³³), the general
    /// path otherwise. Falls back to the identity only for the zero quaternion.
    #[inline]
    pub fn renormalize_raw(q: [i64; 4]) -> Self {
        // With every |c| ≤ 1.25 (in Q30) the sum of squares is < 6.25·2^60 < 2^63.
        let fits = q.iter().all(|c| c.unsigned_abs() <= (1 << 30) + (1 << 28));
        if fits {
            if let Some(r) = Self::newton_step(q.map(|c| c as i32)) {
                return r;
            }
        }
        Self::normalize_raw(q).unwrap_or(Self::IDENTITY)
    }

    /// [`Quat::renormalize_raw`] of [w, x, y, 0], known to keep z = 0: the Newton step
    /// scales 0 to (0·r + 2²⁹) >> 30 = 0, the general path shifts and scales 0 to 0, and
    /// the identity fallback has z = 0 — so the result is the same, but a caller that
    /// inlines a product with it sees the zero and drops its four products (the shortest
    /// arc to vertical is such a rotation, about a horizontal axis).
    #[inline]
    pub fn renormalize_raw_horizontal(q: [i64; 3]) -> Self {
        let r = Self::renormalize_raw([q[0], q[1], q[2], 0]);
        Self { z: 0, ..r }
    }

    /// The one-Newton-step renormalisation of components |c| ≤ 1.25 (Q30), or `None` when
    /// ||q|² − 1| ≥ 2⁻¹⁶ (the step would not be exact to 2⁻³³).
    ///
    /// Only 32 × 32-bit products (one instruction each on a Cortex-M3/M4) and plain adds:
    /// Σc² < 6.25·2⁶⁰ cannot wrap, and inside the window r = (3 − |q|²)/2 is within
    /// 2⁻¹⁷ of 1, so |c·r| < 1.26·2⁶⁰ and the rounded c·r/2³⁰ fits i32 without a clamp.
    #[inline(always)]
    fn newton_step(q: [i32; 4]) -> Option<Self> {
        let n = mul_i32(q[0], q[0])
            .wrapping_add(mul_i32(q[1], q[1]))
            .wrapping_add(mul_i32(q[2], q[2]))
            .wrapping_add(mul_i32(q[3], q[3]));
        let one60 = 1i64 << 60;
        if (n - one60).unsigned_abs() >= (1 << 44) {
            return None;
        }
        // Q30 of (3 − n)/2: |3·2^60 − n| < 2^62, and the result is 2^30 ± 2^13.
        let r = ((3 * one60 - n + (1 << 30)) >> 31) as i32;
        let s = |c: i32| (mul_i32(c, r).wrapping_add(1 << 29) >> 30) as i32;
        Some(Self {
            w: s(q[0]),
            x: s(q[1]),
            y: s(q[2]),
            z: s(q[3]),
        })
    }
}

impl core::ops::Mul for Quat {
    type Output = Quat;
    fn mul(self, o: Quat) -> Quat {
        Quat::mul(self, o)
    }
}

/// (cos θ, sin θ / θ) in Q30 from θ² in Q30 (θ ≤ 0.5): Taylor series by Horner with
/// reciprocal constants, no division; two terms below θ = 2⁻⁷ (error < 2⁻⁴⁴), five up to
/// θ = 0.5 (error < 3·10⁻¹¹).
///
/// θ² ≤ 2²⁸ and every Horner factor is in [0, 2³⁰], so each product is one 32 × 32-bit
/// multiply and every intermediate fits i32 (no saturation can be needed).
#[inline(always)]
fn cos_sinc(t: i64) -> (i64, i64) {
    let t = t.clamp(0, LARGE_T) as i32;
    let m = |a: i32, b: i64| ((mul_i32(a, b as i32) + (1 << 29)) >> 30) as i32;
    let one = ONE_Q30 as i32;
    if (t as i64) < SMALL_T {
        return (
            (one - m(m(t, INV2), (one - m(t, INV12)) as i64)) as i64,
            (one - m(t, INV6)) as i64,
        );
    }
    let c4 = one - m(t, INV90);
    let c3 = one - m(m(t, INV56), c4 as i64);
    let c2 = one - m(m(t, INV30), c3 as i64);
    let c1 = one - m(m(t, INV12), c2 as i64);
    let s3 = one - m(t, INV72);
    let s2 = one - m(m(t, INV42), s3 as i64);
    let s1 = one - m(m(t, INV20), s2 as i64);
    (
        (one - m(m(t, INV2), c1 as i64)) as i64,
        (one - m(m(t, INV6), s1 as i64)) as i64,
    )
}

/// θ² = Σ d² of Q30 components given in i64 (each within the i32 range), returned in
/// Q30 (i64).
#[inline(always)]
fn theta2_q30(d: [i64; 3]) -> i64 {
    // Each square of an i32 is ≤ 2^62 and is shifted to Q30 (≤ 2^32) before the sum of
    // three, which therefore cannot overflow: plain adds.
    let sq = |v: i64| (mul_i32(sat32(v), sat32(v)) + (1 << 29)) >> 30;
    sq(d[0]) + sq(d[1]) + sq(d[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 4], b: [f64; 4], tol: f64) -> bool {
        let d: f64 = (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
        let e: f64 = (0..4).map(|i| (a[i] + b[i]).abs()).fold(0.0, f64::max);
        d.min(e) < tol
    }

    #[test]
    fn the_horizontal_log_is_the_log() {
        let mut v = 0x9e37_79b9_7f4a_7c15u64;
        for k in 0..20_000 {
            v ^= v << 13;
            v ^= v >> 7;
            v ^= v << 17;
            // Shortest arcs of every size, both hemispheres, and the half turn.
            let s = (v % 31) as u32;
            let raw = [
                (v >> 34) as i64,
                (v as i32 >> s) as i64,
                ((v >> 16) as i32 >> s) as i64,
            ];
            let q = if k == 0 {
                Quat::HALF_TURN_X
            } else {
                Quat::renormalize_raw_horizontal(raw)
            };
            let q = if k % 2 == 1 { q.neg() } else { q };
            assert_eq!(q.log_horizontal(), q.log(), "{q:?}");
        }
    }

    #[test]
    fn exp_matches_closed_form_over_angles() {
        for &th in &[
            0.0, 1e-9, 1e-5, 0.003, 0.0078, 0.2, 0.49, 0.51, 1.0, 1.5, 1.9,
        ] {
            let axis = [0.267_261_24, -0.534_522_48, 0.801_783_7];
            let d = axis.map(|a| a * th);
            let q = Quat::exp(Vec3::<Q30>::from_f64(d)).to_f64();
            // Truth from the quantised input.
            let dq = Vec3::<Q30>::from_f64(d).to_f64();
            let n = (dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2]).sqrt();
            let s = if n > 0.0 { n.sin() / n } else { 1.0 };
            let want = [n.cos(), s * dq[0], s * dq[1], s * dq[2]];
            assert!(close(q, want, 4e-9), "θ={th}: {q:?} vs {want:?}");
        }
    }

    #[test]
    fn log_inverts_exp() {
        for &th in &[1e-6, 0.004, 0.3, 1.2, 1.55] {
            let d = [th * 0.6, -th * 0.8, 0.0];
            let back = Quat::exp(Vec3::<Q30>::from_f64(d)).log().to_f64();
            for i in 0..3 {
                assert!((back[i] - d[i]).abs() < 1e-8, "θ={th}: {back:?} vs {d:?}");
            }
        }
    }

    #[test]
    fn product_and_rotation_agree() {
        let q = Quat::from_f64([0.8, 0.1, -0.5, 0.3]).unwrap();
        let v = Vec3::<crate::math::q::Rate>::from_f64([1.5, -2.0, 0.25]);
        let r1 = q.rotate(v).to_f64();
        let m = q.to_mat3().mul_vec(v).to_f64();
        for i in 0..3 {
            assert!((r1[i] - m[i]).abs() < 1e-7);
        }
        // q ⊗ q* = identity.
        assert!(close(q.mul(q.conj()).to_f64(), [1.0, 0.0, 0.0, 0.0], 2e-9));
    }

    #[test]
    fn slerp_halfway_is_half_the_angle() {
        let a = Quat::IDENTITY;
        let b = Quat::exp(Vec3::<Q30>::from_f64([0.0, 0.0, 0.4]));
        let h = a.slerp(b, Q30::from_num(0.5)).to_f64();
        assert!(
            close(h, [0.2f64.cos(), 0.0, 0.0, 0.2f64.sin()], 4e-9),
            "{h:?}"
        );
        let n = a.nlerp(b, Q30::from_num(0.5)).to_f64();
        assert!(close(n, h, 4e-9));
    }

    #[test]
    fn up_in_body_at_the_extremes() {
        // Upside down (2(x² + y²) = 2) and on its side.
        let q = Quat::from_f64([0.0, 1.0, 0.0, 0.0]).unwrap();
        assert_eq!(q.up_in_body().to_bits(), [0, 0, -(1 << 30)]);
        let q = Quat::from_f64([0.0, 0.6, 0.8, 0.0]).unwrap();
        let u = q.up_in_body().to_f64();
        assert!((u[2] + 1.0).abs() < 4e-9 && u[0].abs() < 4e-9 && u[1].abs() < 4e-9);
        let h = core::f64::consts::FRAC_1_SQRT_2;
        let q = Quat::from_f64([h, 0.0, h, 0.0]).unwrap();
        let u = q.up_in_body().to_f64();
        assert!((u[0] + 1.0).abs() < 4e-9 && u[2].abs() < 4e-9, "{u:?}");
    }

    #[test]
    fn the_unrenormalised_product_is_near_unit_and_the_horizontal_forms_agree() {
        let p = Quat::from_f64([0.9, 0.1, -0.3, 0.2]).unwrap();
        let q = Quat::from_f64([0.2, -0.7, 0.4, 0.5]).unwrap();
        let u = p.mul_unrenormalized(q);
        assert_eq!(u.to_bits().map(i64::from), p.mul_unnormalized(q));
        let n: i128 = u.to_bits().iter().map(|&c| c as i128 * c as i128).sum();
        assert!(
            (n - (1i128 << 60)).abs() < 8i128 << 30,
            "|q|² − 1 = {}",
            n - (1 << 60)
        );
        assert_eq!(Quat::renormalize_raw(p.mul_unnormalized(q)), p.mul(q));
        for h in [[1 << 29, 12_345, -987_654], [3, 0, -4], [0, 0, 0]] {
            assert_eq!(
                Quat::renormalize_raw_horizontal(h),
                Quat::renormalize_raw([h[0], h[1], h[2], 0])
            );
        }
        assert_eq!(Quat::from_bits([0, 1 << 30, 0, 0]), Some(Quat::HALF_TURN_X));
    }

    #[test]
    fn normalize_raw_handles_extremes() {
        assert!(Quat::normalize_raw([0; 4]).is_none());
        let q = Quat::normalize_raw([i64::MAX, 0, i64::MIN, 0])
            .unwrap()
            .to_f64();
        let h = core::f64::consts::FRAC_1_SQRT_2;
        assert!(close(q, [h, 0.0, -h, 0.0], 2e-9));
        let t = Quat::normalize_raw([3, 0, 0, 4]).unwrap().to_f64();
        assert!(close(t, [0.6, 0.0, 0.0, 0.8], 2e-9));
    }
}
