//! Orientation filters: strapdown gyro integration, Mahony, Madgwick, VQF — one driver, one
//! trait, and the rest detector that estimates the gyro bias online.
//!
//! Every filter follows `docs/ALGORITHMS.md` to the letter: the f64 reference in the host
//! tool implements the same equations independently and `gyrowarp compare` checks the
//! two against each other.
//!
//! The shared driver [`Fusion`] owns what all filters have in common — time handling
//! (rejected samples, gaps), the initial alignment, the rest-bias estimator and the
//! exponential-map integration of the midpoint rate with error feedback — and a
//! [`Correction`] adds each filter's use of the accelerometer (and magnetometer).

pub mod driver;
pub mod fixed_rate_mahony;
pub mod initial;
pub mod madgwick;
pub mod mahony;
pub mod motion;
pub mod rest;
pub mod vqf;

pub use driver::{Correction, Fusion, FusionParams, GyroSample, NoCorrection};
pub use fixed_rate_mahony::{FixedRateError, FixedRateMahony};
pub use madgwick::{Madgwick, MadgwickParams};
pub use mahony::{Mahony, MahonyParams};
pub use motion::CameraMotion;
pub use rest::{RestBias, RestParams};
pub use vqf::{MagParams, Vqf, VqfParams};

use crate::imu::ImuSample;
use crate::math::{Quat, Rate, Vec3};

/// What an update did with a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Update {
    /// The first sample: the orientation was initialised from it.
    Initialised,
    /// The interval since the previous sample was integrated.
    Integrated,
    /// The interval was longer than `max_dt`: the orientation was held and the sample
    /// became the new start.
    Gap,
}

/// A sample the filter cannot use; the state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FusionError {
    /// The timestamp is not after the previous sample's.
    NonIncreasingTime,
}

impl core::fmt::Display for FusionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NonIncreasingTime => "the sample's time is not after the previous sample's",
        })
    }
}

impl core::error::Error for FusionError {}

/// An orientation filter: feed calibrated samples (camera axes) in time order, read the
/// orientation R_wc.
pub trait OrientationFilter {
    /// Takes one sample.
    fn update(&mut self, s: &ImuSample) -> Result<Update, FusionError>;
    /// The current orientation (camera to world).
    fn orientation(&self) -> Quat;
    /// The current online gyro-bias estimate (zero when rest detection is off).
    fn gyro_bias(&self) -> Vec3<Rate>;
}

/// Pure strapdown integration of the gyro.
pub type GyroIntegrator = Fusion<NoCorrection>;

/// The filters by name, for run-time selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FilterKind {
    /// [`GyroIntegrator`].
    Gyro,
    /// [`Mahony`].
    Mahony,
    /// [`Madgwick`].
    Madgwick,
    /// [`Vqf`].
    Vqf,
}

impl FilterKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [FilterKind; 4] = [
        FilterKind::Gyro,
        FilterKind::Mahony,
        FilterKind::Madgwick,
        FilterKind::Vqf,
    ];

    /// The CLI name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Gyro => "gyro",
            Self::Mahony => "mahony",
            Self::Madgwick => "madgwick",
            Self::Vqf => "vqf",
        }
    }

    /// Parses a CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// Any of the filters, chosen at run time.
///
/// The VQF variant is the largest (its low-pass and Kalman states, about 1 KiB); the core
/// has no allocator to box it, and a filter is created once, so the size is accepted.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum AnyFilter {
    /// Gyro integration.
    Gyro(GyroIntegrator),
    /// Mahony.
    Mahony(Mahony),
    /// Madgwick.
    Madgwick(Madgwick),
    /// VQF.
    Vqf(Vqf),
}

impl AnyFilter {
    /// A filter of `kind` with default parameters; `rest_bias` turns the online bias
    /// estimator on.
    pub fn new(kind: FilterKind, rest_bias: bool) -> Self {
        Self::with_params(kind, FusionParams::with_rest_bias(rest_bias))
    }

    /// A filter of `kind` with the shared parameters `p` and the filter's own defaults;
    /// `p.rest` on or off turns the online bias on or off (for VQF, its own rest and
    /// motion bias estimators).
    pub fn with_params(kind: FilterKind, p: FusionParams) -> Self {
        match kind {
            FilterKind::Gyro => Self::Gyro(Fusion::new(p, NoCorrection)),
            FilterKind::Mahony => Self::Mahony(Fusion::new(p, MahonyParams::default().into())),
            FilterKind::Madgwick => {
                Self::Madgwick(Fusion::new(p, MadgwickParams::default().into()))
            }
            FilterKind::Vqf => Self::Vqf(Vqf::with_fusion(p)),
        }
    }
}

impl OrientationFilter for AnyFilter {
    fn update(&mut self, s: &ImuSample) -> Result<Update, FusionError> {
        match self {
            Self::Gyro(f) => f.update(s),
            Self::Mahony(f) => f.update(s),
            Self::Madgwick(f) => f.update(s),
            Self::Vqf(f) => f.update(s),
        }
    }
    fn orientation(&self) -> Quat {
        match self {
            Self::Gyro(f) => f.orientation(),
            Self::Mahony(f) => f.orientation(),
            Self::Madgwick(f) => f.orientation(),
            Self::Vqf(f) => f.orientation(),
        }
    }
    fn gyro_bias(&self) -> Vec3<Rate> {
        match self {
            Self::Gyro(f) => f.gyro_bias(),
            Self::Mahony(f) => f.gyro_bias(),
            Self::Madgwick(f) => f.gyro_bias(),
            Self::Vqf(f) => f.gyro_bias(),
        }
    }
}
