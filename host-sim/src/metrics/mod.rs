//! Stabilization metrics from the orientations and the warp alone (no video), for any
//! virtual camera. JSON keys are those of issue 5.
//!
//! Per-frame signals: the physical orientation p_k at each frame's middle row (the raw
//! camera) and the virtual orientation v_k (the output view). A view's angular velocity
//! is ω_k = 2 log(q_{k−1}* ⊗ q_k) / Δt_k (camera axes).
//!
//! - `jitter_deg_s`: the RMS of the output's ω above the cut-off (1 Hz), from the
//!   Hann-windowed power spectrum of each axis ([`spectrum`]), summed over the axes;
//!   `jitter_px_per_frame` the same motion in pixels per frame: pitch and yaw times the
//!   focal length, roll times the crop's half-diagonal (its corners move most), divided
//!   by the frame rate; `jitter_reduction_db` = 20 log₁₀(raw / output), the raw camera's
//!   jitter computed the same way from p_k.
//! - `stability`: Liu et al. 2013 on the output path (the integrated ω per axis): the
//!   energy of the DFT bins 1…5 (the lowest after DC) over all bins but DC, the smallest
//!   of the three axes; 1 is a path with only the slowest motion.
//! - `crop_violations`: frames on which any sample of the crop (mapped through the exact
//!   per-row warp, sampled twice as densely as the smoother's own test: 65 rows, 17
//!   columns) falls outside the frame; `crop_overshoot_px` the worst distance outside.
//! - `latency_frames`: frames of future the smoother used (its buffer), given by the
//!   caller; `lag_deg`: RMS angle between v_k and a zero-phase low-pass of the physical
//!   path (the Gaussian average with σ = √ln 2 / (2π · 1 Hz) = 0.133 s, −3 dB at 1 Hz).
//! - `wobble_px`: the largest within-frame residual over the rows: along the centre
//!   column, the exact source of each mid-cell row against the linear interpolation of
//!   the exact sources of the mesh rows around it (what a warper interpolating a mesh of
//!   `cell` px does), less the frame's mean residual; `raw_wobble_px` the same for the
//!   uncorrected rolling shutter (one orientation per frame, the middle row's): the jello
//!   the correction removes.

pub mod plots;
pub mod spectrum;

use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use crate::reference::smoother::bell::middle_row_time;
use crate::reference::smoother::gaussian::smooth_path;
use crate::reference::smoother::{angle, log_half, Orientation, RefCrop, RefCropParams};
use crate::reference::timeline::TimelineError;
use crate::reference::warp::{ExactWarp, RefCamera};

/// The jitter cut-off, Hz.
pub const CUTOFF_HZ: f64 = 1.0;

/// The metrics (JSON keys as in the issue, plus the raw camera's values for context).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Metrics {
    /// Output RMS angular velocity above 1 Hz, deg/s.
    pub jitter_deg_s: f64,
    /// The same in px per frame.
    pub jitter_px_per_frame: f64,
    /// 20 log₁₀(raw / output jitter), dB.
    pub jitter_reduction_db: f64,
    /// Liu et al.'s stability of the output path, [0, 1].
    pub stability: f64,
    /// Frames whose crop shows pixels from outside the frame.
    pub crop_violations: usize,
    /// The worst overshoot, px.
    pub crop_overshoot_px: f64,
    /// Frames of lookahead (buffer) the smoother needs.
    pub latency_frames: usize,
    /// RMS angle to the zero-phase low-pass of the physical path, deg.
    pub lag_deg: f64,
    /// Largest within-frame residual of the corrected output, px.
    pub wobble_px: f64,
    /// Raw camera: RMS angular velocity above 1 Hz, deg/s.
    pub raw_jitter_deg_s: f64,
    /// Raw camera: the same in px per frame.
    pub raw_jitter_px_per_frame: f64,
    /// Raw camera: stability.
    pub raw_stability: f64,
    /// Raw camera: the uncorrected rolling-shutter wobble, px.
    pub raw_wobble_px: f64,
    /// Frames on which not even the physical orientation keeps the crop inside.
    pub crop_infeasible_frames: usize,
    /// Frames measured.
    pub frames: usize,
    /// Frame rate, Hz.
    pub fps: f64,
}

