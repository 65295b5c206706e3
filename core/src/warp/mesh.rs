//! Mesh tables: source coordinates at the vertices of a regular grid of output pixels.
//!
//! Vertex (i, j) sits on output pixel (i·cell, j·cell) (pixel centres, DESIGN.md), for
//! i < cols and j < rows; [`MeshGrid::covering`] gives the hardware's choice
//! (⌈W/cell⌉ + 1) × (⌈H/cell⌉ + 1), whose last row and column may lie beyond the image.
//! Each vertex holds its source pixel in [`Px`](crate::camera::Px) (`I16F16`, 2⁻¹⁶ px),
//! solved with its own rolling-shutter row time and through the lens model, and a
//! [`VertexStatus`]. The hardware interpolates bilinearly between vertices: with a
//! rotation-only warp the curvature over a 16-px cell is small (REFERENCES.md: ≈ 10⁻³ px),
//! and the rolling shutter adds a row-time term that is smooth as well.
//!
//! Memory: a vertex is 12 bytes. A 1920 × 1080 frame at 16 px is 121 × 69 = 8349
//! vertices (100 kB); at 32 px, 61 × 35 (26 kB). The builder writes into a caller's slice
//! (a static buffer on the target, a `Vec` on the host) or into a [`MeshTable`] whose
//! capacity is in its type.

use crate::camera::{Camera, PX_FRAC};

use super::knots::DEFAULT_KNOTS;
use super::solve::LineStart;
use super::{FrameWarp, OrientationSource, WarpError};

/// A grid of output vertices: `cols` × `rows` at a pitch of `cell` px.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MeshGrid {
    /// Vertices per row.
    pub cols: u16,
    /// Vertex rows.
    pub rows: u16,
    /// Distance between neighbouring vertices, px.
    pub cell: u16,
}

impl MeshGrid {
    /// The grid that covers the image with `cell`-px cells, as DW100 and TI LDC lay it
    /// out: (⌈W/cell⌉ + 1) × (⌈H/cell⌉ + 1) vertices.
    pub fn covering(camera: &Camera, cell: u16) -> Result<Self, WarpError> {
        if cell == 0 {
            return Err(WarpError::BadGrid);
        }
        let c = cell as u32;
        let cols = camera.width().div_ceil(c) + 1;
        let rows = camera.height().div_ceil(c) + 1;
        if cols > u16::MAX as u32 || rows > u16::MAX as u32 {
            return Err(WarpError::MeshTooLarge { cols, rows });
        }
        Ok(Self {
            cols: cols as u16,
            rows: rows as u16,
            cell,
        })
    }

    /// Number of vertices.
    pub const fn len(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    /// Whether the grid has no vertex.
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The output pixel of vertex (i, j), px.
    pub const fn position(&self, i: u16, j: u16) -> (u32, u32) {
        (i as u32 * self.cell as u32, j as u32 * self.cell as u32)
    }

    pub(crate) fn check(&self) -> Result<(), WarpError> {
        if self.cell == 0 || self.cols < 2 || self.rows < 2 {
            return Err(WarpError::BadGrid);
        }
        // Vertex positions must stay inside Px's range (with the image ≤ 8192 px, a
        // grid reaching beyond 16384 px is a mistake).
        let (x, y) = self.position(self.cols - 1, self.rows - 1);
        if x > 16_384 || y > 16_384 {
            return Err(WarpError::BadGrid);
        }
        Ok(())
    }
}

/// What a vertex's source coordinate means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum VertexStatus {
    /// The source pixel lies on the sensor.
    #[default]
    Valid = 0,
    /// The source pixel lies outside the frame (the coordinate is still the mapping's).
    OutsideFrame = 1,
    /// The ray points behind the camera, more than 70.5° off its axis, or beyond the lens
    /// model's monotonic range; the coordinate is a continuous clamp.
    OutOfLensRange = 2,
    /// The row-time iteration did not meet its tolerance (the image moves faster than
    /// the readout); the coordinate is the last iterate.
    NotConverged = 3,
}

