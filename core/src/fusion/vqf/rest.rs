//! Rest detection of the VQF-class filter (ALGORITHMS.md, "VQF: rest"): the gyro and the
//! accelerometer are low-passed by the rest Butterworth (τ_rest); the sensor is still
//! while both stay within their thresholds of their low-passed values, and *at rest*
//! once that has held for `rest_min_time` (a whole number of samples N_rest). A steady
//! rotation also stays near its low-pass, so the low-passed gyro must moreover be a
//! possible bias (every component within the bias clip). At rest,
//! the low-passed gyro is the bias measurement.

use crate::math::{Accel, Rate, Vec3};

use super::butterworth::{step_all, Butterworth, GUARD};
use super::coeffs::Coef;
use crate::math::wide::mul_u32;

/// The detector's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RestDetector {
    /// The rest Butterworth of the gyro (channels 0–2) and of the accelerometer (3–5),
    /// side by side so that a sample with both readings steps all six at once (one
    /// coefficient pair).
    lp: [Butterworth; 6],
    /// Whether the gyro and the accelerometer channels have been started.
    gyro_started: bool,
    accel_started: bool,
    still_n: u32,
}

/// The coefficients the detector needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RestCoeffs {
    /// Butterworth b₀ and α for τ_rest.
    pub b0: Coef,
    /// See `b0`.
    pub alpha: Coef,
    /// Squared gyro threshold in Rate raw units squared.
    pub th_gyro2: u64,
    /// Squared accelerometer threshold in Accel raw units squared.
    pub th_accel2: u64,
    /// Samples of stillness before rest.
    pub n_rest: u32,
    /// Largest |low-passed gyro| per axis that can be a bias (the bias clip), Q45.
    pub max_lp: i64,
}

/// Σ (x_i − round(y_i / 2^GUARD))² of a channel group: the squared deviation of the
/// inputs `x` from the low-passed `y`, in raw units squared.
#[inline(always)]
fn deviation2(x: &[i32], y: &[i64]) -> u64 {
    let mut d2 = 0u64;
    for (&x, &y) in x.iter().zip(y) {
        // |x − y| in raw units: < 2^32, so each square < 2^64 / 4 (three fit).
        // |y| < 2^51.1 (the filter's bound), so the rounding add cannot overflow.
        let d = (x as i64 - ((y + (1 << (GUARD - 1))) >> GUARD))
            .unsigned_abs()
            .min(u32::MAX as u64 >> 1);
        d2 += mul_u32(d as u32, d as u32);
    }
    d2
}

/// One group of three channels stepped on its own; its squared deviation.
#[inline(always)]
fn step3(f: Option<&mut [Butterworth; 3]>, x: [i32; 3], c: &RestCoeffs) -> u64 {
    match f {
        Some(f) => deviation2(&x, &step_all(f, x, c.b0, c.alpha)),
        None => 0, // unreachable: the array has both groups
    }
}

impl RestDetector {
    /// Takes one sample; returns whether the sensor is at rest.
    pub fn update(&mut self, gyro: Vec3<Rate>, accel: Option<Vec3<Accel>>, c: &RestCoeffs) -> bool {
        let g = gyro.to_bits();
        let started = self.gyro_started;
        // (|ω − ω_lp|², |a − a_lp|²): a sample with both readings and both groups
        // running steps the six channels together (the same values as group by group;
        // one pass over the shared coefficients).
        let (dg, da) = match accel.map(|a| a.to_bits()) {
            Some(a) if started && self.accel_started => {
                let x = [g[0], g[1], g[2], a[0], a[1], a[2]];
                let y = step_all(&mut self.lp, x, c.b0, c.alpha);
                (
                    deviation2(&x[..3], &y[..3]),
                    Some(deviation2(&x[3..], &y[3..])),
                )
            }
            a => {
                let dg = if started {
                    step3(self.lp.first_chunk_mut::<3>(), g, c)
                } else {
                    0
                };
                let da = match a {
                    Some(a) if self.accel_started => {
                        Some(step3(self.lp.last_chunk_mut::<3>(), a, c))
                    }
                    Some(a) => {
                        for (f, &x) in self.lp[3..].iter_mut().zip(&a) {
                            *f = Butterworth::steady(x);
                        }
                        self.accel_started = true;
                        None
                    }
                    None => None,
                };
                (dg, da)
            }
        };
        let still_g = if started {
            dg < c.th_gyro2 && self.lp[..3].iter().all(|b| b.output().abs() <= c.max_lp)
        } else {
            for (f, &x) in self.lp[..3].iter_mut().zip(&g) {
                *f = Butterworth::steady(x);
            }
            self.gyro_started = true;
            true
        };
        // The accelerometer term only with a reading (`None`: no reading, or the first
        // one, which starts the group and counts as still).
        let still_a = da.is_none_or(|d| d < c.th_accel2);
        self.still_n = if still_g && still_a {
            self.still_n.saturating_add(1)
        } else {
            0
        };
        self.still_n >= c.n_rest
    }

    /// The low-passed gyro, Q45 rad/s (zero before the first sample).
    pub fn gyro_lp(&self) -> [i64; 3] {
        if self.gyro_started {
            [0, 1, 2].map(|i| self.lp[i].output())
        } else {
            [0; 3]
        }
    }
}
