//! The physical per-frame velocity Δp_k the filter pulls its virtual velocity toward:
//! the least-squares slope of the camera's orientation over the last n frame intervals.
//!
//! Bell et al.'s Δp_k = p_{k−1}* ⊗ p_k differences two instantaneous orientations, and
//! the airframe vibration (8–35 Hz on a drone, a tenth of a degree) in each of them
//! aliases into the frame-rate velocity. The mean over n intervals,
//! (p(t_mid − nT)* ⊗ p_k)^(1/n), still differences two point samples. Fitting a line
//! through m orientations spread evenly over the same window keeps its lag (n T / 2) but
//! averages the vibration out of every sample instead of two:
//!
//! ```text
//! t_j = t_mid − j · n T / (m − 1),  j = 0 … m − 1       (t_0 = t_mid, the newest)
//! x_j = log(p_k* ⊗ p(t_j))                              half-angle vectors, camera axes
//! slope per frame, from Σ u_j x_j / Σ u_j² with u_j = (m − 1)/2 − j:
//! log Δp_k = 6 Σ_j c_j x_j / (n m (m + 1)),   c_j = (m − 1) − 2 j
//! ```
//!
//! (Σ u_j² = m (m² − 1)/12, and one index step is n T/(m − 1).) With m = 2 it is
//! −x_1/n = log(p(t_mid − nT)* ⊗ p_k)/n, the n-interval mean exactly.
//!
//! Formats: x_j are [`Q30`] half-angle vectors (|x| ≤ π/2 on the shortest arc, so
//! below 2^31); Σ c_j x_j with |c_j| ≤ 15 and m ≤ 16 is below 2^40 in i64; the quotient
//! saturates to Q30 (a velocity above 2 rad per frame, half angle, cannot occur on a
//! shortest-arc window).

use crate::math::q::sat32;
use crate::math::{Quat, Vec3, Q30};
use crate::time::Instant;
use crate::warp::OrientationSource;

/// The least-squares per-frame velocity over `frames` intervals of `period_ns` ending at
/// `t_mid` (where the orientation is `p`), from `samples` (2..=16) orientations; `None`
/// when the source does not reach back that far (the caller falls back to one frame).
pub fn physical_velocity<O: OrientationSource + ?Sized>(
    source: &O,
    t_mid: Instant,
    p: Quat,
    period_ns: i64,
    frames: u8,
    samples: u8,
) -> Option<Quat> {
    let (n, m) = (frames.max(1) as i64, samples.clamp(2, 16) as i64);
    // n ≤ 8 and a frame period below ~1 s: the window is below 2^33 ns, · 15 < 2^37.
    let window = period_ns.saturating_mul(n);
    let pc = p.conj();
    let mut acc = [0i64; 3];
    for j in 0..m {
        let back = window.saturating_mul(j) / (m - 1);
        let t = Instant::from_nanos(t_mid.nanos().saturating_sub(back));
        let x = pc.mul(source.orientation_at(t).ok()?).log().to_bits();
        let c = (m - 1) - 2 * j;
        for (a, xi) in acc.iter_mut().zip(x) {
            *a += c * xi as i64;
        }
    }
    let den = n * m * (m + 1);
    let d = acc.map(|a| sat32(6 * a / den));
    Some(Quat::exp(Vec3::<Q30>::from_bits(d)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timeline::TimelineError;
    use crate::warp::FnSource;

    /// A yaw rate of 0.6 rad/s plus a 12 Hz pitch shake of 0.002 rad.
    fn motion(t: Instant) -> Result<Quat, TimelineError> {
        let s = t.as_secs_f64();
        if s < 0.0 {
            return Err(TimelineError::TooOld);
        }
        let shake = 0.002 * (2.0 * core::f64::consts::PI * 12.0 * s).sin();
        Ok(Quat::exp(Vec3::<Q30>::from_f64([
            shake / 2.0,
            0.3 * s,
            0.0,
        ])))
    }

    #[test]
    fn the_fit_recovers_the_rate_and_rejects_the_shake_better_than_two_points() {
        let src = FnSource(motion);
        let period = 33_333_333i64;
        let (mut err2, mut errm) = (0.0f64, 0.0f64);
        for k in 10..40 {
            let t = Instant::from_nanos(k * period);
            let p = motion(t).unwrap();
            let two = physical_velocity(&src, t, p, period, 4, 2)
                .unwrap()
                .log()
                .to_f64();
            let fit = physical_velocity(&src, t, p, period, 4, 8)
                .unwrap()
                .log()
                .to_f64();
            // Per-frame yaw (half angle): 0.3 rad/s · T.
            let want = 0.3 * period as f64 * 1e-9;
            assert!((fit[1] - want).abs() < 1e-6, "{fit:?}");
            err2 += two[0] * two[0];
            errm += fit[0] * fit[0];
        }
        // The shake's leak into the velocity: the fit has less than the two-point mean.
        assert!(errm < 0.5 * err2, "{errm} vs {err2}");
        // Before the source starts: no velocity.
        let t = Instant::from_nanos(period);
        assert!(physical_velocity(&src, t, motion(t).unwrap(), period, 4, 8).is_none());
    }
}
