//! The timeline: a fixed-capacity ring of timestamped orientations that answers "what
//! was the orientation at camera time t" for any instant it holds.
//!
//! Camera and IMU clocks differ (DESIGN.md, "Time"): t_imu = t_cam · (1 + ε) + offset,
//! with ε the `clock_drift` and offset the `time_offset`. A lookup maps the camera
//! instant to the IMU clock, brackets it by the two entries t_a ≤ t ≤ t_b and
//! interpolates by slerp. The per-row lookups of the rolling-shutter warp build on it.

use heapless::HistoryBuf;

use crate::math::recip::div_i64_u32;
use crate::math::{Quat, Vec3, Q30};
use crate::time::{Duration, Instant};

/// Why a lookup or a push failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TimelineError {
    /// The timeline holds no entry.
    Empty,
    /// The instant is older than the oldest entry (it has left the ring).
    TooOld,
    /// The instant is newer than the newest entry (the IMU has not got there yet).
    NotYet,
    /// A pushed entry is not after the newest one.
    NotIncreasing,
}

impl core::fmt::Display for TimelineError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Empty => "the timeline holds no orientation yet",
            Self::TooOld => "the instant is older than the oldest orientation held",
            Self::NotYet => "the instant is newer than the newest orientation held",
            Self::NotIncreasing => "an orientation was pushed out of time order",
        })
    }
}

impl core::error::Error for TimelineError {}

/// ε in Q40: |ε| < 2²³ covers any drift, resolution 9·10⁻¹³ (a ppb is 10⁻⁹).
const DRIFT_FRAC: u32 = 40;

/// The camera-to-IMU clock map t_imu = t_cam (1 + ε) + offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TimeMap {
    /// time_offset: IMU timestamp − camera timestamp of the same instant.
    pub time_offset: Duration,
    /// clock_drift ε in Q40 raw bits.
    pub clock_drift_q40: i64,
}

impl TimeMap {
    /// From seconds and a dimensionless drift (saturating; NaN → 0).
    pub fn from_f64(time_offset: f64, clock_drift: f64) -> Self {
        let d = clock_drift * (1u64 << DRIFT_FRAC) as f64;
        let drift = if d.is_nan() {
            0
        } else if d >= i64::MAX as f64 {
            i64::MAX
        } else if d <= i64::MIN as f64 {
            i64::MIN
        } else {
            d as i64
        };
        Self {
            time_offset: Duration::from_secs_f64(time_offset),
            clock_drift_q40: drift,
        }
    }

    /// The IMU instant of camera instant `t`, saturating at the i64 range.
    pub fn imu_time(&self, t: Instant) -> Instant {
        // t·ε: i64 × i64 needs 128 bits; this runs per frame row, not per sample.
        let drift = (t.nanos() as i128 * self.clock_drift_q40 as i128) >> DRIFT_FRAC;
        let drift = drift.clamp(i64::MIN as i128, i64::MAX as i128) as i64;
        t + Duration::from_nanos(drift) + self.time_offset
    }

    /// The camera instant of IMU instant `t`: the inverse of [`Self::imu_time`],
    /// t_cam = (t − offset)/(1 + ε) ≈ u − ε u with u = t − offset (the neglected ε² u is
    /// below a nanosecond for any real drift over days).
    pub fn camera_time(&self, t: Instant) -> Instant {
        let u = t - self.time_offset;
        let drift = (u.nanos() as i128 * self.clock_drift_q40 as i128) >> DRIFT_FRAC;
        let drift = drift.clamp(i64::MIN as i128, i64::MAX as i128) as i64;
        u - Duration::from_nanos(drift)
    }
}

/// ẑ in Q30: up in a gravity-aligned (ENU) world, the up direction of a source that
/// does not say otherwise ([`crate::warp::OrientationSource::up`]).
pub const UP: Vec3<Q30> = Vec3::<Q30>::from_bits([0, 0, 1 << 30]);

/// A ring of the last `N` (t_imu, orientation) entries, in increasing time.
#[derive(Debug, Clone)]
pub struct Timeline<const N: usize> {
    ring: HistoryBuf<(Instant, Quat), N>,
    map: TimeMap,
    /// The world's up direction in the entries' frame (see [`Timeline::set_up`]).
    up: Vec3<Q30>,
}

