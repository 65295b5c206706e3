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
/// orientations. `Clone`, `Copy` and `Debug` are written out, as they need nothing of
/// `O` (a warp holds a reference to it): a warp over a [`Timeline`](crate::timeline::Timeline),
/// which is neither `Copy` nor small, or over a `dyn OrientationSource` is `Copy` too
/// (the [`Stabilizer`](crate::pipeline::Stabilizer)'s frames hand one out).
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

impl<O: ?Sized> Clone for FrameWarp<'_, O> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<O: ?Sized> Copy for FrameWarp<'_, O> {}

impl<O: ?Sized> core::fmt::Debug for FrameWarp<'_, O> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FrameWarp")
            .field("camera", self.camera)
            .field("t_frame", &self.t_frame)
            .field("virtual_orientation", &self.virtual_orientation)
            .finish_non_exhaustive()
    }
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
            // looked at when the step is large, and without a row time's 64-bit division
            // unless the rows are within a few nanoseconds: [`same_row_time`]).
            let converged = step <= TOLERANCE as u64
                || same_row_time(self.camera, self.t_frame, t, y_row, src[1]);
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

    /// [`Self::solve_ray`] by the secant method on h(y) = g(y) − y: the same fixed point
    /// y = g(y), the same stopping rule (a step of at most [`TOLERANCE`], or a row time
    /// that the clamp holds still) and the same result g(y) at the last row, in fewer
    /// steps. The plain iteration's error falls by the contraction c = g′ per step
    /// (c ≈ 0.2 at 8 rad/s of pitch: seven steps from a guess 5 px off); the secant
    /// step
    ///
    /// ```text
    /// y ← y + h(y) / (1 − c),   c = (g(y) − g(y′)) / (y − y′)   (the last two rows)
    /// ```
    ///
    /// removes the linear part of the error, so two or three steps reach the tolerance.
    /// `slope` is an estimate of c for the first step (Q16, e.g. the previous boundary
    /// sample's; 0: a plain first step); it is returned updated for the next point, with
    /// the sensor rotation R_wc(t)ᵀ R_v at the point's row time t, which the last step
    /// looked up (`None` when the point went to the plain iteration, below). A
    /// slope estimate outside |c| ≤ 15/16 (a row-time clamp between the two rows) falls
    /// back to the plain step y ← g(y); one above 1 (g does not contract, and y = g(y) may
    /// have more than one solution) hands the point to [`Self::solve_ray`] from the same
    /// guess. Where g contracts (|c| < 1: one solution) both find the same one.
    ///
    /// | quantity | format | range |
    /// |---|---|---|
    /// | rows y, g(y), h | [`Px`] raw (I16F16) | i32; h and the row steps capped at ±2¹⁴ px for the product |
    /// | c, `slope` | Q16 in i32 | \|c\| ≤ 15/16 |
    ///
    /// [`Px`]: crate::camera::Px
    pub fn solve_ray_secant(
        &self,
        ray: Vec3<Q30>,
        y_guess: i32,
        slope: i32,
    ) -> Result<(SolvedPoint, i32, Option<Quat>), WarpError> {
        // |c| ≤ 15/16 in Q16, and the cap on the rows in the product (2^30 raw = 2^14 px).
        const C_MAX: i64 = 15 << (PX_FRAC - 4);
        const CAP: i64 = 1 << 30;
        let mut c = (slope as i64).clamp(-C_MAX, C_MAX);
        let mut y_row = y_guess;
        let mut last: Option<(i64, i64)> = None; // (y, h) of the previous step
        let mut it = 0u8;
        loop {
            let t = self.camera.row_time(self.t_frame, y_row);
            let rel = self.relative_rotation(t)?;
            let (src, in_range) = self.project(rel, ray);
            it += 1;
            let (y, h) = (y_row as i64, src[1] as i64 - y_row as i64);
            let converged = h.unsigned_abs() <= TOLERANCE as u64
                || same_row_time(self.camera, self.t_frame, t, y_row, src[1]);
            if converged || it >= MAX_ITERATIONS {
                return Ok((
                    SolvedPoint {
                        src,
                        row_time: t,
                        in_range,
                        converged,
                        iterations: it,
                    },
                    c as i32,
                    Some(rel),
                ));
            }
            // The slope of g from the last two rows: c = 1 + Δh/Δy, kept when |c| ≤ 15/16
            // (16 |Δy + Δh| ≤ 15 |Δy|, no division for the test).
            if let Some((y0, h0)) = last {
                let (dy, dh) = (y - y0, h - h0);
                let dg = dy + dh;
                if dg.abs() > dy.abs() && dy.abs() < CAP {
                    // g does not contract here (the image moves faster than the readout
                    // sweeps: y = g(y) may have several solutions): the plain iteration
                    // from the same guess decides, as it would without the secant.
                    return Ok((self.solve_ray(ray, y_guess)?, 0, None));
                }
                c = if dy != 0 && dy.abs() < CAP && 16 * dg.abs() <= 15 * dy.abs() {
                    // |dg| < |dy| < 2^30: the shifted numerator is below 2^46.
                    (dg << PX_FRAC) / dy
                } else {
                    0
                };
            }
            last = Some((y, h));
            // y + h/(1 − c): 1 − c ≥ 1/16 (Q16 ≥ 2^12) and |h| < 2^30 here, so the step is
            // below 2^34 raw and saturates into i32.
            let next = if c != 0 && h.abs() < CAP {
                y + (h << PX_FRAC) / ((1 << PX_FRAC) - c)
            } else {
                y + h
            };
            y_row = crate::math::q::sat32(next);
        }
    }
}

