//! The model lab: compare the model with measured feature tracks, see where it fails,
//! find the missing physical effect, add it and watch the error fall (f64, host only).
//!
//! The steps (and the `gyrowarp lab` command of each):
//!
//! 1. [`residuals`] — every track's later observation predicted from an earlier one
//!    through the model (gyro → orientation at each row's instant → rolling-shutter
//!    projection), over nested pairs of several frame gaps ([`pairs`]), with a robust
//!    loss and an inlier rule ([`robust`]);
//! 2. [`breakdown`] — `lab residuals`: the RMS by time, row, radius, image grid, rate,
//!    angular acceleration and frame gap; the worst frames and tracks; plots
//!    ([`crate::report::plots`]);
//! 3. [`diagnose`] — `lab diagnose`: the score statistic of every catalog effect not yet
//!    fitted, with p-values, ΔBIC, expected RMS, signatures ([`signatures`]), groups the
//!    recording cannot tell apart, what cannot be observed and why; `imu_axes` by a
//!    discrete search ([`imu_axes`]); `translation` detected ([`translation`]);
//! 4. [`fit`] — `lab fit --add`: Levenberg–Marquardt, uncertainties, held-out validation;
//! 5. [`auto`] — `lab auto`: the loop, and its staircase;
//! 6. [`warp_tables`] — the same residuals through per-frame source-coordinate tables,
//!    and [`core_tables`] — those tables from the fixed-point core (`lab residuals
//!    --through-core`: the motion `gyrowarp warp --model` predicts, against the tracks).
//!
//! Model: [`params`] maps the catalog effects onto 25 scalar parameters of a
//! [`CameraModel`](crate::dataset::CameraModel); [`gyro_timeline`] integrates the gyro
//! through the reference's [`Calibration`](crate::reference::Calibration) (with the
//! first-order low-pass undone) and provides the sensitivities of the analytic Jacobian;
//! [`data`] holds a dataset prepared for the lab and the residuals of a model over it.
//!
//! Statistics: residual pairs share no observation, so the pixel noise of different pairs
//! is independent; but every track between the same two instants sees the same gyro
//! noise, so uncertainties and p-values use a heteroskedasticity-and-autocorrelation-
//! consistent variance over time bins ([`data::Normal::hac`]). With the independent-noise
//! formula a fitted gyro bias would look four to eight times more precise than it is.
//!
//! Making tracks from a video: `host-sim/scripts/make_tracks.py` (OpenCV
//! goodFeaturesToTrack + calcOpticalFlowPyrLK with a forward–backward check) writes
//! frames.csv and tracks.csv; put camera.toml and the IMU log beside them. A Gyroflow
//! `.gcsv` log is read in place of imu.csv (its `orientation` is only a hint for
//! `imu_axes`: state `imu_axes` in camera.toml, or let `lab diagnose` search it); its
//! timestamps are on the IMU clock, so `time_offset` (and `clock_drift`) relate them to
//! the video's frame times, and `lab fit --add time_offset` finds the offset.
pub mod auto;
pub mod breakdown;
pub mod core_tables;
pub mod data;
pub mod diagnose;
pub mod fit;
pub mod gyro_timeline;
pub mod imu_axes;
pub mod pairs;
pub mod params;
pub mod residuals;
pub mod robust;
pub mod signatures;
pub mod stats;
#[cfg(test)]
mod tests;
pub mod translation;
pub mod truth;
pub mod warp_tables;

pub use data::{LabData, Residuals};
pub use params::{LabEffect, Param};

use crate::reference::CalibrationError;
use data::SkipCounts;

/// What stops the lab, each with what it means for the recording.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LabError {
    /// The dataset has no tracks.csv (or it is empty).
    #[error("the dataset has no feature tracks (tracks.csv): the lab compares the model with tracked features; see `host-sim/scripts/make_tracks.py` to make them from the video")]
    NoTracks,
    /// The IMU log has fewer than two samples.
    #[error("the IMU log has fewer than two samples: there is no motion to predict with")]
    NoImu,
    /// Too few tracks seen in two frames or more.
    #[error("only {pairs} residual pairs from {tracks} tracks ({single} tracks are seen in one frame only): the lab needs at least {min} pairs, i.e. features tracked over two frames or more", min = data::MIN_PAIRS)]
    TooFewPairs {
        /// Pairs formed.
        pairs: usize,
        /// Tracks in tracks.csv.
        tracks: usize,
        /// Tracks with one observation.
        single: usize,
    },
    /// Too few pairs have a residual under the model.
    #[error("only {inliers} of {pairs} residual pairs can be predicted ({} outside the IMU log, {} across a gap of it, {} without a prediction); the IMU log covers {:.3} … {:.3} s on its clock and the frames {:.3} … {:.3} s on the camera clock: check time_offset and clock_drift", skipped.outside_imu, skipped.gap, skipped.no_prediction, imu_span.0, imu_span.1, frames_span.0, frames_span.1)]
    TooFewResiduals {
        /// Pairs formed.
        pairs: usize,
        /// Inlier pairs with a residual.
        inliers: usize,
        /// Why the others have none.
        skipped: SkipCounts,
        /// IMU log span, s (IMU clock).
        imu_span: (f64, f64),
        /// Frame span, s (camera clock).
        frames_span: (f64, f64),
    },
    /// The model cannot be turned into a calibration.
    #[error("the model cannot be applied: {0}")]
    Calibration(CalibrationError),
    /// An effect cannot be observed in this recording.
    #[error("{effect} cannot be determined from this recording: {reason}")]
    NotObservable {
        /// The effect.
        effect: String,
        /// Why.
        reason: String,
    },
    /// An effect name the lab does not know or cannot fit.
    #[error("{0}")]
    BadEffect(String),
    /// The fit did not converge.
    #[error("the fit did not converge ({0}); the previous model is kept")]
    NotConverged(String),
}
