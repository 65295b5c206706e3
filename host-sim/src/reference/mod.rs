//! The independent f64 reference: the equations of `docs/ALGORITHMS.md` written again in
//! plain floating point with nalgebra, never calling `gyrowarp_core`, so that
//! `gyrowarp compare` measures the agreement of two independent implementations.
//!
//! - [`calibration`]: raw IMU sample → camera-axis rates; camera clock → IMU clock.
//! - [`fusion`]: initial alignment, gyro / Mahony / Madgwick filters, rest detection and
//!   online bias.
//! - [`timeline`]: timestamped orientations, slerp at any instant.
//! - [`warp`]: the exact per-pixel warp with its implicit row time, and the cost of the
//!   approximations (mesh, strips, quantisation).
//!
//! [`run`] feeds a whole IMU log through a filter; [`orientation_at_frames`] reads the
//! result at frame times on the camera clock.

pub mod calibration;
pub mod fusion;
pub mod smoother;
pub mod timeline;
pub mod warp;

use nalgebra::{UnitQuaternion, Vector3};

use crate::dataset::{FrameRecord, ImuRecord};

pub use calibration::{Calibration, CalibrationError, ImuAxes, ImuAxesError, ImuClock, TimeMap};
pub use fusion::{
    FilterKind, FilterParams, GyroFilter, IntegrationParams, MadgwickFilter, MadgwickParams,
    MahonyFilter, MahonyParams, ReferenceFilter, RestDetector, RestParams, UnknownFilter,
    UpdateOutcome, VqfFilter, VqfParams,
};
pub use timeline::{slerp, ReferenceTimeline, TimelineError};

/// Runs a whole IMU log (IMU axes, IMU clock) through `cal` and a filter of `kind` with
/// default parameters, rest detection on or off. Returns one (t_imu, q = R_wc) per
/// accepted sample, the first (initialised) one included; a sample whose time is not
/// after the previous accepted one is rejected by the filter and left out, so the result
/// is strictly increasing in time (for a well-formed log it has one entry per sample).
/// Gap samples are included with the held orientation.
pub fn run(
    imu: &[ImuRecord],
    cal: &Calibration,
    kind: FilterKind,
    rest_bias: bool,
) -> Vec<(f64, UnitQuaternion<f64>)> {
    let mut filter = kind.build(rest_bias);
    run_filter(imu, cal, &mut filter)
}

/// Intervals longer than this (s) are gaps for the low-pass inverse.
const LOWPASS_MAX_INTERVAL: f64 = 0.1;

/// [`run`] with a filter of the caller's choosing (any parameters, any state).
pub fn run_filter<F: ReferenceFilter + ?Sized>(
    imu: &[ImuRecord],
    cal: &Calibration,
    filter: &mut F,
) -> Vec<(f64, UnitQuaternion<f64>)> {
    let mut out = Vec::with_capacity(imu.len());
    let tau = cal.gyro_lowpass();
    let mut prev: Option<(f64, Vector3<f64>)> = None;
    for rec in imu {
        let (y, accel_c) = cal.apply_vec(Vector3::from(rec.gyro), rec.accel.map(Vector3::from));
        // u = y + τ ẏ, ẏ = (y_k − y_{k−1}) / dt; a gap (dt > 0.1 s) or a sample out of
        // order restarts the difference (docs of `calibration`).
        let gyro_c = match prev.replace((rec.t, y)) {
            Some((t0, y0)) if tau > 0.0 && rec.t > t0 && rec.t - t0 <= LOWPASS_MAX_INTERVAL => {
                y + (y - y0) * (tau / (rec.t - t0))
            }
            _ => y,
        };
        match filter.update(rec.t, gyro_c, accel_c, None) {
            UpdateOutcome::Rejected => {}
            UpdateOutcome::Initialised | UpdateOutcome::Integrated | UpdateOutcome::Gap => {
                out.push((rec.t, filter.orientation()));
            }
        }
    }
    out
}

