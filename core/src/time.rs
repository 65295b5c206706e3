//! Time: [`Instant`] and [`Duration`] in signed 64-bit nanoseconds, and the extension of
//! a wrapping 32-bit microsecond hardware timer to an [`Instant`].
//!
//! Nanoseconds, not microseconds: IMU rates such as 285.714 Hz (BROAD) or the re-timed
//! 397 Hz of a GoPro's GPMF stream are not whole microseconds, and a rounded timestamp
//! at 15 rad/s is already 1.5 arcsec of orientation error. i64 ns span ±292 years.

use core::ops::{Add, Sub};

/// A point in time, ns since an arbitrary epoch (the recording's or the boot's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Instant {
    nanos: i64,
}

/// A signed span of time in ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Duration {
    nanos: i64,
}

impl Instant {
    /// The epoch.
    pub const ZERO: Self = Self { nanos: 0 };

    /// From nanoseconds.
    pub const fn from_nanos(nanos: i64) -> Self {
        Self { nanos }
    }

    /// From microseconds (saturating).
    pub const fn from_micros(micros: i64) -> Self {
        Self {
            nanos: micros.saturating_mul(1_000),
        }
    }

    /// From seconds as f64, rounded to the nearest ns and saturated; NaN maps to the
    /// epoch. For host input and configuration.
    pub fn from_secs_f64(s: f64) -> Self {
        Self {
            nanos: secs_f64_to_nanos(s),
        }
    }

    /// Nanoseconds since the epoch.
    pub const fn nanos(self) -> i64 {
        self.nanos
    }

    /// Seconds since the epoch as f64.
    pub fn as_secs_f64(self) -> f64 {
        self.nanos as f64 * 1e-9
    }

    /// `self − earlier`, saturating.
    pub const fn duration_since(self, earlier: Self) -> Duration {
        Duration {
            nanos: self.nanos.saturating_sub(earlier.nanos),
        }
    }
}

impl Duration {
    /// Zero.
    pub const ZERO: Self = Self { nanos: 0 };

    /// From nanoseconds.
    pub const fn from_nanos(nanos: i64) -> Self {
        Self { nanos }
    }

    /// From microseconds (saturating).
    pub const fn from_micros(micros: i64) -> Self {
        Self {
            nanos: micros.saturating_mul(1_000),
        }
    }

    /// From milliseconds (saturating).
    pub const fn from_millis(millis: i64) -> Self {
        Self {
            nanos: millis.saturating_mul(1_000_000),
        }
    }

    /// From seconds as f64, rounded and saturated (NaN → zero).
    pub fn from_secs_f64(s: f64) -> Self {
        Self {
            nanos: secs_f64_to_nanos(s),
        }
    }

    /// Nanoseconds.
    pub const fn nanos(self) -> i64 {
        self.nanos
    }

    /// Seconds as f64.
    pub fn as_secs_f64(self) -> f64 {
        self.nanos as f64 * 1e-9
    }

    /// The span in seconds as [`Secs`](crate::math::Secs) raw bits (U0F32: 2⁻³² s
    /// resolution), or `None` when it is negative or not below one second.
    ///
    /// dt·2³² = ns · 2³²/10⁹ is computed as ns · K >> 30 with K = round(2⁶²/10⁹) =
    /// 4 611 686 018 (relative error 10⁻¹⁰): one multiply, no division on the sample path.
    pub const fn to_secs_q32(self) -> Option<u32> {
        match self.to_secs_q62() {
            Some(q) => {
                let r = (q + (1 << 29)) >> 30;
                if r > u32::MAX as u64 {
                    Some(u32::MAX)
                } else {
                    Some(r as u32)
                }
            }
            None => None,
        }
    }

    /// The span in seconds with 62 fraction bits (ns · round(2⁶²/10⁹)), for callers that
    /// carry the rounding remainder from one interval to the next; `None` outside [0, 1) s.
    pub const fn to_secs_q62(self) -> Option<u64> {
        if self.nanos < 0 || self.nanos >= 1_000_000_000 {
            return None;
        }
        const K: u64 = 4_611_686_018; // 2^62 / 1e9, rounded

        // nanos < 2^30, K < 2^33: the product is below 2^63.
        // K = 2^32 + K₀, so n·K = n·2^32 + n·K₀: one
        // 32 × 32-bit product.
        const K0: u32 = (K - (1 << 32)) as u32;
        let n = self.nanos as u32;
        Some(((n as u64) << 32) + crate::math::wide::mul_u32(n, K0))
    }
}

