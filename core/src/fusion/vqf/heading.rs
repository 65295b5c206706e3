//! Heading from the magnetometer, with magnetic-disturbance rejection (ALGORITHMS.md,
//! "VQF: heading"). The 6D orientation q₆ has an arbitrary heading; the 9D orientation
//! is q₉ = exp(δ/2 · ẑ) ⊗ q₆ with a scalar heading offset δ that turns the horizontal
//! field seen in the 6D frame onto north (+y, ENU).
//!
//! The field's norm |m| and dip angle (its elevation in the 6D frame) are low-passed
//! (τ_cur) and compared with a reference: outside the thresholds the field is disturbed
//! and δ is not corrected (for at most `max_rejection_time`). A different field that
//! stays consistent for `new_time` of rotation becomes the new reference.

use crate::math::q::sat32;
use crate::math::trig::{atan2_norm_q30, PI_Q30};
use crate::math::{Gauss, Quat, Rate, Vec3};

use super::bias::mul_q30_in_range;
use super::butterworth::round_i128;

/// Guard bits of the low-passed norm (Q20 → Q40) and dip (Q30 → Q50).
const GUARD: u32 = 20;

/// Coefficients of the heading correction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct HeadingCoeffs {
    /// 1 − exp(−dt/τ_mag), Q30.
    pub k_mag: i64,
    /// 1 − exp(−dt/τ_cur), Q30.
    pub k_cur: i64,
    /// 1 − exp(−dt/τ_ref), Q30.
    pub k_ref: i64,
    /// Relative norm threshold, Q30.
    pub th_norm: i64,
    /// Dip threshold, Q30 rad.
    pub th_dip: i64,
    /// Squared gyro rate needed to count a candidate's time, Rate raw units squared.
    pub min_gyro2: u64,
    /// Samples of undisturbed field before the reference adapts.
    pub n_undisturbed: u32,
    /// Samples of consistent rotation for a new reference.
    pub n_new: u32,
    /// Longest rejection, samples.
    pub n_max_reject: u32,
    /// Whether disturbances are rejected at all.
    pub reject: bool,
}

/// The heading state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Heading {
    /// δ, Q30 rad in (−π, π].
    delta: i64,
    /// Corrections made so far (the gain is max(k_mag, 1/n)).
    n: u32,
    /// Low-passed [norm Q40, dip Q50]; None before the first reading.
    cur: Option<[i64; 2]>,
    reference: [i64; 2],
    candidate: [i64; 2],
    cand_n: u32,
    undisturbed_n: u32,
    reject_n: u32,
    disturbed: bool,
}

/// a wrapped to (−π, π]. Every angle here is a sum or difference of two wrapped ones,
/// within (−2π, 2π]: one add or subtract of 2π, and the remainder (a division) only for
/// anything beyond.
fn wrap(a: i64) -> i64 {
    let two_pi = 2 * PI_Q30;
    let a = if a.unsigned_abs() < two_pi as u64 {
        a
    } else {
        a % two_pi
    };
    if a > PI_Q30 {
        a - two_pi
    } else if a <= -PI_Q30 {
        a + two_pi
    } else {
        a
    }
}

/// round(d · k / 2³⁰) of an i128 difference and a Q30 gain 0 ≤ k ≤ 2³⁰ (saturated).
/// For |d| < 2⁶¹ the product is below 2⁹¹ and the result below 2⁶¹: nothing saturates,
/// and `mul_q30_in_range` gives ⌊(d·k + 2²⁹)/2³⁰⌋ without the i128 checks (one 128-bit
/// product on a 64-bit host, 32 × 32-bit ones elsewhere). Every difference of the
/// low-passed norm (Q40, below 2⁵²) and dip (Q50, below 2⁵²) is there; the i128 form
/// only for anything larger — the same value either way.
fn mul_gain(d: i128, k: i64) -> i64 {
    if d.unsigned_abs() < 1 << 61 && (0..=1 << 30).contains(&k) {
        mul_q30_in_range(d as i64, k as i32)
    } else {
        round_i128(d * k as i128, 30)
    }
}

/// x + k (t − x), k in Q30 in [0, 1].
fn lp(x: i64, t: i64, k: i64) -> i64 {
    x.saturating_add(mul_gain(t as i128 - x as i128, k))
}

