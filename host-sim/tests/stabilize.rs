//! Issue 5's numbers on the simulator's hover and fpv flights (30 s, seed 0) with a 10 %
//! crop, the agreement of the core's filter with its f64 twin, and bad input.
//!
//! Measured (docs/ALGORITHMS.md § Smoother has the table) on the camera's motion (the
//! strapdown of the bias-corrected gyro, what the warp takes; `fusion::CameraMotion`):
//! bell at zero lookahead reduces the jitter above 1 Hz by 20.2 dB on hover and −1.0 dB
//! on fpv, the offline Gaussian by 35.0 and −0.5 dB, the low-pass by 16.3 and 0.8 dB, all
//! with 0 crop violations; a lookahead of 3 frames reaches 20.8 and −0.2 dB, 8 frames
//! 21.5 and 0.9 dB. The issue's 20 dB at zero lookahead is met on hover (seed 0; not on
//! every seed: `hover_on_other_seeds`) and not on fpv: see `issue_target_20_db_on_fpv`
//! (ignored) and `fpv_manoeuvres_leave_no_room_for_20_db`.

use gyrowarp_core::camera::ReadoutDirection;
use gyrowarp_core::math::Quat;
use gyrowarp_core::smoother::HorizonLock;
use gyrowarp_core::smoother::{BellParams, CropParams, Lookahead};
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::Timeline;
use gyrowarp_sim::cli::common::Fusion;
use gyrowarp_sim::cli::stabilize::virtual_path;
use gyrowarp_sim::dataset::Dataset;
use gyrowarp_sim::export::virtual_camera::{core_timeline, ref_camera};
use gyrowarp_sim::export::{self, Smoother, WarpSettings};
use gyrowarp_sim::metrics::spectrum;
use gyrowarp_sim::metrics::{self, Input, Metrics};
use gyrowarp_sim::reference::smoother::bell::middle_row_time;
use gyrowarp_sim::reference::smoother::bell::RefState;
use gyrowarp_sim::reference::smoother::{angle, log_half, Horizon, RefBell, RefBellParams};
use gyrowarp_sim::reference::{self, ReferenceTimeline};
use gyrowarp_sim::simulate::{simulate, Scenario, SimConfig, TrackConfig};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn dataset(s: Scenario) -> Dataset {
    dataset_seed(s, 0)
}

fn dataset_seed(s: Scenario, seed: u64) -> Dataset {
    flight(s, seed, 30.0)
}

/// A simulated flight without feature tracks.
fn flight(s: Scenario, seed: u64, duration: f64) -> Dataset {
    let cfg = SimConfig {
        scenario: s,
        duration,
        seed,
        tracks: TrackConfig {
            count: 0,
            ..TrackConfig::default()
        },
        ..SimConfig::default()
    };
    simulate(&cfg).unwrap().0
}

fn settings(smoother: Smoother) -> WarpSettings {
    WarpSettings::stabilize(Fusion::Mahony, smoother)
}

fn measure(ds: &Dataset, smoother: Smoother) -> Metrics {
    let s = settings(smoother);
    let path = virtual_path(ds, &s, false).unwrap();
    let tl = core_timeline(ds, &s).unwrap();
    let clock = reference::Calibration::from_camera_model(&ds.camera).unwrap();
    let orient = |t: f64| tl.orientation_at(clock.t_imu(t));
    let frames: Vec<f64> = ds.frames.iter().map(|f| f.t).collect();
    metrics::compute(&Input {
        camera: &ref_camera(ds, s.direction),
        margin: 0.1,
        frames: &frames,
        virtual_path: &path,
        orientation: &orient,
        latency_frames: smoother.latency_frames(30.0),
        cell: 16,
    })
    .unwrap()
    .0
}

const BELL: Smoother = Smoother::Bell {
    lookahead: 0,
    horizon: HorizonLock::Off,
};