impl<const N: usize> Default for Timeline<N> {
    fn default() -> Self {
        Self::new(TimeMap::default())
    }
}

impl<const N: usize> Timeline<N> {
    /// An empty timeline with the given clock map.
    pub fn new(map: TimeMap) -> Self {
        Self {
            ring: HistoryBuf::new(),
            map,
            up: UP,
        }
    }

    /// The world's up direction (against gravity) in the frame of the entries, Q30:
    /// ẑ unless set.
    pub fn up(&self) -> Vec3<Q30> {
        self.up
    }

    /// Sets the up direction: the entries are the camera's motion (strapdown gyro), and
    /// the fusion knows where gravity is in their frame
    /// ([`crate::fusion::CameraMotion::up`]).
    pub fn set_up(&mut self, up: Vec3<Q30>) {
        self.up = up;
    }

    /// The clock map.
    pub fn time_map(&self) -> TimeMap {
        self.map
    }

    /// Replaces the clock map (a new calibration).
    pub fn set_time_map(&mut self, map: TimeMap) {
        self.map = map;
    }

    /// Number of entries held.
    pub fn len(&self) -> usize {
        self.ring.len()
    }

    /// Whether no entry is held.
    pub fn is_empty(&self) -> bool {
        self.ring.is_empty()
    }

    /// Drops every entry (after a gap in the IMU stream).
    pub fn clear(&mut self) {
        self.ring.clear();
    }

    /// The oldest and newest instants held (IMU clock).
    pub fn span(&self) -> Option<(Instant, Instant)> {
        Some((self.ring.oldest()?.0, self.ring.recent()?.0))
    }

    /// Appends an entry; when the ring is full the oldest is overwritten.
    pub fn push(&mut self, t: Instant, q: Quat) -> Result<(), TimelineError> {
        if let Some(&(last, _)) = self.ring.recent() {
            if t <= last {
                return Err(TimelineError::NotIncreasing);
            }
        }
        self.ring.write((t, q));
        Ok(())
    }

    /// Entry `i` in time order (0 = oldest).
    fn get(&self, i: usize) -> Option<(Instant, Quat)> {
        let (a, b) = self.ring.as_slices();
        if i < a.len() {
            a.get(i).copied()
        } else {
            b.get(i - a.len()).copied()
        }
    }

    /// The camera instants of the entries strictly between camera instants `a` and `b`,
    /// oldest first, into `out`: how many, or `None` when more than `out` holds.
    pub fn breakpoints(&self, a: Instant, b: Instant, out: &mut [Instant]) -> Option<usize> {
        let (ia, ib) = (self.map.imu_time(a), self.map.imu_time(b));
        let mut n = 0;
        for (t, _) in self.ring.oldest_ordered() {
            if *t <= ia || *t >= ib {
                continue;
            }
            *out.get_mut(n)? = self.map.camera_time(*t);
            n += 1;
        }
        Some(n)
    }

    /// The orientation at camera instant `t_cam`.
    pub fn orientation_at(&self, t_cam: Instant) -> Result<Quat, TimelineError> {
        self.orientation_at_imu(self.map.imu_time(t_cam))
    }

    /// The orientation at IMU instant `t`: slerp between the bracketing entries.
    pub fn orientation_at_imu(&self, t: Instant) -> Result<Quat, TimelineError> {
        let n = self.ring.len();
        let (t0, _) = self.get(0).ok_or(TimelineError::Empty)?;
        let (tn, qn) = self.get(n - 1).ok_or(TimelineError::Empty)?;
        if t < t0 {
            return Err(TimelineError::TooOld);
        }
        if t > tn {
            return Err(TimelineError::NotYet);
        }
        if t == tn {
            return Ok(qn);
        }
        // Binary search for b = the first entry with t_b ≥ t (b ≥ 1 here, since t < t_n
        // and t ≥ t_0; if t == t_0 it returns entry 0).
        let (mut lo, mut hi) = (0usize, n - 1);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            match self.get(mid) {
                Some((tm, _)) if tm < t => lo = mid + 1,
                _ => hi = mid,
            }
        }
        let (tb, qb) = self.get(lo).ok_or(TimelineError::Empty)?;
        if tb == t || lo == 0 {
            return Ok(qb);
        }
        let (ta, qa) = self.get(lo - 1).ok_or(TimelineError::Empty)?;
        Ok(qa.slerp(qb, fraction(t - ta, tb - ta)))
    }
}

