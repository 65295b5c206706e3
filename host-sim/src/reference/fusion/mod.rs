//! Orientation fusion in f64 (ALGORITHMS.md § Initial alignment … § Rest detection):
//! gyro-only integration, Mahony's complementary filter and Madgwick's gradient-descent
//! filter, each with the optional rest detector and online gyro bias.
//!
//! Every filter takes calibrated samples in camera axes (see
//! [`Calibration`](super::calibration::Calibration)) and keeps q = R_wc, camera to world
//! (ENU, z up). All exponentials and logarithms are nalgebra's exact ones: they are the
//! truth the core's fixed-point series approximate.

mod fixed_rate_mahony;
mod gyro;
mod initial;
mod interval;
mod madgwick;
mod mahony;
mod rest;
mod vqf;

use std::fmt;
use std::str::FromStr;

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

pub use fixed_rate_mahony::FixedRateMahonyFilter;
pub use gyro::{integrate_midpoint, GyroFilter};
pub use initial::{initial_orientation, UPSIDE_DOWN_EPS};
pub use interval::{GyroSampling, IntegrationParams};
pub use madgwick::{gravity_gradient, magnetic_gradient, MadgwickFilter, MadgwickParams};
pub use mahony::{MahonyFilter, MahonyParams};
pub use rest::{RestDetector, RestParams};
pub use vqf::{butterworth_coeffs, VqfFilter, VqfMagParams, VqfParams};

/// What a filter did with one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateOutcome {
    /// The interval since the previous sample was integrated.
    Integrated,
    /// First sample: the orientation was initialised (initial alignment), nothing integrated.
    Initialised,
    /// The sample's time is not after the previous sample's: the state is unchanged.
    Rejected,
    /// The interval exceeded `max_dt`: the orientation is held and this sample is the
    /// new start of integration.
    Gap,
}

/// A float reference orientation filter.
pub trait ReferenceFilter {
    /// Feeds one calibrated sample: `t` on the IMU clock (s), `gyro_c` (rad/s), `accel_c`
    /// (specific force, m/s²) and `mag_c` (any unit; only its direction is used), all in
    /// camera axes.
    fn update(
        &mut self,
        t: f64,
        gyro_c: Vector3<f64>,
        accel_c: Option<Vector3<f64>>,
        mag_c: Option<Vector3<f64>>,
    ) -> UpdateOutcome;

    /// The current orientation q = R_wc (identity before the first sample).
    fn orientation(&self) -> UnitQuaternion<f64>;

    /// The online gyro bias estimate b̂ subtracted from ω_c, rad/s, camera axes (zero
    /// when rest detection is off).
    fn bias(&self) -> Vector3<f64>;
}

impl<F: ReferenceFilter + ?Sized> ReferenceFilter for Box<F> {
    fn update(
        &mut self,
        t: f64,
        gyro_c: Vector3<f64>,
        accel_c: Option<Vector3<f64>>,
        mag_c: Option<Vector3<f64>>,
    ) -> UpdateOutcome {
        (**self).update(t, gyro_c, accel_c, mag_c)
    }

    fn orientation(&self) -> UnitQuaternion<f64> {
        (**self).orientation()
    }

    fn bias(&self) -> Vector3<f64> {
        (**self).bias()
    }
}

/// R(q) of ALGORITHMS.md § Quaternions (q = [w, x, y, z], not necessarily normalised
/// beyond rounding).
pub fn rotation_matrix(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// v = R(q)ᵀ ẑ = [2(xz − wy), 2(yz + wx), 1 − 2(x² + y²)]: the world's up seen in camera
/// axes, which is what a still accelerometer should read (direction only).
pub fn predicted_up(q: &Quaternion<f64>) -> Vector3<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Vector3::new(
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// a / |a|, or `None` when there is no reading or it has zero (or non-finite) length:
/// the correction terms are then skipped.
pub(crate) fn unit_or_none(a: Option<Vector3<f64>>) -> Option<Vector3<f64>> {
    let a = a?;
    let n = a.norm();
    (n > 0.0 && n.is_finite()).then(|| a / n)
}

/// The three filters of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FilterKind {
    /// Gyro integration only (after the initial alignment).
    Gyro,
    /// Mahony's explicit complementary filter.
    Mahony,
    /// Madgwick's gradient-descent filter.
    Madgwick,
    /// The VQF-class filter (its own rest and motion bias estimate).
    Vqf,
}

/// An unknown filter name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown filter {0:?} (expected \"gyro\", \"mahony\", \"madgwick\" or \"vqf\")")]
pub struct UnknownFilter(pub String);

impl FromStr for FilterKind {
    type Err = UnknownFilter;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "gyro" => Ok(FilterKind::Gyro),
            "mahony" => Ok(FilterKind::Mahony),
            "madgwick" => Ok(FilterKind::Madgwick),
            "vqf" => Ok(FilterKind::Vqf),
            _ => Err(UnknownFilter(s.to_owned())),
        }
    }
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FilterKind::Gyro => "gyro",
            FilterKind::Mahony => "mahony",
            FilterKind::Madgwick => "madgwick",
            FilterKind::Vqf => "vqf",
        })
    }
}