#[test]
fn bell_removes_the_vibration_and_never_leaves_the_frame() {
    for (scen, min_db) in [(Scenario::Hover, 20.0), (Scenario::Fpv, -2.0)] {
        let ds = dataset(scen);
        let bell = measure(&ds, BELL);
        let gauss = measure(&ds, Smoother::Gaussian { sigma: 0.5 });
        let low = measure(&ds, Smoother::Lowpass { tau: 0.2 });
        println!(
            "{scen}: bell {:.2} dB, lag {:.2} deg, wobble {:.4} px; gaussian {:.2} dB; lowpass {:.2} dB; raw {:.3} deg/s",
            bell.jitter_reduction_db,
            bell.lag_deg,
            bell.wobble_px,
            gauss.jitter_reduction_db,
            low.jitter_reduction_db,
            bell.raw_jitter_deg_s
        );
        for m in [&bell, &gauss, &low] {
            assert_eq!(m.crop_violations, 0, "{scen}: {m:?}");
            assert_eq!(m.crop_overshoot_px, 0.0);
            assert_eq!(m.frames, 900);
        }
        assert!(bell.jitter_reduction_db >= min_db, "{scen}: {bell:?}");
        assert_eq!(bell.latency_frames, 0);
        // The corrected output has no rolling-shutter wobble to speak of.
        assert!(bell.wobble_px < 0.1 && bell.raw_wobble_px > 5.0, "{bell:?}");
        if scen == Scenario::Fpv {
            // Flips and rolls dominate fpv's motion above 1 Hz and no crop-respecting
            // path can smooth them: the Gaussian, which sees the future, does no better.
            assert!(
                (bell.jitter_reduction_db - gauss.jitter_reduction_db).abs() < 3.0,
                "bell {} vs gaussian {}",
                bell.jitter_reduction_db,
                gauss.jitter_reduction_db
            );
        }
    }
}

/// The issue's target on fpv: not met by any smoother (manoeuvres above 1 Hz,
/// `fpv_manoeuvres_leave_no_room_for_20_db`). On hover seed 0 it is met (20.2 dB,
/// asserted in `bell_removes_the_vibration_and_never_leaves_the_frame`); on hover seeds
/// 1–3 bell reads 14.2, 25.5 and 12.6 dB (`hover_on_other_seeds`).
#[test]
#[ignore]
fn issue_target_20_db_on_fpv() {
    let m = measure(&dataset(Scenario::Fpv), BELL);
    assert!(m.jitter_reduction_db >= 20.0, "fpv: {m:?}");
}

/// The same hover numbers on other seeds (not asserted: a record of how much the seed-0
/// numbers depend on the flight). Run with `--ignored --nocapture`.
#[test]
#[ignore]
fn hover_on_other_seeds() {
    for seed in 1..=3 {
        let ds = dataset_seed(Scenario::Hover, seed);
        let k3 = Smoother::Bell {
            lookahead: 3,
            horizon: HorizonLock::Off,
        };
        let [b, l, g] = [BELL, k3, Smoother::Gaussian { sigma: 0.5 }].map(|s| measure(&ds, s));
        println!(
            "hover seed {seed}: raw {:.2} deg/s; bell {:.2} dB, lookahead 3 {:.2} dB, gaussian {:.2} dB; violations {} {} {}",
            b.raw_jitter_deg_s,
            b.jitter_reduction_db,
            l.jitter_reduction_db,
            g.jitter_reduction_db,
            b.crop_violations,
            l.crop_violations,
            g.crop_violations
        );
    }
}

/// The largest rotation of the view the 10 % crop allows at 1280 × 720, f = 900 px: yaw
/// atan(128 / 900) ≈ 8.1° (pitch 4.6°).
const ROOM_DEG: f64 = 8.1;