impl VertexStatus {
    /// The status of a solved source pixel: not converged before out of the lens range
    /// before outside the frame.
    pub fn classify(camera: &Camera, src: [i32; 2], converged: bool, in_range: bool) -> Self {
        if !converged {
            Self::NotConverged
        } else if !in_range {
            Self::OutOfLensRange
        } else if !camera.contains(src) {
            Self::OutsideFrame
        } else {
            Self::Valid
        }
    }
}

/// One mesh vertex: its source pixel and status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Vertex {
    /// Source x in [`Px`](crate::camera::Px) raw bits (`I16F16`).
    pub x: i32,
    /// Source y in [`Px`](crate::camera::Px) raw bits.
    pub y: i32,
    /// What the coordinate means.
    pub status: VertexStatus,
}

impl Vertex {
    /// Whether the source pixel is on the sensor.
    pub const fn is_valid(&self) -> bool {
        matches!(self.status, VertexStatus::Valid)
    }

    /// The source pixel as f64 px.
    pub fn to_f64(&self) -> [f64; 2] {
        let s = (1u32 << PX_FRAC) as f64;
        [self.x as f64 / s, self.y as f64 / s]
    }
}

/// What a mesh build did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MeshStats {
    /// Vertices whose source is on the sensor.
    pub valid: u32,
    /// Vertices marked otherwise.
    pub invalid: u32,
    /// Vertices whose iteration did not converge (counted in `invalid` too).
    pub not_converged: u32,
    /// Orientation lookups over the whole mesh.
    pub iterations: u32,
    /// The most lookups one vertex needed.
    pub max_iterations: u8,
}

impl MeshStats {
    /// Counts one vertex of `status` that took `iterations` lookups.
    pub fn record(&mut self, status: VertexStatus, iterations: u8) {
        self.iterations = self.iterations.saturating_add(iterations as u32);
        self.max_iterations = self.max_iterations.max(iterations);
        if status == VertexStatus::Valid {
            self.valid += 1;
        } else {
            self.invalid += 1;
        }
        if status == VertexStatus::NotConverged {
            self.not_converged += 1;
        }
    }
}

/// What the vertex values are fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum MeshFit {
    /// Each vertex holds the exact source of its own output pixel.
    Exact,
    /// Each vertex is moved by half the mean bilinear error at the centres of its
    /// neighbouring cells, so that the interpolation error changes sign between vertex
    /// and centre instead of peaking at the centre: it halves the largest error of a
    /// uniformly curved mapping (the rolling-shutter stretch 1/(1 − c) is curved: at
    /// 10 rad/s and 16-px cells, 0.077 px → 0.038 px). Costs one more solve per cell.
    #[default]
    Balanced,
    /// The fast path ([`super::fast`]): vertices from per-frame orientation knots in
    /// source time, forward-differenced along the rows, balanced with the cell centres
    /// solved on the knots as well. Pinhole cameras only (with a lens it
    /// builds [`Self::Balanced`]); its error against the exact mapping is in
    /// docs/warp-accuracy.md.
    Fast,
    /// The sparse path ([`super::sparse`]): every 16th vertex of each grid row solved as
    /// [`Self::Fast`] solves it, refined to every 8th and 4th (then every vertex) only
    /// where the nodes' fourth difference says the cubic between them is not within
    /// 2⁻¹⁰ px, the others interpolated by the cubics (forward differences), then
    /// balanced as [`Self::Balanced`] with the centre errors solved at every 32nd centre,
    /// refined to every 16th and 8th where a second-difference check fails, and linear
    /// between. With a lens the nodes are solved by the exact iteration. Its error
    /// against the exact mapping is in docs/warp-accuracy.md.
    Sparse,
}

/// Builds the mesh of one frame into `out` (row-major, `grid.cols` per row).
///
/// The iteration of each vertex starts from the source row of its left neighbour (or, at
/// the start of a row, of the vertex above plus one cell): neighbours differ by a few
/// pixels, so two or three lookups usually suffice.
pub fn build_mesh<O: OrientationSource + ?Sized>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    out: &mut [Vertex],
) -> Result<MeshStats, WarpError> {
    build_strided(warp, grid, out, grid.cols as usize)
}

/// [`build_mesh`] with a choice of [`MeshFit`]; [`MeshFit::Balanced`] needs `scratch` of
/// at least 2·cols entries (two rows of cell-centre errors).
pub fn build_mesh_fit<O: OrientationSource + ?Sized>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    fit: MeshFit,
    out: &mut [Vertex],
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    build_fit_strided(warp, grid, fit, out, grid.cols as usize, scratch)
}

