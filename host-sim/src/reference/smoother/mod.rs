//! The virtual camera in f64: the twin of the core's `smoother` (`docs/ALGORITHMS.md`
//! § Smoother), written again without calling `gyrowarp_core`, plus the two baselines a
//! user compares it with — the offline Gaussian smoother of Karpenko et al. 2011 and a
//! causal first-order slerp low-pass — both under the same crop guarantee.
//!
//! - [`crop`]: the crop rectangle, its boundary samples and their exact source pixels;
//! - [`regions`]: inner region, outer band, protrusion ω;
//! - [`bell`]: the non-linear filter with the guarantee ([`bell::guarantee`], shared by
//!   the baselines);
//! - [`velocity`]: the physical velocity, a least-squares slope;
//! - [`lookahead`]: k frames ahead;
//! - [`horizon`]: roll / pitch lock to gravity;
//! - [`gaussian`], [`lowpass`]: the baselines.
//!
//! The physical orientation is a closure `t_cam → R_wc` ([`Orientation`]), for a
//! [`ReferenceTimeline`](super::ReferenceTimeline) read on the camera clock, or an
//! analytic trajectory in tests.

pub mod bell;
pub mod crop;
pub mod gaussian;
pub mod horizon;
pub mod lookahead;
pub mod lowpass;
pub mod regions;
pub mod velocity;

pub use bell::{guarantee, RefBell, RefBellParams, RefFrameOutput};
pub use crop::{RefCrop, RefCropEval, RefCropParams};
pub use horizon::Horizon;
pub use lookahead::RefLookahead;

use nalgebra::UnitQuaternion;

use super::timeline::TimelineError;

/// The physical orientation R_wc at a camera instant (s).
pub type Orientation<'a> = &'a dyn Fn(f64) -> Result<UnitQuaternion<f64>, TimelineError>;

/// What the guarantee did on a frame (the core's `CropStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The smoother's orientation fitted.
    Inside,
    /// Moved along slerp(v, p) to the nearest orientation that fits.
    Clamped,
    /// Not even the physical orientation fits: p is used.
    Infeasible,
}

/// One smoothed frame of any smoother.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothed {
    /// Frame's first-row instant, s (camera clock).
    pub t_frame: f64,
    /// The virtual orientation.
    pub v: UnitQuaternion<f64>,
    /// The physical orientation at the middle row.
    pub p: UnitQuaternion<f64>,
    /// What the guarantee did.
    pub status: Status,
    /// The guarantee's slerp fraction toward p.
    pub pull: f64,
}

/// The angle of a unit quaternion's rotation, rad, in [0, π].
pub fn angle(q: &UnitQuaternion<f64>) -> f64 {
    let q = q.quaternion();
    2.0 * q.vector().norm().atan2(q.w.abs())
}

/// log of a unit quaternion on w ≥ 0: the half-angle vector.
pub fn log_half(q: &UnitQuaternion<f64>) -> nalgebra::Vector3<f64> {
    let mut c = *q.quaternion();
    if c.w < 0.0 {
        c = -c;
    }
    let n = c.vector().norm();
    if n == 0.0 {
        return nalgebra::Vector3::zeros();
    }
    c.vector() * (n.atan2(c.w) / n)
}

/// exp of a half-angle vector.
pub fn exp_half(d: &nalgebra::Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(d * 2.0)
}
