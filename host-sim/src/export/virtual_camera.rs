//! The virtual camera of a core warp run: `lock`, the core's non-linear filter (`bell`,
//! optionally with lookahead and horizon lock) streamed sample by sample as on the
//! drone, and the host baselines (`lowpass`, `gaussian`), computed by the f64 reference
//! from the core's own orientations and handed to the core as one orientation per frame.

use std::collections::VecDeque;

use anyhow::{bail, Context};
use gyrowarp_core::camera::{Camera, ReadoutDirection};
use gyrowarp_core::math::{Quat, Q30};
use gyrowarp_core::smoother::{BellParams, CropParams, FrameOutput, HorizonLock, Lookahead};
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::Timeline;
use nalgebra::{UnitQuaternion, Vector3};

use super::{core_camera, WarpSettings, WARP_TIMELINE};
use crate::core_run::{calibrated, camera_motion, core_calibration, run_core, Track};
use crate::dataset::{Dataset, FrameRecord};
use crate::reference::smoother::{gaussian, lowpass, RefCrop, RefCropParams};
use crate::reference::warp::{Readout, RefCamera};
use crate::reference::{self, ReferenceTimeline};

/// The most frames of lookahead the streaming filter buffers.
pub const MAX_LOOKAHEAD: usize = 32;

/// The virtual camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Smoother {
    /// The physical orientation at frame 0's row 0, held for the whole recording.
    Lock,
    /// The core's non-linear filter (Bell et al. 2014) with the crop guarantee.
    Bell {
        /// Frames of lookahead (latency), 0..=[`MAX_LOOKAHEAD`].
        lookahead: u16,
        /// Horizon lock.
        horizon: HorizonLock,
    },
    /// A causal first-order slerp low-pass with time constant `tau` (s), with the
    /// crop guarantee (f64 reference).
    Lowpass {
        /// Time constant, s.
        tau: f64,
    },
    /// Karpenko et al.'s offline Gaussian smoother with σ = `sigma` (s), with the crop
    /// guarantee (f64 reference; non-causal).
    Gaussian {
        /// σ, s.
        sigma: f64,
    },
}

impl Smoother {
    /// The CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            Smoother::Lock => "lock",
            Smoother::Bell { .. } => "bell",
            Smoother::Lowpass { .. } => "lowpass",
            Smoother::Gaussian { .. } => "gaussian",
        }
    }

    /// Frames of future the smoother uses before it can output a frame.
    pub fn latency_frames(&self, fps: f64) -> usize {
        match *self {
            Smoother::Bell { lookahead, .. } => lookahead as usize,
            Smoother::Gaussian { sigma } => (3.0 * sigma * fps).ceil() as usize,
            _ => 0,
        }
    }
}

/// The core's filter parameters for a crop margin and horizon lock, with a clear error.
pub fn bell_params(crop: f64, horizon: HorizonLock) -> anyhow::Result<BellParams> {
    if !(crop > 0.0 && crop <= 0.45) {
        bail!("--crop {crop}: the crop margin must lie in (0, 0.45] (a fraction of the width and the height per side)");
    }
    let mut p = BellParams::with_crop(CropParams::with_margin(Q30::from_num(crop)));
    p.horizon = horizon;
    Ok(p)
}

/// One frame of a stream: its index in frames.csv, the virtual orientation, and the
/// core filter's report (`bell` only).
#[derive(Debug, Clone, Copy)]
pub struct StreamedFrame {
    /// Index in frames.csv.
    pub index: usize,
    /// The frame.
    pub frame: FrameRecord,
    /// R_v.
    pub virtual_orientation: Quat,
    /// What the core's filter did.
    pub output: Option<FrameOutput>,
}

/// The f64 camera matching the core's readout direction.
pub fn ref_camera(ds: &Dataset, direction: ReadoutDirection) -> RefCamera {
    RefCamera::from_model(
        &ds.camera,
        match direction {
            ReadoutDirection::TopToBottom => Readout::TopToBottom,
            ReadoutDirection::BottomToTop => Readout::BottomToTop,
        },
    )
}