/// Everything the plots show, per frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Frame instants (middle row), s.
    pub t: Vec<f64>,
    /// Physical path per axis (integrated ω), deg.
    pub physical_deg: Vec<[f64; 3]>,
    /// Virtual path per axis: the physical path plus v's offset from p, deg.
    pub virtual_deg: Vec<[f64; 3]>,
    /// Use of the crop margin: 0 where the crop sits nominally, 1 at the frame edge.
    pub crop_use: Vec<f64>,
    /// Spectrum frequencies, Hz.
    pub freq: Vec<f64>,
    /// Raw angular-velocity power per bin, (deg/s)².
    pub raw_power: Vec<f64>,
    /// Output angular-velocity power per bin, (deg/s)².
    pub out_power: Vec<f64>,
}

/// What the metrics are computed from.
pub struct Input<'a> {
    /// The camera.
    pub camera: &'a RefCamera,
    /// Crop margin per side.
    pub margin: f64,
    /// Frames' first-row instants, s (camera clock).
    pub frames: &'a [f64],
    /// Virtual orientation per frame.
    pub virtual_path: &'a [UnitQuaternion<f64>],
    /// The physical orientation at a camera instant.
    pub orientation: Orientation<'a>,
    /// Frames of lookahead the smoother used.
    pub latency_frames: usize,
    /// Mesh pitch of the warp, px (for the wobble).
    pub cell: usize,
}

fn rates(t: &[f64], q: &[UnitQuaternion<f64>]) -> Vec<Vector3<f64>> {
    (1..q.len())
        .map(|k| log_half(&(q[k - 1].inverse() * q[k])) * (2.0 / (t[k] - t[k - 1])))
        .collect()
}

fn integrate(w: &[Vector3<f64>], t: &[f64]) -> Vec<Vector3<f64>> {
    let mut acc = Vector3::zeros();
    let mut out = vec![acc];
    for (k, r) in w.iter().enumerate() {
        acc += r * (t[k + 1] - t[k]);
        out.push(acc);
    }
    out
}

/// Axis spectra of ω (rad/s): (freq, power per axis per bin).
fn axis_spectra(w: &[Vector3<f64>], fps: f64) -> (Vec<f64>, Vec<[f64; 3]>) {
    let mut freq = Vec::new();
    let mut per: Vec<[f64; 3]> = Vec::new();
    for a in 0..3 {
        let x: Vec<f64> = w.iter().map(|v| v[a]).collect();
        let (f, p) = spectrum::power_spectrum(&x, fps);
        if per.is_empty() {
            per = vec![[0.0; 3]; p.len()];
            freq = f;
        }
        for (k, v) in p.into_iter().enumerate() {
            per[k][a] = v;
        }
    }
    (freq, per)
}

/// (rad/s RMS above the cut-off, px per frame RMS above the cut-off).
fn jitter(freq: &[f64], per: &[[f64; 3]], fx: f64, fy: f64, r_roll: f64, fps: f64) -> (f64, f64) {
    let band = |a: usize| {
        freq.iter()
            .zip(per)
            .filter(|(f, _)| **f > CUTOFF_HZ)
            .map(|(_, p)| p[a])
            .sum::<f64>()
    };
    let (px, py, pz) = (band(0), band(1), band(2));
    // Pitch (about x) moves the image vertically (fy), yaw (about y) horizontally (fx).
    let pix = (fy * fy * px + fx * fx * py + r_roll * r_roll * pz).sqrt() / fps;
    ((px + py + pz).sqrt(), pix)
}

