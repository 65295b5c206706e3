//! IMU updates per second on the host, per filter, for three implementations side by side:
//!
//! - `core`: the fixed-point `gyrowarp_core` filters (concrete types: `GyroIntegrator`,
//!   `Mahony`, `Madgwick`), rest detection off (`core`) and on (`core_rest`, the default
//!   configuration of the tool);
//! - `reference`: the f64 `gyrowarp_sim::reference` filters, rest detection off and on;
//! - `core_fixed_rate` (Mahony group only): `FixedRateMahony::step`, the core's Mahony at
//!   one fixed period with a first-order step, no timestamps and no rest detector — the
//!   arithmetic closest to ahrs's `update_imu`;
//! - `ahrs_f32`: the `ahrs` crate 0.8 (f32), `Madgwick::update_imu`, `Mahony::update_imu`
//!   and, for the gyro group, `update_gyro` (ahrs's first-order gyro-only step; it has no
//!   separate gyro filter type). ahrs has no rest detection, no timestamps (a fixed
//!   sample period) and integrates with a first-order Euler step, where the core and the
//!   reference use the exact exponential map of the midpoint rate: the comparison is
//!   the cost of one update of each crate's filter, not of identical arithmetic.
//!
//! All three consume the same 10 000 samples (coning motion + gravity + noise at 1 kHz),
//! built once and converted beforehand to each implementation's input type (the core's
//! `ImuSample`, nalgebra f64 vectors, nalgebra f32 vectors), so only the update is
//! timed. Samples are already in camera axes: no calibration is timed. One criterion
//! iteration is one pass over samples 1…9 999 from a filter initialised on sample 0
//! (the filter is rebuilt outside the timed region before each pass), so criterion's
//! `thrpt` line is updates per second and its `time` divided by 9 999 is the time of one
//! update.
//!
//! Run: `cargo bench -p gyrowarp-sim --bench fusion -- --warm-up-time 1 --measurement-time 3`.
//! After the groups the bench prints a table of ns per update and the speed ratios
//! core/ahrs and core/reference, read back from the estimates criterion has just written
//! (`<target>/criterion/<group>/<bench>/new/estimates.json`); a benchmark that was not
//! run in this invocation (filtered out) is shown as "-", never with a stale number.
//!
//! Caveats when reading the numbers:
//! - `ahrs` depends on nalgebra with the `libm-force` feature; cargo unifies features,
//!   so in this bench (dev-dependencies active) the f64 reference's nalgebra also uses
//!   the `libm` crate's sin/cos/atan2 instead of the platform's. The `gyrowarp` binary
//!   (no dev-dependencies) does not.
//! - The timings are wall-clock on whatever machine runs them; on a shared or busy host
//!   they move by tens of percent between runs. Compare ratios from one run, and run on
//!   an idle machine for numbers worth quoting.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::SystemTime;

use criterion::{BatchSize, Criterion, Throughput};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::Normal;

use ahrs::Ahrs;
use gyrowarp_core::fusion::{
    FixedRateMahony, Fusion, FusionParams, GyroIntegrator, Madgwick, MadgwickParams, Mahony,
    MahonyParams, NoCorrection, OrientationFilter, RestParams, Update,
};
use gyrowarp_core::imu::ImuSample;
use gyrowarp_core::math::Vec3;
use gyrowarp_core::time::Duration;
use gyrowarp_sim::reference::{
    GyroFilter, IntegrationParams, MadgwickFilter, MahonyFilter, ReferenceFilter, UpdateOutcome,
};

/// Number of samples (1 kHz: 10 s of motion).
const N: usize = 10_000;
/// Sample period, s.
const DT: f64 = 1e-3;
/// Standard gravity, m/s².
const G: f64 = 9.80665;
/// Criterion group names, one per filter.
const GROUPS: [&str; 3] = ["fusion_gyro", "fusion_mahony", "fusion_madgwick"];
/// Benchmark ids inside each group.
const BENCHES: [&str; 5] = [
    "core",
    "core_rest",
    "reference",
    "reference_rest",
    "ahrs_f32",
];

/// One sample in f64, camera axes: time (s), rate (rad/s), specific force (m/s²).
#[derive(Clone, Copy)]
struct Sample {
    t: f64,
    gyro: [f64; 3],
    accel: [f64; 3],
}

