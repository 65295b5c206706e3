//! Undoing the gyro's first-order low-pass (`gyro_lowpass`, DESIGN.md's gyro error
//! model: ω_meas is "optionally followed by a first-order low-pass of time constant τ").
//!
//! The sensor reports y with τ ẏ + y = u, so the rate before the filter is the
//! first-order inverse u = y + τ ẏ — right at every frequency, where an equivalent delay
//! of τ is right only well below the corner 1/(2πτ). Per sample, with the backward
//! difference:
//!
//! ```text
//! u_k = y_k + τ (y_k − y_{k−1}) / (t_k − t_{k−1})
//! ```
//!
//! The filters integrate the midpoint (u_{k−1} + u_k)/2 over each interval, so the
//! correction terms τ Δy telescope: the angle integrated up to t_n is
//! ∫y + τ (y_n + y_{n−1})/2 + const, where the exact inverse gives ∫y + τ y_n + const
//! (the lab's f64 gyro timeline, host-sim/src/lab/gyro_timeline.rs, integrates that
//! exactly). The difference, τ (y_n − y_{n−1})/2, is bounded and does not
//! grow with time: τ = 5 ms at 1 kHz with 0.005 rad/s of gyro noise per sample gives
//! 2·10⁻⁵ rad (0.02 px at f = 1000 px). The per-sample rate that the filter sees carries
//! the gyro noise amplified by about √2·τ/dt (7× at τ = 5 ms, 1 kHz); its integral does
//! not, but a rest detector thresholding the rate sees the larger noise.
//!
//! | quantity | type | range | resolution |
//! |---|---|---|---|
//! | τ | [`Duration`] (ns) | [0, [`MAX_TAU`]] = [0, 0.1 s] (the lab's range) | 1 ns |
//! | rates y, u | [`Rate`] = `I7F25` | [−64, 64) rad/s | 3·10⁻⁸ rad/s |
//!
//! The correction Δ·τ/dt is computed in i64: |Δ| < 2³² raw, τ ≤ 10⁸ ns < 2²⁷, so the
//! product is below 2⁵⁹; the quotient is saturated to i32 and added saturating, never
//! wrapping. An interval that is not positive or longer than [`MAX_INTERVAL`] (a gap in
//! the stream) restarts the difference: that sample passes unchanged.

use crate::math::q::sat32;
use crate::math::{Rate, Vec3};
use crate::time::{Duration, Instant};

use super::ImuSample;

/// The largest τ accepted, 0.1 s (a gyro filter slower than that is not a MEMS gyro's
/// anti-alias or DLPF stage).
pub const MAX_TAU: Duration = Duration::from_millis(100);

/// Intervals longer than this are gaps: the difference restarts after one.
pub const MAX_INTERVAL: Duration = Duration::from_millis(100);

/// Why a low-pass inverse cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LowpassError {
    /// τ is NaN or infinite.
    NotFinite,
    /// τ is negative or above [`MAX_TAU`].
    OutOfRange,
}

impl core::fmt::Display for LowpassError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NotFinite => "gyro_lowpass is NaN or infinite",
            Self::OutOfRange => "gyro_lowpass must lie in [0, 0.1] s",
        })
    }
}

impl core::error::Error for LowpassError {}

/// The first-order inverse u = y + τ ẏ, applied sample by sample (it keeps the previous
/// sample). With τ = 0 it passes every sample unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LowpassInverse {
    tau: Duration,
    /// The previous sample's instant and (uncorrected) rate.
    last: Option<(Instant, Vec3<Rate>)>,
}

impl LowpassInverse {
    /// No low-pass to undo.
    pub const OFF: Self = Self {
        tau: Duration::from_nanos(0),
        last: None,
    };

    /// The inverse of a first-order low-pass of time constant `tau_s` seconds.
    pub fn new(tau_s: f64) -> Result<Self, LowpassError> {
        if !tau_s.is_finite() {
            return Err(LowpassError::NotFinite);
        }
        if !(0.0..=MAX_TAU.as_secs_f64()).contains(&tau_s) {
            return Err(LowpassError::OutOfRange);
        }
        Ok(Self::from_tau(Duration::from_secs_f64(tau_s)))
    }

    /// The inverse for a τ already in [`Duration`], clamped to [0, [`MAX_TAU`]]: the
    /// constant form, for a τ computed elsewhere (a calibration compiled into firmware,
    /// [`super::Calibration::from_bits`]).
    pub const fn from_tau(tau: Duration) -> Self {
        let (n, max) = (tau.nanos(), MAX_TAU.nanos());
        let n = if n < 0 {
            0
        } else if n > max {
            max
        } else {
            n
        };
        Self {
            tau: Duration::from_nanos(n),
            last: None,
        }
    }