/// Every filter parameter, for [`FilterKind::build_with`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FilterParams {
    /// Gap limit and rest detection (all filters).
    pub integration: IntegrationParams,
    /// Mahony gains (used by [`FilterKind::Mahony`]).
    pub mahony: MahonyParams,
    /// Madgwick gain (used by [`FilterKind::Madgwick`]).
    pub madgwick: MadgwickParams,
    /// VQF parameters (used by [`FilterKind::Vqf`]; its bias estimation follows
    /// `integration.rest` being on or off).
    pub vqf: VqfParams,
}

impl FilterKind {
    /// All kinds, in the order gyro, mahony, madgwick, vqf.
    pub const ALL: [FilterKind; 4] = [
        FilterKind::Gyro,
        FilterKind::Mahony,
        FilterKind::Madgwick,
        FilterKind::Vqf,
    ];

    /// A filter of this kind with the default parameters, rest detection on or off.
    pub fn build(self, rest_bias: bool) -> Box<dyn ReferenceFilter> {
        self.build_with(&FilterParams {
            integration: IntegrationParams::with_rest_bias(rest_bias),
            ..FilterParams::default()
        })
    }

    /// A filter of this kind with the given parameters.
    pub fn build_with(self, params: &FilterParams) -> Box<dyn ReferenceFilter> {
        match self {
            FilterKind::Gyro => Box::new(GyroFilter::new(params.integration)),
            FilterKind::Mahony => Box::new(MahonyFilter::new(params.integration, params.mahony)),
            FilterKind::Madgwick => {
                Box::new(MadgwickFilter::new(params.integration, params.madgwick))
            }
            FilterKind::Vqf => {
                let on = params.integration.rest.is_some();
                Box::new(VqfFilter::new(
                    params.integration,
                    VqfParams {
                        rest_bias: on && params.vqf.rest_bias,
                        motion_bias: on && params.vqf.motion_bias,
                        ..params.vqf
                    },
                ))
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    //! Shared helpers of the filter tests.
    use super::*;

    /// Angle (rad) between the estimated up R(q)ᵀ ẑ and the true up in camera axes.
    pub fn tilt_error(q: &UnitQuaternion<f64>, true_up_c: Vector3<f64>) -> f64 {
        predicted_up(q.quaternion()).angle(&true_up_c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_matrix_matches_nalgebra_and_up_is_its_last_row() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.9);
        let r = rotation_matrix(q.quaternion());
        assert!((r - q.to_rotation_matrix().into_inner()).norm() < 1e-15);
        let up = predicted_up(q.quaternion());
        assert!((up - q.inverse() * Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn filter_kind_parses_and_prints() {
        for kind in FilterKind::ALL {
            assert_eq!(kind.to_string().parse::<FilterKind>(), Ok(kind));
        }
        assert_eq!("mahony".parse::<FilterKind>(), Ok(FilterKind::Mahony));
        assert!("Mahony".parse::<FilterKind>().is_err());
        assert!("kalman".parse::<FilterKind>().is_err());
    }

    #[test]
    fn every_kind_reports_the_same_outcomes() {
        for kind in FilterKind::ALL {
            let mut f = kind.build(true);
            let w = Vector3::new(0.1, 0.0, 0.0);
            let a = Some(Vector3::new(0.0, 0.0, 9.81));
            assert_eq!(f.orientation(), UnitQuaternion::identity());
            assert_eq!(f.update(f64::NAN, w, a, None), UpdateOutcome::Rejected);
            assert_eq!(f.update(0.0, w, a, None), UpdateOutcome::Initialised);
            assert_eq!(f.update(0.001, w, a, None), UpdateOutcome::Integrated);
            let q = f.orientation();
            assert_eq!(f.update(0.001, w, a, None), UpdateOutcome::Rejected);
            assert_eq!(f.update(0.0005, w, a, None), UpdateOutcome::Rejected);
            assert_eq!(f.update(f64::NAN, w, a, None), UpdateOutcome::Rejected);
            assert_eq!(f.orientation(), q);
            assert_eq!(f.update(0.2, w, a, None), UpdateOutcome::Gap);
            assert_eq!(f.orientation(), q, "{kind}: a gap holds the orientation");
            assert_eq!(f.update(0.201, w, a, None), UpdateOutcome::Integrated);
        }
        // Exactly max_dt is still an interval (dyadic times so that dt is exact).
        let params = FilterParams {
            integration: IntegrationParams {
                max_dt: 0.125,
                rest: None,
                ..IntegrationParams::default()
            },
            ..FilterParams::default()
        };
        for kind in FilterKind::ALL {
            let mut f = kind.build_with(&params);
            let w = Vector3::new(0.1, 0.0, 0.0);
            f.update(0.25, w, None, None);
            assert_eq!(f.update(0.375, w, None, None), UpdateOutcome::Integrated);
            assert_eq!(
                f.update(0.5 + 2f64.powi(-20), w, None, None),
                UpdateOutcome::Gap
            );
        }
    }
}
