//! The `gyrowarp` binary on bad input: every case exits non-zero (or warns) with a
//! message that names the file, the line and the problem — and never panics.

use std::path::Path;

mod common;
use common::gyrowarp;

const CAMERA: &str = "width = 640\nheight = 480\nfx = 500.0\nfy = 500.0\ncx = 319.5\ncy = 239.5\nreadout_time = 0.01\n";

/// A small valid dataset: 2 s of 1 kHz IMU, 30 fps frames.
fn good_imu() -> String {
    let mut s = String::from("t,gx,gy,gz,ax,ay,az\n");
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        s.push_str(&format!(
            "{t},{},0.01,-0.02,0.1,0.0,9.81\n",
            0.3 * (3.0 * t).sin()
        ));
    }
    s
}

fn good_frames() -> String {
    let mut s = String::from("frame,t\n");
    for i in 0..50 {
        s.push_str(&format!("{i},{}\n", 0.1 + i as f64 / 30.0));
    }
    s
}

fn dataset(dir: &Path, imu: &str, frames: &str) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("camera.toml"), CAMERA).unwrap();
    std::fs::write(dir.join("imu.csv"), imu).unwrap();
    std::fs::write(dir.join("frames.csv"), frames).unwrap();
}

/// Replaces line `n` (1-based) of the IMU text.
fn with_imu_line(n: usize, line: &str) -> String {
    let mut lines: Vec<String> = good_imu().lines().map(str::to_string).collect();
    lines[n - 1] = line.to_string();
    lines.join("\n") + "\n"
}

fn expect_error(imu: &str, must_contain: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    dataset(&d, imu, &good_frames());
    for cmd in ["replay", "compare"] {
        let (code, _, err) = gyrowarp(&[cmd, d.to_str().unwrap()]);
        assert_ne!(code, 0, "{cmd} should fail; stderr: {err}");
        assert!(!err.contains("panicked"), "{cmd} panicked: {err}");
        for m in must_contain {
            assert!(err.contains(m), "{cmd}: {m:?} not in {err:?}");
        }
    }
}

#[test]
fn a_good_dataset_replays_and_compares() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    dataset(&d, &good_imu(), &good_frames());
    let (code, out, err) = gyrowarp(&["replay", d.to_str().unwrap(), "--fusion", "gyro"]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "frame,t,qw,qx,qy,qz");
    assert_eq!(lines.len(), 51);
    let (code, out, err) = gyrowarp(&[
        "compare",
        d.to_str().unwrap(),
        "--json",
        "--fusion",
        "mahony",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["samples"], 2000);
    assert!(v["orientation_max_arcsec"].as_f64().unwrap() < 1.0, "{out}");
}

#[test]
fn missing_file_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    dataset(&d, &good_imu(), &good_frames());
    std::fs::remove_file(d.join("frames.csv")).unwrap();
    let (code, _, err) = gyrowarp(&["replay", d.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("frames.csv"), "{err}");
}

#[test]
fn missing_column_is_named() {
    let imu = good_imu().replacen("t,gx,gy,gz", "t,gx,gy,gq", 1);
    expect_error(&imu, &["imu.csv", "gz"]);
}

#[test]
fn non_numeric_field_names_line_and_column() {
    expect_error(
        &with_imu_line(17, "0.015,abc,0,0,0,0,9.81"),
        &["imu.csv:17", "gx", "abc"],
    );
}

#[test]
fn nan_and_infinity_are_rejected_with_their_line() {
    expect_error(
        &with_imu_line(9, "0.007,0,NaN,0,0,0,9.81"),
        &["imu.csv:9", "gy"],
    );
    expect_error(
        &with_imu_line(12, "0.010,0,0,inf,0,0,9.81"),
        &["imu.csv:12", "gz"],
    );
}

#[test]
fn backwards_and_repeated_time_are_rejected() {
    // Line 101 holds t = 0.099; make it go back and repeat.
    expect_error(&with_imu_line(101, "0.05,0,0,0,0,0,9.81"), &["imu.csv:101"]);
    expect_error(
        &with_imu_line(101, "0.098,0,0,0,0,0,9.81"),
        &["imu.csv:101"],
    );
}

#[test]
fn a_long_gap_is_a_warning_with_its_line() {
    // Drop 30 samples after line 501 (t = 0.499): a 31 ms gap in a 1 ms log.
    let lines: Vec<String> = good_imu().lines().map(str::to_string).collect();
    let mut kept: Vec<String> = lines[..501].to_vec();
    kept.extend_from_slice(&lines[531..]);
    let imu = kept.join("\n") + "\n";
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    dataset(&d, &imu, &good_frames());
    let (code, _, err) = gyrowarp(&["replay", d.to_str().unwrap()]);
    assert_eq!(code, 0, "a gap is not fatal: {err}");
    assert!(
        err.contains("warning") && err.contains("imu.csv:502"),
        "{err}"
    );
}

#[test]
fn frames_after_the_imu_log_are_an_error_naming_the_frame() {
    let mut frames = good_frames();
    frames.push_str("50,5.0\n");
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    dataset(&d, &good_imu(), &frames);
    let (code, _, err) = gyrowarp(&["replay", d.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("frame 50"), "{err}");
}

#[test]
fn replay_never_overwrites_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    dataset(&d, &good_imu(), &good_frames());
    let out = tmp.path().join("q.csv");
    std::fs::write(&out, "precious").unwrap();
    let (code, _, err) = gyrowarp(&[
        "replay",
        d.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    let (code, _, _) = gyrowarp(&[
        "replay",
        d.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 0);
    assert!(std::fs::read_to_string(&out)
        .unwrap()
        .starts_with("frame,t,"));
}
