//! `gyrowarp lab …` on bad input and the model-file rules: clear messages, non-zero exits
//! where nothing useful can be produced, a model file never replaced by a worse fit
//! without saying so.

use std::path::Path;

use gyrowarp_sim::dataset::{self, Dataset};
use gyrowarp_sim::export::firmware_model;
use gyrowarp_sim::simulate::{simulate, Scenario, SimConfig, TrackConfig};

mod common;
use common::gyrowarp;

fn small(effects: &[&str], accel: bool, tracks: usize) -> Dataset {
    let mut cfg = SimConfig {
        scenario: Scenario::Hover,
        duration: 4.0,
        seed: 2,
        tracks: TrackConfig {
            count: tracks,
            ..TrackConfig::default()
        },
        ..SimConfig::default()
    };
    cfg.imu.accelerometer = accel;
    for e in effects {
        cfg.effects.set(e).unwrap();
    }
    simulate(&cfg).unwrap().0
}

fn write(dir: &Path, ds: &Dataset) -> String {
    dataset::write(dir, ds, true).unwrap();
    dir.to_str().unwrap().to_string()
}

#[test]
fn tracks_of_unknown_frames_are_refused_with_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = write(&tmp.path().join("ds"), &small(&[], true, 50));
    let tracks = std::fs::read_to_string(Path::new(&d).join("tracks.csv")).unwrap();
    std::fs::write(
        Path::new(&d).join("tracks.csv"),
        format!("{tracks}9999,1,10.0,10.0\n"),
    )
    .unwrap();
    for cmd in ["residuals", "diagnose", "auto"] {
        let (code, _, err) = gyrowarp(&["lab", cmd, &d]);
        assert_ne!(code, 0, "{cmd}");
        assert!(
            err.contains("tracks.csv") && err.contains("frame 9999 is not in frames.csv"),
            "{cmd}: {err}"
        );
    }
}

#[test]
fn frames_outside_the_imu_log_are_counted_or_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let mut ds = small(&[], true, 50);
    // The IMU log ends ~1 s after the video: an offset of 2.5 s puts the last frames
    // outside it, one of 100 s every frame.
    ds.camera.time_offset = Some(2.5);
    let d = write(&tmp.path().join("part"), &ds);
    let (code, out, err) = gyrowarp(&["lab", "residuals", &d]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fall outside the IMU log"), "{err}");
    assert!(out.contains("outside the IMU log"), "{out}");
    ds.camera.time_offset = Some(100.0);
    let d = write(&tmp.path().join("all"), &ds);
    let (code, _, err) = gyrowarp(&["lab", "diagnose", &d]);
    assert_ne!(code, 0);
    assert!(
        err.contains("can be predicted")
            && err.contains("outside the IMU log")
            && err.contains("check time_offset"),
        "{err}"
    );
}

#[test]
fn too_few_tracks_and_missing_tracks_say_why() {
    let tmp = tempfile::tempdir().unwrap();
    let mut ds = small(&[], true, 50);
    let keep: Vec<u64> = ds.tracks.iter().map(|o| o.track).take(3).collect();
    ds.tracks.retain(|o| keep.contains(&o.track) && o.frame < 4);
    let d = write(&tmp.path().join("few"), &ds);
    let (code, _, err) = gyrowarp(&["lab", "residuals", &d]);
    assert_ne!(code, 0);
    assert!(
        err.contains("residual pairs") && err.contains("at least 20"),
        "{err}"
    );
    ds.tracks.clear();
    let d = write(&tmp.path().join("none"), &ds);
    let (code, _, err) = gyrowarp(&["lab", "diagnose", &d]);
    assert_ne!(code, 0);
    assert!(
        err.contains("no feature tracks") && err.contains("make_tracks.py"),
        "{err}"
    );
}

