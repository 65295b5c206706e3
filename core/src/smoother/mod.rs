//! The second stage: the virtual camera — the orientation R_v the output view looks
//! along, following the physical camera smoothly without buffering frames.
//!
//! After Bell, Troccoli & Pulli 2014 ("A Non-Linear Filter for Gyroscope-Based Video
//! Stabilization"), with the contract in `docs/ALGORITHMS.md` § Smoother:
//!
//! - [`crop`]: the output crop rectangle (margin m per side) mapped into the input frame
//!   through the frame's own per-row warp ([`FrameWarp::solve`], rolling shutter and lens
//!   included), sampled on both side edges at every strip row and along the top and
//!   bottom edges;
//! - [`regions`]: the inner region (the crop plus a padding band) and the outer band up
//!   to the frame edge; the protrusion ω ∈ [0, 1] of the mapped crop into the band;
//! - [`bell`]: the filter. Inside the inner region the virtual per-frame velocity decays
//!   toward zero (a tripod); protruding by ω it is pulled toward the physical velocity by
//!   slerp with weight α = 1 − ω^β; and the hard guarantee: if the crop would show a pixel
//!   from outside the frame, the orientation moves along slerp(v, p) to the nearest one
//!   that fits (on the grid of a bisection, found by interpolating the crop's distance
//!   from fitting);
//! - [`lookahead`]: k frames of latency for a smoother path (k = 0 by default), in a
//!   fixed-capacity buffer, with the same guarantee;
//! - [`horizon`]: the roll (and optionally the pitch) of the virtual camera locked to the
//!   gravity direction of the fusion, under the same guarantee.
//!
//! Fixed point like the rest of the core: orientations and velocities are [`Quat`]
//! (Q30), fractions (margin, padding, damping, α, ω, slerp weights) are [`Q30`] in
//! [0, 1], pixel positions [`Px`](crate::camera::Px) (I16F16). Bad configuration is a
//! [`SmootherError`] at construction; at run time nothing panics: a frame without IMU
//! coverage is [`SmootherError::Orientation`] and the filter holds its last virtual
//! orientation (see [`bell::Bell::update`]); a frame on which no orientation along the
//! search keeps the crop inside the frame (a rolling-shutter stretch larger than the
//! margin) is reported as [`CropStatus::Infeasible`], never silently.
//!
//! [`FrameWarp::solve`]: crate::warp::FrameWarp::solve
//! [`Quat`]: crate::math::Quat
//! [`Q30`]: crate::math::Q30

pub mod bell;
pub mod crop;
pub mod horizon;
pub mod lookahead;
pub mod regions;
pub mod velocity;

pub use bell::{Bell, BellParams, FrameOutput};
pub use crop::{Crop, CropEval, CropParams};
pub use horizon::HorizonLock;
pub use lookahead::Lookahead;
pub use regions::Regions;

use crate::timeline::TimelineError;
use crate::warp::WarpError;

/// What the guarantee had to do on a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CropStatus {
    /// The filter's orientation kept the crop inside the frame.
    Inside,
    /// The filter's orientation would have shown pixels from outside the frame; it was
    /// moved along slerp(v, p) to the nearest orientation that fits.
    Clamped,
    /// Not even the physical orientation keeps the crop inside the frame (the crop,
    /// mapped through this frame's rolling-shutter readout, is larger than the frame):
    /// the physical orientation is used and the overshoot is reported.
    Infeasible,
}

/// Why a smoother cannot be built or a frame cannot be smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SmootherError {
    /// The crop margin is outside (0, 0.45].
    MarginOutOfRange,
    /// The padding is outside [0, 1) (a fraction of the margin).
    PaddingOutOfRange,
    /// Fewer than 2 test rows or columns, or more than [`crop::MAX_SAMPLES`] per edge.
    SampleCount,
    /// The damping or a weight is outside [0, 1], β is outside 1..=8, or the search has
    /// no step or more than 30.
    BadParameter,
    /// The lookahead is larger than the buffer's capacity.
    LookaheadTooLarge {
        /// Frames requested.
        requested: u16,
        /// Frames the buffer holds.
        capacity: u16,
    },
    /// A frame's rows are not covered by the orientation source (no IMU yet, or it left
    /// the timeline). The filter holds its last virtual orientation and forgets its
    /// velocity.
    Orientation(TimelineError),
    /// A frame time is not after the previous frame's.
    NotIncreasing,
}

impl From<TimelineError> for SmootherError {
    fn from(e: TimelineError) -> Self {
        Self::Orientation(e)
    }
}

impl From<WarpError> for SmootherError {
    fn from(e: WarpError) -> Self {
        match e {
            WarpError::Orientation(t) => Self::Orientation(t),
            // The crop solver builds no mesh and no strips.
            _ => Self::SampleCount,
        }
    }
}

impl core::fmt::Display for SmootherError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::MarginOutOfRange => {
                f.write_str("the crop margin must lie in (0, 0.45] (a fraction per side)")
            }
            Self::PaddingOutOfRange => {
                f.write_str("the padding must lie in [0, 1) (a fraction of the crop margin)")
            }
            Self::SampleCount => write!(
                f,
                "the crop test needs 2 to {} rows and columns",
                crop::MAX_SAMPLES
            ),
            Self::BadParameter => f.write_str(
                "damping and weights must lie in [0, 1], beta in 1..=8, search steps in 1..=30",
            ),
            Self::LookaheadTooLarge {
                requested,
                capacity,
            } => write!(
                f,
                "a lookahead of {requested} frames exceeds the buffer's capacity of {capacity}"
            ),
            Self::Orientation(e) => write!(
                f,
                "no orientation for the frame's rows ({e}); the last virtual orientation is held"
            ),
            Self::NotIncreasing => f.write_str("the frame time is not after the previous frame's"),
        }
    }
}

impl core::error::Error for SmootherError {}

/// Q30 one.
pub(crate) const ONE: i32 = 1 << 30;

/// A Q30 fraction in [0, 1] from raw bits, or [`SmootherError::BadParameter`].
pub(crate) fn unit_fraction(raw: i32) -> Result<i32, SmootherError> {
    if (0..=ONE).contains(&raw) {
        Ok(raw)
    } else {
        Err(SmootherError::BadParameter)
    }
}
