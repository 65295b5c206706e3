//! The non-linear filter in f64 (the core's `smoother::bell`, same equations, same
//! decisions). The guarantee's fraction is the point of the bisection below; the core
//! finds the same grid point by a search that interpolates the crop's distance from
//! fitting (`docs/ALGORITHMS.md` § Smoother), which is the same point whenever fitting
//! is monotone along slerp(v, p).

use nalgebra::{UnitQuaternion, Vector3};

use super::crop::{RefCrop, RefCropParams};
use super::horizon::Horizon;
use super::velocity::physical_velocity;
use super::{Orientation, Status};
use crate::reference::timeline::{slerp, TimelineError};
use crate::reference::warp::RefCamera;

/// Parameters (the core's defaults: d = 7/8, β = 1, α from 3/4 (ω → 0) to 1/2 (ω = 1), the velocity
/// fitted to 8 orientations over 4 frame intervals, 12 halvings; padding 1/64 of the
/// margin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefBellParams {
    /// The crop.
    pub crop: RefCropParams,
    /// d.
    pub damping: f64,
    /// β.
    pub beta: u8,
    /// Halvings of the guarantee's search.
    pub search_steps: u8,
    /// Horizon lock.
    pub horizon: Horizon,
    /// n: the physical velocity is the slope over the last n frame intervals,
    /// T = t_k − t_{k−1}.
    pub velocity_frames: u32,
    /// m: orientations the slope is fitted to, 2..=16 (2: the n-interval mean).
    pub velocity_samples: u32,
    /// α at ω = 1 (α = α_max − (α_max − α_min) ω^β).
    pub alpha_min: f64,
    /// α as ω → 0.
    pub alpha_max: f64,
}

impl RefBellParams {
    /// Defaults with margin `m`.
    pub fn with_margin(m: f64) -> Self {
        Self {
            crop: RefCropParams::with_margin(m),
            damping: 7.0 / 8.0,
            beta: 1,
            search_steps: 12,
            horizon: Horizon::Off,
            alpha_min: 0.5,
            alpha_max: 0.75,
            velocity_frames: 4,
            velocity_samples: 8,
        }
    }
}

/// One frame's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefFrameOutput {
    /// R_v.
    pub orientation: UnitQuaternion<f64>,
    /// p_k at the middle row.
    pub physical: UnitQuaternion<f64>,
    /// Applied Δv_k.
    pub velocity: UnitQuaternion<f64>,
    /// ω of the prediction.
    pub protrusion: f64,
    /// α used (d when inside).
    pub alpha: f64,
    /// The guarantee's fraction toward p.
    pub pull: f64,
    /// What the guarantee did.
    pub status: Status,
    /// Overshoot of the orientation used, px (infeasible frames only).
    pub overshoot: f64,
}

/// The filter's state between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefState {
    /// v_{k−1}.
    pub v: UnitQuaternion<f64>,
    /// Δv_{k−1}.
    pub dv: UnitQuaternion<f64>,
    /// p_{k−1} (None after a hold).
    pub p: Option<UnitQuaternion<f64>>,
    /// t_{k−1}.
    pub t: f64,
    /// Whether Δv_{k−1} is known (false after the first frame and after a hold: the
    /// next frame starts with the physical velocity).
    pub moving: bool,
}

/// The filter.
#[derive(Debug, Clone)]
pub struct RefBell {
    /// The camera.
    pub camera: RefCamera,
    /// The crop.
    pub crop: RefCrop,
    /// Parameters.
    pub params: RefBellParams,
    /// State (None before the first frame).
    pub state: Option<RefState>,
    /// The world's up direction in the orientations' frame (ẑ unless set; the core
    /// reads it from its source, `OrientationSource::up`).
    pub up: Vector3<f64>,
}

/// The middle row's instant.
pub fn middle_row_time(cam: &RefCamera, t_frame: f64) -> f64 {
    cam.row_time(t_frame, (cam.height as f64 - 1.0) / 2.0)
}