/// [`build_mesh_fit`] into rows `stride` apart.
fn build_fit_strided<O: OrientationSource + ?Sized>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    fit: MeshFit,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    match fit {
        MeshFit::Exact => build_strided(warp, grid, out, stride),
        MeshFit::Balanced => build_exact_balanced(warp, grid, out, stride, scratch),
        MeshFit::Fast => {
            super::fast::build_fast::<O, DEFAULT_KNOTS>(warp, grid, out, stride, scratch)
        }
        MeshFit::Sparse => {
            super::sparse::build_sparse::<O, DEFAULT_KNOTS>(warp, grid, out, stride, scratch)
        }
    }
}

/// The exact vertices, then [`MeshFit::Balanced`]'s solve per cell centre.
pub(crate) fn build_exact_balanced<O: OrientationSource + ?Sized>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    let stats = build_strided(warp, grid, out, stride)?;
    // Each centre by the secant form from its corners' mean source row, with the slope
    // of the centre solved before it.
    let mut slope = 0i32;
    balance(grid, out, stride, scratch, |_, _, x, y, guess| {
        let (p, c, _) = warp.solve_ray_secant(warp.output_ray(x, y), guess, slope)?;
        slope = c;
        Ok(p.src)
    })?;
    Ok(stats)
}

/// Checks that `len` vertices hold `grid` with rows `stride` apart.
pub(crate) fn check_capacity(grid: MeshGrid, len: usize, stride: usize) -> Result<(), WarpError> {
    grid.check()?;
    let need = (grid.rows as usize - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(grid.cols as usize));
    if stride < grid.cols as usize || need.is_none_or(|n| n > len) {
        return Err(WarpError::MeshTooLarge {
            cols: grid.cols as u32,
            rows: grid.rows as u32,
        });
    }
    Ok(())
}

/// Moves each vertex by half the mean centre error of its (up to four) cells
/// ([`balance_rows`]), with cell (i, j)'s error the source of its centre less the mean
/// of its corners.
///
/// `centre(i, j, x, y, guess)` is the source of the centre (x, y) ([`Px`] raw) of cell
/// (i, j), called row by row, i increasing (the exact solve, or the fast path's knots),
/// with `guess` the mean source row of its corners.
///
/// [`Px`]: crate::camera::Px
pub(crate) fn balance(
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
    mut centre: impl FnMut(u16, u16, i32, i32, i32) -> Result<[i32; 2], WarpError>,
) -> Result<(), WarpError> {
    let cell = (grid.cell as i32) << PX_FRAC;
    let half = cell / 2;
    balance_rows(grid, out, stride, scratch, |j, top, bottom, row| {
        let y = j as i32 * cell + half;
        for (i, e) in row.iter_mut().enumerate() {
            if let Some(mean) = corner_mean(top, bottom, i) {
                let src = centre(i as u16, j as u16, i as i32 * cell + half, y, mean[1])?;
                *e = cell_error(src, mean);
            }
        }
        Ok(())
    })
}

/// Centre errors beyond ±4096 px (a vertex far off the sensor) are clamped, so that
/// four of them sum in i32.
pub(crate) const ERROR_CLAMP: i32 = 1 << 28;

/// The mean of cell i's corners `top`[i], [i + 1], `bottom`[i], [i + 1] (Px raw), rounded
/// half up; `None` past the row's end.
#[inline(always)]
pub(crate) fn corner_mean(top: &[Vertex], bottom: &[Vertex], i: usize) -> Option<[i32; 2]> {
    let (t, b) = (top.get(i..i + 2)?, bottom.get(i..i + 2)?);
    Some([
        mean4(t[0].x, t[1].x, b[0].x, b[1].x),
        mean4(t[0].y, t[1].y, b[0].y, b[1].y),
    ])
}

/// A cell's centre error: its source less the mean of its corners, within
/// ±[`ERROR_CLAMP`].
#[inline(always)]
pub(crate) fn cell_error(src: [i32; 2], mean: [i32; 2]) -> [i32; 2] {
    [
        src[0]
            .saturating_sub(mean[0])
            .clamp(-ERROR_CLAMP, ERROR_CLAMP),
        src[1]
            .saturating_sub(mean[1])
            .clamp(-ERROR_CLAMP, ERROR_CLAMP),
    ]
}