/// The same samples in each implementation's input type.
struct Inputs {
    core: Vec<ImuSample>,
    reference: Vec<(f64, Vector3<f64>, Option<Vector3<f64>>)>,
    ahrs: Vec<(Vector3<f32>, Vector3<f32>)>,
}

/// Coning motion: the body rate turns about z at 2 Hz (a cone of 0.6 rad/s), with a slow
/// yaw of 0.3 rad/s and a 0.5 Hz nod, from a 0.2 rad initial tilt. The true orientation
/// is integrated in f64 with the exact exponential map at 10 kHz; the accelerometer reads
/// R(q)ᵀ ẑ g plus a small linear acceleration; white noise (0.005 rad/s, 0.05 m/s²) and a
/// constant gyro bias (0.002 rad/s) are added. Seeded: every run sees the same samples.
fn generate() -> Vec<Sample> {
    let mut rng = StdRng::seed_from_u64(0x6779_726f);
    let gn = Normal::new(0.0, 0.005).expect("sigma");
    let an = Normal::new(0.0, 0.05).expect("sigma");
    let rate = |t: f64| {
        let w = 2.0 * std::f64::consts::PI * 2.0;
        Vector3::new(
            0.6 * (w * t).cos(),
            0.6 * (w * t).sin() + 0.2 * (std::f64::consts::PI * t).sin(),
            0.3,
        )
    };
    let mut q = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.1, 0.0));
    let sub = 10;
    let mut out = Vec::with_capacity(N);
    for k in 0..N {
        let t = k as f64 * DT;
        if k > 0 {
            for j in 0..sub {
                let tm = t - DT + (j as f64 + 0.5) * DT / sub as f64;
                q *= UnitQuaternion::from_scaled_axis(rate(tm) * (DT / sub as f64));
            }
        }
        let up = q.inverse() * Vector3::z();
        let lin = Vector3::new(0.3 * (3.0 * t).sin(), 0.2 * (2.0 * t).cos(), 0.0);
        let w = rate(t);
        let gyro = [0, 1, 2].map(|i| w[i] + 0.002 + rng.sample(gn));
        let accel = [0, 1, 2].map(|i| up[i] * G + lin[i] + rng.sample(an));
        out.push(Sample { t, gyro, accel });
    }
    out
}

fn inputs(samples: &[Sample]) -> Inputs {
    Inputs {
        core: samples
            .iter()
            .map(|s| ImuSample::from_f64(s.t, s.gyro, Some(s.accel), None))
            .collect(),
        reference: samples
            .iter()
            .map(|s| (s.t, Vector3::from(s.gyro), Some(Vector3::from(s.accel))))
            .collect(),
        ahrs: samples
            .iter()
            .map(|s| {
                (
                    Vector3::from(s.gyro.map(|v| v as f32)),
                    Vector3::from(s.accel.map(|v| v as f32)),
                )
            })
            .collect(),
    }
}

fn fusion_params(rest: bool) -> FusionParams {
    FusionParams {
        rest: rest.then(RestParams::default),
        ..FusionParams::default()
    }
}

fn core_filter<F: OrientationFilter>(mut f: F, input: &Inputs) -> F {
    assert_eq!(f.update(&input.core[0]), Ok(Update::Initialised));
    f
}

fn ref_filter<F: ReferenceFilter>(mut f: F, input: &Inputs) -> F {
    let (t, w, a) = input.reference[0];
    assert_eq!(f.update(t, w, a, None), UpdateOutcome::Initialised);
    f
}

/// The initial orientation ahrs starts from: the reference's alignment on sample 0, so
/// that every implementation starts from the same state.
fn ahrs_q0(input: &Inputs) -> UnitQuaternion<f32> {
    let q = ref_filter(
        GyroFilter::new(IntegrationParams::with_rest_bias(false)),
        input,
    )
    .orientation()
    .into_inner();
    UnitQuaternion::from_quaternion(Quaternion::new(
        q.w as f32, q.i as f32, q.j as f32, q.k as f32,
    ))
}

fn run_core<F: OrientationFilter>(f: &mut F, input: &Inputs) {
    for s in &input.core[1..] {
        black_box(f.update(black_box(s))).ok();
    }
}

