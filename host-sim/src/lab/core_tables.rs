//! Step 6, the core side: the lab's residuals computed through the fixed-point core's
//! mesh tables, so that a fitted model can be seen to improve the core's warp by the
//! same amount as the lab's f64 prediction (`gyrowarp lab residuals DIR --model MODEL
//! --through-core`).
//!
//! The tables are built exactly as `gyrowarp warp DIR --model MODEL` builds them
//! ([`crate::export::run_core_warp`]: the model's calibration, clock map, camera and lens
//! in the core's Q formats, the core's filter streaming the IMU into its timeline, one
//! rolling-shutter mesh per frame). [`CoreTables`] is the [`SourceTables`] over them: the
//! source pixel of an output pixel is the bilinear interpolation of the four vertices
//! around it — what a hardware warper does with the table — and the virtual camera's own
//! motion between two frames is the exact rotation of their virtual orientations (the
//! tables' input, not a prediction). A pair's residual is then x_b − s_b(T_ba s_a⁻¹(x_a))
//! ([`super::warp_tables`]).
//!
//! Where they differ from the lab's residuals: the interpolation inside a cell (the
//! balanced fit keeps it to a few hundredths of a pixel at 16-px cells), the fixed-point
//! arithmetic (far smaller), and the filter's bias estimate. The timeline of the core
//! holds the camera's motion (the strapdown of the filter's bias-corrected gyro,
//! `fusion::CameraMotion`), not the filter's attitude, so the accelerometer corrections
//! do not move the image; the filter only enters through its gyro-bias estimate. The
//! comparison runs the core's strapdown filter (`gyro`) without the online bias by
//! default: then every difference is the calibration, the clock, the lens or the table.
//! On the demo's 30 s hover every filter gives 0.6059 px (the lab's 0.6058 px), except
//! `--fusion vqf --rest-bias`, 0.876 px: VQF's in-motion bias estimate is an error there
//! (the recording has no gyro bias).

use std::collections::{HashMap, HashSet};

use gyrowarp_core::camera::ReadoutDirection;
use gyrowarp_core::smoother::HorizonLock;
use gyrowarp_core::warp::{MeshFit, MeshGrid, VertexStatus};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::data::LabData;
use super::robust::Robust;
use super::warp_tables::{table_residual, SourceTables};
use crate::cli::common::Fusion;
use crate::core_run::core_calibration;
use crate::dataset::Dataset;
use crate::export::{core_camera, run_core_warp, Smoother, WarpSettings};
use gyrowarp_core::time::Instant;

/// How the core's tables are built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreOptions {
    /// The core's filter.
    pub fusion: Fusion,
    /// Rest detection and the online gyro-bias estimate.
    pub rest_bias: bool,
    /// Vertex pitch, px.
    pub cell: u16,
    /// The virtual camera: `bell` (the default, lookahead 0) keeps the output view near
    /// the physical one, so every track stays inside the table.
    pub smoother: Smoother,
    /// Crop margin of the virtual camera.
    pub crop: f64,
}

impl Default for CoreOptions {
    /// The strapdown filter without the online bias (the lab's own physics), 16-px
    /// cells, `bell` with a 0.1 crop.
    fn default() -> Self {
        CoreOptions {
            fusion: Fusion::Gyro,
            rest_bias: false,
            cell: 16,
            smoother: Smoother::Bell {
                lookahead: 0,
                horizon: HorizonLock::Off,
            },
            crop: 0.1,
        }
    }
}

/// One frame's mesh: source pixels (f32 px, ample for a table whose resolution is
/// 2⁻¹⁶ px of a few thousand px), whether each vertex is usable, and R_v.
struct FrameTable {
    grid: MeshGrid,
    src: Vec<[f32; 2]>,
    usable: Vec<bool>,
    r_v: UnitQuaternion<f64>,
}

/// The core's mesh tables of the frames a recording's pairs use.
pub struct CoreTables {
    /// fx, fy, cx, cy of the output view (the input's K, DESIGN.md).
    k: [f64; 4],
    frames: HashMap<u64, FrameTable>,
}

