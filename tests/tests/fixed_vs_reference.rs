//! The fixed-point core against the independent f64 reference over minutes of realistic
//! drone motion with gyro noise (the foundation issue's agreement test): within 5 arcsec
//! for every filter, over every sample — the filters of `gyrowarp compare` and the
//! FIFO form `FixedRateMahony` (rounding 32-bit products) against its twin
//! `FixedRateMahonyFilter`.

use fixed::types::I16F16;
use gyrowarp_core::fusion::{MahonyParams, OrientationFilter};
use gyrowarp_core::imu::ImuSample;
use gyrowarp_core::math::Rate;
use gyrowarp_core::time::Duration;
use gyrowarp_sim::cli::common::Fusion;
use gyrowarp_sim::cli::compare::compare_orientations;
use gyrowarp_sim::core_run::fixed_rate_mahony_pair;
use gyrowarp_sim::simulate::{simulate, Scenario, SimConfig};
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};

fn recording(scenario: Scenario, duration: f64, seed: u64) -> gyrowarp_sim::dataset::Dataset {
    let mut cfg = SimConfig {
        scenario,
        duration,
        seed,
        ..SimConfig::default()
    };
    cfg.imu.rate = 1000.0;
    cfg.tracks.count = 0;
    simulate(&cfg).expect("a valid configuration").0
}

#[test]
fn ten_minutes_of_hover_at_1khz_agree_within_5_arcsec() {
    let ds = recording(Scenario::Hover, 600.0, 11);
    assert!(ds.imu.len() >= 600_000);
    for f in Fusion::ALL {
        let r = compare_orientations(&ds, f, true).unwrap();
        assert_eq!(r.samples, ds.imu.len());
        assert!(
            r.orientation_max_arcsec < 5.0,
            "{}: max {} arcsec at t = {} s (rms {})",
            r.fusion,
            r.orientation_max_arcsec,
            r.worst_t,
            r.orientation_rms_arcsec
        );
        // A discrepancy of exactly zero would mean the comparison compared nothing.
        assert!(r.orientation_rms_arcsec > 0.0);
    }
}

#[test]
fn aggressive_fpv_flight_agrees_within_5_arcsec() {
    let ds = recording(Scenario::Fpv, 120.0, 4);
    for f in Fusion::ALL {
        let r = compare_orientations(&ds, f, true).unwrap();
        assert!(r.orientation_max_arcsec < 5.0, "{}: {:?}", r.fusion, r);
    }
}

#[test]
fn rest_periods_with_a_gyro_bias_agree_within_5_arcsec() {
    let mut cfg = SimConfig {
        scenario: Scenario::Static,
        duration: 120.0,
        seed: 9,
        ..SimConfig::default()
    };
    cfg.tracks.count = 0;
    cfg.effects.set("gyro_bias=0.01,-0.02,0.005").unwrap();
    let ds = simulate(&cfg).unwrap().0;
    for f in Fusion::ALL {
        let r = compare_orientations(&ds, f, true).unwrap();
        assert!(r.orientation_max_arcsec < 5.0, "{}: {:?}", r.fusion, r);
    }
}

/// A stated gyro low-pass is undone by both implementations (the core's
/// `LowpassInverse`, the reference's filter runs) and they still agree; the undone
/// low-pass moves the orientation (the comparison is not of two unchanged runs).
#[test]
fn a_stated_gyro_lowpass_is_undone_alike() {
    let mut cfg = SimConfig {
        scenario: Scenario::Fpv,
        duration: 20.0,
        seed: 5,
        ..SimConfig::default()
    };
    cfg.tracks.count = 0;
    cfg.effects.set("gyro_lowpass=0.004").unwrap();
    cfg.nominal.set("gyro_lowpass=0.004").unwrap();
    let ds = simulate(&cfg).unwrap().0;
    assert_eq!(ds.camera.gyro_lowpass, Some(0.004));
    let mut plain = ds.clone();
    plain.camera.gyro_lowpass = None;
    for f in Fusion::ALL {
        let r = compare_orientations(&ds, f, true).unwrap();
        assert!(r.orientation_max_arcsec < 5.0, "{}: {:?}", r.fusion, r);
    }
    // With and without the inverse (the core follows the reference, above): the 4 ms
    // lag at FPV rates is a large fraction of a degree.
    use gyrowarp_sim::reference::{run, Calibration, FilterKind};
    let with = Calibration::from_camera_model(&ds.camera).unwrap();
    let without = Calibration::from_camera_model(&plain.camera).unwrap();
    let a = run(&ds.imu, &with, FilterKind::Gyro, false);
    let b = run(&ds.imu, &without, FilterKind::Gyro, false);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| x.1.angle_to(&y.1))
        .fold(0.0f64, f64::max);
    assert!(worst > 0.01, "{worst} rad");
}

/// The worst angle (arcsec) between the two over a recording, and its RMS.
fn fixed_rate_agreement(
    scenario: Scenario,
    duration: f64,
    seed: u64,
    kp: f64,
    ki: f64,
) -> (f64, f64) {
    let ds = recording(scenario, duration, seed);
    let p = MahonyParams {
        kp: I16F16::from_num(kp),
        ki: I16F16::from_num(ki),
        integral_limit: Rate::from_num(0.125),
    };
    // The twin gets the gains and the period the core holds, and the samples as the
    // core reads them.
    let (mut core, mut twin) =
        fixed_rate_mahony_pair(p, Duration::from_millis(1), Duration::from_millis(100)).unwrap();
    let (mut worst, mut sum2) = (0f64, 0f64);
    for r in &ds.imu {
        let s = ImuSample::from_f64(r.t, r.gyro, r.accel, None);
        core.update(&s).unwrap();
        let a = s.accel.map(|a| Vector3::from(a.to_f64()));
        twin.update(r.t, Vector3::from(s.gyro.to_f64()), a);
        let [w, x, y, z] = core.orientation().to_f64();
        let qc = UnitQuaternion::from_quaternion(Quaternion::from(Vector4::new(x, y, z, w)));
        let d = qc.angle_to(&twin.orientation()).to_degrees() * 3600.0;
        worst = worst.max(d);
        sum2 += d * d;
    }
    (worst, (sum2 / ds.imu.len() as f64).sqrt())
}

#[test]
fn fixed_rate_mahony_agrees_within_5_arcsec_over_ten_minutes_of_hover() {
    let (worst, rms) = fixed_rate_agreement(Scenario::Hover, 600.0, 11, 0.5, 0.0078125);
    eprintln!("hover: max {worst:.3} arcsec, rms {rms:.3}");
    assert!(worst < 5.0 && rms > 0.0, "max {worst} arcsec, rms {rms}");
}

#[test]
fn fixed_rate_mahony_agrees_within_5_arcsec_in_aggressive_fpv_flight() {
    // k_p = 2: a stiffer loop, so the accelerometer's disturbances in the flips reach the
    // orientation and the correction's path is exercised hard. k_i = 0: the step without
    // its integral term (the ahrs peer's gains).
    for (kp, ki) in [(0.5, 0.0078125), (2.0, 0.1), (0.5, 0.0)] {
        let (worst, rms) = fixed_rate_agreement(Scenario::Fpv, 120.0, 4, kp, ki);
        eprintln!("fpv k_p {kp} k_i {ki}: max {worst:.3} arcsec, rms {rms:.3}");
        assert!(
            worst < 5.0 && rms > 0.0,
            "k_p {kp}: max {worst} arcsec, rms {rms}"
        );
    }
}