/// ⌊(a + b + c + d + 2) / 4⌋ in i32 for any i32 inputs: the quarters and the sum of
/// the remainders (each quarter below 2²⁹ in magnitude, so the sum fits).
#[inline(always)]
fn mean4(a: i32, b: i32, c: i32, d: i32) -> i32 {
    (a >> 2) + (b >> 2) + (c >> 2) + (d >> 2) + (((a & 3) + (b & 3) + (c & 3) + (d & 3) + 2) >> 2)
}

/// [`MeshFit::Balanced`]'s move of each vertex by half the mean centre error of its (up
/// to four) cells, with cell row j's centre errors from `centres(j, top, bottom, row)`
/// (the unmoved vertex rows j and j + 1; written into `row`, cols − 1 entries, each
/// within ±[`ERROR_CLAMP`]; an error it returns ends the balancing).
///
/// Cell row j's errors need the unmoved vertex rows j and j + 1, and vertex row j moves
/// once cell rows j − 1 and j are known: two rows of errors are all the memory.
pub(crate) fn balance_rows(
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
    mut centres: impl FnMut(usize, &[Vertex], &[Vertex], &mut [[i32; 2]]) -> Result<(), WarpError>,
) -> Result<(), WarpError> {
    let cols = grid.cols as usize;
    let rows = grid.rows as usize;
    let too_small = WarpError::MeshTooLarge {
        cols: grid.cols as u32,
        rows: grid.rows as u32,
    };
    if scratch.len() < 2 * cols {
        return Err(too_small);
    }
    let (prev, rest) = scratch.split_at_mut(cols);
    let (mut prev, mut cur) = (&mut prev[..cols - 1], &mut rest[..cols - 1]);
    for j in 0..rows {
        let below = j + 1 < rows;
        if below {
            let top = out.get(j * stride..j * stride + cols).ok_or(too_small)?;
            let bottom = out
                .get((j + 1) * stride..(j + 1) * stride + cols)
                .ok_or(too_small)?;
            centres(j, top, bottom, cur)?;
        }
        let row = out
            .get_mut(j * stride..j * stride + cols)
            .ok_or(too_small)?;
        // The cell rows around vertex row j: above (j − 1) and below (j).
        let (a, b): (&[[i32; 2]], &[[i32; 2]]) = match (j > 0, below) {
            (true, true) => (prev, cur),
            (true, false) => (prev, prev),
            _ => (cur, cur),
        };
        // Half the mean of n cells' errors is s / 2n, truncated toward zero: n = 4 for
        // inner vertices of inner rows, 2 at an edge, 1 at a corner. A single cell row
        // (the first and last vertex rows) is summed twice (a = b), which doubles both
        // s and n: s / 8 inside a row, s / 4 at its ends, in every row.
        // Vertex i gets (c[i − 1] + c[i]) / 8 with c[i] = a[i] + b[i] the column sum of
        // cell i (none beyond the row's ends: there c is counted twice, / 4 of one).
        // s / 2^k truncated toward zero, as shifts (no division on an M0): the bias
        // 2^k − 1 for negative s; |s| ≤ 2³⁰, so the add cannot overflow.
        let add = |v: &mut Vertex, s: [i32; 2], k: u32| {
            let div = |s: i32| (s + ((s >> 31) & ((1 << k) - 1))) >> k;
            v.x = v.x.saturating_add(div(s[0]));
            v.y = v.y.saturating_add(div(s[1]));
        };
        // The first vertex (one cell column), the inner ones (two), the last (one): a and
        // b hold cols − 1 cells each, so the inner vertices pair with the cells after the
        // first.
        let mut cells = a.iter().zip(b).map(|(p, q)| [p[0] + q[0], p[1] + q[1]]);
        if let (Some(mut left), Some((first, rest))) = (cells.next(), row.split_first_mut()) {
            add(first, left, 2);
            if let Some((last, inner)) = rest.split_last_mut() {
                for (v, c) in inner.iter_mut().zip(cells) {
                    add(v, [left[0] + c[0], left[1] + c[1]], 3);
                    left = c;
                }
                add(last, left, 2);
            }
        }
        core::mem::swap(&mut prev, &mut cur);
    }
    Ok(())
}

