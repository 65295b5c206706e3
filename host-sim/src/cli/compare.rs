//! `gyrowarp compare DIR`: the fixed-point core against the independent f64 reference,
//! sample by sample.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use serde::Serialize;

use super::common::{load_dataset, progress, Fusion};
use crate::core_run::{angle_between, core_calibration, run_core, Track};
use crate::dataset::Dataset;
use crate::reference;

/// Arguments of `compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The dataset directory.
    pub dir: PathBuf,
    /// Orientation filter (default: every filter in turn).
    #[arg(long, value_enum)]
    pub fusion: Option<Fusion>,
    /// A model file to use instead of camera.toml.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Turn off rest detection and the online gyro-bias estimate (both sides).
    #[arg(long)]
    pub no_rest_bias: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Skip the warp agreement (mesh tables against the exact mapping).
    #[arg(long)]
    pub no_warp: bool,
    /// Frames (evenly spaced) over which the warp agreement is measured.
    #[arg(long, default_value_t = 10)]
    pub warp_frames: usize,
    /// Mesh cell of the warp agreement, px.
    #[arg(long, default_value_t = 16)]
    pub warp_cell: u16,
}

/// The agreement of the two implementations for one filter.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct OrientationAgreement {
    /// The filter.
    pub fusion: String,
    /// Largest angle between the core's and the reference's orientation, arcsec.
    pub orientation_max_arcsec: f64,
    /// RMS of that angle over every sample, arcsec.
    pub orientation_rms_arcsec: f64,
    /// Samples compared.
    pub samples: usize,
    /// IMU time of the largest difference, s.
    pub worst_t: f64,
    /// The warp agreement (absent with --no-warp).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub warp: Option<crate::export::agreement::WarpAgreement>,
}

/// Runs both implementations of `fusion` over the dataset and measures the difference.
pub fn compare_orientations(
    ds: &Dataset,
    fusion: Fusion,
    rest_bias: bool,
) -> anyhow::Result<OrientationAgreement> {
    let (cal, _) = core_calibration(&ds.camera)?;
    let ref_cal = reference::Calibration::from_camera_model(&ds.camera)?;
    let pb = progress(ds.imu.len() as u64, fusion.name());
    let core = run_core(
        &ds.imu,
        &cal,
        fusion.core(),
        rest_bias,
        Track::Attitude,
        &pb,
    );
    pb.finish_and_clear();
    let refr = reference::run(&ds.imu, &ref_cal, fusion.reference(), rest_bias);
    if core.orientations.len() != refr.len() {
        bail!(
            "the core accepted {} samples and the reference {}: the log's timestamps are not strictly increasing",
            core.orientations.len(),
            refr.len()
        );
    }
    let (mut max, mut sum2, mut worst_t) = (0.0f64, 0.0f64, 0.0);
    for ((t, qc), (_, qr)) in core.orientations.iter().zip(&refr) {
        let r = [qr.w, qr.i, qr.j, qr.k];
        let a = angle_between(*qc, r).to_degrees() * 3600.0;
        sum2 += a * a;
        if a > max {
            max = a;
            worst_t = *t;
        }
    }
    let n = refr.len().max(1);
    Ok(OrientationAgreement {
        fusion: fusion.name().to_string(),
        orientation_max_arcsec: max,
        orientation_rms_arcsec: (sum2 / n as f64).sqrt(),
        samples: refr.len(),
        worst_t,
        warp: None,
    })
}

/// Runs `compare`.
pub fn run(a: &CompareArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.dir, a.model.as_deref())?;
    let list: Vec<Fusion> = match a.fusion {
        Some(f) => vec![f],
        None => Fusion::ALL.to_vec(),
    };
    let mut results = Vec::new();
    for f in list {
        let mut r = compare_orientations(&ds, f, !a.no_rest_bias)?;
        if !a.no_warp && !ds.frames.is_empty() {
            r.warp = Some(crate::export::agreement::compare_warp(
                &ds,
                f,
                !a.no_rest_bias,
                a.warp_frames,
                a.warp_cell,
            )?);
        }
        results.push(r);
    }
    if a.json {
        let text = if results.len() == 1 {
            serde_json::to_string_pretty(&results[0])?
        } else {
            serde_json::to_string_pretty(&results)?
        };
        println!("{text}");
    } else {
        println!(
            "{:<10} {:>10} {:>22} {:>22}",
            "fusion", "samples", "orientation max arcsec", "orientation rms arcsec"
        );
        for r in &results {
            println!(
                "{:<10} {:>10} {:>22.4} {:>22.4}",
                r.fusion, r.samples, r.orientation_max_arcsec, r.orientation_rms_arcsec
            );
        }
        if results.iter().any(|r| r.warp.is_some()) {
            println!(
                "\n{:<10} {:>7} {:>13} {:>13} {:>15} {:>15} {:>14} {:>14}",
                "fusion",
                "frames",
                "warp max px",
                "warp rms px",
                "approx max px",
                "approx rms px",
                "quant max px",
                "quant rms px"
            );
            for r in &results {
                if let Some(w) = &r.warp {
                    println!(
                        "{:<10} {:>7} {:>13.5} {:>13.5} {:>15.5} {:>15.5} {:>14.6} {:>14.6}",
                        r.fusion,
                        w.warp_frames,
                        w.warp_max_px,
                        w.warp_rms_px,
                        w.warp_approximation_max_px,
                        w.warp_approximation_rms_px,
                        w.warp_quantisation_max_px,
                        w.warp_quantisation_rms_px
                    );
                }
            }
        }
    }
    Ok(())
}