/// The core's camera motion (the strapdown of its filter's bias-corrected gyro over the
/// whole log, what its warp takes) as an f64 timeline.
pub fn core_timeline(ds: &Dataset, s: &WarpSettings) -> anyhow::Result<ReferenceTimeline> {
    Ok(core_motion(ds, s)?.0)
}

/// Per timeline entry, the fusion's up direction in the motion's frame (t_imu in s, unit
/// vector): what the core's horizon lock levels against.
pub type UpTrack = Vec<(f64, Vector3<f64>)>;

/// [`core_timeline`] and its [`UpTrack`].
pub fn core_motion(ds: &Dataset, s: &WarpSettings) -> anyhow::Result<(ReferenceTimeline, UpTrack)> {
    let (cal, _) = core_calibration(&ds.camera)?;
    let run = run_core(
        &ds.imu,
        &cal,
        s.fusion.core(),
        s.rest_bias,
        Track::Motion,
        &indicatif::ProgressBar::hidden(),
    );
    let entries = run
        .orientations
        .iter()
        .map(|&(t, q)| {
            (
                t,
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
            )
        })
        .collect();
    let up = run
        .orientations
        .iter()
        .zip(&run.up)
        .map(|(&(t, _), u)| (t, Vector3::from(*u)))
        .collect();
    Ok((ReferenceTimeline::from_entries(entries)?, up))
}

/// The baselines' virtual orientations (one per frame), from the core's orientations.
pub fn baseline_orientations(
    ds: &Dataset,
    s: &WarpSettings,
) -> anyhow::Result<Vec<UnitQuaternion<f64>>> {
    let tl = core_timeline(ds, s)?;
    let clock = reference::Calibration::from_camera_model(&ds.camera)?;
    let orient = |t: f64| tl.orientation_at(clock.t_imu(t));
    let cam = ref_camera(ds, s.direction);
    if !(s.crop > 0.0 && s.crop <= 0.45) {
        bail!("--crop {}: the crop margin must lie in (0, 0.45]", s.crop);
    }
    let crop = RefCrop::new(&cam, &RefCropParams::with_margin(s.crop))?;
    let frames: Vec<f64> = ds.frames.iter().map(|f| f.t).collect();
    let out = match s.smoother {
        Smoother::Lowpass { tau } => {
            if !(tau > 0.0 && tau.is_finite()) {
                bail!("--tau {tau}: the low-pass time constant must be positive (s)");
            }
            lowpass::lowpass(&cam, &crop, &frames, tau, &orient, 12)
        }
        Smoother::Gaussian { sigma } => {
            if !(sigma > 0.0 && sigma.is_finite()) {
                bail!("--sigma {sigma}: the Gaussian σ must be positive (s)");
            }
            gaussian::gaussian(&cam, &crop, &frames, sigma, &orient, 12)
        }
        _ => bail!("{} is not a baseline", s.smoother.name()),
    };
    Ok(out
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("a frame's rows are not covered by the IMU log")?
        .into_iter()
        .map(|f| f.v)
        .collect())
}

enum Virtual {
    Lock(Option<Quat>),
    Bell(Box<Lookahead<MAX_LOOKAHEAD>>),
    Given(Vec<Quat>),
}