/// Why 20 dB is out of reach on fpv with a 10 % crop, in numbers: the raw camera's
/// motion above 1 Hz is almost all in the 1–2 Hz band of the flips, rolls and turns (not
/// the vibration), and a path smooth enough to cut it by 20 dB — the camera's own
/// angular velocity through a zero-phase low-pass, which sees the future, with no crop —
/// has to leave the camera by tens of degrees, where the crop has about 8° of room; with
/// the guarantee the offline Gaussian gains nothing.
#[test]
fn fpv_manoeuvres_leave_no_room_for_20_db() {
    let ds = dataset(Scenario::Fpv);
    let s = settings(BELL);
    let tl = core_timeline(&ds, &s).unwrap();
    let clock = reference::Calibration::from_camera_model(&ds.camera).unwrap();
    let orient = |t: f64| tl.orientation_at(clock.t_imu(t));
    let cam = ref_camera(&ds, s.direction);
    let frames: Vec<f64> = ds.frames.iter().map(|f| f.t).collect();
    let tm: Vec<f64> = frames.iter().map(|&t| middle_row_time(&cam, t)).collect();
    let p: Vec<_> = tm.iter().map(|&t| orient(t).unwrap()).collect();
    let run = |path: &[UnitQuaternion<f64>]| {
        metrics::compute(&Input {
            camera: &cam,
            margin: 0.1,
            frames: &frames,
            virtual_path: path,
            orientation: &orient,
            latency_frames: 0,
            cell: 16,
        })
        .unwrap()
    };
    // The raw camera: the share of its > 1 Hz power below 2 Hz.
    let (raw, series) = run(&p);
    let band = |lo: f64, hi: f64| -> f64 {
        series
            .freq
            .iter()
            .zip(&series.raw_power)
            .filter(|(f, _)| **f > lo && **f <= hi)
            .map(|(_, w)| w)
            .sum()
    };
    let share = band(1.0, 2.0) / band(1.0, f64::MAX);
    println!(
        "fpv raw: {:.1} deg/s above 1 Hz, {:.1} % of its power in 1-2 Hz",
        raw.raw_jitter_deg_s,
        100.0 * share
    );
    // Measured: 97.0 %.
    assert!(share > 0.9, "{share}");
    // The path a 20 dB cut needs: the camera's own angular velocity through a zero-phase
    // Gaussian low-pass (σ in frames), integrated; its offset from the camera is the
    // integral of the velocity removed (small-angle, per axis).
    let fps = 30.0;
    let w: Vec<Vector3<f64>> = (1..p.len())
        .map(|k| log_half(&(p[k - 1].inverse() * p[k])) * (2.0 * fps))
        .collect();
    let above = |x: &[Vector3<f64>]| -> f64 {
        (0..3)
            .map(|a| {
                let v: Vec<f64> = x.iter().map(|r| r[a]).collect();
                let (f, pw) = spectrum::power_spectrum(&v, fps);
                spectrum::band_power(&f, &pw, 1.0)
            })
            .sum::<f64>()
            .sqrt()
    };
    let mut reached = false;
    for sigma_s in [0.1, 0.2, 0.3] {
        let sig = sigma_s * fps;
        let r = (3.0 * sig).ceil() as usize;
        let smooth: Vec<Vector3<f64>> = (0..w.len())
            .map(|k| {
                let (mut acc, mut ws) = (Vector3::zeros(), 0.0);
                let lo = k.saturating_sub(r);
                for (j, wj) in w.iter().enumerate().skip(lo).take(k + r + 1 - lo) {
                    let x = (j as f64 - k as f64) / sig;
                    let g = (-0.5 * x * x).exp();
                    acc += wj * g;
                    ws += g;
                }
                acc / ws
            })
            .collect();
        let db = 20.0 * (above(&w) / above(&smooth)).log10();
        let mut off = Vector3::zeros();
        let (mut worst, mut beyond) = (0.0f64, 0usize);
        for (a, b) in smooth.iter().zip(&w) {
            off += (a - b) / fps;
            let d = off.norm().to_degrees();
            worst = worst.max(d);
            beyond += (d > ROOM_DEG) as usize;
        }
        println!(
            "fpv: zero-phase low-pass of the camera's velocity, sigma {sigma_s} s: {db:.1} dB, up to {worst:.0} deg from the camera, {beyond} of 899 frames beyond {ROOM_DEG} deg"
        );
        // Measured: σ 0.1, 0.2, 0.3 s give 3.5, 11.8, 23.0 dB and leave the camera by up
        // to 12°, 34°, 56° (33, 280, 442 frames beyond the crop's room): the one that
        // reaches 20 dB needs far more room than the crop has, on half the frames.
        if db >= 20.0 {
            reached = true;
            assert!(
                worst > 3.0 * ROOM_DEG && beyond > 300,
                "sigma {sigma_s}: {worst} {beyond}"
            );
        }
    }
    assert!(reached, "no low-pass reached 20 dB");
    let guarded = measure(&ds, Smoother::Gaussian { sigma: 0.5 });
    println!(
        "fpv gaussian sigma 0.5 s with the guarantee: {:.2} dB",
        guarded.jitter_reduction_db
    );
    assert!(guarded.jitter_reduction_db < 3.0, "{guarded:?}");
}

