//! `gyrowarp stabilize DIR --smoother lock|bell|lowpass|gaussian [--crop 0.1]
//! [--lookahead K] [--horizon-lock] [--json] [--plots OUTDIR]`: runs a virtual camera
//! over a recording and measures it (`metrics`), from the orientations and the warp
//! alone.
//!
//! `bell` runs the fixed-point core's filter streamed as on the drone (or its f64 twin
//! with `--reference`); `lowpass` and `gaussian` are the f64 baselines, computed from the
//! core's own orientations; all of them under the same crop guarantee. The metrics are
//! computed in f64 on the core's orientations.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use gyrowarp_core::camera::ReadoutDirection;
use gyrowarp_core::smoother::HorizonLock;
use gyrowarp_core::warp::MeshFit;
use nalgebra::{Quaternion, UnitQuaternion};

use super::common::{emit, load_dataset, write_output, Fusion};
use crate::export::virtual_camera::{core_motion, core_timeline, ref_camera};
use crate::export::{self, Smoother, WarpSettings, MAX_LOOKAHEAD};
use crate::metrics::{self, plots, Input};
use crate::reference::smoother::{Horizon, RefBell, RefBellParams, RefLookahead};
use crate::reference::warp::ROW_TIME_MARGIN;
use crate::reference::{self};

/// The virtual camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SmootherArg {
    /// Hold the physical orientation of frame 0's row 0 for the whole recording (a tripod).
    Lock,
    /// The non-linear filter (Bell et al. 2014) of the core, with the crop guarantee.
    Bell,
    /// A causal first-order slerp low-pass (time constant --tau), with the crop guarantee.
    Lowpass,
    /// Karpenko et al.'s offline Gaussian smoother (--sigma), non-causal, with the crop
    /// guarantee.
    Gaussian,
}

/// The virtual camera's options, shared by `warp` and `stabilize`.
#[derive(Debug, Clone, Args)]
pub struct SmootherOpts {
    /// Virtual camera (warp: lock by default; stabilize: bell).
    #[arg(long, value_enum)]
    pub smoother: Option<SmootherArg>,
    /// Crop margin per side, a fraction of the width and of the height, in (0, 0.45].
    #[arg(long, default_value_t = 0.1)]
    pub crop: f64,
    /// Frames of lookahead (latency) for bell, 0..=32.
    #[arg(long, default_value_t = 0)]
    pub lookahead: u16,
    /// Lock the virtual camera's roll to gravity (bell).
    #[arg(long)]
    pub horizon_lock: bool,
    /// With --horizon-lock: lock the pitch too (the optical axis stays horizontal).
    #[arg(long, requires = "horizon_lock")]
    pub horizon_pitch: bool,
    /// Time constant of lowpass, s.
    #[arg(long, default_value_t = 0.2)]
    pub tau: f64,
    /// σ of gaussian, s.
    #[arg(long, default_value_t = 0.5)]
    pub sigma: f64,
}

impl SmootherOpts {
    /// The smoother, `default` when none was named; bad values are clear errors.
    pub fn smoother_or(&self, default: SmootherArg) -> anyhow::Result<Smoother> {
        if !(self.crop > 0.0 && self.crop <= 0.45) {
            anyhow::bail!(
                "--crop {}: the crop margin must lie in (0, 0.45] (a fraction of the width and the height per side)",
                self.crop
            );
        }
        if self.lookahead as usize > MAX_LOOKAHEAD {
            anyhow::bail!(
                "--lookahead {}: the buffer holds at most {MAX_LOOKAHEAD} frames",
                self.lookahead
            );
        }
        let which = self.smoother.unwrap_or(default);
        if which != SmootherArg::Bell && (self.lookahead > 0 || self.horizon_lock) {
            anyhow::bail!("--lookahead and --horizon-lock apply to --smoother bell only");
        }
        Ok(match which {
            SmootherArg::Lock => Smoother::Lock,
            SmootherArg::Bell => Smoother::Bell {
                lookahead: self.lookahead,
                horizon: self.horizon(),
            },
            SmootherArg::Lowpass => Smoother::Lowpass { tau: self.tau },
            SmootherArg::Gaussian => Smoother::Gaussian { sigma: self.sigma },
        })
    }

