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
    gyro: Option<[Butterworth; 3]>,
    accel: Option<[Butterworth; 3]>,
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

fn step3(f: &mut [Butterworth; 3], x: [i32; 3], c: &RestCoeffs) -> u64 {
    let y = step_all(f, x, c.b0, c.alpha);
    let mut d2 = 0u64;
    for i in 0..3 {
        let y = y[i];
        // |x − y| in raw units: < 2^32, so each square < 2^64 / 4 (three fit).
        // |y| < 2^51.1 (the filter's bound), so the rounding add cannot overflow.
        let d = (x[i] as i64 - ((y + (1 << (GUARD - 1))) >> GUARD))
            .unsigned_abs()
            .min(u32::MAX as u64 >> 1);
        d2 += mul_u32(d as u32, d as u32);
    }
    d2
}

impl RestDetector {
    /// Takes one sample; returns whether the sensor is at rest.
    pub fn update(&mut self, gyro: Vec3<Rate>, accel: Option<Vec3<Accel>>, c: &RestCoeffs) -> bool {
        let g = gyro.to_bits();
        let still_g = match self.gyro.as_mut() {
            Some(f) => {
                step3(f, g, c) < c.th_gyro2 && f.iter().all(|b| b.output().abs() <= c.max_lp)
            }
            None => {
                self.gyro = Some(g.map(Butterworth::steady));
                true
            }
        };
        let still_a = match (accel, self.accel.as_mut()) {
            (Some(a), Some(f)) => step3(f, a.to_bits(), c) < c.th_accel2,
            (Some(a), None) => {
                self.accel = Some(a.to_bits().map(Butterworth::steady));
                true
            }
            (None, _) => true,
        };
        self.still_n = if still_g && still_a {
            self.still_n.saturating_add(1)
        } else {
            0
        };
        self.still_n >= c.n_rest
    }

    /// The low-passed gyro, Q45 rad/s (zero before the first sample).
    pub fn gyro_lp(&self) -> [i64; 3] {
        self.gyro.map_or([0; 3], |f| f.map(|b| b.output()))
    }
}