/// A lookahead of k frames uses the future: at least as good as k = 0 on both flights,
/// with the same guarantee (0 violations) and k frames of latency.
#[test]
fn lookahead_is_at_least_as_good_as_none() {
    for scen in [Scenario::Hover, Scenario::Fpv] {
        let ds = dataset(scen);
        let none = measure(&ds, BELL);
        for k in [3u16, 8] {
            let m = measure(
                &ds,
                Smoother::Bell {
                    lookahead: k,
                    horizon: HorizonLock::Off,
                },
            );
            println!(
                "{scen}: lookahead {k}: {:.2} dB (k = 0: {:.2} dB), lag {:.2} deg",
                m.jitter_reduction_db, none.jitter_reduction_db, m.lag_deg
            );
            assert_eq!(m.crop_violations, 0, "{scen} k {k}: {m:?}");
            assert_eq!(m.latency_frames, k as usize);
            assert_eq!(m.frames, 900);
            // Measured: hover 19.0 → 19.7 dB (k = 3) → 20.5 dB (k = 8); fpv −0.9 → −0.1 → 1.0 dB.
            assert!(
                m.jitter_reduction_db >= none.jitter_reduction_db,
                "{scen} k {k}: {m:?}"
            );
        }
    }
}

fn to_ref(q: Quat) -> UnitQuaternion<f64> {
    let [w, x, y, z] = q.to_f64();
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// The same orientation samples as the core's Q30 timeline and as an f64 timeline that
/// reads exactly the core's quantised values.
fn twin_timelines(
    entries: &[(f64, UnitQuaternion<f64>)],
) -> (Box<Timeline<65536>>, ReferenceTimeline) {
    let mut tl: Box<Timeline<65536>> = Box::default();
    let mut exact = Vec::with_capacity(entries.len());
    for &(t, q) in entries {
        let c = q.quaternion();
        let q = Quat::from_f64([c.w, c.i, c.j, c.k]).unwrap();
        tl.push(Instant::from_secs_f64(t), q).unwrap();
        exact.push((t, to_ref(q)));
    }
    (tl, ReferenceTimeline::from_entries(exact).unwrap())
}

/// The core's filter against its f64 twin on the same orientation samples (the core's
/// own fusion, given to both): per frame (one step from the core's state) and over the
/// whole run.
#[test]
fn core_filter_agrees_with_its_f64_twin() {
    let ds = dataset(Scenario::Hover);
    let s = settings(BELL);
    let (tl, rtl) = twin_timelines(core_timeline(&ds, &s).unwrap().entries());
    let orient = |t: f64| rtl.orientation_at(t);
    let cam = export::core_camera(&ds.camera, ReadoutDirection::TopToBottom, &ds.frames).unwrap();
    let rcam = ref_camera(&ds, ReadoutDirection::TopToBottom);
    let p = BellParams::with_crop(CropParams::default());
    let mut core: Lookahead<4> = Lookahead::new(&cam, &p, 0).unwrap();
    let mut twin = RefBell::new(&rcam, &RefBellParams::with_margin(0.1)).unwrap();
    let mut free = RefBell::new(&rcam, &RefBellParams::with_margin(0.1)).unwrap();
    let (mut step_max, mut free_max, mut free_sum2) = (0.0f64, 0.0f64, 0.0f64);
    let mut flips = 0usize;
    let n = 300;
    for (k, f) in ds.frames.iter().take(n).enumerate() {
        let out = core
            .push(&cam, Instant::from_secs_f64(f.t), tl.as_ref())
            .unwrap()
            .unwrap()
            .output
            .unwrap();
        let r = twin.update(f.t, &orient).unwrap();
        let e = angle(&(to_ref(out.orientation).inverse() * r.orientation)).to_degrees() * 3600.0;
        step_max = step_max.max(e);
        if (out.protrusion == 0) != (r.protrusion == 0.0) || (out.status as u8) != (r.status as u8)
        {
            flips += 1;
        }
        let fr = free.update(f.t, &orient).unwrap();
        let ef = angle(&(to_ref(out.orientation).inverse() * fr.orientation)).to_degrees() * 3600.0;
        free_max = free_max.max(ef);
        free_sum2 += ef * ef;
        // Next frame: the twin starts from the core's state.
        twin.state = Some(RefState {
            v: to_ref(out.orientation),
            dv: to_ref(out.velocity),
            p: Some(to_ref(out.physical)),
            t: f.t,
            moving: k > 0,
        });
    }
    let free_rms = (free_sum2 / n as f64).sqrt();
    println!(
        "one step: max {step_max:.4} arcsec ({flips} decisions differ); free run: max {free_max:.3} arcsec, rms {free_rms:.3} arcsec"
    );
    // Measured: 0.001 arcsec one step, 0.066 arcsec over the run.
    assert!(step_max < 0.05, "{step_max}");
    assert!(free_max < 1.0 && free_rms < 0.5, "{free_max} {free_rms}");
}

/// A banked turn at 1 kHz over 12 s: a level camera looking north banks (a roll about
/// its optical axis) to `bank_deg` between t = 2 and 3 s (minimum jerk), turns at
/// 0.3 rad/s about the vertical while banked, levels out between 8 and 9 s; a 0.1° 11 Hz
/// pitch shake throughout.
fn banked_turn(bank_deg: f64) -> Vec<(f64, UnitQuaternion<f64>)> {
    use nalgebra::Vector3;
    let level = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    let ease = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
    };
    let mut yaw = 0.0;
    (0..=12_000)
        .map(|i| {
            let t = i as f64 * 1e-3;
            let s = ease(t - 2.0) - ease(t - 8.0);
            yaw += 0.3 * s * 1e-3;
            let shake = 0.1f64.to_radians() * (2.0 * std::f64::consts::PI * 11.0 * t).sin();
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
                * level
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), bank_deg.to_radians() * s)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), shake);
            (t, q)
        })
        .collect()
}