/// The start of the next point's [`FrameWarp::solve_ray_secant`] along a line of points
/// (the strips down the frame, the vertices along a mesh row): a value of the last two
/// points extrapolated linearly, 2v₁ − v₂ (v₁ alone after one point), and the slope
/// c = g′ of the last point.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct LineStart {
    last: Option<i32>,
    before: Option<i32>,
    /// c of the last point (Q16; 0 before any: a plain first step).
    pub(crate) slope: i32,
}

impl LineStart {
    /// A line whose first point starts with `slope`.
    pub(crate) fn with_slope(slope: i32) -> Self {
        Self {
            slope,
            ..Self::default()
        }
    }

    /// The extrapolated value; `first` before any point.
    #[inline(always)]
    pub(crate) fn next(&self, first: i32) -> i32 {
        match (self.last, self.before) {
            (Some(a), Some(b)) => a.saturating_mul(2).saturating_sub(b),
            (Some(a), None) => a,
            _ => first,
        }
    }

    /// Records a solved point's value and slope.
    #[inline(always)]
    pub(crate) fn push(&mut self, value: i32, slope: i32) {
        (self.before, self.last, self.slope) = (self.last, Some(value), slope);
    }
}

/// Whether rows `a` (row time `t_a`) and `b` have the same row time: decided without the
/// division of [`Camera::row_time`] when both clamp to the same row (equal) or when the
/// clamped rows are at least two nanoseconds' worth of readout apart (different: the
/// time is readout · rows / (H · 2¹⁶), rounded toward zero, so a difference of two
/// units moves it by at least one); otherwise by comparing the row times themselves.
fn same_row_time(camera: &Camera, t_frame: Instant, t_a: Instant, a: i32, b: i32) -> bool {
    let h = camera.height() as i64;
    let d = (camera.timed_row(a) - camera.timed_row(b)).abs();
    if d == 0 {
        return true;
    }
    // readout < 2^30 ns, d < 2^31: the product is below 2^61.
    if camera.readout_time().nanos().saturating_mul(d) >= 2 * (h << PX_FRAC) {
        return false;
    }
    camera.row_time(t_frame, b) == t_a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::timeline::TimelineError;
    use crate::warp::FnSource;

    /// A rotation at `rate` rad/s about an oblique axis (mostly pitch), zero at t = 1 s.
    fn spin(rate: f64) -> impl Fn(Instant) -> Result<Quat, TimelineError> {
        move |t: Instant| {
            let h = 0.5 * rate * (t.as_secs_f64() - 1.0) / 1.29;
            Ok(Quat::exp(Vec3::<Q30>::from_f64([h, -0.7 * h, 0.4 * h])))
        }
    }

    #[test]
    fn the_secant_finds_the_plain_iterations_point_in_fewer_steps() {
        let mut c = CameraConfig::pinhole(1280, 720, 1000.0, 1000.0, 639.5, 359.5);
        c.readout_time = 0.02;
        c.distortion = [-0.05, 0.01];
        let cam = Camera::new(&c).unwrap();
        let t0 = Instant::from_secs_f64(0.99);
        for rate in [0.0, 3.0, 10.0, -20.0] {
            let src = FnSource(spin(rate));
            let v = Quat::exp(Vec3::<Q30>::from_f64([0.01, -0.02, 0.005]));
            let warp = FrameWarp::new(&cam, t0, v, &src);
            let (mut plain, mut secant, mut slope) = (0u32, 0u32, 0i32);
            for k in 0..40 {
                let (x, y) = (((k % 8) * 180) << PX_FRAC, ((k / 8) * 170) << PX_FRAC);
                let ray = warp.output_ray(x, y);
                let a = warp.solve_ray(ray, y).unwrap();
                let (b, c, _) = warp.solve_ray_secant(ray, y, slope).unwrap();
                slope = c;
                // At 20 rad/s (c ≈ 0.6 at the corners) the plain iteration needs more
                // than its 16 steps at some points; the secant converges everywhere.
                assert!(b.converged && b.iterations <= 6, "{rate} {k}: {b:?}");
                if a.converged {
                    // Both are within c/(1 − c) · tolerance of the fixed point.
                    for i in 0..2 {
                        assert!(
                            (a.src[i] - b.src[i]).abs() <= TOLERANCE,
                            "{rate} {k}: {a:?} {b:?}"
                        );
                    }
                } else {
                    assert_eq!(rate, -20.0);
                }
                plain += a.iterations as u32;
                secant += b.iterations as u32;
            }
            assert!(secant <= plain, "{rate}: {secant} vs {plain}");
            if rate.abs() >= 10.0 {
                assert!(2 * secant < plain, "{rate}: {secant} vs {plain}");
            }
        }
        // A global shutter: one row time, one step.
        c.readout_time = 0.0;
        let cam = Camera::new(&c).unwrap();
        let src = FnSource(spin(10.0));
        let warp = FrameWarp::new(&cam, t0, Quat::IDENTITY, &src);
        let (p, _, _) = warp
            .solve_ray_secant(warp.output_ray(0, 0), 300 << PX_FRAC, 1 << 15)
            .unwrap();
        assert!(p.converged && p.iterations == 1, "{p:?}");
    }
}