pub(crate) fn build_strided<O: OrientationSource + ?Sized>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
) -> Result<MeshStats, WarpError> {
    check_capacity(grid, out.len(), stride)?;
    let mut stats = MeshStats::default();
    exact_vertices(warp, grid, |i, j, v, iterations| {
        stats.record(v.status, iterations);
        if let Some(slot) = out.get_mut(j * stride + i) {
            *slot = v;
        }
        Ok::<(), WarpError>(())
    })?;
    Ok(stats)
}

/// [`MeshFit::Exact`]'s vertices of `grid`, row-major, each handed to `f(i, j, vertex,
/// orientation lookups)` as soon as it is solved: what [`build_strided`] writes into a
/// table and [`stream_gwmt`](crate::pipeline::stream_gwmt) sends without one. The first
/// error, the solve's or `f`'s, ends the walk.
pub(crate) fn exact_vertices<O: OrientationSource + ?Sized, E: From<WarpError>>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    mut f: impl FnMut(usize, usize, Vertex, u8) -> Result<(), E>,
) -> Result<(), E> {
    let cam = warp.camera;
    let cell = (grid.cell as i32) << PX_FRAC;
    // The first vertex of a row starts one cell below the source row of the row above's
    // (with that vertex's slope c = g′); along the row each vertex starts at the source
    // row extrapolated from its two left neighbours (2y₁ − y₂), with the left neighbour's
    // slope, and is solved by the secant form ([`FrameWarp::solve_ray_secant`]: the
    // plain iteration's fixed point and stopping rule in fewer lookups).
    let (mut row_start, mut row_slope) = (0i32, 0i32);
    for j in 0..grid.rows {
        let y = j as i32 * cell;
        let first = if j == 0 {
            y
        } else {
            row_start.saturating_add(cell)
        };
        let mut left = LineStart::with_slope(row_slope);
        for i in 0..grid.cols {
            let x = i as i32 * cell;
            let guess = left.next(first);
            let (p, c, _) = warp.solve_ray_secant(warp.output_ray(x, y), guess, left.slope)?;
            left.push(p.src[1], c);
            if i == 0 {
                (row_start, row_slope) = (p.src[1], c);
            }
            let status = VertexStatus::classify(cam, p.src, p.converged, p.in_range);
            let v = Vertex {
                x: p.src[0],
                y: p.src[1],
                status,
            };
            f(i as usize, j as usize, v, p.iterations)?;
        }
    }
    Ok(())
}

/// A mesh table with room for `GX` × `GY` vertices (the capacity is in the type; a
/// smaller grid uses the top-left part).
#[derive(Debug, Clone)]
pub struct MeshTable<const GX: usize, const GY: usize> {
    grid: Option<MeshGrid>,
    v: [[Vertex; GX]; GY],
    scratch: [[[i32; 2]; GX]; 2],
}

impl<const GX: usize, const GY: usize> Default for MeshTable<GX, GY> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const GX: usize, const GY: usize> MeshTable<GX, GY> {
    /// An empty table (usable in a `static`).
    pub const fn new() -> Self {
        Self {
            grid: None,
            v: [[Vertex {
                x: 0,
                y: 0,
                status: VertexStatus::Valid,
            }; GX]; GY],
            scratch: [[[0; 2]; GX]; 2],
        }
    }

    /// Builds the frame's mesh on `grid`; [`WarpError::MeshTooLarge`] when the grid
    /// exceeds GX × GY. On error the table is left empty.
    pub fn build<O: OrientationSource + ?Sized>(
        &mut self,
        warp: &FrameWarp<'_, O>,
        grid: MeshGrid,
        fit: MeshFit,
    ) -> Result<MeshStats, WarpError> {
        self.grid = None;
        if grid.cols as usize > GX || grid.rows as usize > GY {
            return Err(WarpError::MeshTooLarge {
                cols: grid.cols as u32,
                rows: grid.rows as u32,
            });
        }
        let stats = build_fit_strided(
            warp,
            grid,
            fit,
            self.v.as_flattened_mut(),
            GX,
            self.scratch.as_flattened_mut(),
        )?;
        self.grid = Some(grid);
        Ok(stats)
    }

