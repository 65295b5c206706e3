//! `gyrowarp lab residuals|diagnose|fit|auto`: the model lab on a dataset directory.
//!
//! ```text
//! gyrowarp lab residuals DIR [--model FILE] [--json] [--plots OUTDIR] [--force]
//!                        [--through-core [--fusion F] [--rest-bias] [--cell PX]]
//! gyrowarp lab diagnose  DIR [--model FILE] [--json]
//! gyrowarp lab fit       DIR [--model FILE] --add EFFECT[,EFFECT…] [--out MODEL] [--json] [--force]
//! gyrowarp lab auto      DIR [--model FILE] [--out MODEL] [--plots OUTDIR] [--json] [--force]
//! ```
//!
//! The model is camera.toml unless `--model` names a model file (camera.toml's keys plus
//! `fitted`). `fit` and `auto` write the fitted model to `--out` (default: the `--model`
//! file, else ./model.toml). A model file is never replaced silently: an existing file
//! other than the input model needs `--force`, and a file holding a model that fits this
//! recording better than the new one is kept unless `--force`, which says so.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};

use super::common::{load_dataset, load_model, Fusion};
use crate::dataset::{self, CameraModel};
use crate::lab::auto::{auto, AutoReport};
use crate::lab::breakdown::{self, Bin, Breakdown};
use crate::lab::core_tables::{through_core, CoreOptions, CoreResiduals};
use crate::lab::diagnose::{diagnose, DiagnoseOptions, Diagnosis};
use crate::lab::fit::{fit, FitOptions, FitReport};
use crate::lab::{LabData, LabEffect};
use crate::report::plots;

/// Arguments of `lab`.
#[derive(Debug, Args)]
pub struct LabArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: LabCommand,
}

/// The lab's sub-commands.
#[derive(Debug, Subcommand)]
pub enum LabCommand {
    /// How well the model predicts the tracks, and where it fails.
    Residuals(ResidualsArgs),
    /// Which catalog effect is missing (score statistics, most likely first).
    Diagnose(DiagnoseArgs),
    /// Fit the effects fitted so far plus the added ones (Levenberg–Marquardt).
    Fit(FitArgs),
    /// Diagnose → add the best → fit, until nothing significant is left.
    Auto(AutoArgs),
}

