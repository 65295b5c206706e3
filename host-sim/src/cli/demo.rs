//! `gyrowarp demo`: the whole pipeline on a built-in synthetic recording — simulate a
//! hover flight whose camera.toml hides effects (by default a 12 ms IMU–camera time
//! offset, and a rolling-shutter readout of 18 ms that camera.toml calls global
//! shutter), replay it through the fixed-point core, check the core against the
//! independent f64 reference, stabilize it (the core's causal filter against the
//! offline Gaussian, with the metrics and plots of `stabilize`), then run the model lab (residuals, diagnose, fit, auto),
//! show the error fall — in the lab's f64 prediction and through the core's warp tables
//! built from the fitted model (step 6 of the lab) — and write an HTML report with the
//! plots. Everything goes to one
//! folder (default ./gyrowarp-demo; report.html is the page to open).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;

use super::common::{progress, write_output, Fusion};
use super::compare::compare_orientations;
use super::lab::{diagnosis_text, residual_breakdown, staircase_plot, through_core_text};
use super::stabilize::measure;
use crate::core_run::{core_calibration, frame_orientations};
use crate::export::firmware_model::{firmware_model_source, Sensor};
use crate::export::{Smoother, WarpSettings};
use crate::lab::auto::auto;
use crate::lab::core_tables::{through_core, CoreOptions};
use crate::lab::diagnose::{diagnose, DiagnoseOptions};
use crate::lab::fit::{fit, FitOptions};
use crate::lab::truth::true_model;
use crate::lab::{LabData, LabEffect};
use crate::metrics::plots as stabilize_plots;
use crate::report::{plots, Html};
use crate::simulate::{simulate, Scenario, SimConfig, TrackConfig};
use gyrowarp_core::smoother::HorizonLock;

/// The file that marks a folder as written by `demo`, so that a later run may replace
/// it without touching anything else.
const MARKER: &str = ".gyrowarp-demo";

/// Arguments of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder (replaced if an earlier demo wrote it; refused otherwise).
    #[arg(long, default_value = "gyrowarp-demo")]
    pub out: PathBuf,
    /// Length of the simulated flight, s.
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Hidden effects, KEY=VALUE (repeatable; replaces the default pair).
    #[arg(long = "effect", value_name = "KEY=VALUE", default_values_t = ["time_offset=0.012".to_string(), "readout_time=0.018".to_string()])]
    pub effects: Vec<String>,
    /// What camera.toml states, KEY=VALUE (repeatable).
    #[arg(long = "nominal", value_name = "KEY=VALUE", default_values_t = ["readout_time=0".to_string()])]
    pub nominal: Vec<String>,
    /// Feature tracks per frame.
    #[arg(long, default_value_t = 200)]
    pub tracks: usize,
}