fn run_ref<F: ReferenceFilter>(f: &mut F, input: &Inputs) {
    for &(t, w, a) in &input.reference[1..] {
        black_box(f.update(black_box(t), black_box(w), black_box(a), None));
    }
}

const KP: f32 = 0.5;
const KI: f32 = 0.01;
const BETA: f32 = 0.05;

/// Untimed: the core must integrate every sample, and the final orientations of the
/// three implementations are compared (they do the real work on consistent data).
/// Prints one line per filter.
fn sanity(input: &Inputs) {
    // Angle of a* ⊗ b: 2 atan2(|vector part|, |w|), well conditioned at small angles and
    // insensitive to the norm of either input (acos of the dot product is neither).
    let angle = |a: [f64; 4], b: [f64; 4]| {
        let w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
        let v = [
            a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2],
            a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1],
            a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0],
        ];
        2.0 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            .sqrt()
            .atan2(w.abs())
    };
    let core_q = |f: &dyn OrientationFilter| f.orientation().to_f64();
    let ref_q = |q: UnitQuaternion<f64>| [q.w, q.i, q.j, q.k];
    let ahrs_q = |q: &UnitQuaternion<f32>| [q.w as f64, q.i as f64, q.j as f64, q.k as f64];

    let mut c = core_filter(Fusion::new(fusion_params(false), NoCorrection), input);
    for s in &input.core[1..] {
        assert_eq!(c.update(s), Ok(Update::Integrated));
    }
    let mut r = ref_filter(
        GyroFilter::new(IntegrationParams::with_rest_bias(false)),
        input,
    );
    run_ref(&mut r, input);
    let mut a = ahrs::Madgwick::new_with_quat(DT as f32, BETA, ahrs_q0(input));
    let mut qa = ahrs_q(&ahrs_q0(input));
    for (w, _) in &input.ahrs[1..] {
        qa = ahrs_q(a.update_gyro(w));
    }
    eprintln!(
        "sanity gyro:     after {} s, core–reference {:.2e} rad, ahrs–reference {:.2e} rad",
        (N - 1) as f64 * DT,
        angle(core_q(&c), ref_q(r.orientation())),
        angle(qa, ref_q(r.orientation()))
    );

    let mut c = core_filter(
        Mahony::new(fusion_params(false), MahonyParams::default().into()),
        input,
    );
    run_core(&mut c, input);
    let mut r = ref_filter(
        MahonyFilter::new(IntegrationParams::with_rest_bias(false), Default::default()),
        input,
    );
    run_ref(&mut r, input);
    let mut a = ahrs::Mahony::new_with_quat(DT as f32, KP, KI, ahrs_q0(input));
    let mut qa = ahrs_q(&ahrs_q0(input));
    for (w, acc) in &input.ahrs[1..] {
        qa = ahrs_q(a.update_imu(w, acc).expect("non-zero accel"));
    }
    eprintln!(
        "sanity mahony:   after {} s, core–reference {:.2e} rad, ahrs–reference {:.2e} rad",
        (N - 1) as f64 * DT,
        angle(core_q(&c), ref_q(r.orientation())),
        angle(qa, ref_q(r.orientation()))
    );

    let mut c = core_filter(
        Madgwick::new(fusion_params(false), MadgwickParams::default().into()),
        input,
    );
    run_core(&mut c, input);
    let mut r = ref_filter(
        MadgwickFilter::new(IntegrationParams::with_rest_bias(false), Default::default()),
        input,
    );
    run_ref(&mut r, input);
    let mut a = ahrs::Madgwick::new_with_quat(DT as f32, BETA, ahrs_q0(input));
    let mut qa = ahrs_q(&ahrs_q0(input));
    for (w, acc) in &input.ahrs[1..] {
        qa = ahrs_q(a.update_imu(w, acc).expect("non-zero accel"));
    }
    eprintln!(
        "sanity madgwick: after {} s, core–reference {:.2e} rad, ahrs–reference {:.2e} rad",
        (N - 1) as f64 * DT,
        angle(core_q(&c), ref_q(r.orientation())),
        angle(qa, ref_q(r.orientation()))
    );
}