    /// The grid of the last successful build.
    pub fn grid(&self) -> Option<MeshGrid> {
        self.grid
    }

    /// Vertex (i, j) of the last build.
    pub fn vertex(&self, i: u16, j: u16) -> Option<Vertex> {
        let g = self.grid?;
        if i >= g.cols || j >= g.rows {
            return None;
        }
        self.v.get(j as usize)?.get(i as usize).copied()
    }

    /// Row `j` of the last build.
    pub fn row(&self, j: u16) -> Option<&[Vertex]> {
        let g = self.grid?;
        if j >= g.rows {
            return None;
        }
        self.v.get(j as usize)?.get(..g.cols as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::{Quat, Vec3, Q30};
    use crate::time::Instant;
    use crate::timeline::TimelineError;
    use crate::warp::{FnSource, StripTable};

    fn cam() -> Camera {
        let mut c = CameraConfig::pinhole(64, 48, 60.0, 60.0, 31.5, 23.5);
        c.readout_time = 0.01;
        Camera::new(&c).unwrap()
    }

    #[test]
    fn a_still_camera_maps_every_vertex_to_itself() {
        let cam = cam();
        let q = Quat::exp(Vec3::<Q30>::from_f64([0.1, -0.2, 0.3]));
        let src = FnSource(|_t: Instant| -> Result<Quat, TimelineError> { Ok(q) });
        let warp = FrameWarp::new(&cam, Instant::ZERO, q, &src);
        let grid = MeshGrid::covering(&cam, 16).unwrap();
        assert_eq!((grid.cols, grid.rows), (5, 4));
        let mut t: MeshTable<5, 4> = MeshTable::new();
        let s = t.build(&warp, grid, MeshFit::Balanced).unwrap();
        // The last column (x = 64) and row (y = 48) lie beyond the frame.
        assert_eq!((s.valid, s.invalid), (12, 8));
        for j in 0..4 {
            for i in 0..5 {
                let v = t.vertex(i, j).unwrap();
                let (x, y) = grid.position(i, j);
                assert!((v.x - ((x as i32) << 16)).abs() < 8, "{i},{j}: {v:?}");
                assert!((v.y - ((y as i32) << 16)).abs() < 8, "{i},{j}: {v:?}");
            }
        }
    }

    #[test]
    fn capacity_and_counts_are_checked() {
        let cam = cam();
        let src = FnSource(|_t: Instant| -> Result<Quat, TimelineError> { Ok(Quat::IDENTITY) });
        let warp = FrameWarp::new(&cam, Instant::ZERO, Quat::IDENTITY, &src);
        let grid = MeshGrid::covering(&cam, 16).unwrap();
        let mut small: MeshTable<4, 4> = MeshTable::new();
        assert_eq!(
            small.build(&warp, grid, MeshFit::Exact),
            Err(WarpError::MeshTooLarge { cols: 5, rows: 4 })
        );
        assert!(small.grid().is_none());
        let mut buf = [Vertex::default(); 19];
        assert!(matches!(
            build_mesh(&warp, grid, &mut buf),
            Err(WarpError::MeshTooLarge { .. })
        ));
        assert_eq!(MeshGrid::covering(&cam, 0), Err(WarpError::BadGrid));
        assert_eq!(
            StripTable::<0>::build(&warp).err(),
            Some(WarpError::StripCount)
        );
        assert_eq!(
            StripTable::<49>::build(&warp).err(),
            Some(WarpError::StripCount)
        );
        let strips = StripTable::<4>::build(&warp).unwrap();
        assert_eq!(strips.strips()[3].first_row, 36);
        assert_eq!(strips.strip_for_row(35).unwrap().first_row, 24);
        // No orientation: an error, not a panic.
        let none =
            FnSource(|_t: Instant| -> Result<Quat, TimelineError> { Err(TimelineError::NotYet) });
        let warp = FrameWarp::new(&cam, Instant::ZERO, Quat::IDENTITY, &none);
        assert_eq!(
            build_mesh(&warp, grid, &mut [Vertex::default(); 20]),
            Err(WarpError::Orientation(TimelineError::NotYet))
        );
    }
}