impl CoreTables {
    /// Builds the core's tables of `ds` (its camera.toml or model) for the frames of
    /// `data`'s pairs. Frames whose rows (with the core's row-time margin) the IMU log
    /// does not cover are left out, as the lab leaves their pairs out: the core could
    /// not warp them (`gyrowarp warp` refuses such a recording, naming the frame).
    pub fn build(ds: &Dataset, data: &LabData, o: &CoreOptions) -> anyhow::Result<Self> {
        let (_, map) = core_calibration(&ds.camera)?;
        let cam = core_camera(&ds.camera, ReadoutDirection::TopToBottom, &ds.frames)?;
        let (first, last) = match (ds.imu.first(), ds.imu.last()) {
            (Some(a), Some(b)) => (Instant::from_secs_f64(a.t), Instant::from_secs_f64(b.t)),
            _ => anyhow::bail!("the IMU log is empty"),
        };
        let covered = |t: f64| {
            let (a, b) = cam.lookup_span(Instant::from_secs_f64(t));
            map.imu_time(a) >= first && map.imu_time(b) <= last
        };
        let mut inside = ds.clone();
        inside.frames.retain(|f| covered(f.t));
        let ds = &inside;
        let wanted: HashSet<u64> = data
            .pairs()
            .iter()
            .flat_map(|p| [p.frame_a, p.frame_b])
            .collect();
        let s = WarpSettings {
            fusion: o.fusion,
            rest_bias: o.rest_bias,
            smoother: o.smoother,
            crop: o.crop,
            cell: o.cell,
            fit: MeshFit::Balanced,
            direction: ReadoutDirection::TopToBottom,
        };
        let mut frames = HashMap::new();
        let want = |i: usize| ds.frames.get(i).is_some_and(|f| wanted.contains(&f.frame));
        run_core_warp(ds, &s, &want, &mut |f| {
            let q = f.virtual_orientation.to_f64();
            frames.insert(
                f.frame.frame,
                FrameTable {
                    grid: f.grid,
                    src: f
                        .vertices
                        .iter()
                        .map(|v| v.to_f64().map(|c| c as f32))
                        .collect(),
                    // A vertex outside the frame still holds the mapping; one beyond the
                    // lens range or not converged holds a clamp.
                    usable: f
                        .vertices
                        .iter()
                        .map(|v| {
                            matches!(v.status, VertexStatus::Valid | VertexStatus::OutsideFrame)
                        })
                        .collect(),
                    r_v: UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
                },
            );
            Ok(())
        })?;
        let m = &ds.camera;
        Ok(CoreTables {
            k: [m.fx, m.fy, m.cx, m.cy],
            frames,
        })
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

impl SourceTables for CoreTables {
    fn source(&self, frame: u64, out: [f64; 2]) -> Option<[f64; 2]> {
        let t = self.frames.get(&frame)?;
        let (cols, rows) = (t.grid.cols as usize, t.grid.rows as usize);
        let c = t.grid.cell as f64;
        let (gx, gy) = (out[0] / c, out[1] / c);
        // Up to one cell beyond the grid the outermost cell is extrapolated (the mapping
        // is smooth there); further out the table says nothing.
        if !(gx >= -1.0 && gy >= -1.0 && gx <= cols as f64 && gy <= rows as f64) {
            return None;
        }
        let i = (gx.floor() as i64).clamp(0, cols as i64 - 2) as usize;
        let j = (gy.floor() as i64).clamp(0, rows as i64 - 2) as usize;
        let (fx, fy) = (gx - i as f64, gy - j as f64);
        let v = |ii: usize, jj: usize| {
            let n = jj * cols + ii;
            match (t.src.get(n), t.usable.get(n)) {
                (Some(p), Some(true)) => Some([p[0] as f64, p[1] as f64]),
                _ => None,
            }
        };
        let (a, b, cc, d) = (v(i, j)?, v(i + 1, j)?, v(i, j + 1)?, v(i + 1, j + 1)?);
        let lerp = |k: usize| {
            (1.0 - fy) * ((1.0 - fx) * a[k] + fx * b[k]) + fy * ((1.0 - fx) * cc[k] + fx * d[k])
        };
        Some([lerp(0), lerp(1)])
    }

    fn transfer(&self, from: u64, to: u64, out: [f64; 2]) -> Option<[f64; 2]> {
        let (a, b) = (self.frames.get(&from)?, self.frames.get(&to)?);
        let [fx, fy, cx, cy] = self.k;
        let ray = Vector3::new((out[0] - cx) / fx, (out[1] - cy) / fy, 1.0);
        let r = b.r_v.inverse() * (a.r_v * ray);
        (r.z > 1e-6).then(|| [fx * r.x / r.z + cx, fy * r.y / r.z + cy])
    }
}

/// The residuals through the core's tables, beside the lab's f64 residuals of the same
/// model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CoreResiduals {
    /// Residual pairs of the recording.
    pub pairs: usize,
    /// Pairs the core's tables predict (both frames held, inside the tables).
    pub predicted: usize,
    /// Inliers among them (the lab's rule, its own scale).
    pub inliers: usize,
    /// sqrt(mean |r|²) over those inliers, px.
    pub rms_px: f64,
    /// The lab's f64 rms_px of the same model.
    pub lab_rms_px: f64,
    /// RMS of |r_core − r_lab| over pairs both predict and both count as inliers, px.
    pub difference_rms_px: f64,
    /// Largest such |r_core − r_lab|, px.
    pub difference_max_px: f64,
}

/// The residuals of `ds`'s model through the core's tables, and how they compare with
/// the lab's.
pub fn through_core(
    ds: &Dataset,
    data: &LabData,
    o: &CoreOptions,
) -> anyhow::Result<CoreResiduals> {
    let lab = data.residuals(&ds.camera, None)?;
    let tables = CoreTables::build(ds, data, o)?;
    let core: Vec<Option<[f64; 2]>> = data
        .pairs()
        .iter()
        .map(|p| table_residual(&tables, p))
        .collect();
    let norms: Vec<f64> = core.iter().flatten().map(|r| r[0].hypot(r[1])).collect();
    let robust = Robust::from_norms(&norms);
    let inl: Vec<f64> = norms
        .iter()
        .copied()
        .filter(|&n| robust.is_inlier(n))
        .collect();
    let rms = (inl.iter().map(|n| n * n).sum::<f64>() / inl.len() as f64).sqrt();
    let (mut s, mut n, mut max) = (0.0, 0usize, 0.0f64);
    for e in lab.entries.iter().filter(|e| e.inlier) {
        let Some(Some(c)) = core.get(e.pair) else {
            continue;
        };
        if !robust.is_inlier(c[0].hypot(c[1])) {
            continue;
        }
        let d = (c[0] - e.pred.residual[0]).hypot(c[1] - e.pred.residual[1]);
        s += d * d;
        n += 1;
        max = max.max(d);
    }
    if inl.is_empty() {
        anyhow::bail!(
            "none of the {} residual pairs can be predicted through the core's tables ({} frames built)",
            core.len(),
            tables.len()
        );
    }
    Ok(CoreResiduals {
        pairs: core.len(),
        predicted: norms.len(),
        inliers: inl.len(),
        rms_px: rms,
        lab_rms_px: lab.rms_px(),
        difference_rms_px: if n > 0 {
            (s / n as f64).sqrt()
        } else {
            f64::NAN
        },
        difference_max_px: max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::fit::{fit, FitOptions};
    use crate::lab::tests::hidden;
    use crate::lab::LabEffect;
    use crate::simulate::record;

    /// The loop closes in the core: camera.toml misses four effects (one of them the
    /// gyro low-pass, which only the core's [`LowpassInverse`] undoes); through the
    /// core's tables its residuals are far above the floor, and after `lab fit` the
    /// fitted model's tables predict the tracks as well as the lab's f64 model does.
    ///
    /// [`LowpassInverse`]: gyrowarp_core::imu::LowpassInverse
    #[test]
    fn fitted_model_through_the_core_matches_the_lab() {
        let cfg = hidden(
            6.0,
            120,
            11,
            "readout_time=0.018;nominal:readout_time=0;gyro_lowpass=0.004;distortion=-0.1,0;gyro_bias=0.01,-0.008,0.005",
        );
        let rec = record(&cfg).unwrap();
        let floor = 2.0 * cfg.tracks.pixel_sigma;
        let data = LabData::new(&rec.dataset).unwrap();
        let o = CoreOptions::default();
        let before = through_core(&rec.dataset, &data, &o).unwrap();
        eprintln!("camera.toml: {before:?}");
        assert!(before.rms_px > 5.0 * floor, "{before:?}");
        let add = [
            LabEffect::GyroBias,
            LabEffect::ReadoutTime,
            LabEffect::GyroLowpass,
            LabEffect::Distortion,
        ];
        let f = fit(&data, &rec.dataset.camera, &add, FitOptions::default()).unwrap();
        let mut ds = rec.dataset.clone();
        ds.camera = f.model.clone();
        {
            let after = through_core(&ds, &data, &o).unwrap();
            eprintln!("fitted: {after:?} (floor {floor})");
            assert!(
                after.predicted as f64 > 0.95 * after.pairs as f64,
                "{after:?}"
            );
            assert!((after.lab_rms_px - f.rms_px).abs() < 1e-6 * f.rms_px);
            // The same model through the core: within 5 % of the lab's RMS, and within
            // 10 % of the noise floor.
            assert!(
                (after.rms_px / after.lab_rms_px - 1.0).abs() < 0.05,
                "{after:?}"
            );
            assert!(after.rms_px < 1.1 * floor, "{after:?}");
        }
    }
}