    /// `warp`'s smoother (lock by default).
    pub fn smoother(&self) -> anyhow::Result<Smoother> {
        self.smoother_or(SmootherArg::Lock)
    }

    fn horizon(&self) -> HorizonLock {
        match (self.horizon_lock, self.horizon_pitch) {
            (false, _) => HorizonLock::Off,
            (true, false) => HorizonLock::Roll,
            (true, true) => HorizonLock::RollPitch,
        }
    }
}

/// Arguments of `stabilize`.
#[derive(Debug, Args)]
pub struct StabilizeArgs {
    /// The dataset directory.
    pub dir: PathBuf,
    /// A model file (output of `lab fit`) to use instead of camera.toml.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Orientation filter.
    #[arg(long, value_enum, default_value_t = Fusion::Vqf)]
    pub fusion: Fusion,
    /// Virtual camera and crop.
    #[command(flatten)]
    pub smoothing: SmootherOpts,
    /// Run bell's f64 twin instead of the fixed-point core.
    #[arg(long)]
    pub reference: bool,
    /// Mesh pitch of the warp the wobble is measured for, px.
    #[arg(long, default_value_t = 16)]
    pub cell: u16,
    /// Turn off rest detection and the online gyro-bias estimate.
    #[arg(long)]
    pub no_rest_bias: bool,
    /// Print the metrics as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write orientation.png, crop.png and spectrum.png into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Also write the per-frame virtual orientations (frame,t,w,x,y,z) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

fn to_ref(q: gyrowarp_core::math::Quat) -> UnitQuaternion<f64> {
    let [w, x, y, z] = q.to_f64();
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// The virtual path of a run and its latency.
pub fn virtual_path(
    ds: &crate::dataset::Dataset,
    s: &WarpSettings,
    reference_twin: bool,
) -> anyhow::Result<Vec<UnitQuaternion<f64>>> {
    match s.smoother {
        Smoother::Lowpass { .. } | Smoother::Gaussian { .. } => {
            export::baseline_orientations(ds, s)
        }
        Smoother::Bell { lookahead, horizon } if reference_twin => {
            let (tl, up) = core_motion(ds, s)?;
            let clock = reference::Calibration::from_camera_model(&ds.camera)?;
            let orient = |t: f64| tl.orientation_at(clock.t_imu(t));
            let cam = ref_camera(ds, s.direction);
            let mut p = RefBellParams::with_margin(s.crop);
            p.horizon = match horizon {
                HorizonLock::Off => Horizon::Off,
                HorizonLock::Roll => Horizon::Roll,
                HorizonLock::RollPitch => Horizon::RollPitch,
            };
            let mut la = RefLookahead::new(RefBell::new(&cam, &p)?, lookahead as usize);
            let mut out = Vec::with_capacity(ds.frames.len());
            let mut take = |r: Option<(f64, Result<_, _>)>| -> anyhow::Result<()> {
                if let Some((t, r)) = r {
                    let r: crate::reference::smoother::RefFrameOutput = r
                        .map_err(|e| anyhow::anyhow!("{e}"))
                        .with_context(|| format!("the frame at t = {t} s has no IMU coverage"))?;
                    out.push(r.orientation);
                }
                Ok(())
            };
            for f in &ds.frames {
                // The core's up as the streaming core reads it: at the first sample that
                // covers the frame's lookup span (its rows and the row-time margin).
                let h = cam.height as f64;
                let last = [-ROW_TIME_MARGIN, h - 1.0 + ROW_TIME_MARGIN]
                    .map(|y| cam.row_time(f.t, y))
                    .into_iter()
                    .fold(f64::MIN, f64::max);
                let t = clock.t_imu(last);
                if let Some(&(_, u)) = up.get(up.partition_point(|&(tu, _)| tu < t)) {
                    la.bell.up = u;
                }
                take(la.push(f.t, &orient))?;
            }
            loop {
                let r = la.flush(&orient);
                if r.is_none() {
                    break;
                }
                take(r)?;
            }
            Ok(out)
        }
        _ => {
            let mut out = vec![UnitQuaternion::identity(); ds.frames.len()];
            export::stream_core(ds, s, &mut |f, _| {
                out[f.index] = to_ref(f.virtual_orientation);
                Ok(())
            })?;
            Ok(out)
        }
    }
}

/// Runs a virtual camera over a recording and measures it: the metrics, their time
/// series (for the plots) and the virtual path, one orientation per frame. The metrics
/// are f64, on the core's own orientations (the same timeline every smoother sees).
pub fn measure(
    ds: &crate::dataset::Dataset,
    s: &WarpSettings,
    reference_twin: bool,
) -> anyhow::Result<(metrics::Metrics, metrics::Series, Vec<UnitQuaternion<f64>>)> {
    let path = virtual_path(ds, s, reference_twin)?;
    let tl = core_timeline(ds, s)?;
    let clock = reference::Calibration::from_camera_model(&ds.camera)?;
    let orient = |t: f64| tl.orientation_at(clock.t_imu(t));
    let cam = ref_camera(ds, s.direction);
    let frames: Vec<f64> = ds.frames.iter().map(|f| f.t).collect();
    let fps = export::frame_period(&ds.frames).map_or(30.0, |p| 1.0 / p);
    let (m, series) = metrics::compute(&Input {
        camera: &cam,
        margin: s.crop,
        frames: &frames,
        virtual_path: &path,
        orientation: &orient,
        latency_frames: s.smoother.latency_frames(fps),
        cell: s.cell as usize,
    })
    .map_err(|e| anyhow::anyhow!("{e}"))
    .context("a frame's rows are not covered by the IMU log")?;
    Ok((m, series, path))
}

/// Runs `stabilize`.
pub fn run(a: &StabilizeArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.dir, a.model.as_deref())?;
    let smoother = a.smoothing.smoother_or(SmootherArg::Bell)?;
    if a.reference && !matches!(smoother, Smoother::Bell { .. }) {
        anyhow::bail!("--reference applies to --smoother bell only");
    }
    if a.cell == 0 {
        anyhow::bail!("--cell must be at least 1 px");
    }
    let s = WarpSettings {
        fusion: a.fusion,
        rest_bias: !a.no_rest_bias,
        smoother,
        crop: a.smoothing.crop,
        cell: a.cell,
        fit: MeshFit::Balanced,
        direction: ReadoutDirection::TopToBottom,
    };
    let (m, series, path) = measure(&ds, &s, a.reference)?;
    if let Some(out) = &a.out {
        let mut text = String::from("frame,t,w,x,y,z\n");
        for (f, q) in ds.frames.iter().zip(&path) {
            let c = q.quaternion();
            text.push_str(&format!(
                "{},{},{},{},{},{}\n",
                f.frame, f.t, c.w, c.i, c.j, c.k
            ));
        }
        write_output(out, &text, a.force)?;
    }
    if let Some(dir) = &a.plots {
        let title = format!("{} ({}, crop {})", a.dir.display(), smoother.name(), s.crop);
        let written = plots::write_all(dir, &title, &series, a.force)?;
        for p in written {
            eprintln!("wrote {}", p.display());
        }
    }
    let text = if a.json {
        format!("{}\n", serde_json::to_string_pretty(&m)?)
    } else {
        format!(
            "{} frames at {:.2} fps, smoother {}, crop {} per side, latency {} frames\n\
             jitter above 1 Hz: {:.3} deg/s ({:.3} px/frame), raw camera {:.3} deg/s: reduced by {:.1} dB\n\
             stability {:.3} (raw {:.3}); lag {:.2} deg; wobble {:.4} px (uncorrected rolling shutter {:.2} px)\n\
             crop violations: {} frames, worst overshoot {:.3} px ({} frames where not even the physical view fits)\n",
            m.frames,
            m.fps,
            smoother.name(),
            s.crop,
            m.latency_frames,
            m.jitter_deg_s,
            m.jitter_px_per_frame,
            m.raw_jitter_deg_s,
            m.jitter_reduction_db,
            m.stability,
            m.raw_stability,
            m.lag_deg,
            m.wobble_px,
            m.raw_wobble_px,
            m.crop_violations,
            m.crop_overshoot_px,
            m.crop_infeasible_frames
        )
    };
    emit(None, &text, false)?;
    Ok(())
}