/// Liu et al.'s stability of a path (per axis: bins 1..=5 over bins 1..N−1, the
/// smallest of the axes; an axis without motion counts as 1).
pub fn stability(path: &[Vector3<f64>]) -> f64 {
    let n = path.len();
    if n < 12 {
        return 1.0;
    }
    (0..3)
        .map(|a| {
            let x: Vec<f64> = path.iter().map(|v| v[a]).collect();
            let mean = x.iter().sum::<f64>() / n as f64;
            let var: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
            if var < 1e-18 {
                return 1.0;
            }
            let low: f64 = (1..=5)
                .map(|k| {
                    let (mut re, mut im) = (0.0, 0.0);
                    for (i, v) in x.iter().enumerate() {
                        let ph = -2.0 * std::f64::consts::PI * (k * i) as f64 / n as f64;
                        re += (v - mean) * ph.cos();
                        im += (v - mean) * ph.sin();
                    }
                    re * re + im * im
                })
                .sum();
            // Σ_{k=1}^{N−1} |X_k|² = N Σ (x − x̄)²; the one-sided half of it.
            (low / (n as f64 * var / 2.0)).min(1.0)
        })
        .fold(1.0, f64::min)
}

/// Computes the metrics and the plot series.
pub fn compute(inp: &Input<'_>) -> Result<(Metrics, Series), TimelineError> {
    let cam = inp.camera;
    let n = inp.frames.len().min(inp.virtual_path.len());
    let frames = &inp.frames[..n];
    let tm: Vec<f64> = frames.iter().map(|&t| middle_row_time(cam, t)).collect();
    let p: Vec<UnitQuaternion<f64>> = tm
        .iter()
        .map(|&t| (inp.orientation)(t))
        .collect::<Result<_, _>>()?;
    let v = &inp.virtual_path[..n];
    let fps = {
        let mut d: Vec<f64> = tm.windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).map_or(30.0, |x| 1.0 / x)
    };
    let (wp, wv) = (rates(&tm, &p), rates(&tm, v));
    let half_diag = {
        let (w, h) = (cam.width as f64, cam.height as f64);
        0.5 * ((1.0 - 2.0 * inp.margin) * w).hypot((1.0 - 2.0 * inp.margin) * h)
    };
    let (freq, sp) = axis_spectra(&wp, fps);
    let (_, sv) = axis_spectra(&wv, fps);
    let (raw_j, raw_px) = jitter(&freq, &sp, cam.fx, cam.fy, half_diag, fps);
    let (out_j, out_px) = jitter(&freq, &sv, cam.fx, cam.fy, half_diag, fps);
    let path_p = integrate(&wp, &tm);
    let offsets: Vec<Vector3<f64>> = (0..n)
        .map(|k| log_half(&(p[k].inverse() * v[k])) * 2.0)
        .collect();
    let path_v: Vec<Vector3<f64>> = (0..n).map(|k| path_p[k] + offsets[k]).collect();

    // Zero-phase low-pass of the physical path, −3 dB at 1 Hz.
    let sigma = (2f64.ln()).sqrt() / (2.0 * std::f64::consts::PI * CUTOFF_HZ);
    let lp = smooth_path(&tm, &p, sigma);
    let lag = (v
        .iter()
        .zip(&lp)
        .map(|(a, b)| angle(&(a.inverse() * b)).powi(2))
        .sum::<f64>()
        / n.max(1) as f64)
        .sqrt();

    // Crop, densely, without a guard.
    let mut cp = RefCropParams::with_margin(inp.margin);
    cp.rows = 65;
    cp.columns = 17;
    cp.guard = 0.0;
    cp.curvature = false;
    let crop = RefCrop::new(cam, &cp).map_err(|_| TimelineError::NotANumber)?;
    let (mut violations, mut overshoot, mut infeasible) = (0usize, 0.0f64, 0usize);
    let mut crop_use = Vec::with_capacity(n);
    let (mut wobble, mut raw_wobble) = (0.0f64, 0.0f64);
    for k in 0..n {
        let e = crop.evaluate(cam, frames[k], &v[k], inp.orientation, true)?;
        if !e.fits {
            violations += 1;
            overshoot = overshoot.max(e.overshoot);
            let ep = crop.evaluate(cam, frames[k], &p[k], inp.orientation, true)?;
            if !ep.fits {
                infeasible += 1;
            }
        }
        crop_use.push(1.0 - e.slack);
        let (w, rw) = frame_wobble(cam, &crop, frames[k], v[k], p[k], inp.orientation, inp.cell)?;
        wobble = wobble.max(w);
        raw_wobble = raw_wobble.max(rw);
    }
    let deg = 180.0 / std::f64::consts::PI;
    let d3 = |x: &Vector3<f64>| [x.x * deg, x.y * deg, x.z * deg];
    let metrics = Metrics {
        jitter_deg_s: out_j * deg,
        jitter_px_per_frame: out_px,
        // A view that does not move at all (lock) reads as 1e-9 rad/s: a finite number.
        jitter_reduction_db: 20.0 * (raw_j.max(1e-9) / out_j.max(1e-9)).log10(),
        stability: stability(&path_v),
        crop_violations: violations,
        crop_overshoot_px: overshoot,
        latency_frames: inp.latency_frames,
        lag_deg: lag * deg,
        wobble_px: wobble,
        raw_jitter_deg_s: raw_j * deg,
        raw_jitter_px_per_frame: raw_px,
        raw_stability: stability(&path_p),
        raw_wobble_px: raw_wobble,
        crop_infeasible_frames: infeasible,
        frames: n,
        fps,
    };
    let sum = |s: &[[f64; 3]]| -> Vec<f64> {
        s.iter().map(|p| (p[0] + p[1] + p[2]) * deg * deg).collect()
    };
    let series = Series {
        t: tm.clone(),
        physical_deg: path_p.iter().map(d3).collect(),
        virtual_deg: path_v.iter().map(d3).collect(),
        crop_use,
        freq: freq.clone(),
        raw_power: sum(&sp),
        out_power: sum(&sv),
    };
    Ok((metrics, series))
}