/// The horizon's tilt in a view R_wc, deg: the angle of the image's x axis to the
/// horizontal, atan2(u_x, −u_y) with u = R_wcᵀ ẑ the up direction in camera axes.
fn tilt_deg(q: &UnitQuaternion<f64>) -> f64 {
    let u = q.inverse() * nalgebra::Vector3::z();
    u.x.atan2(-u.y).to_degrees()
}

/// Horizon lock through a banked turn: a bank the 10 % crop can absorb is levelled; a
/// steeper one is levelled as far as the crop allows and no further (0 violations); the
/// f64 twin agrees with the core.
#[test]
fn horizon_lock_levels_a_banked_turn_within_the_crop() {
    let ds = flight(Scenario::Static, SimConfig::default().seed, 11.5);
    let cam = export::core_camera(&ds.camera, ReadoutDirection::TopToBottom, &ds.frames).unwrap();
    let rcam = ref_camera(&ds, ReadoutDirection::TopToBottom);
    let frames: Vec<f64> = ds.frames.iter().map(|f| f.t).filter(|&t| t > 0.1).collect();
    // Measured: 3° → at most 0.09° left; 15° → at most 6.78° left (the crop's room for
    // roll at 16:9 is about 8°); the twin within 0.03 arcsec over the run.
    for (bank, max_out) in [(3.0f64, 0.2f64), (15.0, 7.5)] {
        let (tl, rtl) = twin_timelines(&banked_turn(bank));
        let orient = |t: f64| rtl.orientation_at(t);
        let mut p = BellParams::with_crop(CropParams::default());
        p.horizon = HorizonLock::Roll;
        let mut core: Lookahead<4> = Lookahead::new(&cam, &p, 0).unwrap();
        let mut rp = RefBellParams::with_margin(0.1);
        rp.horizon = Horizon::Roll;
        let mut twin = RefBell::new(&rcam, &rp).unwrap();
        let (mut path, mut twin_max, mut hold_max, mut phys_min) =
            (Vec::new(), 0.0f64, 0.0f64, f64::MAX);
        for &t in &frames {
            let o = core
                .push(&cam, Instant::from_secs_f64(t), tl.as_ref())
                .unwrap()
                .unwrap()
                .output
                .unwrap();
            let r = twin.update(t, &orient).unwrap();
            let v = to_ref(o.orientation);
            twin_max = twin_max.max(angle(&(v.inverse() * r.orientation)).to_degrees() * 3600.0);
            if (4.0..7.5).contains(&t) {
                // The bank held: the output's tilt against the camera's.
                hold_max = hold_max.max(tilt_deg(&v).abs());
                phys_min = phys_min.min(tilt_deg(&to_ref(o.physical)).abs());
            }
            path.push(v);
        }
        let m = metrics::compute(&Input {
            camera: &rcam,
            margin: 0.1,
            frames: &frames,
            virtual_path: &path,
            orientation: &orient,
            latency_frames: 0,
            cell: 16,
        })
        .unwrap()
        .0;
        println!(
            "bank {bank} deg: output tilt at most {hold_max:.3} deg (camera {phys_min:.2} deg), {} violations, twin {twin_max:.3} arcsec",
            m.crop_violations
        );
        assert_eq!(m.crop_violations, 0, "bank {bank}: {m:?}");
        assert!(phys_min > bank - 0.3, "{phys_min}");
        assert!(hold_max < max_out, "bank {bank}: {hold_max}");
        assert!(twin_max < 10.0, "bank {bank}: {twin_max} arcsec");
    }
}