/// num/den in Q30 for 0 ≤ num ≤ den, den > 0: both are scaled below 2^32 first so the
/// shifted numerator fits i64 (entries further apart than 4.3 s lose only low bits).
fn fraction(num: Duration, den: Duration) -> Q30 {
    let (mut n, mut d) = (num.nanos().max(0), den.nanos().max(1));
    while d >= 1 << 32 {
        n >>= 1;
        d >>= 1;
    }
    let d = d.max(1);
    // (n·2^30 + d/2) / d: below 2^62, a quotient of at most 2^30 + 1/2, by a 32-bit d
    // (`div_i64_u32`: on a Cortex-M the exact long division instead of the compiler's
    // 64-bit division call — the same value).
    let q = div_i64_u32((n << 30) + d / 2, d as u32);
    Q30::from_bits(q.clamp(0, 1 << 30) as i32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    fn rot_z(angle: f64) -> Quat {
        Quat::exp(Vec3::<Q30>::from_f64([0.0, 0.0, angle / 2.0]))
    }

    #[test]
    fn interpolates_between_entries_and_reports_the_edges() {
        let mut tl: Timeline<4> = Timeline::default();
        assert_eq!(tl.orientation_at(Instant::ZERO), Err(TimelineError::Empty));
        for k in 0..6 {
            tl.push(Instant::from_micros(1000 * k), rot_z(0.01 * k as f64))
                .unwrap();
        }
        // Capacity 4: entries 2..=5 remain.
        assert_eq!(tl.span().unwrap().0, Instant::from_micros(2000));
        assert_eq!(
            tl.orientation_at(Instant::from_micros(1500)),
            Err(TimelineError::TooOld)
        );
        assert_eq!(
            tl.orientation_at(Instant::from_micros(5001)),
            Err(TimelineError::NotYet)
        );
        let q = tl
            .orientation_at(Instant::from_micros(3250))
            .unwrap()
            .to_f64();
        let angle = 2.0 * q[3].atan2(q[0]);
        assert!((angle - 0.0325).abs() < 3e-9, "{angle}");
        assert_eq!(
            tl.orientation_at(Instant::from_micros(4000)).unwrap(),
            rot_z(0.04)
        );
        assert_eq!(
            tl.push(Instant::from_micros(5000), Quat::IDENTITY),
            Err(TimelineError::NotIncreasing)
        );
    }

    #[test]
    fn applies_offset_and_drift() {
        let map = TimeMap::from_f64(0.002, 100e-6);
        // 10 s on the camera clock is 10.001 s + 2 ms on the IMU clock.
        let t = map.imu_time(Instant::from_secs_f64(10.0));
        assert!((t.nanos() - 10_003_000_000).abs() <= 1, "{t:?}");
        let mut tl: Timeline<8> = Timeline::new(TimeMap::from_f64(0.0005, 0.0));
        tl.push(Instant::from_micros(0), rot_z(0.0)).unwrap();
        tl.push(Instant::from_micros(1000), rot_z(0.01)).unwrap();
        // Camera 0 ↔ IMU 0.5 ms: halfway.
        let q = tl.orientation_at(Instant::ZERO).unwrap().to_f64();
        assert!((2.0 * q[3].atan2(q[0]) - 0.005).abs() < 3e-9);
    }

    #[test]
    fn fraction_is_exact_and_safe_for_long_spans() {
        assert_eq!(
            fraction(Duration::from_nanos(1), Duration::from_nanos(2)).to_bits(),
            1 << 29
        );
        let f = fraction(
            Duration::from_nanos(i64::MAX / 3),
            Duration::from_nanos(i64::MAX),
        );
        assert!((f.to_num::<f64>() - 1.0 / 3.0).abs() < 1e-9);
    }
}
