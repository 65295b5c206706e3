//! Step 6: the same residuals computed through per-frame source-coordinate tables, so
//! that the motion the core's warp tables predict for the tracks can be compared with
//! the measurements ([`super::core_tables`] is the adapter over the core's mesh tables).
//!
//! A warp table of frame f maps each output pixel u to the (distorted) source pixel
//! s_f(u) that the output shows (DESIGN.md: the output view is an ideal pinhole camera
//! with the input's K and no distortion). If every frame's table is built for one
//! *locked* virtual orientation R_v (the virtual camera held still in the world), a
//! distant static point appears at the same output pixel in every frame. A track seen at
//! x_a in frame a is then predicted in frame b by
//!
//! ```text
//! u = s_a⁻¹(x_a)        (Newton on the table of frame a)
//! x̂_b = s_b(u),          residual = x_b − x̂_b
//! ```
//!
//! which equals the lab's residual ([`super::residuals`]) when the tables are exact.
//! When the virtual camera moves (a smoother), output pixel u of frame a shows the world
//! direction R_v,a K⁻¹ u, which frame b's output shows at u' ~ K R_v,bᵀ R_v,a K⁻¹ u
//! ([`SourceTables::transfer`]): the virtual orientations are the tables' own input, so
//! this step is exact and the prediction is still the tables'.
//! [`ModelTables`] is the exact table from the lab's own f64 model, so the interface is
//! tested here; [`super::core_tables::CoreTables`] implements it over the fixed-point
//! core's mesh tables (`gyrowarp lab residuals --through-core`).

use nalgebra::{UnitQuaternion, Vector3};

use super::data::LabData;
use super::pairs::Pair;
use super::residuals::Evaluator;
use crate::simulate::camera_model::solve_rolling_shutter;

/// Per-frame source-coordinate tables of one recording.
pub trait SourceTables {
    /// The (distorted) source pixel that output pixel `out` of frame `frame` shows, or
    /// None outside the table (or for a frame it does not hold).
    fn source(&self, frame: u64, out: [f64; 2]) -> Option<[f64; 2]>;

    /// The output pixel of frame `to` that shows what output pixel `out` of frame `from`
    /// shows (the virtual camera's own motion); the identity for a locked virtual camera.
    fn transfer(&self, from: u64, to: u64, out: [f64; 2]) -> Option<[f64; 2]> {
        let _ = (from, to);
        Some(out)
    }
}

/// The output pixel of frame `frame` whose source is `src` (Newton with a
/// finite-difference Jacobian of the table, from `guess`), or None.
pub fn invert<T: SourceTables + ?Sized>(
    tables: &T,
    frame: u64,
    src: [f64; 2],
    guess: [f64; 2],
) -> Option<[f64; 2]> {
    let mut u = guess;
    let h = 0.5;
    for _ in 0..30 {
        let s = tables.source(frame, u)?;
        let f = [s[0] - src[0], s[1] - src[1]];
        if f[0].hypot(f[1]) < 1e-9 {
            return Some(u);
        }
        let sx = tables.source(frame, [u[0] + h, u[1]])?;
        let sy = tables.source(frame, [u[0], u[1] + h])?;
        let (a, b) = ((sx[0] - s[0]) / h, (sy[0] - s[0]) / h);
        let (c, d) = ((sx[1] - s[1]) / h, (sy[1] - s[1]) / h);
        let det = a * d - b * c;
        if det.abs() < 1e-12 {
            return None;
        }
        u = [
            u[0] - (d * f[0] - b * f[1]) / det,
            u[1] - (-c * f[0] + a * f[1]) / det,
        ];
    }
    let s = tables.source(frame, u)?;
    ((s[0] - src[0]).hypot(s[1] - src[1]) < 1e-6).then_some(u)
}

/// The residual of pair `p` through the tables (x_b − s_b(T_ba s_a⁻¹(x_a)), T_ba the
/// [`SourceTables::transfer`]), or None.
pub fn table_residual<T: SourceTables + ?Sized>(tables: &T, p: &Pair) -> Option<[f64; 2]> {
    let u = invert(tables, p.frame_a, p.a, p.a)?;
    let u = tables.transfer(p.frame_a, p.frame_b, u)?;
    let b = tables.source(p.frame_b, u)?;
    Some([p.b[0] - b[0], p.b[1] - b[1]])
}

/// Residuals of every pair of `data` through `tables` (None where a table cannot
/// predict it).
pub fn table_residuals<T: SourceTables + ?Sized>(
    tables: &T,
    data: &LabData,
) -> Vec<Option<[f64; 2]>> {
    data.pairs()
        .iter()
        .map(|p| table_residual(tables, p))
        .collect()
}

/// Exact f64 source tables of the lab's model with the virtual camera locked at `r_v`
/// (R_wc of the output view): output pixel u → ray K⁻¹u → world R_v K⁻¹u → the pixel of
/// frame f that sees it, rolling shutter and lens included.
pub struct ModelTables<'a> {
    ev: &'a Evaluator,
    frames: std::collections::HashMap<u64, f64>,
    r_v: UnitQuaternion<f64>,
}

impl<'a> ModelTables<'a> {
    /// Tables of `ev`'s model for the frames of `data`, locked at `r_v`.
    pub fn new(ev: &'a Evaluator, data: &LabData, r_v: UnitQuaternion<f64>) -> Self {
        let frames = data
            .pairs()
            .iter()
            .flat_map(|p| [(p.frame_a, p.t_a), (p.frame_b, p.t_b)])
            .collect();
        ModelTables { ev, frames, r_v }
    }
}

impl SourceTables for ModelTables<'_> {
    fn source(&self, frame: u64, out: [f64; 2]) -> Option<[f64; 2]> {
        let t_frame = *self.frames.get(&frame)?;
        let cam = self.ev.camera();
        let ray = Vector3::new((out[0] - cam.cx) / cam.fx, (out[1] - cam.cy) / cam.fy, 1.0);
        let d_w = self.r_v * ray;
        let tl = self.ev.timeline();
        let clock = tl.calibration();
        let mut hint = 0;
        solve_rolling_shutter(cam, t_frame, out[1], |t| {
            match tl.orientation(clock.t_imu(t), &mut hint) {
                Some(q) => q.inverse_transform_vector(&d_w),
                None => Vector3::new(0.0, 0.0, -1.0),
            }
        })
        .map(|s| s.pixel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::tests::hidden;
    use crate::simulate::record;

    #[test]
    fn exact_tables_give_the_lab_residuals() {
        let cfg = hidden(3.0, 60, 8, "distortion=-0.1,0;readout_time=0.02");
        let rec = record(&cfg).unwrap();
        let data = LabData::new(&rec.dataset).unwrap();
        let ev = data.evaluator(&rec.dataset.camera, false).unwrap();
        // lock the virtual camera at the orientation of the first pair's frame
        let p0 = data.pairs()[0];
        let mut h = 0;
        let r_v = ev
            .timeline()
            .orientation(ev.timeline().calibration().t_imu(p0.t_a), &mut h)
            .unwrap();
        let tables = ModelTables::new(&ev, &data, r_v);
        let mut n = 0;
        for (p, r) in data
            .pairs()
            .iter()
            .zip(table_residuals(&tables, &data))
            .take(500)
        {
            let (Some(r), Ok(pred)) = (r, ev.predict(p)) else {
                continue;
            };
            assert!(
                (r[0] - pred.residual[0]).abs() < 1e-5 && (r[1] - pred.residual[1]).abs() < 1e-5,
                "{r:?} vs {:?}",
                pred.residual
            );
            n += 1;
        }
        assert!(n > 400, "{n}");
    }
}