/// The crop guarantee: `v` if its crop fits; else the nearest orientation along
/// slerp(v, p) that fits, by `steps` halvings; else `p` (infeasible). Returns
/// (orientation, status, fraction toward p, overshoot px).
pub fn guarantee(
    crop: &RefCrop,
    cam: &RefCamera,
    t_frame: f64,
    v: UnitQuaternion<f64>,
    p: UnitQuaternion<f64>,
    orientation: Orientation<'_>,
    steps: u8,
) -> Result<(UnitQuaternion<f64>, Status, f64, f64), TimelineError> {
    if crop.evaluate(cam, t_frame, &v, orientation, false)?.fits {
        return Ok((v, Status::Inside, 0.0, 0.0));
    }
    let at_p = crop.evaluate(cam, t_frame, &p, orientation, true)?;
    if !at_p.fits {
        return Ok((p, Status::Infeasible, 1.0, at_p.overshoot));
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..steps {
        let mid = lo + (hi - lo) / 2.0;
        let q = slerp(&v, &p, mid);
        if crop.evaluate(cam, t_frame, &q, orientation, false)?.fits {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let q = if hi == 1.0 { p } else { slerp(&v, &p, hi) };
    Ok((q, Status::Clamped, hi, 0.0))
}

impl RefBell {
    /// A filter; errors name the bad parameter.
    pub fn new(camera: &RefCamera, params: &RefBellParams) -> anyhow::Result<Self> {
        if !(0.0..=1.0).contains(&params.damping) {
            anyhow::bail!("the damping must lie in [0, 1]");
        }
        if !(1..=8).contains(&params.beta)
            || !(1..=30).contains(&params.search_steps)
            || !(1..=8).contains(&params.velocity_frames)
            || !(2..=16).contains(&params.velocity_samples)
        {
            anyhow::bail!(
                "beta and the velocity window must lie in 1..=8, the velocity samples in 2..=16, the search steps in 1..=30"
            );
        }
        if !(0.0 <= params.alpha_min
            && params.alpha_min <= params.alpha_max
            && params.alpha_max <= 1.0)
        {
            anyhow::bail!("alpha_min and alpha_max must satisfy 0 <= alpha_min <= alpha_max <= 1");
        }
        Ok(Self {
            camera: *camera,
            crop: RefCrop::new(camera, &params.crop)?,
            params: *params,
            state: None,
            up: Vector3::z(),
        })
    }

    /// One frame. On an error the filter holds (v kept, velocity zero, no physical
    /// velocity next frame).
    pub fn update(
        &mut self,
        t_frame: f64,
        orientation: Orientation<'_>,
    ) -> Result<RefFrameOutput, TimelineError> {
        match self.try_step(t_frame, orientation) {
            Ok(o) => Ok(o),
            Err(e) => {
                if let Some(s) = self.state.as_mut() {
                    s.dv = UnitQuaternion::identity();
                    s.p = None;
                    s.t = t_frame;
                    s.moving = false;
                }
                Err(e)
            }
        }
    }

    fn try_step(
        &mut self,
        t_frame: f64,
        orientation: Orientation<'_>,
    ) -> Result<RefFrameOutput, TimelineError> {
        let cam = self.camera;
        let p = orientation(middle_row_time(&cam, t_frame))?;
        let id = UnitQuaternion::identity();
        let (v_prev, dv_prev, p_prev, moving) = match self.state {
            Some(s) => (s.v, s.dv, s.p, s.moving),
            None => (p, id, Some(p), false),
        };
        let mut dp = p_prev.map_or(id, |q| q.inverse() * p);
        if let (Some(s), true) = (self.state, p_prev.is_some()) {
            let tm = middle_row_time(&cam, t_frame);
            if let Some(v) = physical_velocity(
                orientation,
                tm,
                &p,
                t_frame - s.t,
                self.params.velocity_frames,
                self.params.velocity_samples,
            ) {
                dp = v;
            }
        }
        // A filter that has no velocity yet starts with the physical one.
        let dv_prev = if moving || self.state.is_none() {
            dv_prev
        } else {
            dp
        };
        let (dv, protrusion, alpha) = if self.state.is_none() {
            (id, 0.0, 1.0)
        } else {
            let e = self
                .crop
                .evaluate(&cam, t_frame, &(v_prev * dv_prev), orientation, true)?;
            if e.protrusion == 0.0 {
                let d = self.params.damping;
                (slerp(&id, &dv_prev, d), 0.0, d)
            } else {
                let w = e.protrusion.min(1.0);
                let (lo, hi) = (self.params.alpha_min, self.params.alpha_max);
                let alpha = hi - (hi - lo) * w.powi(self.params.beta as i32);
                (slerp(&dp, &dv_prev, alpha), e.protrusion, alpha)
            }
        };
        let first = self.state.is_none();
        let v = self.params.horizon.apply(v_prev * dv, &self.up);
        let (v, status, pull, overshoot) = guarantee(
            &self.crop,
            &cam,
            t_frame,
            v,
            p,
            orientation,
            self.params.search_steps,
        )?;
        let applied = v_prev.inverse() * v;
        self.state = Some(RefState {
            v,
            dv: applied,
            p: Some(p),
            t: t_frame,
            moving: !first,
        });
        Ok(RefFrameOutput {
            orientation: v,
            physical: p,
            velocity: applied,
            protrusion,
            alpha,
            pull,
            status,
            overshoot,
        })
    }
}
