//! Three-vectors of a fixed-point type.
//!
//! `Vec3<T>` carries its Q format in `T` ([`Q30`] for unit vectors, [`Rate`] for angular
//! velocity, [`Accel`] for specific force, …), so a rate cannot be added to an
//! acceleration by mistake. Operations that mix formats name the formats they take.

use fixed::types::extra::LeEqU32;
use fixed::FixedI32;

use super::q::{sat32, Q30};
#[allow(unused_imports)] // used by the doc links above
use super::q::{Accel, Rate};
use super::wide::{leading_zeros, mul_i32};

/// A 3-vector; `T` is its Q format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Vec3<T> {
    /// x component (camera: right).
    pub x: T,
    /// y component (camera: down).
    pub y: T,
    /// z component (camera: forward).
    pub z: T,
}

impl<F: LeEqU32> Vec3<FixedI32<F>> {
    /// The zero vector.
    pub const ZERO: Self = Self::new(FixedI32::ZERO, FixedI32::ZERO, FixedI32::ZERO);

    /// From three components.
    pub const fn new(x: FixedI32<F>, y: FixedI32<F>, z: FixedI32<F>) -> Self {
        Self { x, y, z }
    }

    /// From raw bits.
    pub const fn from_bits(b: [i32; 3]) -> Self {
        Self::new(
            FixedI32::from_bits(b[0]),
            FixedI32::from_bits(b[1]),
            FixedI32::from_bits(b[2]),
        )
    }

    /// The raw bits.
    pub const fn to_bits(self) -> [i32; 3] {
        [self.x.to_bits(), self.y.to_bits(), self.z.to_bits()]
    }

    /// From f64 components, rounding to nearest and saturating at the format's range
    /// (NaN becomes 0). For configuration and tests, not for the sample path.
    pub fn from_f64(v: [f64; 3]) -> Self {
        let f = FixedI32::<F>::FRAC_NBITS;
        Self::from_bits([
            super::q::f64_to_raw(v[0], f),
            super::q::f64_to_raw(v[1], f),
            super::q::f64_to_raw(v[2], f),
        ])
    }

    /// As f64 components (exact).
    pub fn to_f64(self) -> [f64; 3] {
        let f = FixedI32::<F>::FRAC_NBITS;
        let b = self.to_bits();
        [
            super::q::raw_to_f64(b[0], f),
            super::q::raw_to_f64(b[1], f),
            super::q::raw_to_f64(b[2], f),
        ]
    }

    /// Component-wise sum, saturating.
    pub fn saturating_add(self, o: Self) -> Self {
        Self::new(
            self.x.saturating_add(o.x),
            self.y.saturating_add(o.y),
            self.z.saturating_add(o.z),
        )
    }

    /// Component-wise difference, saturating.
    pub fn saturating_sub(self, o: Self) -> Self {
        Self::new(
            self.x.saturating_sub(o.x),
            self.y.saturating_sub(o.y),
            self.z.saturating_sub(o.z),
        )
    }

    /// Squared norm in the raw units squared (2·FRAC fraction bits); at most 3·2⁶², so it
    /// is returned as u64 (never overflows).
    pub fn norm_squared_raw(self) -> u64 {
        let b = self.to_bits();
        let s = |v: i32| (v as i64 * v as i64) as u64;
        s(b[0]) + s(b[1]) + s(b[2])
    }

    /// The unit vector v/|v| in Q30, or `None` for the zero vector.
    ///
    /// Block floating point keeps full relative precision for tiny and huge vectors: the
    /// components are shifted so that the largest has its leading one at bit 29, then
    /// scaled by 1/√(Σv²) (see [`super::q::inv_sqrt`]).
    pub fn normalize(self) -> Option<Vec3<Q30>> {
        normalize_raw(self.to_bits().map(|v| v as i64)).map(Vec3::<Q30>::from_bits)
    }

    /// The unit vector v/|v| in Q30 for the sample path, `None` for zero: the same block
    /// floating point as [`Self::normalize`] on the i32 components, then
    /// [`super::q::inv_sqrt_q60`] (two Newton steps instead of three, every shift
    /// fixed): a quarter of the instructions on a Cortex-M4, for the accelerometer's
    /// direction in Madgwick's correction (agrees with [`Self::normalize`] to a few Q30
    /// units; a test).
    pub fn direction(self) -> Option<Vec3<Q30>> {
        self.scaled_by(super::q::inv_sqrt_q60)
    }