/// The orientation (R_wc) at each frame's row-0 instant (camera clock), mapped to the IMU
/// clock by `clock` and interpolated on `timeline`; one result per frame, in order.
pub fn orientation_at_frames<C: ImuClock + ?Sized>(
    timeline: &ReferenceTimeline,
    frames: &[FrameRecord],
    clock: &C,
) -> Vec<Result<UnitQuaternion<f64>, TimelineError>> {
    frames
        .iter()
        .map(|f| timeline.orientation_at_camera_time(f.t, clock))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::CameraModel;

    fn camera() -> CameraModel {
        CameraModel {
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 500.0,
            cx: 319.5,
            cy: 239.5,
            readout_time: 0.0,
            time_offset: Some(0.5),
            clock_drift: None,
            gyro_bias: Some([0.01, -0.02, 0.005]),
            gyro_scale: Some([0.02, 0.0, -0.01]),
            gyro_cross_axis: None,
            imu_axes: Some("yXz".into()),
            imu_rotation: None,
            gyro_lowpass: None,
            g_sensitivity: None,
            distortion: None,
            fitted: Vec::new(),
        }
    }

    #[test]
    fn run_calibrates_integrates_and_frames_interpolate() {
        let model = camera();
        let cal = Calibration::from_camera_model(&model).unwrap();
        // True motion: 0.4 rad/s about camera z, camera level (gravity along camera +z up).
        // Build the raw IMU samples by inverting the calibration: camera z = −IMU z, so
        // ω_imu,z = −0.4 and a_imu,z = −9.81; then ω_m = M ω_imu + b.
        let dt = 0.001;
        let imu: Vec<ImuRecord> = (0..=2000)
            .map(|k| ImuRecord {
                t: 0.5 + k as f64 * dt,
                gyro: [0.01, -0.02, 0.99 * -0.4 + 0.005],
                accel: Some([0.0, 0.0, -9.81]),
            })
            .collect();
        for kind in FilterKind::ALL {
            let out = run(&imu, &cal, kind, false);
            assert_eq!(out.len(), imu.len());
            assert_eq!(out[0].1, UnitQuaternion::identity());
            let (t_end, q_end) = out[2000];
            assert_eq!(t_end, imu[2000].t);
            let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.8);
            // Rotation about the vertical does not disturb the tilt, so every filter
            // integrates exactly.
            assert!(q_end.angle_to(&expected) < 1e-12, "{kind}");
            let tl = ReferenceTimeline::from_entries(out).unwrap();
            // Frames on the camera clock: t_imu = t_cam + 0.5.
            let frames = [
                FrameRecord { frame: 0, t: -0.1 },
                FrameRecord { frame: 1, t: 0.0 },
                FrameRecord { frame: 2, t: 1.0 },
                FrameRecord {
                    frame: 3,
                    t: 1.23456,
                },
                FrameRecord { frame: 4, t: 2.5 },
            ];
            let q = orientation_at_frames(&tl, &frames, &cal);
            assert!(matches!(q[0], Err(TimelineError::TooOld { .. })));
            assert_eq!(q[1], Ok(UnitQuaternion::identity()));
            assert!((q[2].unwrap().angle() - 0.4).abs() < 1e-12);
            assert!((q[3].unwrap().angle() - 0.4 * 1.23456).abs() < 1e-12);
            assert!(matches!(q[4], Err(TimelineError::NotYet { .. })));
        }
    }

    #[test]
    fn run_leaves_out_rejected_samples_and_keeps_gaps() {
        let rec = |t: f64| ImuRecord {
            t,
            gyro: [0.0, 0.0, 1.0],
            accel: None,
        };
        let imu = [
            rec(0.0),
            rec(0.01),
            rec(0.01),
            rec(0.005),
            rec(0.5),
            rec(0.51),
        ];
        let out = run(&imu, &Calibration::default(), FilterKind::Gyro, true);
        let times: Vec<f64> = out.iter().map(|e| e.0).collect();
        assert_eq!(times, vec![0.0, 0.01, 0.5, 0.51]);
        assert_eq!(out[2].1, out[1].1); // the gap holds
        assert!((out[3].1.angle() - 0.02).abs() < 1e-15);
    }
}