/// (output wobble, raw wobble) of one frame, px.
fn frame_wobble(
    cam: &RefCamera,
    crop: &RefCrop,
    t_frame: f64,
    v: UnitQuaternion<f64>,
    p: UnitQuaternion<f64>,
    orientation: Orientation<'_>,
    cell: usize,
) -> Result<(f64, f64), TimelineError> {
    let [_, _, y0, y1] = crop.rect;
    let x = cam.cx;
    let exact = ExactWarp {
        camera: cam,
        t_frame,
        virtual_orientation: v,
        orientation,
    };
    let c = cell.max(1) as f64;
    let mut out_res: Vec<[f64; 2]> = Vec::new();
    let j0 = (y0 / c).floor().max(0.0) as usize;
    let j1 = (y1 / c).ceil() as usize;
    let mut prev = exact.source(x, j0 as f64 * c)?;
    for j in j0..j1 {
        let next = exact.source(x, (j + 1) as f64 * c)?;
        let mid = exact.source(x, (j as f64 + 0.5) * c)?;
        if prev.valid && next.valid && mid.valid {
            out_res.push([
                mid.src[0] - 0.5 * (prev.src[0] + next.src[0]),
                mid.src[1] - 0.5 * (prev.src[1] + next.src[1]),
            ]);
        }
        prev = next;
    }
    // Raw: the exact rolling-shutter source of the physical view against one
    // orientation for the whole frame (the middle row's).
    let raw = ExactWarp {
        camera: cam,
        t_frame,
        virtual_orientation: p,
        orientation,
    };
    let t_mid = middle_row_time(cam, t_frame);
    let mut raw_res: Vec<[f64; 2]> = Vec::new();
    for k in 0..crop.params.rows {
        let y = y0 + (y1 - y0) * k as f64 / (crop.params.rows - 1) as f64;
        let e = raw.source(x, y)?;
        if let (true, Some((g, _))) = (e.valid, raw.source_at_time(x, y, t_mid)?) {
            raw_res.push([e.src[0] - g[0], e.src[1] - g[1]]);
        }
    }
    Ok((spread(&out_res), spread(&raw_res)))
}

/// The largest distance of a residual from the mean residual.
fn spread(r: &[[f64; 2]]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    let n = r.len() as f64;
    let m = [
        r.iter().map(|v| v[0]).sum::<f64>() / n,
        r.iter().map(|v| v[1]).sum::<f64>() / n,
    ];
    r.iter()
        .map(|v| (v[0] - m[0]).hypot(v[1] - m[1]))
        .fold(0.0, f64::max)
}