    /// [`Self::direction`] with one Newton step from a finer seed
    /// ([`super::q::inv_sqrt_q60_once`]): the direction is the same to the Q30 rounding
    /// (every component is scaled by one factor), the length is 1 + ε with |ε| < 2·10⁻⁸.
    /// For Mahony's error â × v, where ε only changes k_p by that fraction; three
    /// products fewer.
    pub fn direction_once(self) -> Option<Vec3<Q30>> {
        self.scaled_by(super::q::inv_sqrt_q60_once)
    }

    /// The block normalisation of [`Self::direction`] with the given 1/√ of the sum of
    /// squares.
    #[inline(always)]
    fn scaled_by(self, inv_sqrt: impl Fn(u64) -> Option<(i32, u32)>) -> Option<Vec3<Q30>> {
        let b = self.to_bits();
        let m = b[0]
            .unsigned_abs()
            .max(b[1].unsigned_abs())
            .max(b[2].unsigned_abs());
        if m == 0 {
            return None;
        }
        // Bring the largest magnitude to [2^29, 2^30): a left shift by lz − 2 ≥ 0, or
        // (|v| ≥ 2^30 raw) one or two bits right, by a floor shift (direction error
        // below 2⁻²⁹; a rounding add could wrap at i32::MAX).
        let s = leading_zeros(m) as i32 - 2;
        let c = if s >= 0 {
            b.map(|v| v << s)
        } else {
            b.map(|v| v >> -s)
        };
        // Largest |c| in [2^29, 2^30]: Σc² in [2^58, 3·2^60], three squares ≤ 2^60.
        let sq = |v: i32| mul_i32(v, v);
        let (y, s) = inv_sqrt((sq(c[0]) + sq(c[1]) + sq(c[2])) as u64)?;
        // y = 1/√u ≤ 1 (Q30, up to rounding): |c·y| < 2^61, and the result, ≤ 1 in Q30
        // up to rounding, fits i32.
        Some(Vec3::<Q30>::from_bits(
            c.map(|v| ((mul_i32(v, y) + (1 << (s - 1))) >> s) as i32),
        ))
    }
}

impl Vec3<Q30> {
    /// Dot product of two Q30 vectors, as Q60 raw bits (|result| < 3·2⁶²: i64-safe only
    /// for vectors of norm ≤ 1 + 2⁻²⁰; callers pass unit vectors), saturating otherwise.
    pub fn dot_q60(self, o: Self) -> i64 {
        let a = self.to_bits();
        let b = o.to_bits();
        (a[0] as i64 * b[0] as i64)
            .saturating_add(a[1] as i64 * b[1] as i64)
            .saturating_add(a[2] as i64 * b[2] as i64)
    }

    /// Cross product of two Q30 vectors, Q30 result (rounded, saturated).
    pub fn cross(self, o: Self) -> Self {
        let (a, b) = (self.to_bits(), o.to_bits());
        // Each product of two i32 is at most 2^62 in magnitude, so the difference of two
        // and the rounding bias stay below 2^63: plain arithmetic, one saturation at the
        // end (which only bites for vectors far from unit length).
        let c = |i: usize, j: usize| {
            sat32((mul_i32(a[i], b[j]) - mul_i32(a[j], b[i]) + (1 << 29)) >> 30)
        };
        Self::from_bits([c(1, 2), c(2, 0), c(0, 1)])
    }
}

impl Vec3<Q30> {
    /// Cross product of two vectors of norm ≤ 1 + 2⁻¹⁶ (unit vectors and the rows of a
    /// rotation), Q30 result rounded: |a × b| ≤ |a||b| keeps every component within
    /// the i32 range, so unlike [`Vec3::cross`] it needs no saturation.
    #[inline]
    pub fn cross_unit(self, o: Self) -> Self {
        let (a, b) = (self.to_bits(), o.to_bits());
        // Each difference of two products is a component of a × b in Q60: < 2^61.
        let c = |i: usize, j: usize| {
            ((mul_i32(a[i], b[j]) - mul_i32(a[j], b[i]) + (1 << 29)) >> 30) as i32
        };
        Self::from_bits([c(1, 2), c(2, 0), c(0, 1)])
    }
}

