//! `gyrowarp bench-fusion [DIR]`: every orientation filter on the BROAD trials, against
//! the optical reference, with the peers run side by side on the same samples.
//!
//! Filters: gyro, mahony, madgwick, vqf, each as the fixed-point core and as the f64
//! reference (default parameters, rest/online bias on); peers: `vqf-rs` 0.3 (the port
//! of the authors' VQF), `ahrs` 0.8 Madgwick (β = 0.12) and Mahony (k_p = 0.5, k_i = 0),
//! `imu-fusion` 0.2 (x-io Fusion: gain 0.5, 10° acceleration and magnetic rejection,
//! 5 s recovery). The peers are regular dependencies of the host tool, not
//! dev-dependencies, because this command — part of the shipped CLI — runs them; none of
//! them is linked into the core or the firmware. 6D runs use gyro + accelerometer; 9D
//! runs add the magnetometer (vqf, madgwick and the peers; mahony and gyro have no
//! magnetometer term in gyrowarp). `mahony-fixed-rate` is the FIFO form of Mahony
//! (`FixedRateMahony`, default gains, BROAD's period; no rest detector) and its f64 twin:
//! the arithmetic of the `ahrs` Mahony. Metric: [`crate::broad::metric`]. No parameter
//! is set per trial.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use gyrowarp_core::fusion::{
    AnyFilter, FilterKind, FusionParams, GyroSample, MahonyParams, OrientationFilter,
};
use gyrowarp_core::imu::ImuSample;
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use super::common::progress;
use crate::broad::{list_trials, read_trial, trial_errors, ErrorAngles, Trial, BROAD_RATE_HZ};
use crate::core_run::fixed_rate_mahony_pair;
use crate::reference::fusion::{
    FilterKind as RefKind, FilterParams, GyroSampling, IntegrationParams, ReferenceFilter,
    VqfFilter, VqfParams,
};

/// Arguments of `bench-fusion`.
#[derive(Debug, Args)]
pub struct BenchFusionArgs {
    /// Folder of BROAD trials (`*.csv.gz`).
    #[arg(default_value = "../shared/broad")]
    pub dir: PathBuf,
    /// Expected sample rate, Hz.
    #[arg(long, default_value_t = BROAD_RATE_HZ)]
    pub rate: f64,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Integrate gyrowarp's filters with the midpoint of two samples (DESIGN.md's
    /// instant-rate convention) instead of the newest sample. BROAD's gyro samples are
    /// interval means — every peer integrates them held — so the default holds them too.
    #[arg(long)]
    pub midpoint: bool,
}

/// How the benchmark feeds gyrowarp's filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchOptions {
    /// Expected sample rate, Hz.
    pub rate: f64,
    /// Integrate with the midpoint (instant-rate samples) instead of the newest sample.
    pub midpoint: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            rate: BROAD_RATE_HZ,
            midpoint: false,
        }
    }
}

fn core_params(midpoint: bool) -> FusionParams {
    FusionParams {
        gyro_sample: if midpoint {
            GyroSample::Instant
        } else {
            GyroSample::IntervalMean
        },
        ..FusionParams::default()
    }
}

fn ref_params(midpoint: bool) -> IntegrationParams {
    IntegrationParams {
        gyro_sampling: if midpoint {
            GyroSampling::Instant
        } else {
            GyroSampling::IntervalMean
        },
        ..IntegrationParams::default()
    }
}

/// Who computed an estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Impl {
    /// gyrowarp's fixed-point core.
    Fixed,
    /// gyrowarp's f64 reference.
    F64,
    /// Another crate.
    Peer,
}

/// One estimator's result on one trial.
#[derive(Debug, Clone, Serialize)]
pub struct Result1 {
    /// Filter name.
    pub filter: String,
    /// Implementation.
    pub implementation: Impl,
    /// 6D errors (heading offset removed).
    pub six_d: ErrorAngles,
    /// 9D errors, where a magnetometer is used.
    pub nine_d: Option<ErrorAngles>,
    /// Host time per sample, ns (the 9D run when there is one).
    pub ns_per_sample: f64,
}

