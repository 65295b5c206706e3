//! The crop mapped into the input frame through the exact per-row warp (the core's
//! `smoother::crop`): the same rectangle, the same boundary samples in the same order.

use nalgebra::UnitQuaternion;

use super::regions::RefRegions;
use super::Orientation;
use crate::reference::timeline::TimelineError;
use crate::reference::warp::{ExactWarp, RefCamera};

/// How the crop is tested.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefCropParams {
    /// Margin per side, (0, 0.45].
    pub margin: f64,
    /// Padding, a fraction of the margin, [0, 1).
    pub padding: f64,
    /// Test rows along the side edges.
    pub rows: usize,
    /// Test points along the top and bottom edges.
    pub columns: usize,
    /// Guard, px.
    pub guard: f64,
    /// Bound the mapped edges' curvature between samples (the core's test): each triple
    /// of consecutive samples of an edge must fit by κ = max(|Δ²x|, |Δ²y|) / 8 more.
    /// Off for a plain check of the samples (the metrics').
    pub curvature: bool,
}

impl RefCropParams {
    /// The core's defaults for margin `m`: padding 1/64, 33 rows, 9 columns, guard 1/4 px,
    /// the curvature bound.
    pub fn with_margin(margin: f64) -> Self {
        Self {
            margin,
            padding: 0.015625,
            rows: 33,
            columns: 9,
            guard: 0.25,
            curvature: true,
        }
    }
}

/// One orientation's crop test.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefCropEval {
    /// Largest ω.
    pub protrusion: f64,
    /// Largest overshoot beyond the frame edge, px.
    pub overshoot: f64,
    /// Every sample fits (in range, converged, inside the frame less the guard).
    pub fits: bool,
    /// Smallest slack (fraction of the margin left to the frame edge).
    pub slack: f64,
    /// Samples evaluated.
    pub samples: usize,
}

/// A crop for one camera.
#[derive(Debug, Clone, PartialEq)]
pub struct RefCrop {
    /// Parameters.
    pub params: RefCropParams,
    /// Rectangle [x0, x1, y0, y1] in output pixels.
    pub rect: [f64; 4],
    /// Regions.
    pub regions: RefRegions,
    /// Boundary samples (output pixels), with whether each starts an edge.
    pub points: Vec<[f64; 2]>,
}

impl RefCrop {
    /// Checks the parameters (the core's rules).
    pub fn new(cam: &RefCamera, p: &RefCropParams) -> anyhow::Result<Self> {
        if !(p.margin > 0.0 && p.margin <= 0.45) {
            anyhow::bail!(
                "the crop margin must lie in (0, 0.45] (a fraction per side); got {}",
                p.margin
            );
        }
        if !(0.0..1.0).contains(&p.padding) {
            anyhow::bail!("the padding must lie in [0, 1); got {}", p.padding);
        }
        if !(2..=257).contains(&p.rows) || !(2..=257).contains(&p.columns) {
            anyhow::bail!("the crop test needs 2 to 257 rows and columns");
        }
        let (w, h) = (cam.width as f64, cam.height as f64);
        let (mw, mh) = (p.margin * w, p.margin * h);
        let rect = [-0.5 + mw, w - 0.5 - mw, -0.5 + mh, h - 0.5 - mh];
        let [x0, x1, y0, y1] = rect;
        let lerp = |a: f64, b: f64, k: usize, n: usize| a + (b - a) * k as f64 / (n - 1) as f64;
        let mut points = Vec::new();
        for x in [x0, x1] {
            for k in 0..p.rows {
                points.push([x, lerp(y0, y1, k, p.rows)]);
            }
        }
        for y in [y0, y1] {
            for k in 1..p.columns - 1 {
                points.push([lerp(x0, x1, k, p.columns), y]);
            }
        }
        Ok(Self {
            params: *p,
            rect,
            regions: RefRegions::new(cam, p.margin, p.padding, p.guard),
            points,
        })
    }