/// Normalises a vector of raw i64 components (any common scale) to a Q30 unit vector.
/// Inline on a 64-bit host (callgrind, VQF per 6D update: −23 instructions).
#[cfg_attr(target_pointer_width = "64", inline(always))]
pub(crate) fn normalize_raw(v: [i64; 3]) -> Option<[i32; 3]> {
    let m = v[0]
        .unsigned_abs()
        .max(v[1].unsigned_abs())
        .max(v[2].unsigned_abs());
    if m == 0 {
        return None;
    }
    // Bring the largest magnitude to [2^29, 2^30]: then Σv² is in [2^58, 3·2^60].
    let b = super::q::block_scale(v, m);
    // |b| ≤ 2^30 fits i32: three 32 × 32-bit squares.
    let sq = |c: i64| mul_i32(c as i32, c as i32);
    let n = sq(b[0]) + sq(b[1]) + sq(b[2]);
    // Σb² ∈ [2^58, 3·2^60] is a value in [1/4, 3].
    super::q::normalize_by_sum60(b, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::q::Rate;

    #[test]
    fn normalize_keeps_direction_for_tiny_and_huge_vectors() {
        for v in [
            [1e-7, -2e-7, 3e-7],
            [30.0, -40.0, 5.0],
            [0.0, 0.0, -63.0],
            [3e-8, 0.0, 0.0],
        ] {
            let u = Vec3::<Rate>::from_f64(v).normalize().unwrap().to_f64();
            let q = Vec3::<Rate>::from_f64(v).to_f64(); // the quantised input
            let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            for i in 0..3 {
                assert!((u[i] - q[i] / n).abs() < 3e-9, "{v:?}: {u:?}");
            }
        }
        assert!(Vec3::<Rate>::ZERO.normalize().is_none());
    }

    #[test]
    fn direction_agrees_with_normalize() {
        let mut worst = 0i32;
        for v in [
            [1e-7, -2e-7, 3e-7],
            [30.0, -40.0, 5.0],
            [0.0, 0.0, -63.0],
            [3e-8, 0.0, 0.0],
            [0.3, 9.7, -1.1],
            [-63.9, 63.9, -63.9],
            [1.0, 1.0, 1.0],
        ] {
            let v = Vec3::<Rate>::from_f64(v);
            let (a, b) = (
                v.direction().unwrap().to_bits(),
                v.normalize().unwrap().to_bits(),
            );
            for i in 0..3 {
                worst = worst.max((a[i] - b[i]).abs());
            }
        }
        assert!(worst <= 4, "{worst} Q30 units");
        // One Newton step: the same direction, the length within 2·10⁻⁸.
        for v in [[0.3, 9.7, -1.1], [1e-7, -2e-7, 3e-7], [-63.9, 63.9, -63.9]] {
            let v = Vec3::<Rate>::from_f64(v);
            let (a, b) = (v.direction_once().unwrap(), v.normalize().unwrap());
            let n = a.dot_q60(a) as f64 / 2f64.powi(60);
            assert!((1.0 - n).abs() < 5e-8, "|a|² = {n}");
            let c = a.cross(b).to_f64();
            assert!(c.iter().all(|x| x.abs() < 8e-9), "{c:?}");
        }
        assert!(Vec3::<Rate>::ZERO.direction().is_none());
        let m = Vec3::<Rate>::from_bits([i32::MIN, i32::MAX, i32::MIN])
            .direction()
            .unwrap();
        let h = 1.0 / 3f64.sqrt();
        for (got, want) in m.to_f64().into_iter().zip([-h, h, -h]) {
            assert!((got - want).abs() < 4e-9);
        }
    }

    #[test]
    fn cross_of_axes() {
        let x = Vec3::<Q30>::from_f64([1.0, 0.0, 0.0]);
        let y = Vec3::<Q30>::from_f64([0.0, 1.0, 0.0]);
        assert_eq!(x.cross(y).to_f64(), [0.0, 0.0, 1.0]);
        assert_eq!(y.cross(x).to_f64(), [0.0, 0.0, -1.0]);
        assert_eq!(x.dot_q60(x), 1 << 60);
    }
}