/// One trial's results.
#[derive(Debug, Clone, Serialize)]
pub struct TrialResult {
    /// Trial name.
    pub trial: String,
    /// Samples in the trial.
    pub samples: usize,
    /// Samples evaluated (movement = 1, reference present).
    pub evaluated: usize,
    /// Per estimator.
    pub results: Vec<Result1>,
}

/// Mean over trials for one estimator.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Filter name.
    pub filter: String,
    /// Implementation.
    pub implementation: Impl,
    /// Mean 6D errors.
    pub six_d: ErrorAngles,
    /// Mean 9D errors.
    pub nine_d: Option<ErrorAngles>,
    /// Mean host time per sample, ns.
    pub ns_per_sample: f64,
}

/// The whole benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Per trial.
    pub trials: Vec<TrialResult>,
    /// Means over the trials.
    pub summary: Vec<Summary>,
}

/// (6D, 9D) orientation per sample, IMU-to-ENU [w, x, y, z].
type Run = (Vec<[f64; 4]>, Option<Vec<[f64; 4]>>);

fn uq(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn core_run(kind: FilterKind, tr: &Trial, mag: bool, midpoint: bool) -> Run {
    let mut f = AnyFilter::with_params(kind, core_params(midpoint));
    let mut q6 = Vec::with_capacity(tr.len());
    let mut q9 = Vec::with_capacity(tr.len());
    for k in 0..tr.len() {
        let m = mag.then_some(tr.mag[k]);
        let s = ImuSample::from_f64(tr.t[k], tr.gyro[k], Some(tr.accel[k]), m);
        let _ = f.update(&s);
        match &f {
            AnyFilter::Vqf(v) => {
                q6.push(v.orientation_6d().to_f64());
                q9.push(v.orientation_9d().to_f64());
            }
            other => {
                let q = other.orientation().to_f64();
                q6.push(q);
                q9.push(q);
            }
        }
    }
    (q6, mag.then_some(q9))
}

fn ref_run(kind: RefKind, tr: &Trial, mag: bool, midpoint: bool) -> Run {
    let v = |k: usize, a: &[[f64; 3]]| Vector3::from(a[k]);
    if kind == RefKind::Vqf {
        let mut f = VqfFilter::new(ref_params(midpoint), VqfParams::default());
        let mut q6 = Vec::with_capacity(tr.len());
        let mut q9 = Vec::with_capacity(tr.len());
        for k in 0..tr.len() {
            let m = mag.then(|| v(k, &tr.mag));
            f.update(tr.t[k], v(k, &tr.gyro), Some(v(k, &tr.accel)), m);
            q6.push(uq(&f.orientation_6d()));
            q9.push(uq(&f.orientation_9d()));
        }
        return (q6, mag.then_some(q9));
    }
    let mut f = kind.build_with(&FilterParams {
        integration: ref_params(midpoint),
        ..FilterParams::default()
    });
    let mut q = Vec::with_capacity(tr.len());
    for k in 0..tr.len() {
        let m = mag.then(|| v(k, &tr.mag));
        f.update(tr.t[k], v(k, &tr.gyro), Some(v(k, &tr.accel)), m);
        q.push(uq(&f.orientation()));
    }
    if mag {
        (q.clone(), Some(q))
    } else {
        (q, None)
    }
}

fn vqf_rs_run(tr: &Trial, dt: f64) -> Run {
    let mut f = vqf_rs::VQF::new(dt, None, None, None);
    let mut q6 = Vec::with_capacity(tr.len());
    let mut q9 = Vec::with_capacity(tr.len());
    for k in 0..tr.len() {
        f.update(tr.gyro[k], tr.accel[k], Some(tr.mag[k]));
        let a = f.quat_6d();
        let b = f.quat_9d();
        q6.push([a.0, a.1, a.2, a.3]);
        q9.push([b.0, b.1, b.2, b.3]);
    }
    (q6, Some(q9))
}

/// The longest interval the fixed-rate Mahony (core and twin) integrates as one period;
/// a longer one holds the orientation (the core's `max_dt`).
const FIXED_RATE_MAX_DT: f64 = 0.1;

/// The fixed-rate Mahony (6D), the core's (`fixed`) or its f64 twin's, at the period
/// `dt`, from [`fixed_rate_mahony_pair`], on the samples as the core reads them. A period
/// the core refuses (an ODR of 128 Hz or less) gives NaN orientations, which the metric
/// reports.
fn fixed_rate_run(tr: &Trial, dt: f64, fixed: bool) -> Vec<[f64; 4]> {
    let period = gyrowarp_core::time::Duration::from_secs_f64(dt);
    let max_dt = gyrowarp_core::time::Duration::from_secs_f64(FIXED_RATE_MAX_DT);
    let Ok((mut core, mut twin)) = fixed_rate_mahony_pair(MahonyParams::DEFAULT, period, max_dt)
    else {
        return vec![[f64::NAN; 4]; tr.len()];
    };
    (0..tr.len())
        .map(|k| {
            let s = ImuSample::from_f64(tr.t[k], tr.gyro[k], Some(tr.accel[k]), None);
            if fixed {
                let _ = core.update(&s);
                core.orientation().to_f64()
            } else {
                let a = s.accel.map(|a| Vector3::from(a.to_f64()));
                twin.update(tr.t[k], Vector3::from(s.gyro.to_f64()), a);
                uq(&twin.orientation())
            }
        })
        .collect()
}

/// Rz(90°): from ahrs's north-west-up earth frame to ENU.
const NWU_TO_ENU: [f64; 4] = [
    std::f64::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    std::f64::consts::FRAC_1_SQRT_2,
];

fn ahrs_run(tr: &Trial, dt: f64, madgwick: bool, mag: bool) -> Vec<[f64; 4]> {
    use ahrs::Ahrs;
    let mut mw = ahrs::Madgwick::new(dt, 0.12);
    let mut mh = ahrs::Mahony::new(dt, 0.5, 0.0);
    let mut out = Vec::with_capacity(tr.len());
    for k in 0..tr.len() {
        let g = Vector3::from(tr.gyro[k]);
        let a = Vector3::from(tr.accel[k]);
        let m = Vector3::from(tr.mag[k]);
        let f: &mut dyn Ahrs<f64> = if madgwick { &mut mw } else { &mut mh };
        let _ = if mag {
            f.update(&g, &a, &m)
        } else {
            f.update_imu(&g, &a)
        };
        let q = if madgwick { mw.quat } else { mh.quat };
        let q = uq(&q);
        out.push(if mag {
            crate::broad::metric::qmul(NWU_TO_ENU, q)
        } else {
            q
        });
    }
    out
}

fn imu_fusion_run(tr: &Trial, dt: f64, mag: bool) -> Vec<[f64; 4]> {
    use imu_fusion::{Fusion, FusionAhrsSettings, FusionConvention, FusionVector};
    let mut s = FusionAhrsSettings::new();
    s.convention = FusionConvention::ENU;
    s.gain = 0.5;
    s.acc_rejection = 10.0;
    s.mag_rejection = 10.0;
    let rate = (1.0 / dt).round() as u32;
    s.recovery_trigger_period = 5 * rate as i32;
    let mut f = Fusion::new(rate, s);
    let mut out = Vec::with_capacity(tr.len());
    let v = |a: [f64; 3], k: f64| {
        FusionVector::new((a[0] * k) as f32, (a[1] * k) as f32, (a[2] * k) as f32)
    };
    for k in 0..tr.len() {
        let g = v(tr.gyro[k], 180.0 / std::f64::consts::PI);
        let a = v(tr.accel[k], 1.0 / 9.80665);
        if mag {
            f.update_by_duration_seconds(g, a, v(tr.mag[k], 1.0), dt as f32);
        } else {
            f.update_no_mag_by_duration_seconds(g, a, dt as f32);
        }
        let q = f.quaternion();
        out.push([q.w as f64, q.x as f64, q.y as f64, q.z as f64]);
    }
    out
}

/// The estimators, in table order: (label, implementation, uses a magnetometer run).
const ESTIMATORS: [(&str, Impl); 15] = [
    ("gyro", Impl::Fixed),
    ("mahony", Impl::Fixed),
    ("madgwick", Impl::Fixed),
    ("vqf", Impl::Fixed),
    ("mahony-fixed-rate", Impl::Fixed),
    ("gyro", Impl::F64),
    ("mahony", Impl::F64),
    ("madgwick", Impl::F64),
    ("vqf", Impl::F64),
    ("mahony-fixed-rate", Impl::F64),
    ("vqf-rs", Impl::Peer),
    ("ahrs-madgwick", Impl::Peer),
    ("ahrs-mahony", Impl::Peer),
    ("imu-fusion", Impl::Peer),
    ("", Impl::Peer),
];

fn estimators() -> &'static [(&'static str, Impl)] {
    &ESTIMATORS[..14]
}