fn gyrowarp(args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrowarp"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Bad input: a clear error, never a panic and never a crop that leaves the frame.
#[test]
fn bad_input_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ds");
    let mut cfg = SimConfig {
        duration: 2.0,
        tracks: TrackConfig {
            count: 0,
            ..TrackConfig::default()
        },
        ..SimConfig::default()
    };
    cfg.scenario = Scenario::Hover;
    let (mut ds, _) = simulate(&cfg).unwrap();
    gyrowarp_sim::dataset::write(&d, &ds, true).unwrap();
    let dir = d.to_str().unwrap();
    for (args, want) in [
        (vec!["--crop", "0"], "(0, 0.45]"),
        (vec!["--crop", "0.46"], "(0, 0.45]"),
        (vec!["--crop=-0.1"], "(0, 0.45]"),
        (vec!["--lookahead", "33"], "at most 32"),
        (vec!["--smoother", "gaussian", "--sigma", "0"], "positive"),
        (
            vec!["--smoother", "lowpass", "--lookahead", "2"],
            "bell only",
        ),
    ] {
        let mut a = vec!["stabilize", dir];
        a.extend(args.iter().copied());
        let (code, err) = gyrowarp(&a);
        assert_ne!(code, 0, "{a:?}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{a:?}: {err}"
        );
        let mut w = vec!["warp", dir, "--format", "csv", "--out"];
        let out = tmp.path().join("w");
        w.push(out.to_str().unwrap());
        w.extend(args.iter().copied());
        if !args.contains(&"--sigma") {
            let (code, err) = gyrowarp(&w);
            assert_ne!(code, 0, "{w:?}");
            assert!(err.contains(want), "{w:?}: {err}");
        }
    }
    // Frames before the IMU log: an error naming the frame.
    for f in &mut ds.frames {
        f.t -= 0.6; // the first frames now start before the IMU log (t = 0)
    }
    let d2 = tmp.path().join("early");
    gyrowarp_sim::dataset::write(&d2, &ds, true).unwrap();
    for sm in ["bell", "gaussian", "lowpass"] {
        let (code, err) = gyrowarp(&["stabilize", d2.to_str().unwrap(), "--smoother", sm]);
        assert_ne!(code, 0, "{sm}");
        assert!(
            !err.contains("panicked") && err.contains("IMU"),
            "{sm}: {err}"
        );
    }
    // A good run: JSON with the issue's keys.
    let (code, err) = gyrowarp(&["stabilize", dir, "--json"]);
    assert_eq!(code, 0, "{err}");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrowarp"))
        .args(["stabilize", dir, "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "jitter_deg_s",
        "jitter_px_per_frame",
        "jitter_reduction_db",
        "stability",
        "crop_violations",
        "crop_overshoot_px",
        "latency_frames",
        "lag_deg",
        "wobble_px",
    ] {
        assert!(v.get(k).is_some_and(|x| x.is_number()), "{k}: {v}");
    }
    assert_eq!(v["crop_violations"], 0);
}

/// `stabilize --reference --horizon-lock`: the f64 twin levels against the core's up
/// direction in the motion's frame (`core_motion`), read at the same sample as the
/// streaming core, so it follows the core's path. Measured: 0.06 arcsec over 8 s of
/// hover (against the world's ẑ instead: 29 477 arcsec, the motion frame's start-up tilt).
#[test]
fn the_twin_levels_against_the_cores_up() {
    let ds = flight(Scenario::Hover, SimConfig::default().seed, 8.0);
    let s = settings(Smoother::Bell {
        lookahead: 0,
        horizon: HorizonLock::Roll,
    });
    let core = virtual_path(&ds, &s, false).unwrap();
    let twin = virtual_path(&ds, &s, true).unwrap();
    let worst = core
        .iter()
        .zip(&twin)
        .map(|(a, b)| angle(&(a.inverse() * b)).to_degrees() * 3600.0)
        .fold(0.0f64, f64::max);
    println!(
        "horizon-locked twin vs core: at most {worst:.3} arcsec over {} frames",
        core.len()
    );
    assert!(worst < 1.0, "{worst} arcsec");
}