/// The dataset and model of every lab command.
#[derive(Debug, Args, Clone)]
pub struct Input {
    /// Dataset directory (camera.toml, imu.csv or *.gcsv, frames.csv, tracks.csv).
    pub dir: PathBuf,
    /// Model file to use instead of camera.toml (camera.toml keys plus `fitted`).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Arguments of `lab residuals`.
#[derive(Debug, Args)]
pub struct ResidualsArgs {
    #[command(flatten)]
    input: Input,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Write the plots (residual against time and row, quiver, histogram) here.
    #[arg(long, value_name = "OUTDIR")]
    plots: Option<PathBuf>,
    /// Replace existing plot files.
    #[arg(long)]
    force: bool,
    /// Also compute the residuals through the fixed-point core's warp tables (the
    /// tables `gyrowarp warp DIR --model MODEL` writes) and compare them with the lab's.
    #[arg(long)]
    through_core: bool,
    /// The core's filter for --through-core. The default, `gyro` (strapdown), is the
    /// lab's own physics, so the difference is the core's calibration, clock, lens and
    /// tables; with another filter only its gyro-bias estimate (--rest-bias) changes the
    /// tables (the core warps with the camera's motion, not the filter's attitude).
    #[arg(long, value_enum, default_value_t = Fusion::Gyro, requires = "through_core")]
    fusion: Fusion,
    /// With --through-core: the core's rest detection and online gyro bias.
    #[arg(long, requires = "through_core")]
    rest_bias: bool,
    /// With --through-core: the mesh's vertex pitch, px.
    #[arg(long, default_value_t = 16, requires = "through_core")]
    cell: u16,
}

/// Arguments of `lab diagnose`.
#[derive(Debug, Args)]
pub struct DiagnoseArgs {
    #[command(flatten)]
    input: Input,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Arguments of `lab fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    #[command(flatten)]
    input: Input,
    /// Effects to add, comma-separated catalog names (e.g. readout_time,time_offset).
    #[arg(long, value_delimiter = ',', required = true)]
    add: Vec<String>,
    /// Model file to write [default: the --model file, else ./model.toml].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Replace an existing model file, even one that fits this recording better.
    #[arg(long)]
    force: bool,
}

/// Arguments of `lab auto`.
#[derive(Debug, Args)]
pub struct AutoArgs {
    #[command(flatten)]
    input: Input,
    /// Model file to write [default: the --model file, else ./model.toml].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder of the staircase plot.
    #[arg(long, value_name = "OUTDIR", default_value = "gyrowarp-auto")]
    plots: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Replace existing files, even a model file that fits this recording better.
    #[arg(long)]
    force: bool,
}

/// Runs `lab`.
pub fn run(a: &LabArgs) -> anyhow::Result<()> {
    match &a.command {
        LabCommand::Residuals(r) => residuals(r),
        LabCommand::Diagnose(d) => run_diagnose(d),
        LabCommand::Fit(f) => run_fit(f),
        LabCommand::Auto(x) => run_auto(x),
    }
}

/// Loads the dataset (with the model applied) and prepares it for the lab.
pub fn prepare(input: &Input) -> anyhow::Result<(LabData, CameraModel)> {
    let ds = load_dataset(&input.dir, input.model.as_deref())?;
    let data = LabData::new(&ds).with_context(|| format!("{}", input.dir.display()))?;
    Ok((data, ds.camera))
}

fn skipped_line(s: &crate::lab::data::SkipCounts) -> String {
    if s.total() == 0 {
        return String::new();
    }
    format!(
        "; {} pairs without a residual ({} outside the IMU log, {} across a gap, {} without a prediction)",
        s.total(),
        s.outside_imu,
        s.gap,
        s.no_prediction
    )
}

fn bins_text(name: &str, unit: &str, bins: &[Bin], overall: f64) -> String {
    let mut s = format!("  by {name}:\n");
    let worst = bins
        .iter()
        .filter(|b| b.count > 0)
        .map(|b| b.rms_px)
        .fold(0.0f64, f64::max);
    for b in bins {
        if b.count == 0 && b.outliers == 0 {
            continue;
        }
        let bar = if b.rms_px.is_finite() && overall > 0.0 {
            "#".repeat(((b.rms_px / overall) * 10.0).round().clamp(0.0, 40.0) as usize)
        } else {
            String::new()
        };
        let mark = if b.rms_px == worst {
            "  ← largest"
        } else {
            ""
        };
        s.push_str(&format!(
            "    {:>10.4} … {:<10.4} {unit:<6} {:>8.3} px  {:>7} pairs {:>5} out  {bar}{mark}\n",
            b.from,
            if b.to > 1e8 { f64::INFINITY } else { b.to },
            b.rms_px,
            b.count,
            b.outliers
        ));
    }
    s
}

/// The breakdown with the largest spread of bin RMS, in words.
fn verdict(b: &Breakdown) -> String {
    let spread = |bins: &[Bin]| {
        let v: Vec<f64> = bins
            .iter()
            .filter(|x| x.count >= 20)
            .map(|x| x.rms_px)
            .collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(0.0f64, f64::max);
        if lo > 0.0 && lo.is_finite() {
            (hi / lo, lo, hi)
        } else {
            (1.0, lo, hi)
        }
    };
    let cands = [
        ("time", spread(&b.by_time), "it changes along the recording"),
        (
            "image row",
            spread(&b.by_row),
            "it changes down the image (rolling shutter?)",
        ),
        (
            "radius",
            spread(&b.by_radius),
            "it changes from the centre outwards (lens, focal length?)",
        ),
        (
            "angular rate",
            spread(&b.by_rate),
            "it grows with the rate (scale, readout, offset?)",
        ),
        (
            "angular acceleration",
            spread(&b.by_acceleration),
            "it grows with the angular acceleration (time offset, low-pass?)",
        ),
        (
            "frame gap",
            spread(&b.by_gap),
            "it grows with the time between frames (bias, scale?)",
        ),
    ];
    let best = cands
        .iter()
        .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .expect("six breakdowns");
    if best.1 .0 < 1.15 {
        "the residual is even across time, rows, radius, rate, acceleration and gap: no systematic failure is visible".into()
    } else {
        format!(
            "largest variation by {}: {:.3} → {:.3} px per bin ({:.1}×): {}",
            best.0, best.1 .1, best.1 .2, best.1 .0, best.2
        )
    }
}

fn breakdown_text(b: &Breakdown) -> String {
    let mut s = format!(
        "rms {:.4} px over {} inlier pairs of {} ({} outliers beyond the inlier cut {:.3} px = 4 × scale {:.3} px{})\n",
        b.rms_px, b.observations, b.pairs, b.outliers, b.inlier_cut_px, b.scale_px, skipped_line(&b.skipped)
    );
    s.push_str(&format!("{}\n", verdict(b)));
    s.push_str(&bins_text(
        "time of the later frame",
        "s",
        &b.by_time,
        b.rms_px,
    ));
    s.push_str(&bins_text("image row", "px", &b.by_row, b.rms_px));
    s.push_str(&bins_text(
        "radius (1 = corner)",
        "",
        &b.by_radius,
        b.rms_px,
    ));
    s.push_str(&bins_text("angular rate", "rad/s", &b.by_rate, b.rms_px));
    s.push_str(&bins_text(
        "angular acceleration",
        "rad/s²",
        &b.by_acceleration,
        b.rms_px,
    ));
    s.push_str(&bins_text("frame gap", "frames", &b.by_gap, b.rms_px));
    s.push_str("  image grid (rms px, rows top to bottom):\n");
    for r in 0..b.grid.rows {
        let line: Vec<String> = (0..b.grid.cols)
            .map(|c| {
                let cell = &b.grid.cells[r * b.grid.cols + c];
                if cell.count == 0 {
                    "    - ".into()
                } else {
                    format!("{:6.3}", cell.rms_px)
                }
            })
            .collect();
        s.push_str(&format!("    {}\n", line.join(" ")));
    }
    s.push_str("  worst frames: ");
    s.push_str(
        &b.worst_frames
            .iter()
            .take(5)
            .map(|w| {
                format!(
                    "{} ({:.2} px, {} pairs, {} out)",
                    w.id, w.rms_px, w.pairs, w.outliers
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
    );
    s.push_str("\n  worst tracks: ");
    s.push_str(
        &b.worst_tracks
            .iter()
            .take(5)
            .map(|w| {
                format!(
                    "{} ({:.2} px, {} pairs, {} out)",
                    w.id, w.rms_px, w.pairs, w.outliers
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
    );
    s.push('\n');
    s
}

/// The residuals of `model` with their breakdown and plot points.
pub fn residual_breakdown(
    data: &LabData,
    model: &CameraModel,
) -> anyhow::Result<(Breakdown, Vec<breakdown::Point>)> {
    let ev = data.evaluator(model, false)?;
    let res = data.residuals_with(&ev, None, None);
    res.require_enough(data)?;
    let pts = breakdown::points(data, &res, &ev);
    Ok((breakdown::breakdown(data, &res, &pts), pts))
}

/// Refuses to write into `dir` files that exist unless `force`.
fn check_plot_files(dir: &Path, files: &[&str], force: bool) -> anyhow::Result<()> {
    if force {
        return Ok(());
    }
    for f in files {
        let p = dir.join(f);
        if p.exists() {
            bail!("{} exists already; pass --force to replace it", p.display());
        }
    }
    Ok(())
}

/// The residuals through the core's tables as one line of text.
pub fn through_core_text(c: &CoreResiduals, o: &CoreOptions) -> String {
    format!(
        "through the core's warp tables ({}{}, {}-px cells): rms {:.4} px over {} inlier pairs of {} predicted (of {}); the lab's f64 rms {:.4} px; |core − lab| per pair rms {:.4} px, max {:.4} px\n",
        o.fusion.name(),
        if o.rest_bias { " with rest bias" } else { "" },
        o.cell,
        c.rms_px,
        c.inliers,
        c.predicted,
        c.pairs,
        c.lab_rms_px,
        c.difference_rms_px,
        c.difference_max_px
    )
}

fn residuals(a: &ResidualsArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.input.dir, a.input.model.as_deref())?;
    let data = LabData::new(&ds).with_context(|| format!("{}", a.input.dir.display()))?;
    let model = &ds.camera;
    let (b, pts) = residual_breakdown(&data, model)?;
    if a.cell == 0 {
        bail!("--cell must be at least 1 px");
    }
    let o = CoreOptions {
        fusion: a.fusion,
        rest_bias: a.rest_bias,
        cell: a.cell,
        ..CoreOptions::default()
    };
    let core = if a.through_core {
        Some(through_core(&ds, &data, &o).context("the residuals through the core's tables")?)
    } else {
        None
    };
    if let Some(dir) = &a.plots {
        check_plot_files(dir, &plots::PLOT_FILES, a.force)?;
        plots::residual_plots(dir, &pts, &b, model.width, model.height)?;
    }
    if a.json {
        let mut v = serde_json::to_value(&b)?;
        if let (Some(c), Some(obj)) = (core, v.as_object_mut()) {
            let mut cv = serde_json::to_value(c)?;
            if let Some(m) = cv.as_object_mut() {
                m.insert("fusion".into(), o.fusion.name().into());
                m.insert("cell".into(), o.cell.into());
            }
            obj.insert("through_core".into(), cv);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", breakdown_text(&b));
        if let Some(c) = &core {
            print!("{}", through_core_text(c, &o));
        }
        if let Some(dir) = &a.plots {
            println!("plots → {}", dir.display());
        }
    }
    Ok(())
}

/// The diagnosis as text.
pub fn diagnosis_text(d: &Diagnosis) -> String {
    let mut s = format!(
        "rms {:.4} px over {} inlier pairs (of {} pairs{}); fitted: {}\n",
        d.rms_px,
        d.observations,
        d.pairs,
        skipped_line(&d.skipped),
        if d.fitted.is_empty() {
            "none".to_string()
        } else {
            d.fitted.join(", ")
        }
    );
    s.push_str(&format!(
        "{:<16} {:>12} {:>10} {:>12} {:>9}  estimate\n",
        "effect", "statistic", "p-value", "ΔBIC", "rms after"
    ));
    for c in &d.candidates {
        let est = if c.estimate.is_empty() {
            String::new()
        } else {
            serde_json::Value::Object(c.estimate.clone()).to_string()
        };
        s.push_str(&format!(
            "{:<16} {:>12.1} {:>10.2e} {:>12.1} {:>9.4}  {}{}\n",
            c.effect,
            c.statistic,
            c.p_value,
            c.delta_bic,
            c.expected_rms_px,
            est,
            if c.observable {
                ""
            } else {
                "  (not observable)"
            }
        ));
        s.push_str(&format!("    {}\n", c.signature));
        if let Some(n) = &c.note {
            s.push_str(&format!("    {n}\n"));
        }
    }
    if !d.indistinguishable.is_empty() {
        s.push_str(
            "this recording cannot tell apart (cosine of the projected signatures > 0.9):\n",
        );
        for g in &d.indistinguishable {
            s.push_str(&format!(
                "  {} (cosine up to {:.3})\n",
                g.effects.join(" ~ "),
                g.cosine
            ));
            for l in &g.separated_by {
                s.push_str(&format!("    {l}\n"));
            }
        }
    }
    s
}

fn run_diagnose(a: &DiagnoseArgs) -> anyhow::Result<()> {
    let (data, model) = prepare(&a.input)?;
    let d = diagnose(&data, &model, DiagnoseOptions::default())?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&d)?);
    } else {
        print!("{}", diagnosis_text(&d));
    }
    Ok(())
}

fn parse_effects(names: &[String]) -> anyhow::Result<Vec<LabEffect>> {
    let mut out = Vec::new();
    for n in names {
        let n = n.trim();
        let e = LabEffect::from_name(n).with_context(|| {
            format!(
                "unknown effect {n:?}; the catalog: {}",
                LabEffect::ALL.map(|e| e.name()).join(", ")
            )
        })?;
        if !out.contains(&e) {
            out.push(e);
        }
    }
    Ok(out)
}

/// Where a fitted model goes: `--out`, else the input model file, else ./model.toml.
fn out_path(out: &Option<PathBuf>, input: &Input) -> PathBuf {
    out.clone()
        .or_else(|| input.model.clone())
        .unwrap_or_else(|| PathBuf::from("model.toml"))
}

/// A fit is worse than another model when its RMS is higher by more than this fraction
/// (below it the two are the same fit: the robust objective, not the inlier RMS, is
/// what LM minimises).
pub const WORSE: f64 = 1e-3;

/// Writes a fitted model to `path`, never over a better one or an unrelated file
/// without `force`; returns what was done, in words.
pub fn write_model(
    path: &Path,
    report_rms: f64,
    rms_before: f64,
    model: &CameraModel,
    data: &LabData,
    input_model: Option<&Path>,
    force: bool,
) -> anyhow::Result<String> {
    if report_rms > rms_before * (1.0 + WORSE) && !force {
        bail!(
            "the fit is worse than the model it started from (rms {report_rms:.4} px against {rms_before:.4} px): {} not written (pass --force to write it anyway)",
            path.display()
        );
    }
    let mut note = String::new();
    if path.exists() {
        let same_as_input =
            input_model.is_some_and(|m| m.canonicalize().ok() == path.canonicalize().ok());
        let existing = load_model(path)
            .ok()
            .and_then(|m| data.residuals(&m, None).ok().map(|r| r.rms_px()));
        match existing {
            Some(old) if old < report_rms * (1.0 - WORSE) => {
                if !force {
                    bail!(
                        "{} holds a model that fits this recording better (rms {old:.4} px against {report_rms:.4} px of this fit): kept; pass --force to replace it",
                        path.display()
                    );
                }
                note = format!(
                    " (replacing, as --force says, a model that fitted better: rms {old:.4} px)"
                );
            }
            Some(old) => {
                if !same_as_input && !force {
                    bail!(
                        "{} exists already (rms {old:.4} px on this recording); pass --force to replace it, or --out another file",
                        path.display()
                    );
                }
                note = format!(" (was rms {old:.4} px)");
            }
            None => {
                if !force {
                    bail!(
                        "{} exists and is not a model for this recording; pass --force to replace it, or --out another file",
                        path.display()
                    );
                }
            }
        }
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create the folder {}", parent.display()))?;
    }
    dataset::write_camera(path, model)?;
    Ok(format!("model → {}{note}", path.display()))
}

fn fmt_value(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 0.1 && v.abs() < 1e5 {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

/// The fit as text.
pub fn fit_text(r: &FitReport) -> String {
    let mut s = format!(
        "rms {:.4} px → {:.4} px{} over {} inlier pairs (LM: {}, {} evaluations)\n",
        r.rms_before_px,
        r.rms_px,
        r.heldout_rms_px
            .map(|h| format!(" (held out: {h:.4} px)"))
            .unwrap_or_default(),
        r.observations,
        r.termination,
        r.evaluations
    );
    for (p, sigma) in &r.sigma {
        s.push_str(&format!(
            "  {:<20} {:>14} ± {}\n",
            p.key(),
            fmt_value(p.get(&r.model)),
            fmt_value(*sigma)
        ));
    }
    for n in &r.notes {
        s.push_str(&format!("  note: {n}\n"));
    }
    s
}

fn run_fit(a: &FitArgs) -> anyhow::Result<()> {
    let (data, model) = prepare(&a.input)?;
    let add = parse_effects(&a.add)?;
    let r = fit(&data, &model, &add, FitOptions::default())?;
    let path = out_path(&a.out, &a.input);
    let written = write_model(
        &path,
        r.rms_px,
        r.rms_before_px,
        &r.model,
        &data,
        a.input.model.as_deref(),
        a.force,
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{}", fit_text(&r));
        println!("{written}");
    }
    Ok(())
}

/// The staircase as text.
pub fn auto_text(r: &AutoReport) -> String {
    let mut s = String::from("staircase:\n");
    for st in &r.steps {
        s.push_str(&format!(
            "  {:<24} rms {:.4} px{}\n",
            if st.effect.is_empty() {
                "model as given".to_string()
            } else {
                format!("+ {}", st.effect)
            },
            st.rms_px,
            st.heldout_rms_px
                .map(|h| format!("  (held out {h:.4} px)"))
                .unwrap_or_default()
        ));
    }
    if let Some(f) = &r.last_fit {
        s.push_str("final model:\n");
        for (p, sigma) in &f.sigma {
            s.push_str(&format!(
                "  {:<20} {:>14} ± {}\n",
                p.key(),
                fmt_value(p.get(&r.model)),
                fmt_value(*sigma)
            ));
        }
    }
    if let Some(a) = &r.model.imu_axes {
        s.push_str(&format!("  imu_axes = {a:?}\n"));
    }
    for n in &r.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s
}

/// The staircase plot of an auto run.
pub fn staircase_plot(path: &Path, r: &AutoReport, floor: Option<f64>) -> anyhow::Result<()> {
    let steps: Vec<(String, f64, Option<f64>)> = r
        .steps
        .iter()
        .map(|s| (s.effect.clone(), s.rms_px, s.heldout_rms_px))
        .collect();
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    plots::staircase(path, &steps, floor)
}

fn run_auto(a: &AutoArgs) -> anyhow::Result<()> {
    let (data, model) = prepare(&a.input)?;
    let plot = a.plots.join("staircase.png");
    check_plot_files(&a.plots, &["staircase.png"], a.force)?;
    let json = a.json;
    let r = auto(&data, &model, |s| {
        if !json {
            if s.effect.is_empty() {
                println!("start: rms {:.4} px", s.rms_px);
            } else {
                println!(
                    "+ {:<16} rms {:.4} px (statistic {:.1}, p {:.1e})",
                    s.effect, s.rms_px, s.statistic, s.p_value
                );
            }
        }
    })?;
    staircase_plot(&plot, &r, None)?;
    let path = out_path(&a.out, &a.input);
    let written = if r.steps.len() > 1 {
        let first = r.steps[0].rms_px;
        let last = r.steps.last().map_or(first, |s| s.rms_px);
        write_model(
            &path,
            last,
            first,
            &r.model,
            &data,
            a.input.model.as_deref(),
            a.force,
        )?
    } else {
        "nothing was added: no model written".to_string()
    };
    if json {
        let mut v = serde_json::to_value(&r)?;
        v["written"] = written.clone().into();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", auto_text(&r));
        println!("{written}");
        println!("staircase plot → {}", plot.display());
    }
    Ok(())
}