/// Runs one estimator; returns (6D run, 9D run, ns per sample).
fn run_one(label: &str, imp: Impl, tr: &Trial, opt: &BenchOptions) -> (Run, f64) {
    let dt = 1.0 / opt.rate;
    let mp = opt.midpoint;
    let start = Instant::now();
    let (six, nine, runs) = match (label, imp) {
        ("mahony-fixed-rate", imp) => (fixed_rate_run(tr, dt, imp == Impl::Fixed), None, 1.0),
        (name, Impl::Fixed) => {
            let kind = FilterKind::from_name(name).unwrap_or(FilterKind::Gyro);
            match kind {
                FilterKind::Vqf => {
                    let (a, b) = core_run(kind, tr, true, mp);
                    (a, b, 1.0)
                }
                FilterKind::Madgwick => {
                    let (a, _) = core_run(kind, tr, false, mp);
                    let (_, b) = core_run(kind, tr, true, mp);
                    (a, b, 2.0)
                }
                _ => (core_run(kind, tr, false, mp).0, None, 1.0),
            }
        }
        (name, Impl::F64) => {
            let kind: RefKind = name.parse().unwrap_or(RefKind::Gyro);
            match kind {
                RefKind::Vqf => {
                    let (a, b) = ref_run(kind, tr, true, mp);
                    (a, b, 1.0)
                }
                RefKind::Madgwick => {
                    let (a, _) = ref_run(kind, tr, false, mp);
                    let (_, b) = ref_run(kind, tr, true, mp);
                    (a, b, 2.0)
                }
                _ => (ref_run(kind, tr, false, mp).0, None, 1.0),
            }
        }
        ("vqf-rs", _) => {
            let (a, b) = vqf_rs_run(tr, dt);
            (a, b, 1.0)
        }
        ("ahrs-madgwick", _) => (
            ahrs_run(tr, dt, true, false),
            Some(ahrs_run(tr, dt, true, true)),
            2.0,
        ),
        ("ahrs-mahony", _) => (
            ahrs_run(tr, dt, false, false),
            Some(ahrs_run(tr, dt, false, true)),
            2.0,
        ),
        _ => (
            imu_fusion_run(tr, dt, false),
            Some(imu_fusion_run(tr, dt, true)),
            2.0,
        ),
    };
    let ns = start.elapsed().as_nanos() as f64 / (runs * tr.len().max(1) as f64);
    ((six, nine), ns)
}

