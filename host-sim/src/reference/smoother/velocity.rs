//! The physical per-frame velocity in f64 (the core's `smoother::velocity`): the
//! least-squares slope of the orientation over the last n frame intervals,
//!
//! ```text
//! t_j = t_mid − j n T/(m − 1),  x_j = log(p_k* ⊗ p(t_j)),  j = 0 … m − 1
//! log Δp_k = 6 Σ_j ((m − 1) − 2 j) x_j / (n m (m + 1))
//! ```

use nalgebra::{UnitQuaternion, Vector3};

use super::{exp_half, log_half, Orientation};

/// The slope over `frames` intervals of `period` s ending at `t_mid` (orientation `p`),
/// from `samples` orientations; `None` when the source does not reach back that far.
pub fn physical_velocity(
    orientation: Orientation<'_>,
    t_mid: f64,
    p: &UnitQuaternion<f64>,
    period: f64,
    frames: u32,
    samples: u32,
) -> Option<UnitQuaternion<f64>> {
    let (n, m) = (frames.max(1) as f64, samples.clamp(2, 16));
    let window = period * n;
    let pi = p.inverse();
    let mut acc = Vector3::zeros();
    for j in 0..m {
        let t = t_mid - window * j as f64 / (m - 1) as f64;
        let x = log_half(&(pi * orientation(t).ok()?));
        acc += x * ((m - 1) as f64 - 2.0 * j as f64);
    }
    let m = m as f64;
    Some(exp_half(&(acc * 6.0 / (n * m * (m + 1.0)))))
}