fn benches(c: &mut Criterion, input: &Inputs) {
    let elements = (N - 1) as u64;
    let ref_params = |rest: bool| IntegrationParams::with_rest_bias(rest);
    let q0 = ahrs_q0(input);

    // --- gyro integration -------------------------------------------------------
    let mut g = c.benchmark_group(GROUPS[0]);
    g.throughput(Throughput::Elements(elements));
    for (id, rest) in [("core", false), ("core_rest", true)] {
        let tmpl: GyroIntegrator =
            core_filter(Fusion::new(fusion_params(rest), NoCorrection), input);
        g.bench_function(id, |b| {
            b.iter_batched_ref(
                || tmpl.clone(),
                |f| run_core(f, input),
                BatchSize::SmallInput,
            )
        });
    }
    for (id, rest) in [("reference", false), ("reference_rest", true)] {
        let tmpl = ref_filter(GyroFilter::new(ref_params(rest)), input);
        g.bench_function(id, |b| {
            b.iter_batched_ref(
                || tmpl.clone(),
                |f| run_ref(f, input),
                BatchSize::SmallInput,
            )
        });
    }
    g.bench_function("ahrs_f32", |b| {
        b.iter_batched_ref(
            || ahrs::Madgwick::new_with_quat(DT as f32, BETA, q0),
            |f| {
                for (w, _) in &input.ahrs[1..] {
                    black_box(f.update_gyro(black_box(w)));
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();

    // --- Mahony -----------------------------------------------------------------
    let mut g = c.benchmark_group(GROUPS[1]);
    g.throughput(Throughput::Elements(elements));
    for (id, rest) in [("core", false), ("core_rest", true)] {
        let tmpl = core_filter(
            Mahony::new(fusion_params(rest), MahonyParams::default().into()),
            input,
        );
        g.bench_function(id, |b| {
            b.iter_batched_ref(
                || tmpl.clone(),
                |f| run_core(f, input),
                BatchSize::SmallInput,
            )
        });
    }
    for (id, rest) in [("reference", false), ("reference_rest", true)] {
        let tmpl = ref_filter(
            MahonyFilter::new(ref_params(rest), Default::default()),
            input,
        );
        g.bench_function(id, |b| {
            b.iter_batched_ref(
                || tmpl.clone(),
                |f| run_ref(f, input),
                BatchSize::SmallInput,
            )
        });
    }
    // The FIFO form: one fixed period, the step alone (as ahrs's update_imu).
    let tmpl = core_filter(
        FixedRateMahony::new(
            MahonyParams::default(),
            Duration::from_millis(1),
            Duration::from_millis(100),
        )
        .expect("1 kHz and the default gains are in range"),
        input,
    );
    g.bench_function("core_fixed_rate", |b| {
        b.iter_batched_ref(
            || tmpl,
            |f| {
                for s in &input.core[1..] {
                    let a = s.accel.unwrap_or(Vec3::from_bits([0; 3]));
                    f.step(black_box(&s.gyro), black_box(&a));
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("ahrs_f32", |b| {
        b.iter_batched_ref(
            || ahrs::Mahony::new_with_quat(DT as f32, KP, KI, q0),
            |f| {
                for (w, a) in &input.ahrs[1..] {
                    black_box(f.update_imu(black_box(w), black_box(a)).ok());
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();

    // --- Madgwick ---------------------------------------------------------------
    let mut g = c.benchmark_group(GROUPS[2]);
    g.throughput(Throughput::Elements(elements));
    for (id, rest) in [("core", false), ("core_rest", true)] {
        let tmpl = core_filter(
            Madgwick::new(fusion_params(rest), MadgwickParams::default().into()),
            input,
        );
        g.bench_function(id, |b| {
            b.iter_batched_ref(
                || tmpl.clone(),
                |f| run_core(f, input),
                BatchSize::SmallInput,
            )
        });
    }
    for (id, rest) in [("reference", false), ("reference_rest", true)] {
        let tmpl = ref_filter(
            MadgwickFilter::new(ref_params(rest), Default::default()),
            input,
        );
        g.bench_function(id, |b| {
            b.iter_batched_ref(
                || tmpl.clone(),
                |f| run_ref(f, input),
                BatchSize::SmallInput,
            )
        });
    }
    g.bench_function("ahrs_f32", |b| {
        b.iter_batched_ref(
            || ahrs::Madgwick::new_with_quat(DT as f32, BETA, q0),
            |f| {
                for (w, a) in &input.ahrs[1..] {
                    black_box(f.update_imu(black_box(w), black_box(a)).ok());
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

/// Where criterion writes its results: the same rule as criterion 0.8
/// ($CRITERION_HOME, else $CARGO_TARGET_DIR/criterion, else `cargo metadata`'s target
/// directory, else ./target/criterion).
fn criterion_home() -> PathBuf {
    if let Some(h) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(h);
    }
    if let Some(t) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(t).join("criterion");
    }
    let from_metadata = std::env::var_os("CARGO").and_then(|cargo| {
        let out = std::process::Command::new(cargo)
            .args(["metadata", "--format-version", "1", "--no-deps"])
            .output()
            .ok()?;
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).ok()?;
        Some(PathBuf::from(v.get("target_directory")?.as_str()?))
    });
    from_metadata
        .unwrap_or_else(|| PathBuf::from("target"))
        .join("criterion")
}

/// ns per update of one benchmark, from the estimates criterion wrote in this run
/// (slope when criterion fitted one, else the mean); `None` if it was not run now.
fn ns_per_update(
    home: &std::path::Path,
    group: &str,
    bench: &str,
    since: SystemTime,
) -> Option<f64> {
    let path = home
        .join(group)
        .join(bench)
        .join("new")
        .join("estimates.json");
    let modified = std::fs::metadata(&path).ok()?.modified().ok()?;
    if modified < since {
        return None; // left from an earlier run: not measured now
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).ok()?).ok()?;
    let est = v
        .get("slope")
        .filter(|s| !s.is_null())
        .or_else(|| v.get("mean"))?;
    let ns_per_iter = est.get("point_estimate")?.as_f64()?;
    Some(ns_per_iter / (N - 1) as f64)
}

fn print_ratios(since: SystemTime) {
    let home = criterion_home();
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.1}"));
    let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
        // Speed ratio: > 1 means the core does more updates per second.
        (Some(a), Some(b)) => format!("{:.2}", b / a),
        _ => "-".to_string(),
    };
    println!();
    println!(
        "ns per update (criterion's estimate / {} updates per iteration)",
        N - 1
    );
    println!(
        "{:<10} {:>8} {:>10} {:>10} {:>15} {:>9} {:>10} {:>15}",
        "filter",
        "core",
        "core_rest",
        "reference",
        "reference_rest",
        "ahrs_f32",
        "core/ahrs",
        "core/reference"
    );
    for (group, name) in GROUPS.iter().zip(["gyro", "mahony", "madgwick"]) {
        let v: Vec<Option<f64>> = BENCHES
            .iter()
            .map(|b| ns_per_update(&home, group, b, since))
            .collect();
        println!(
            "{:<10} {:>8} {:>10} {:>10} {:>15} {:>9} {:>10} {:>15}",
            name,
            fmt(v[0]),
            fmt(v[1]),
            fmt(v[2]),
            fmt(v[3]),
            fmt(v[4]),
            ratio(v[0], v[4]),
            ratio(v[0], v[2])
        );
    }
    let fixed = ns_per_update(&home, GROUPS[1], "core_fixed_rate", since);
    let peer = ns_per_update(&home, GROUPS[1], "ahrs_f32", since);
    println!(
        "mahony core_fixed_rate (FixedRateMahony::step, the FIFO form) {} ns, core/ahrs {}",
        fmt(fixed),
        ratio(fixed, peer)
    );
    println!(
        "core/ahrs and core/reference are speed ratios (updates/s of core ÷ updates/s of \
         the other), rest detection off on both sides; ahrs's gyro row is its \
         first-order update_gyro step."
    );
    println!("results read from {}", home.display());
}

fn main() {
    // A second before now: file times on some filesystems have a one-second resolution.
    let since = SystemTime::now() - std::time::Duration::from_secs(1);
    let samples = generate();
    let input = inputs(&samples);
    // criterion draws its plots through plotters, whose text needs the shipped font.
    gyrowarp_sim::metrics::plots::register_font();
    let mut c = Criterion::default().configure_from_args();
    // `cargo test --benches` runs the bench in test mode: check, don't measure.
    let args: Vec<String> = std::env::args().collect();
    let bench_mode = args.iter().any(|a| a == "--bench");
    if bench_mode {
        sanity(&input);
    }
    benches(&mut c, &input);
    c.final_summary();
    if bench_mode {
        print_ratios(since);
    }
}