/// Benchmarks every estimator on one trial.
pub fn bench_trial(tr: &Trial, opt: &BenchOptions, pb: &indicatif::ProgressBar) -> TrialResult {
    let mut results = Vec::new();
    let mut evaluated = 0;
    for &(label, imp) in estimators() {
        let ((six, nine), ns) = run_one(label, imp, tr, opt);
        let e6 = trial_errors(&six, &tr.q_ref, &tr.movement, true);
        evaluated = e6.samples;
        let e9 = nine.map(|q| trial_errors(&q, &tr.q_ref, &tr.movement, false).rmse);
        results.push(Result1 {
            filter: label.to_string(),
            implementation: imp,
            six_d: e6.rmse,
            nine_d: e9,
            ns_per_sample: ns,
        });
        pb.inc(1);
    }
    TrialResult {
        trial: tr.name.clone(),
        samples: tr.len(),
        evaluated,
        results,
    }
}

fn mean(v: impl Iterator<Item = ErrorAngles>) -> ErrorAngles {
    let (mut s, mut n) = (ErrorAngles::default(), 0.0);
    for e in v {
        s.total += e.total;
        s.heading += e.heading;
        s.inclination += e.inclination;
        n += 1.0;
    }
    if n > 0.0 {
        s.total /= n;
        s.heading /= n;
        s.inclination /= n;
    }
    s
}