fn secs_f64_to_nanos(s: f64) -> i64 {
    if s.is_nan() {
        return 0;
    }
    let n = s * 1e9;
    let r = if n >= 0.0 { n + 0.5 } else { n - 0.5 };
    if r >= i64::MAX as f64 {
        i64::MAX
    } else if r <= i64::MIN as f64 {
        i64::MIN
    } else {
        r as i64
    }
}

impl Add<Duration> for Instant {
    type Output = Instant;
    fn add(self, d: Duration) -> Instant {
        Instant {
            nanos: self.nanos.saturating_add(d.nanos),
        }
    }
}

impl Sub<Duration> for Instant {
    type Output = Instant;
    fn sub(self, d: Duration) -> Instant {
        Instant {
            nanos: self.nanos.saturating_sub(d.nanos),
        }
    }
}

impl Sub<Instant> for Instant {
    type Output = Duration;
    fn sub(self, o: Instant) -> Duration {
        self.duration_since(o)
    }
}

impl Add for Duration {
    type Output = Duration;
    fn add(self, o: Duration) -> Duration {
        Duration {
            nanos: self.nanos.saturating_add(o.nanos),
        }
    }
}

/// Extends a free-running 32-bit microsecond timer (which wraps every 2³² µs =
/// 71.58 minutes) to a monotonic 64-bit [`Instant`].
///
/// Each reading is compared with the previous one in wrapping arithmetic: the forward
/// distance `now.wrapping_sub(last)` is the elapsed time as long as readings come at
/// least once per wrap period — the IMU interrupt runs at ≥ 100 Hz, so it always does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TimerExtender32 {
    last: Option<u32>,
    micros: i64,
    wraps: u32,
}

impl TimerExtender32 {
    /// A new extender; its first reading maps to `Instant::from_micros(reading)`.
    pub const fn new() -> Self {
        Self {
            last: None,
            micros: 0,
            wraps: 0,
        }
    }

    /// Maps a timer reading (µs) to an Instant, accounting for wraps since the last call.
    pub fn extend(&mut self, now: u32) -> Instant {
        match self.last {
            None => self.micros = now as i64,
            Some(last) => {
                if now < last {
                    self.wraps = self.wraps.saturating_add(1);
                }
                self.micros = self.micros.saturating_add(now.wrapping_sub(last) as i64);
            }
        }
        self.last = Some(now);
        Instant::from_micros(self.micros)
    }

    /// How many times the timer has wrapped.
    pub const fn wraps(&self) -> u32 {
        self.wraps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dt_in_q32_seconds() {
        assert_eq!(Duration::from_millis(1).to_secs_q32(), Some(4_294_967)); // 2^32/1000
        let d = Duration::from_nanos(3_500_000).to_secs_q32().unwrap();
        assert!((d as f64 / 4294967296.0 - 0.0035).abs() < 2.4e-10);
        assert_eq!(Duration::from_nanos(-1).to_secs_q32(), None);
        assert_eq!(Duration::from_nanos(1_000_000_000).to_secs_q32(), None);
        let near_one = Duration::from_nanos(999_999_999).to_secs_q32().unwrap();
        assert!(u32::MAX - near_one < 8, "{near_one}");
    }

    #[test]
    fn timer_wrap_is_seamless() {
        let mut t = TimerExtender32::new();
        let a = t.extend(u32::MAX - 499);
        let b = t.extend(500); // wrapped: 1000 µs later
        assert_eq!((b - a).nanos(), 1_000_000);
        assert_eq!(t.wraps(), 1);
        // Many wraps in a row stay monotonic.
        let mut prev = b;
        let mut now: u32 = 500;
        for _ in 0..10_000 {
            now = now.wrapping_add(1_500_000_000);
            let i = t.extend(now);
            assert_eq!((i - prev).nanos(), 1_500_000_000_000);
            prev = i;
        }
        assert!(t.wraps() > 3000);
    }

    #[test]
    fn seconds_round_trip_and_saturate() {
        assert_eq!(Instant::from_secs_f64(1.5).nanos(), 1_500_000_000);
        assert_eq!(Instant::from_secs_f64(f64::INFINITY).nanos(), i64::MAX);
        assert_eq!(Instant::from_secs_f64(f64::NAN).nanos(), 0);
        assert_eq!(
            (Instant::from_nanos(i64::MAX) + Duration::from_nanos(5)).nanos(),
            i64::MAX
        );
    }
}
