//! The third stage: from the physical orientation during the frame's readout and the
//! virtual (desired) orientation, the mapping from each output pixel to its source pixel,
//! in the forms that hardware warpers consume.
//!
//! The output view is an ideal pinhole camera with the input's K and no distortion
//! (DESIGN.md). An output pixel x_out sees the world direction R_v K⁻¹ x_out; the
//! sensor recorded that direction at the source pixel
//!
//! ```text
//! x_src = distort(K · R_wc(t_row)ᵀ · R_v · K⁻¹ · x_out)      t_row = row_time(y_src)
//! ```
//!
//! where t_row is the capture instant of the source row — which depends on x_src
//! itself. The equation y_src = g(y_src) is solved by fixed-point iteration
//! ([`solve`]): its contraction factor is the image's vertical speed times the row
//! period, (readout/height)·|∂y_src/∂t| ≈ 0.19 at 10 rad/s with f = 1000 px and a 20 ms
//! readout over 1080 rows, so each iteration gains a factor five.
//!
//! Forms of the mapping:
//! - [`mesh`]: a table of source coordinates at the vertices of a regular grid of output
//!   pixels (DW100: 16-px cells; TI LDC: 2^m), each vertex with its own implicit row
//!   time and the lens distortion; the hardware interpolates bilinearly inside a cell.
//! - [`fast`] on [`knots`]: the same balanced mesh from orientation knots in source time
//!   (one lookup per timeline entry of the readout), forward-differenced along the rows
//!   (pinhole cameras).
//! - [`sparse`]: the same balanced mesh with every 4th point of each row solved (on the
//!   knots, or exactly with a lens) and cubics between, checked per segment: the
//!   on-target path.
//! - [`strips`]: S homographies H_s = K R_wc(t_s)ᵀ R_v K⁻¹, one per band of output rows
//!   (Karpenko et al.'s mesh rows, AMD's warp descriptors). They hold no lens model.
//! - [`wire`]: gyrowarp's own binary container for a mesh table (header, Q format,
//!   CRC-32), and [`dw100`] / [`ldc`]: the vendor layouts written straight into a
//!   hardware buffer.
//!
//! Bad input never panics: an out-of-range camera is a [`CameraError`](crate::camera::CameraError)
//! at construction, a grid beyond a table's capacity is [`WarpError::MeshTooLarge`], and
//! a source coordinate outside the frame is kept (finite, continuous) with its vertex
//! marked invalid.

pub mod crc32;
pub mod dw100;
pub mod fast;
pub mod knots;
pub mod ldc;
pub mod mesh;
pub mod solve;
pub mod sparse;
pub mod strips;
#[cfg(test)]
mod test_support;
pub mod wire;

pub use knots::{KnotPoint, Knots, DEFAULT_KNOTS};
pub(crate) use mesh::exact_vertices;
pub use mesh::{MeshFit, MeshGrid, MeshStats, MeshTable, Vertex, VertexStatus};
pub use solve::{FrameWarp, SolvedPoint};
pub use strips::{Homography, Strip, StripTable};

use crate::math::{Quat, Vec3, Q30};
use crate::time::Instant;
use crate::timeline::{Timeline, TimelineError};

/// Why a warp could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WarpError {
    /// The orientation at a row time is not available (the IMU has not reached it, or it
    /// has left the timeline).
    Orientation(TimelineError),
    /// The grid needs more vertices than the table holds (columns, rows needed).
    MeshTooLarge {
        /// Columns the grid needs.
        cols: u32,
        /// Rows the grid needs.
        rows: u32,
    },
    /// The mesh cell is zero, or the grid has fewer than two vertices along a side.
    BadGrid,
    /// The strip count is zero or larger than the image height.
    StripCount,
}

impl From<TimelineError> for WarpError {
    fn from(e: TimelineError) -> Self {
        Self::Orientation(e)
    }
}

impl core::fmt::Display for WarpError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Orientation(e) => write!(f, "no orientation for a row of the frame: {e}"),
            Self::MeshTooLarge { cols, rows } => write!(
                f,
                "the mesh needs {cols} x {rows} vertices, more than the table holds"
            ),
            Self::BadGrid => f.write_str(
                "the mesh cell must be at least 1 px and the grid at least 2 x 2 vertices",
            ),
            Self::StripCount => {
                f.write_str("the strip count must be between 1 and the image height")
            }
        }
    }
}

impl core::error::Error for WarpError {}

/// Anything that answers "the physical orientation R_wc at camera instant t".
pub trait OrientationSource {
    /// The orientation at camera instant `t_cam`.
    fn orientation_at(&self, t_cam: Instant) -> Result<Quat, TimelineError>;

    /// The camera instants strictly between `a` and `b` at which the interpolation
    /// changes (a timeline's entries, where its piecewise slerp has a kink), in
    /// increasing order, written into `out`: how many, or `None` when they do not fit or
    /// the source has none to tell. The fast warp puts its knots there
    /// ([`knots`]); without them it spreads the knots evenly.
    fn breakpoints(&self, a: Instant, b: Instant, out: &mut [Instant]) -> Option<usize> {
        let _ = (a, b, out);
        None
    }

    /// The world's up direction (against gravity) in the frame of these orientations,
    /// Q30 unit vector: ẑ for a gravity-aligned source (the default), the fusion's
    /// estimate for a timeline of the camera's motion ([`crate::fusion::CameraMotion`]).
    /// The horizon lock levels against it.
    fn up(&self) -> Vec3<Q30> {
        crate::timeline::UP
    }
}

impl<const N: usize> OrientationSource for Timeline<N> {
    fn orientation_at(&self, t_cam: Instant) -> Result<Quat, TimelineError> {
        Timeline::orientation_at(self, t_cam)
    }

    fn breakpoints(&self, a: Instant, b: Instant, out: &mut [Instant]) -> Option<usize> {
        Timeline::breakpoints(self, a, b, out)
    }

    fn up(&self) -> Vec3<Q30> {
        Timeline::up(self)
    }
}

/// A closure as an [`OrientationSource`] (tests, analytic trajectories).
#[derive(Debug, Clone, Copy)]
pub struct FnSource<F>(pub F);

impl<F: Fn(Instant) -> Result<Quat, TimelineError>> OrientationSource for FnSource<F> {
    fn orientation_at(&self, t_cam: Instant) -> Result<Quat, TimelineError> {
        (self.0)(t_cam)
    }
}