/// Means over trials.
pub fn summarise(trials: &[TrialResult]) -> Vec<Summary> {
    let Some(first) = trials.first() else {
        return Vec::new();
    };
    (0..first.results.len())
        .map(|i| {
            let r = &first.results[i];
            let nine = r
                .nine_d
                .map(|_| mean(trials.iter().filter_map(|t| t.results[i].nine_d)));
            Summary {
                filter: r.filter.clone(),
                implementation: r.implementation,
                six_d: mean(trials.iter().map(|t| t.results[i].six_d)),
                nine_d: nine,
                ns_per_sample: trials
                    .iter()
                    .map(|t| t.results[i].ns_per_sample)
                    .sum::<f64>()
                    / trials.len() as f64,
            }
        })
        .collect()
}

fn label(r: &Result1) -> String {
    match r.implementation {
        Impl::Fixed => r.filter.clone(),
        Impl::F64 => format!("{}/f64", r.filter),
        Impl::Peer => r.filter.clone(),
    }
}

/// The report as text tables.
pub fn render(rep: &BenchReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let Some(first) = rep.trials.first() else {
        return s;
    };
    let _ = writeln!(
        s,
        "6D RMSE per trial, degrees: total/inclination (mean heading offset removed)"
    );
    let _ = write!(s, "{:<44}", "trial");
    for r in &first.results {
        let _ = write!(s, " {:>13}", label(r));
    }
    let _ = writeln!(s);
    for t in &rep.trials {
        let _ = write!(s, "{:<44}", t.trial);
        for r in &t.results {
            let _ = write!(
                s,
                " {:>13}",
                format!("{:.2}/{:.2}", r.six_d.total, r.six_d.inclination)
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "\n9D total RMSE per trial, degrees (magnetometer used)");
    let _ = write!(s, "{:<44}", "trial");
    for r in first.results.iter().filter(|r| r.nine_d.is_some()) {
        let _ = write!(s, " {:>13}", label(r));
    }
    let _ = writeln!(s);
    for t in &rep.trials {
        let _ = write!(s, "{:<44}", t.trial);
        for r in t.results.iter().filter_map(|r| r.nine_d) {
            let _ = write!(s, " {:>13.2}", r.total);
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "\nmean over {} trials, degrees", rep.trials.len());
    let _ = writeln!(
        s,
        "{:<16} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
        "filter", "impl", "6D total", "6D incl", "9D total", "9D head", "9D incl", "ns/sample"
    );
    for m in &rep.summary {
        let imp = match m.implementation {
            Impl::Fixed => "fixed",
            Impl::F64 => "f64",
            Impl::Peer => "peer",
        };
        let nine = |f: fn(&ErrorAngles) -> f64| {
            m.nine_d
                .map_or("-".to_string(), |e| format!("{:.3}", f(&e)))
        };
        let _ = writeln!(
            s,
            "{:<16} {:>6} {:>9.3} {:>9.3} {:>9} {:>9} {:>9} {:>10.0}",
            m.filter,
            imp,
            m.six_d.total,
            m.six_d.inclination,
            nine(|e| e.total),
            nine(|e| e.heading),
            nine(|e| e.inclination),
            m.ns_per_sample
        );
    }
    let _ = writeln!(
        s,
        "\nfixed − f64 (6D total, degrees): mean difference, largest per-trial difference"
    );
    for m in rep
        .summary
        .iter()
        .filter(|m| m.implementation == Impl::Fixed)
    {
        let idx = |imp: Impl| {
            first
                .results
                .iter()
                .position(|r| r.filter == m.filter && r.implementation == imp)
        };
        if let (Some(a), Some(b)) = (idx(Impl::Fixed), idx(Impl::F64)) {
            let d: Vec<f64> = rep
                .trials
                .iter()
                .map(|t| t.results[a].six_d.total - t.results[b].six_d.total)
                .collect();
            let md = d.iter().sum::<f64>() / d.len() as f64;
            let mx = d.iter().fold(0.0f64, |x, v| x.max(v.abs()));
            let _ = writeln!(s, "{:<16} {:>+9.4} {:>9.4}", m.filter, md, mx);
        }
    }
    s
}

/// Runs the benchmark over every trial of `dir`; `None` when BROAD is not there.
pub fn bench_dir(dir: &Path, opt: &BenchOptions) -> anyhow::Result<Option<BenchReport>> {
    if !dir.is_dir() {
        return Ok(None);
    }
    let files = list_trials(dir)?;
    if files.is_empty() {
        return Ok(None);
    }
    let pb = progress((files.len() * estimators().len()) as u64, "bench-fusion");
    let mut trials = Vec::new();
    for f in &files {
        let tr = read_trial(f, opt.rate)?;
        pb.set_message(tr.name.chars().take(12).collect::<String>());
        trials.push(bench_trial(&tr, opt, &pb));
    }
    pb.finish_and_clear();
    let summary = summarise(&trials);
    Ok(Some(BenchReport { trials, summary }))
}

/// Runs `bench-fusion`.
pub fn run(a: &BenchFusionArgs) -> anyhow::Result<()> {
    let opt = BenchOptions {
        rate: a.rate,
        midpoint: a.midpoint,
    };
    let Some(rep) = bench_dir(&a.dir, &opt).context("bench-fusion")? else {
        println!(
            "BROAD is not there: {} has no *.csv.gz trials; nothing to benchmark (skipped).",
            a.dir.display()
        );
        return Ok(());
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rep)?);
    } else {
        print!("{}", render(&rep));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::broad::reader::tests::{write_gz, HEADER};

    #[test]
    fn absent_folder_is_skipped_and_a_synthetic_trial_runs_every_estimator() {
        assert!(
            bench_dir(Path::new("/nonexistent/broad"), &BenchOptions::default())
                .unwrap()
                .is_none()
        );
        let dir = tempfile::tempdir().unwrap();
        // 20 s level and still, then a slow turn about the vertical: every filter should
        // keep the inclination near zero.
        let rows: Vec<String> = (0..6000)
            .map(|k| {
                let t = k as f64 / BROAD_RATE_HZ;
                let w = if t > 20.0 { 0.3 } else { 0.0 };
                let yaw: f64 = if t > 20.0 { 0.3 * (t - 20.0) } else { 0.0 };
                let (c, s) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
                // Field north and down, seen in the IMU frame turned by yaw.
                let (mx, my) = (20.0 * yaw.sin(), 20.0 * yaw.cos());
                format!("{t},0,0,{w},0,0,9.81,{mx},{my},-40,{c},0,0,{s},1")
            })
            .collect();
        write_gz(&dir.path().join("01_synthetic.csv.gz"), HEADER, &rows);
        let rep = bench_dir(dir.path(), &BenchOptions::default())
            .unwrap()
            .unwrap();
        assert_eq!(rep.trials.len(), 1);
        for m in &rep.summary {
            assert!(m.six_d.inclination < 0.5, "{m:?}");
        }
        let vqf = rep
            .summary
            .iter()
            .find(|m| m.filter == "vqf" && m.implementation == Impl::Fixed)
            .unwrap();
        assert!(vqf.nine_d.unwrap().total < 1.0, "{vqf:?}");
        assert!(render(&rep).contains("vqf-rs"));
    }

    /// The fixed-point VQF and its f64 twin on a minute of tilted, accelerated, turning
    /// motion with a biased gyro and a magnetometer: within arcseconds of each other.
    #[test]
    fn fixed_vqf_agrees_with_its_f64_twin() {
        let n = 17_000;
        let mut tr = Trial::default();
        let mut q = UnitQuaternion::identity();
        let b = Vector3::new(0.004, -0.003, 0.002);
        for k in 0..n {
            let t = k as f64 / BROAD_RATE_HZ;
            let w = if t < 5.0 {
                Vector3::zeros()
            } else {
                Vector3::new(0.8 * (0.9 * t).sin(), 0.5 * (0.4 * t).cos(), 0.6)
            };
            if k > 0 {
                q *= UnitQuaternion::from_scaled_axis(w / BROAD_RATE_HZ);
            }
            let lin = Vector3::new(0.5 * (3.0 * t).sin(), 0.0, 0.3 * (2.0 * t).cos());
            let a = q.inverse() * (Vector3::new(0.0, 0.0, 9.81) + lin);
            let m = q.inverse() * Vector3::new(0.0, 20.0, -40.0);
            tr.t.push(t);
            tr.gyro.push((w + b).into());
            tr.accel.push(a.into());
            tr.mag.push(m.into());
            tr.q_ref.push(uq(&q));
            tr.movement.push(true);
        }
        let (c6, c9) = core_run(FilterKind::Vqf, &tr, true, false);
        let (r6, r9) = ref_run(RefKind::Vqf, &tr, true, false);
        let (c9, r9) = (c9.unwrap(), r9.unwrap());
        let mut worst: f64 = 0.0;
        for k in 0..n {
            worst = worst
                .max(crate::core_run::angle_between(c6[k], r6[k]))
                .max(crate::core_run::angle_between(c9[k], r9[k]));
        }
        let arcsec = worst.to_degrees() * 3600.0;
        assert!(arcsec < 5.0, "fixed vs f64: {arcsec} arcsec");
        let e = trial_errors(&c9, &tr.q_ref, &tr.movement, false).rmse;
        assert!(e.inclination < 1.0 && e.total < 2.0, "{e:?}");
    }
}

#[cfg(test)]
mod tuning {
    //! The global (not per-trial) parameter search on BROAD, run by hand:
    //! `cargo test --release -p gyrowarp-sim tune_vqf -- --ignored --nocapture`.
    use super::*;

    fn score(trials: &[Trial], p: VqfParams) -> (f64, f64) {
        let (mut t, mut i) = (0.0, 0.0);
        for tr in trials {
            let mp = std::env::var("GW_MIDPOINT").is_ok();
            let mut f = VqfFilter::new(ref_params(mp), p);
            let mut q = Vec::with_capacity(tr.len());
            for k in 0..tr.len() {
                f.update(
                    tr.t[k],
                    Vector3::from(tr.gyro[k]),
                    Some(Vector3::from(tr.accel[k])),
                    None,
                );
                q.push(uq(&f.orientation_6d()));
            }
            let e = trial_errors(&q, &tr.q_ref, &tr.movement, true).rmse;
            t += e.total;
            i += e.inclination;
        }
        (t / trials.len() as f64, i / trials.len() as f64)
    }

    #[test]
    #[ignore]
    fn tune_vqf() {
        let d = std::env::var("GW_BROAD").unwrap_or_else(|_| "../../shared/broad".into());
        let dir = Path::new(&d);
        let Ok(files) = list_trials(dir) else { return };
        let trials: Vec<Trial> = files
            .iter()
            .map(|f| read_trial(f, BROAD_RATE_HZ).unwrap())
            .collect();
        let base = VqfParams::default();
        println!("base {:?}", score(&trials, base));
        let grid: Vec<(&str, VqfParams)> = std::env::var("GW_TUNE")
            .unwrap_or_default()
            .split(';')
            .filter(|s| !s.is_empty())
            .map(|spec| {
                let mut p = base;
                for kv in spec.split(',') {
                    let (k, v) = kv.split_once('=').unwrap();
                    let v: f64 = v.parse().unwrap();
                    match k {
                        "tau_acc" => p.tau_acc = v,
                        "sm" => p.bias_sigma_motion = v,
                        "sr" => p.bias_sigma_rest = v,
                        "s0" => p.bias_sigma_init = v,
                        "tf" => p.bias_forgetting_time = v,
                        "eps" => p.bias_vertical_forgetting = v,
                        "clip" => p.bias_clip = v,
                        "thg" => p.rest_gyro_threshold = v,
                        "tha" => p.rest_accel_threshold = v,
                        "motion" => p.motion_bias = v != 0.0,
                        _ => panic!("{k}"),
                    }
                }
                (Box::leak(spec.to_string().into_boxed_str()) as &str, p)
            })
            .collect();
        for (name, p) in grid {
            println!("{name}: {:?}", score(&trials, p));
        }
    }
}