    /// Tests the crop of virtual orientation `v` on the frame starting at `t_frame`:
    /// every sample (`full`) or up to the first that does not fit.
    pub fn evaluate(
        &self,
        cam: &RefCamera,
        t_frame: f64,
        v: &UnitQuaternion<f64>,
        orientation: Orientation<'_>,
        full: bool,
    ) -> Result<RefCropEval, TimelineError> {
        let warp = ExactWarp {
            camera: cam,
            t_frame,
            virtual_orientation: *v,
            orientation,
        };
        let mut e = RefCropEval {
            fits: true,
            slack: f64::INFINITY,
            ..Default::default()
        };
        // Each sample's signed distance beyond the guarded frame (∞: not valid), for the
        // curvature bound.
        let g = &self.regions;
        let mut bound = Vec::with_capacity(self.points.len());
        for &[x, y] in &self.points {
            let s = warp.source(x, y)?;
            e.samples += 1;
            let w = if s.valid && s.src[0].is_finite() && s.src[1].is_finite() {
                (0..2)
                    .map(|a| {
                        (g.frame[2 * a] + g.guard - s.src[a])
                            .max(s.src[a] - (g.frame[2 * a + 1] - g.guard))
                    })
                    .fold(f64::NEG_INFINITY, f64::max)
            } else {
                f64::INFINITY
            };
            bound.push((s.src, w));
            // `valid`: converged, in front, inside the lens range and on the sensor; a
            // sample that fits the guarded frame is on the sensor, so `fits && valid` is
            // the core's `fits && in_range && converged`.
            let j = if s.src[0].is_finite() {
                self.regions.judge(s.src)
            } else {
                super::regions::RefPointEval {
                    protrusion: 2.0,
                    // Behind the camera: at least the frame's diagonal.
                    overshoot: (cam.width as f64).hypot(cam.height as f64),
                    fits: false,
                    slack: f64::NEG_INFINITY,
                }
            };
            e.protrusion = e.protrusion.max(j.protrusion);
            e.overshoot = e.overshoot.max(j.overshoot);
            e.slack = e.slack.min(j.slack);
            if !(j.fits && s.valid) {
                e.fits = false;
                if !full {
                    break;
                }
            }
        }
        if self.params.curvature && bound.len() == self.points.len() && !self.curvature_fits(&bound)
        {
            e.fits = false;
        }
        Ok(e)
    }

    /// The curvature bound (the core's `smoother::crop` docs): through every three
    /// consecutive samples of an edge — the side edges top to bottom, the top and bottom
    /// edges from corner to corner — max(w) + max(|Δ²x|, |Δ²y|) / 8 ≤ 0, with w each
    /// sample's signed distance beyond the guarded frame.
    fn curvature_fits(&self, samples: &[([f64; 2], f64)]) -> bool {
        let (r, c) = (self.params.rows, self.params.columns);
        let inner = c - 2;
        let left: Vec<usize> = (0..r).collect();
        let right: Vec<usize> = (r..2 * r).collect();
        let top: Vec<usize> = [0]
            .into_iter()
            .chain(2 * r..2 * r + inner)
            .chain([r])
            .collect();
        let bottom: Vec<usize> = [r - 1]
            .into_iter()
            .chain(2 * r + inner..2 * r + 2 * inner)
            .chain([2 * r - 1])
            .collect();
        [left, right, top, bottom].iter().all(|edge| {
            edge.windows(3).all(|t| {
                let [(a, wa), (b, wb), (s, ws)] = [samples[t[0]], samples[t[1]], samples[t[2]]];
                let kappa = (0..2)
                    .map(|k| (s[k] - 2.0 * b[k] + a[k]).abs())
                    .fold(0.0, f64::max)
                    / 8.0;
                wa.max(wb).max(ws) + kappa <= 0.0
            })
        })
    }
}