    /// τ.
    pub const fn tau(&self) -> Duration {
        self.tau
    }

    /// Forgets the previous sample (after a gap or a reset of the stream).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// u = y + τ (y − y_prev)/dt for the gyro of `s` (the accelerometer and magnetometer
    /// pass unchanged). Apply it to samples in time order, after the calibration.
    pub fn apply(&mut self, s: &ImuSample) -> ImuSample {
        let y = s.gyro;
        let prev = self.last.replace((s.t, y));
        let tau = self.tau.nanos();
        let Some((t0, y0)) = prev else {
            return *s;
        };
        let dt = s.t.duration_since(t0).nanos();
        if tau == 0 || dt <= 0 || dt > MAX_INTERVAL.nanos() {
            return *s;
        }
        let (a, b) = (y.to_bits(), y0.to_bits());
        let corr = [0, 1, 2].map(|i| {
            // |Δ| < 2^32, τ < 2^27: below 2^59 (module docs).
            let d = (a[i] as i64 - b[i] as i64) * tau;
            sat32((d + dt / 2 * d.signum()) / dt)
        });
        ImuSample {
            gyro: y.saturating_add(Vec3::<Rate>::from_bits(corr)),
            ..*s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_ms: f64, w: [f64; 3]) -> ImuSample {
        ImuSample::from_f64(t_ms * 1e-3, w, None, None)
    }

    #[test]
    fn inverts_a_simulated_first_order_lowpass() {
        // u(t) = sin(2π·20 t) through τ ẏ + y = u (exact discretisation at 10 kHz,
        // sampled at 1 kHz): the inverse must return u far better than y is.
        let tau = 0.004;
        let mut inv = LowpassInverse::new(tau).unwrap();
        let (mut y, h) = (0.0f64, 1e-4);
        let u = |t: f64| (2.0 * core::f64::consts::PI * 20.0 * t).sin();
        let (mut worst_raw, mut worst_inv) = (0.0f64, 0.0f64);
        for k in 0..20_000 {
            let t = k as f64 * h;
            // exact for u linear over the step
            let a = (-h / tau).exp();
            let (u0, u1) = (u(t), u(t + h));
            y = a * y + (1.0 - a) * u0 + (u1 - u0) * (1.0 - tau / h * (1.0 - a));
            if (k + 1) % 10 == 0 {
                let ts = t + h;
                let out = inv.apply(&sample(ts * 1e3, [y, 0.0, 0.0])).gyro.to_f64()[0];
                if ts > 0.1 {
                    // The backward difference is ẏ half a sample early: an error of
                    // τ ÿ dt/2 ≈ 0.004 · (2π·20)² · 0.0005 = 0.03 at most.
                    worst_inv = worst_inv.max((out - u(ts)).abs());
                    worst_raw = worst_raw.max((y - u(ts)).abs());
                }
            }
        }
        assert!(worst_raw > 0.3, "{worst_raw}");
        assert!(worst_inv < 0.04, "{worst_inv} vs {worst_raw}");
    }

    #[test]
    fn off_gaps_and_bad_values() {
        let mut off = LowpassInverse::OFF;
        let s1 = sample(1.0, [1.0, 2.0, 3.0]);
        assert_eq!(off.apply(&sample(0.0, [0.0; 3])), sample(0.0, [0.0; 3]));
        assert_eq!(off.apply(&s1), s1);
        let mut inv = LowpassInverse::new(0.01).unwrap();
        inv.apply(&sample(0.0, [0.0; 3]));
        // 1 rad/s over 1 ms with τ = 10 ms: +10 rad/s
        let out = inv.apply(&sample(1.0, [1.0, 0.0, 0.0])).gyro.to_f64();
        assert!((out[0] - 11.0).abs() < 1e-6, "{out:?}");
        // a gap restarts the difference
        let s = sample(500.0, [5.0, 0.0, 0.0]);
        assert_eq!(inv.apply(&s), s);
        // saturates instead of wrapping
        let mut big = LowpassInverse::new(0.1).unwrap();
        big.apply(&sample(0.0, [-60.0; 3]));
        let out = big.apply(&sample(0.001, [60.0; 3])).gyro.to_f64();
        assert!(out[0] > 63.9, "{out:?}");
        assert_eq!(LowpassInverse::new(-0.001), Err(LowpassError::OutOfRange));
        assert_eq!(LowpassInverse::new(0.2), Err(LowpassError::OutOfRange));
        assert_eq!(LowpassInverse::new(f64::NAN), Err(LowpassError::NotFinite));
    }
}