fn close(a: [i64; 2], b: [i64; 2], c: &HeadingCoeffs) -> bool {
    let tn = mul_gain(b[0] as i128, c.th_norm);
    (a[0] - b[0]).abs() < tn && (a[1] - b[1]).abs() < c.th_dip << GUARD
}

impl Heading {
    /// δ, Q30 rad.
    pub fn delta(&self) -> i64 {
        self.delta
    }

    /// Whether a magnetometer reading has been used.
    pub fn started(&self) -> bool {
        self.cur.is_some()
    }

    /// Whether the field is currently judged disturbed.
    pub fn disturbed(&self) -> bool {
        self.disturbed
    }

    /// exp(δ/2 · ẑ): the heading rotation.
    pub fn rotation(&self) -> Quat {
        // |δ/2| ≤ π/2 < 2: fits Q30.
        Quat::exp(Vec3::from_bits([0, 0, sat32(self.delta / 2)]))
    }

    /// Takes one reading with the (inclination-corrected) 6D orientation `q6`.
    pub fn update(&mut self, q6: Quat, m: Vec3<Gauss>, gyro: Vec3<Rate>, c: &HeadingCoeffs) {
        if m.to_bits() == [0; 3] {
            return;
        }
        // The heading angle and the horizontal length h = |m_E,xy| from one short
        // CORDIC, then the dip and the length |m_E| = |m| (a rotation keeps it, to its
        // rounding) from a second one of (h, m_E,z): no square root. h ≤ √2·2³¹ (i32
        // components) is saturated to i32, which only a horizontal field beyond Gauss'
        // 2048 µT reaches; the norm is then below √2·2³¹ < 2³² (Q20; with GUARD below
        // 2⁵²).
        let me = q6.rotate(m).to_bits();
        let (target, h) = atan2_norm_q30(me[0], me[1]);
        let (dip, norm) = atan2_norm_q30(me[2], sat32(h));
        let now = [norm << GUARD, dip << GUARD];
        let cur = match self.cur {
            None => {
                self.reference = now;
                now
            }
            Some(p) => [lp(p[0], now[0], c.k_cur), lp(p[1], now[1], c.k_cur)],
        };
        self.cur = Some(cur);
        if !c.reject || close(cur, self.reference, c) {
            self.disturbed = false;
            self.undisturbed_n = self.undisturbed_n.saturating_add(1);
            self.reject_n = 0;
            self.cand_n = 0;
            if self.undisturbed_n >= c.n_undisturbed {
                self.reference = [
                    lp(self.reference[0], cur[0], c.k_ref),
                    lp(self.reference[1], cur[1], c.k_ref),
                ];
            }
        } else {
            self.disturbed = true;
            self.undisturbed_n = 0;
            self.reject_n = self.reject_n.saturating_add(1);
            if self.cand_n == 0 || !close(cur, self.candidate, c) {
                self.candidate = cur;
                self.cand_n = 1;
            } else {
                self.candidate = [
                    lp(self.candidate[0], cur[0], c.k_ref),
                    lp(self.candidate[1], cur[1], c.k_ref),
                ];
                if gyro.norm_squared_raw() >= c.min_gyro2 {
                    self.cand_n = self.cand_n.saturating_add(1);
                }
            }
            if self.cand_n >= c.n_new {
                self.reference = self.candidate;
                self.cand_n = 0;
                self.disturbed = false;
            }
        }
        if !self.disturbed || self.reject_n > c.n_max_reject {
            self.n = self.n.saturating_add(1);
            let n = self.n as i64;
            // k = max(k_mag, ⌊(2³⁰ + ⌊n/2⌋)/n⌋). The quotient is at most 2³⁰/n + ½, which
            // falls with n: once n(k_mag − ½) ≥ 2³⁰ it can no longer exceed k_mag, and
            // the division (one per sample otherwise) is skipped for good.
            let k = if n.saturating_mul(c.k_mag.saturating_mul(2).saturating_sub(1)) >= 1 << 31 {
                c.k_mag
            } else {
                c.k_mag.max(((1i64 << 30) + n / 2) / n)
            };
            let e = wrap(target - self.delta);
            self.delta = wrap(self.delta + mul_gain(e as i128, k));
        }
    }
}