#[test]
fn unobservable_unknown_and_outside_the_model_effects_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = write(&tmp.path().join("noacc"), &small(&[], false, 100));
    let out = tmp.path().join("m.toml");
    let o = out.to_str().unwrap();
    let (code, _, err) = gyrowarp(&["lab", "fit", &d, "--add", "g_sensitivity", "--out", o]);
    assert_ne!(code, 0);
    assert!(
        err.contains("g_sensitivity cannot be determined") && err.contains("no accelerometer"),
        "{err}"
    );
    let (code, _, err) = gyrowarp(&["lab", "fit", &d, "--add", "gyro_bais", "--out", o]);
    assert_ne!(code, 0);
    assert!(
        err.contains("unknown effect") && err.contains("gyro_bias"),
        "{err}"
    );
    let (code, _, err) = gyrowarp(&["lab", "fit", &d, "--add", "translation", "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("outside the rotation model"), "{err}");
    assert!(!out.exists());
    // diagnose reports it as not observable, with the reason
    let (code, text, _) = gyrowarp(&["lab", "diagnose", &d]);
    assert_eq!(code, 0);
    assert!(text.contains("no accelerometer columns"), "{text}");
}

#[test]
fn a_model_file_is_never_replaced_by_a_worse_fit_without_saying_so() {
    let tmp = tempfile::tempdir().unwrap();
    let d = write(
        &tmp.path().join("ds"),
        &small(&["time_offset=0.008"], true, 100),
    );
    let model = tmp.path().join("model.toml");
    let m = model.to_str().unwrap();
    let (code, out, err) = gyrowarp(&["lab", "fit", &d, "--add", "time_offset", "--out", m]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("model →"), "{out}");
    let good = std::fs::read_to_string(&model).unwrap();
    assert!(good.contains("fitted = [\"time_offset\"]"), "{good}");
    // From camera.toml, a fit of the wrong effect is worse than model.toml: kept.
    let (code, _, err) = gyrowarp(&["lab", "fit", &d, "--add", "gyro_bias", "--out", m]);
    assert_ne!(code, 0);
    assert!(
        err.contains("fits this recording better") && err.contains("kept"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&model).unwrap(), good);
    // --force replaces it, and says what it replaced.
    let (code, out, err) = gyrowarp(&[
        "lab",
        "fit",
        &d,
        "--add",
        "gyro_bias",
        "--out",
        m,
        "--force",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("replacing") && out.contains("fitted better"),
        "{out}"
    );
    // Refining the input model in place is allowed when it improves or keeps the fit.
    std::fs::write(&model, &good).unwrap();
    let (code, out, err) = gyrowarp(&["lab", "fit", &d, "--model", m, "--add", "readout_time"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("was rms"), "{out}");
    let refined = std::fs::read_to_string(&model).unwrap();
    assert!(
        refined.contains("\"time_offset\", \"readout_time\""),
        "{refined}"
    );
    // An unrelated existing file is not replaced.
    let other = tmp.path().join("notes.toml");
    std::fs::write(&other, "not a model\n").unwrap();
    let (code, _, err) = gyrowarp(&[
        "lab",
        "fit",
        &d,
        "--add",
        "time_offset",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("is not a model for this recording"), "{err}");
}

#[test]
fn residuals_json_and_plots() {
    let tmp = tempfile::tempdir().unwrap();
    let d = write(
        &tmp.path().join("ds"),
        &small(&["gyro_bias=0.01,0,0"], true, 100),
    );
    let plots = tmp.path().join("plots");
    let (code, out, err) = gyrowarp(&[
        "lab",
        "residuals",
        &d,
        "--json",
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "rms_px",
        "by_time",
        "by_row",
        "by_radius",
        "grid",
        "by_rate",
        "by_acceleration",
        "by_gap",
        "worst_frames",
        "worst_tracks",
    ] {
        assert!(v.get(k).is_some(), "{k}");
    }
    for f in [
        "residual_time.png",
        "residual_row.png",
        "quiver.png",
        "histogram.png",
    ] {
        let bytes = std::fs::read(plots.join(f)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
    // the plots are not replaced without --force
    let (code, _, err) = gyrowarp(&["lab", "residuals", &d, "--plots", plots.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("--force"), "{err}");
    // diagnose JSON: the schema
    let (code, out, _) = gyrowarp(&["lab", "diagnose", &d, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["rms_px"].is_number() && v["observations"].is_number() && v["fitted"].is_array());
    let c = &v["candidates"][0];
    assert_eq!(c["effect"], "gyro_bias");
    for k in ["statistic", "p_value", "expected_rms_px", "signature"] {
        assert!(c.get(k).is_some(), "{k}");
    }
    // fit JSON
    let m = tmp.path().join("m.toml");
    let (code, out, err) = gyrowarp(&[
        "lab",
        "fit",
        &d,
        "--add",
        "gyro_bias",
        "--out",
        m.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "rms_before_px",
        "rms_px",
        "heldout_rms_px",
        "model",
        "uncertainty",
    ] {
        assert!(v.get(k).is_some(), "{k}");
    }
    assert!(v["model"]["gyro_bias"].is_array() && v["uncertainty"]["gyro_bias"].is_array());
    assert!(v["model"]["fx"].is_number());
}

/// Step 6 from the command line: `lab fit` writes a model, `warp --model` takes it, and
/// `lab residuals --through-core` shows the core's tables predicting the tracks as well
/// as the lab's f64 model does — and camera.toml's tables far worse.
#[test]
fn a_fitted_model_closes_the_loop_through_the_core() {
    let tmp = tempfile::tempdir().unwrap();
    let d = write(
        &tmp.path().join("ds"),
        &small(&["time_offset=0.01", "distortion=-0.1,0"], true, 80),
    );
    let core = |model: Option<&str>| {
        let mut args = vec!["lab", "residuals", d.as_str(), "--through-core", "--json"];
        if let Some(m) = model {
            args.extend(["--model", m]);
        }
        let (code, out, err) = gyrowarp(&args);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let c = &v["through_core"];
        assert_eq!(c["fusion"], "gyro");
        assert!((c["lab_rms_px"].as_f64().unwrap() - v["rms_px"].as_f64().unwrap()).abs() < 1e-9);
        (
            c["rms_px"].as_f64().unwrap(),
            c["lab_rms_px"].as_f64().unwrap(),
        )
    };
    let (before, _) = core(None);
    let m = tmp.path().join("m.toml");
    let ms = m.to_str().unwrap();
    let (code, _, err) = gyrowarp(&[
        "lab",
        "fit",
        &d,
        "--add",
        "time_offset,distortion",
        "--out",
        ms,
    ]);
    assert_eq!(code, 0, "{err}");
    let w = tmp.path().join("w");
    let (code, _, err) = gyrowarp(&[
        "warp",
        &d,
        "--model",
        ms,
        "--format",
        "bin",
        "--out",
        w.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(w.join("warp.gwmt").exists());
    let (after, lab) = core(Some(ms));
    assert!(
        (after / lab - 1.0).abs() < 0.05,
        "core {after} px, lab {lab} px"
    );
    assert!(before > 3.0 * after, "before {before} px, after {after} px");
    // the filter options need --through-core
    let (code, _, err) = gyrowarp(&["lab", "residuals", &d, "--fusion", "vqf"]);
    assert_ne!(code, 0);
    assert!(err.contains("--through-core"), "{err}");
}

#[test]
fn demo_shows_the_error_fall_and_writes_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let (code, text, err) = gyrowarp(&[
        "demo",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "6",
        "--tracks",
        "100",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("+ time_offset") && text.contains("+ readout_time"),
        "{text}"
    );
    for f in [
        "report.html",
        "model.toml",
        "lab/staircase.png",
        "lab/before/quiver.png",
        "lab/after/residual_row.png",
        "stabilize/bell/spectrum.png",
        "stabilize/gaussian/orientation.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("staircase.png") && html.contains("Diagnosis"));
    // the fitted model as the firmware's constants, in step with model.toml
    let model = dataset::read_camera(&out.join("model.toml")).unwrap();
    let firmware = firmware_model::firmware_model_source(
        &model,
        "model.toml",
        &firmware_model::Sensor::default(),
    )
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("model.rs")).unwrap(),
        firmware.source
    );
    assert!(
        text.contains(&format!("model id {:#010x}", firmware.id)),
        "{text}"
    );
    // the stabilization step: the causal filter reduces the jitter within the crop
    let bell = text
        .lines()
        .find(|l| l.trim_start().starts_with("bell ") && l.contains("jitter above 1 Hz"))
        .unwrap_or_else(|| panic!("{text}"));
    let db: f64 = bell
        .split("): ")
        .nth(1)
        .unwrap()
        .split(" dB")
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(db > 6.0, "{bell}");
    assert!(bell.ends_with("crop violations 0"), "{bell}");
    assert!(html.contains("Stabilization (10 % crop per side)"));
    // step 6: camera.toml's and the fitted model's residuals through the core's tables
    let rms = |line: &str, key: &str| -> f64 {
        let at = line.find(key).unwrap() + key.len();
        line[at..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("through the core's warp tables (gyro"))
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    let (before, after) = (rms(lines[0], "): rms "), rms(lines[1], "): rms "));
    let lab = rms(lines[1], "the lab's f64 rms ");
    assert!((after / lab - 1.0).abs() < 0.05, "{}", lines[1]);
    assert!(before > 3.0 * after, "{text}");
    assert!(html.contains("The fitted model in the core"));
    // a second run replaces its own folder, never another one
    let (code, _, err) = gyrowarp(&[
        "demo",
        "--out",
        tmp.path().to_str().unwrap(),
        "--duration",
        "2",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("not written by `gyrowarp demo`"), "{err}");
}