fn prepare(out: &Path) -> anyhow::Result<()> {
    if out.exists() {
        if !out.join(MARKER).exists() {
            bail!(
                "{} exists and was not written by `gyrowarp demo`; choose another --out",
                out.display()
            );
        }
        eprintln!("replacing {} from an earlier demo run", out.display());
        std::fs::remove_dir_all(out).with_context(|| format!("cannot remove {}", out.display()))?;
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::write(out.join(MARKER), "written by gyrowarp demo\n")
        .with_context(|| format!("cannot write in {}", out.display()))?;
    Ok(())
}

fn fmt(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 0.1 && v.abs() < 1e5 {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

/// Runs `demo`.
pub fn run(a: &DemoArgs) -> anyhow::Result<()> {
    prepare(&a.out)?;
    let rec_dir = a.out.join("recording");
    let mut cfg = SimConfig {
        scenario: Scenario::Hover,
        duration: a.duration,
        seed: a.seed,
        tracks: TrackConfig {
            count: a.tracks,
            ..TrackConfig::default()
        },
        ..SimConfig::default()
    };
    for e in &a.effects {
        cfg.effects
            .set(e)
            .with_context(|| format!("--effect {e}"))?;
    }
    for e in &a.nominal {
        cfg.nominal
            .set(e)
            .with_context(|| format!("--nominal {e}"))?;
    }
    println!(
        "1. simulate: {} s of hover flight at 1 kHz, {} tracks per frame (seed {}); hidden from camera.toml: {}",
        a.duration,
        a.tracks,
        a.seed,
        a.effects.join(", ")
    );
    let (ds, truth) = simulate(&cfg)?;
    crate::dataset::write(&rec_dir, &ds, false)?;
    truth.write(&rec_dir, false)?;
    println!(
        "   {} IMU samples, {} frames, {} track observations → {}",
        ds.imu.len(),
        ds.frames.len(),
        ds.tracks.len(),
        rec_dir.display()
    );

    println!("2. replay through the fixed-point core (vqf, the default filter)");
    let (cal, map) = core_calibration(&ds.camera)?;
    let pb = progress(ds.imu.len() as u64, "replay");
    let rows = frame_orientations(
        &ds.imu,
        &ds.frames,
        &cal,
        map,
        Fusion::Vqf.core(),
        true,
        &pb,
    )?;
    pb.finish_and_clear();
    let mut csv = String::from("frame,t,qw,qx,qy,qz\n");
    for (fr, q) in &rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{}\n",
            fr.frame, fr.t, q[0], q[1], q[2], q[3]
        ));
    }
    let orient = a.out.join("orientations.csv");
    write_output(&orient, &csv, false)?;
    println!(
        "   {} frame orientations → {}",
        rows.len(),
        orient.display()
    );

    println!("3. compare the core with the independent f64 reference");
    let mut results = Vec::new();
    for f in Fusion::ALL {
        let r = compare_orientations(&ds, f, true)?;
        println!(
            "   {:<9} max {:>8.4} arcsec, rms {:>8.4} arcsec over {} samples",
            r.fusion, r.orientation_max_arcsec, r.orientation_rms_arcsec, r.samples
        );
        results.push(r);
    }
    let json = a.out.join("compare.json");
    write_output(&json, &serde_json::to_string_pretty(&results)?, false)?;
    println!("   → {}", json.display());

    println!(
        "4. stabilize: the core's causal filter (bell, no latency) against the offline Gaussian"
    );
    let mut stab_rows = Vec::new();
    let stab_dir = a.out.join("stabilize");
    for smoother in [
        Smoother::Bell {
            lookahead: 0,
            horizon: HorizonLock::Off,
        },
        Smoother::Gaussian { sigma: 0.5 },
    ] {
        let s = WarpSettings::stabilize(Fusion::Vqf, smoother);
        let (m, series, _) = measure(&ds, &s, false)?;
        println!(
            "   {:<9} jitter above 1 Hz {:.3} deg/s (raw {:.3}): {:+.1} dB; latency {} frames; \
             lag {:.2} deg; crop violations {}",
            smoother.name(),
            m.jitter_deg_s,
            m.raw_jitter_deg_s,
            m.jitter_reduction_db,
            m.latency_frames,
            m.lag_deg,
            m.crop_violations
        );
        let dir = stab_dir.join(smoother.name());
        stabilize_plots::write_all(
            &dir,
            &format!("demo ({}, crop 0.1)", smoother.name()),
            &series,
            false,
        )?;
        stab_rows.push(vec![
            smoother.name().to_string(),
            format!("{:.3}", m.jitter_deg_s),
            format!("{:.3}", m.raw_jitter_deg_s),
            format!("{:+.1}", m.jitter_reduction_db),
            m.latency_frames.to_string(),
            format!("{:.2}", m.lag_deg),
            format!("{:.3}", m.stability),
            m.crop_violations.to_string(),
        ]);
    }
    println!("   plots → {}", stab_dir.display());

    // ---- the lab
    let floor = 2.0 * cfg.tracks.pixel_sigma;
    let data = LabData::new(&ds)?;
    println!("5. lab residuals: how well camera.toml predicts the tracks");
    let (before, pts) = residual_breakdown(&data, &ds.camera)?;
    let before_dir = a.out.join("lab").join("before");
    plots::residual_plots(
        &before_dir,
        &pts,
        &before,
        ds.camera.width,
        ds.camera.height,
    )?;
    println!(
        "   rms {:.3} px over {} pairs (noise floor 2σ = {floor:.2} px); plots → {}",
        before.rms_px,
        before.observations,
        before_dir.display()
    );

    println!("6. lab diagnose: which effect is missing");
    let diag = diagnose(&data, &ds.camera, DiagnoseOptions::default())?;
    for c in diag.candidates.iter().take(3) {
        println!(
            "   {:<14} statistic {:>10.0}  rms after ≈ {:.3} px  — {}",
            c.effect, c.statistic, c.expected_rms_px, c.signature
        );
    }
    write_output(
        &a.out.join("lab").join("diagnose.txt"),
        &diagnosis_text(&diag),
        false,
    )?;

    let top = diag
        .candidates
        .iter()
        .find(|c| c.observable && c.lab_effect().is_some_and(|e| !e.params().is_empty()))
        .and_then(|c| c.lab_effect())
        .unwrap_or(LabEffect::TimeOffset);
    println!("7. lab fit --add {top}");
    let one = fit(&data, &ds.camera, &[top], FitOptions::default())?;
    println!(
        "   rms {:.3} → {:.3} px (held out {})",
        one.rms_before_px,
        one.rms_px,
        one.heldout_rms_px
            .map_or("-".into(), |h| format!("{h:.3} px"))
    );

    println!("8. lab auto: diagnose → add → fit until nothing significant is left");
    let r = auto(&data, &ds.camera, |s| {
        if s.effect.is_empty() {
            println!("   start              rms {:.3} px", s.rms_px);
        } else {
            println!("   + {:<16} rms {:.3} px", s.effect, s.rms_px);
        }
    })?;
    let model_path = a.out.join("model.toml");
    crate::dataset::write_camera(&model_path, &r.model)?;
    let stairs = a.out.join("lab").join("staircase.png");
    staircase_plot(&stairs, &r, Some(floor))?;
    let (after, pts_after) = residual_breakdown(&data, &r.model)?;
    let after_dir = a.out.join("lab").join("after");
    plots::residual_plots(
        &after_dir,
        &pts_after,
        &after,
        ds.camera.width,
        ds.camera.height,
    )?;
    println!(
        "   rms {:.3} → {:.3} px (floor {floor:.2} px); model → {}",
        before.rms_px,
        after.rms_px,
        model_path.display()
    );

    println!("9. the fitted model in the core: the same residuals through the core's warp tables");
    let strapdown = CoreOptions::default();
    let default_filter = CoreOptions {
        fusion: Fusion::Vqf,
        rest_bias: true,
        ..CoreOptions::default()
    };
    let mut fitted_ds = ds.clone();
    fitted_ds.camera = r.model.clone();
    let mut core_rows = Vec::new();
    for (what, d, o) in [
        ("camera.toml", &ds, strapdown),
        ("fitted model", &fitted_ds, strapdown),
        ("fitted model", &fitted_ds, default_filter),
    ] {
        let c = through_core(d, &data, &o)?;
        print!("   {what}: {}", through_core_text(&c, &o));
        core_rows.push(vec![
            what.to_string(),
            o.fusion.name().to_string(),
            format!("{:.3}", c.rms_px),
            format!("{:.3}", c.lab_rms_px),
            format!("{:.4}", c.difference_rms_px),
            format!("{} / {}", c.inliers, c.pairs),
        ]);
    }

    // The fitted model as the board firmware's constants (firmware/boards/*/model.rs).
    let firmware_path = a.out.join("model.rs");
    let firmware = firmware_model_source(&r.model, "model.toml", &Sensor::default())?;
    write_output(&firmware_path, &firmware.source, false)?;
    println!(
        "   firmware constants (gyrowarp firmware-model, model id {:#010x}) → {}: with \
         model.toml, the board's firmware/boards/speedybee-f405-v4/ pair",
        firmware.id,
        firmware_path.display()
    );

    // fitted against truth
    let truth_m = true_model(&truth);
    let mut rows_t = Vec::new();
    if let Some(f) = &r.last_fit {
        println!("   fitted value ± 1σ against the truth:");
        for (p, s) in &f.sigma {
            let (v, t) = (p.get(&r.model), p.get(&truth_m));
            println!(
                "     {:<18} {:>12} ± {:<10} truth {:>12} ({:+.1}σ)",
                p.key(),
                fmt(v),
                fmt(*s),
                fmt(t),
                (v - t) / s
            );
            rows_t.push(vec![
                p.key(),
                fmt(v),
                fmt(*s),
                fmt(t),
                format!("{:+.2}", (v - t) / s),
            ]);
        }
    }

    // ---- the report
    let mut h = Html::new();
    h.heading(
        1,
        "gyrowarp demo: find the missing effect, add it, watch the error fall",
    );
    h.para(&format!(
        "A simulated {} s hover flight (seed {}, 1 kHz IMU, {} fps, {} tracks per frame, pixel noise σ = {} px). \
         camera.toml does not state: {}. The noise floor of a residual pair is 2σ = {floor:.2} px.",
        a.duration,
        a.seed,
        cfg.camera.fps,
        a.tracks,
        cfg.tracks.pixel_sigma,
        truth.hidden.join(", ")
    ));
    h.heading(2, "Core against the f64 reference");
    h.table(
        &["filter", "max, arcsec", "rms, arcsec", "samples"],
        &results
            .iter()
            .map(|r| {
                vec![
                    r.fusion.clone(),
                    format!("{:.4}", r.orientation_max_arcsec),
                    format!("{:.4}", r.orientation_rms_arcsec),
                    r.samples.to_string(),
                ]
            })
            .collect::<Vec<_>>(),
    );
    h.heading(2, "Stabilization (10 % crop per side)");
    h.para(
        "The core's causal non-linear filter (Bell et al. 2014, zero lookahead: the frame goes out \
         as soon as its rows are read) against Karpenko et al.'s offline Gaussian (σ = 0.5 s, \
         which needs the future), both under the crop guarantee. Jitter is the RMS angular \
         velocity of the output view above 1 Hz.",
    );
    h.table(
        &[
            "smoother",
            "jitter, deg/s",
            "raw camera, deg/s",
            "reduction, dB",
            "latency, frames",
            "lag, deg",
            "stability",
            "crop violations",
        ],
        &stab_rows,
    );
    for name in ["bell", "gaussian"] {
        for (f, c) in [
            ("orientation.png", "physical and virtual orientation"),
            ("crop.png", "use of the crop margin"),
            ("spectrum.png", "jitter spectrum before and after"),
        ] {
            h.image(&format!("stabilize/{name}/{f}"), &format!("{name}: {c}"));
        }
    }
    h.heading(2, "1. Residuals of camera.toml");
    h.para(&format!(
        "RMS {:.3} px over {} inlier pairs ({} outliers).",
        before.rms_px, before.observations, before.outliers
    ));
    for (f, c) in plots::PLOT_FILES.iter().zip([
        "residual against time",
        "residual against image row",
        "mean residual over the image",
        "histogram of |residual|",
    ]) {
        h.image(&format!("lab/before/{f}"), c);
    }
    h.heading(2, "2. Diagnosis");
    h.table(
        &[
            "effect",
            "statistic",
            "p-value",
            "ΔBIC",
            "expected rms, px",
            "signature",
        ],
        &diag
            .candidates
            .iter()
            .take(8)
            .map(|c| {
                vec![
                    c.effect.clone(),
                    format!("{:.1}", c.statistic),
                    format!("{:.2e}", c.p_value),
                    format!("{:.1}", c.delta_bic),
                    format!("{:.3}", c.expected_rms_px),
                    c.signature.clone(),
                ]
            })
            .collect::<Vec<_>>(),
    );
    if !diag.indistinguishable.is_empty() {
        h.para("This recording cannot tell apart:");
        h.pre(
            &diag
                .indistinguishable
                .iter()
                .flat_map(|g| g.separated_by.iter().cloned())
                .collect::<Vec<_>>()
                .join("\n"),
        );
    }
    h.heading(2, &format!("3. fit --add {top}"));
    h.para(&format!(
        "RMS {:.3} → {:.3} px; held out {}.",
        one.rms_before_px,
        one.rms_px,
        one.heldout_rms_px
            .map_or("-".into(), |x| format!("{x:.3} px"))
    ));
    h.heading(2, "4. auto: the staircase");
    h.image("lab/staircase.png", "RMS as each effect goes in");
    h.table(
        &["parameter", "fitted", "1σ", "truth", "error / σ"],
        &rows_t,
    );
    h.para(&r.notes.join("; "));
    h.heading(2, "5. Residuals of the fitted model");
    h.para(&format!(
        "RMS {:.3} px over {} inlier pairs.",
        after.rms_px, after.observations
    ));
    for f in plots::PLOT_FILES {
        h.image(&format!("lab/after/{f}"), f);
    }
    h.heading(2, "6. The fitted model in the core");
    h.para(
        "The same residual pairs predicted through the fixed-point core's warp tables (the mesh \
         `gyrowarp warp --model model.toml` writes, interpolated as a hardware warper does), \
         against the lab's f64 prediction of the same model. With the strapdown filter (`gyro`, \
         the lab's own physics) every difference is the core's calibration, clock, lens and \
         tables; with the default filter (`vqf` with its bias estimators) it also holds what \
         its gyro-bias estimate does to the motion between frames (the core warps with the \
         strapdown of the bias-corrected gyro, so the accelerometer correction never moves \
         the image). `model.rs` beside model.toml holds the same model as the constants the \
         board firmware is built with (`gyrowarp firmware-model`; copy both into \
         firmware/boards/speedybee-f405-v4/).",
    );
    h.table(
        &[
            "model",
            "core filter",
            "rms through the core, px",
            "lab f64 rms, px",
            "|core − lab| rms, px",
            "inliers / pairs",
        ],
        &core_rows,
    );
    let page = a.out.join("report.html");
    write_output(&page, &h.finish("gyrowarp demo"), false)?;
    println!("10. report → {}", page.display());
    Ok(())
}
