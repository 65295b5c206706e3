//! The per-point mapping with its implicit rolling-shutter row time.
//!
//! For an output pixel x_out the source pixel solves
//!
//! ```text
//! y_src = g(y_src),   g(y) = [distort(K R_wc(row_time(y))ᵀ R_v K⁻¹ x_out)]_y
//! ```
//!
//! Fixed-point iteration y ← g(y) converges when the contraction factor
//! c = (readout/height)·|∂y_src/∂t| is below one, i.e. while the image moves vertically
//! more slowly than the readout sweeps the rows (at f = 1000 px, 1080 rows, 20 ms: up
//! to 54 rad/s of pitch). The error falls by c per step; the iteration stops when a step
//! moves y by at most [`TOLERANCE`] (the remaining error is then ≈ c/(1 − c)·tolerance)
//! or after [`MAX_ITERATIONS`], and the point is then marked as not converged. Row times
//! are extrapolated a little beyond the frame and then clamped ([`Camera::row_time`]),
//! so g is constant far outside it and points whose source leaves the frame converge too.
//!
//! Each step looks the orientation up exactly on the [`OrientationSource`] (slerp between
//! IMU samples on a [`Timeline`](crate::timeline::Timeline)), rotates the unit ray by
//! q(t)* ⊗ q_v and projects it through the lens: no approximation other than rounding.

use crate::camera::{Camera, PX_FRAC};
use crate::math::vec3::normalize_raw;
use crate::math::{Quat, Vec3, Q30};
use crate::time::Instant;

use super::{OrientationSource, WarpError};

/// Stop iterating when a step moves the source row by at most 2⁻¹⁰ px ([`Px`] raw 64).
///
/// [`Px`]: crate::camera::Px
pub const TOLERANCE: i32 = 1 << (PX_FRAC - 10);
/// Give up after this many steps (c = 0.5 still converges to 2⁻¹⁰ px from 100 px).
pub const MAX_ITERATIONS: u8 = 16;

/// A solved point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SolvedPoint {
    /// Source pixel [x, y] in [`Px`](crate::camera::Px) raw bits.
    pub src: [i32; 2],
    /// The capture instant of the source row used.
    pub row_time: Instant,
    /// The ray is in front of the camera and inside the lens model's range.
    pub in_range: bool,
    /// The iteration met the tolerance.
    pub converged: bool,
    /// Steps taken (orientation lookups).
    pub iterations: u8,
}

/// One frame's warp problem: camera, frame instant, virtual orientation, physical
/// orientations.
#[derive(Debug, Clone, Copy)]
pub struct FrameWarp<'a, O: ?Sized> {
    /// The camera.
    pub camera: &'a Camera,
    /// Capture instant of the first-read row (frames.csv's t for a top-to-bottom readout).
    pub t_frame: Instant,
    /// The virtual orientation R_v (camera to world) of the output view.
    pub virtual_orientation: Quat,
    /// The physical orientations.
    pub source: &'a O,
}

impl<'a, O: OrientationSource + ?Sized> FrameWarp<'a, O> {
    /// A frame's warp problem.
    pub fn new(
        camera: &'a Camera,
        t_frame: Instant,
        virtual_orientation: Quat,
        source: &'a O,
    ) -> Self {
        Self {
            camera,
            t_frame,
            virtual_orientation,
            source,
        }
    }

    /// The unit output ray of pixel (x, y) ([`Px`](crate::camera::Px) raw), Q30.
    pub fn output_ray(&self, x: i32, y: i32) -> Vec3<Q30> {
        let r = self.camera.ray(x, y);
        // z = 1 is never zero: normalisation always succeeds.
        Vec3::from_bits(normalize_raw(r).unwrap_or([0, 0, 1 << 30]))
    }

    /// q(t)* ⊗ q_v: the rotation R_wc(t)ᵀ R_v from the output view to the sensor at t.
    pub fn relative_rotation(&self, t: Instant) -> Result<Quat, WarpError> {
        let q = self.source.orientation_at(t)?;
        Ok(q.conj().mul(self.virtual_orientation))
    }

    /// The source pixel of a unit output ray through the sensor orientation `rel`.
    pub fn project(&self, rel: Quat, ray: Vec3<Q30>) -> ([i32; 2], bool) {
        self.camera.project(rel.rotate(ray).to_bits())
    }

    /// Solves the source pixel of output pixel (x, y) ([`Px`](crate::camera::Px) raw),
    /// starting the iteration at source row `y_guess` (the neighbouring vertex's
    /// solution, or y itself).
    pub fn solve(&self, x: i32, y: i32, y_guess: i32) -> Result<SolvedPoint, WarpError> {
        self.solve_ray(self.output_ray(x, y), y_guess)
    }

    /// [`Self::solve`] for a precomputed unit output ray.
    pub fn solve_ray(&self, ray: Vec3<Q30>, y_guess: i32) -> Result<SolvedPoint, WarpError> {
        let mut y_row = y_guess;
        let mut it = 0u8;
        loop {
            let t = self.camera.row_time(self.t_frame, y_row);
            let (src, in_range) = self.project(self.relative_rotation(t)?, ray);
            it += 1;
            let step = (src[1] as i64 - y_row as i64).unsigned_abs();
            // A step that stays on the same clamped row time has converged too (only
            // looked at when the step is large: a row time is a 64-bit division).
            let converged =
                step <= TOLERANCE as u64 || self.camera.row_time(self.t_frame, src[1]) == t;
            if converged || it >= MAX_ITERATIONS {
                return Ok(SolvedPoint {
                    src,
                    row_time: t,
                    in_range,
                    converged,
                    iterations: it,
                });
            }
            y_row = src[1];
        }
    }
}
