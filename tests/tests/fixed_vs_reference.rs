//! The fixed-point core against the independent f64 reference over minutes of realistic
//! drone motion with gyro noise (the foundation issue's agreement test): within 5 arcsec
//! for every filter, over every sample.

use gyrowarp_sim::cli::common::Fusion;
use gyrowarp_sim::cli::compare::compare_orientations;
use gyrowarp_sim::simulate::{simulate, Scenario, SimConfig};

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