/// Streams the dataset through the core — IMU samples through the filter into the
/// timeline, each frame to the virtual camera as soon as the IMU covers its rows (and
/// its lookahead) — and calls `each` with every frame and the timeline (which still
/// holds the frame's rows). A frame outside the IMU log is an error naming it.
pub fn stream_core(
    ds: &Dataset,
    s: &WarpSettings,
    each: &mut dyn FnMut(&StreamedFrame, &Timeline<WARP_TIMELINE>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let (cal, map) = core_calibration(&ds.camera)?;
    let cam: Camera = core_camera(&ds.camera, s.direction, &ds.frames)?;
    let mut virt = match s.smoother {
        Smoother::Lock => Virtual::Lock(None),
        Smoother::Bell { lookahead, horizon } => {
            let p = bell_params(s.crop, horizon)?;
            Virtual::Bell(Box::new(
                Lookahead::new(&cam, &p, lookahead)
                    .map_err(|e| anyhow::anyhow!("--lookahead {lookahead}: {e}"))?,
            ))
        }
        _ => Virtual::Given(
            baseline_orientations(ds, s)?
                .into_iter()
                .map(|q| {
                    let c = q.quaternion();
                    Quat::from_f64([c.w, c.i, c.j, c.k]).unwrap_or(Quat::IDENTITY)
                })
                .collect(),
        ),
    };
    let mut f = camera_motion(s.fusion.core(), s.rest_bias);
    let mut tl: Box<Timeline<WARP_TIMELINE>> = Box::new(Timeline::new(map));
    let mut next = 0usize;
    let mut pending: VecDeque<usize> = VecDeque::new();
    let first_imu = ds.imu.first().map(|r| r.t).unwrap_or(0.0);
    let what = |i: usize| {
        let fr = ds.frames[i];
        let t_frame = Instant::from_secs_f64(fr.t);
        format!(
            "frame {} at t = {} s: its rows need the IMU from {:.6} s (IMU clock), but the log starts at {} s",
            fr.frame,
            fr.t,
            map.imu_time(cam.lookup_span(t_frame).0).as_secs_f64(),
            first_imu
        )
    };
    let mut emit = |index: usize,
                    output: Option<FrameOutput>,
                    q: Quat,
                    tl: &Timeline<WARP_TIMELINE>|
     -> anyhow::Result<()> {
        each(
            &StreamedFrame {
                index,
                frame: ds.frames[index],
                virtual_orientation: q,
                output,
            },
            tl,
        )
    };
    let mut handle = |virt: &mut Virtual,
                      pending: &mut VecDeque<usize>,
                      index: Option<usize>,
                      tl: &Timeline<WARP_TIMELINE>|
     -> anyhow::Result<bool> {
        match virt {
            Virtual::Lock(held) => {
                let Some(i) = index else { return Ok(false) };
                let t_frame = Instant::from_secs_f64(ds.frames[i].t);
                let q = match *held {
                    Some(q) => q,
                    None => {
                        let q = tl
                            .orientation_at(cam.top_row_time(t_frame))
                            .map_err(|e| anyhow::anyhow!("{e}"))
                            .with_context(|| what(i))?;
                        *held = Some(q);
                        q
                    }
                };
                emit(i, None, q, tl)?;
                Ok(true)
            }
            Virtual::Given(v) => {
                let Some(i) = index else { return Ok(false) };
                emit(i, None, v[i], tl)?;
                Ok(true)
            }
            Virtual::Bell(la) => {
                let ready = match index {
                    Some(i) => {
                        pending.push_back(i);
                        la.push(&cam, Instant::from_secs_f64(ds.frames[i].t), tl)
                            .map_err(|e| anyhow::anyhow!("{e}"))
                            .with_context(|| what(i))?
                    }
                    None => la.flush(&cam, tl),
                };
                let Some(r) = ready else {
                    return Ok(index.is_some());
                };
                let Some(i) = pending.pop_front() else {
                    return Ok(false);
                };
                let out = r
                    .output
                    .map_err(|e| anyhow::anyhow!("{e}"))
                    .with_context(|| what(i))?;
                emit(i, Some(out), out.orientation, tl)?;
                Ok(true)
            }
        }
    };
    let mut lp = cal.lowpass();
    for rec in &ds.imu {
        if f.update(&calibrated(&cal, &mut lp, rec)).is_err() {
            continue;
        }
        let t_rec = Instant::from_secs_f64(rec.t);
        tl.push(t_rec, f.motion()).ok();
        while let Some(fr) = ds.frames.get(next) {
            let (_, last) = cam.lookup_span(Instant::from_secs_f64(fr.t));
            if map.imu_time(last) > t_rec {
                break;
            }
            // The fusion's gravity in the motion's frame, for the horizon lock.
            tl.set_up(f.up());
            handle(&mut virt, &mut pending, Some(next), &tl)?;
            next += 1;
        }
    }
    if let Some(fr) = ds.frames.get(next) {
        bail!(
            "frame {} at t = {} s (camera clock) needs the IMU beyond the end of the log ({} s on the IMU clock); {} frames have no warp",
            fr.frame,
            fr.t,
            ds.imu.last().map(|r| r.t).unwrap_or(0.0),
            ds.frames.len() - next
        );
    }
    while handle(&mut virt, &mut pending, None, &tl)? {}
    Ok(())
}
