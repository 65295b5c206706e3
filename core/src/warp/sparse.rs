//! The sparse mesh ([`MeshFit::Sparse`](super::MeshFit::Sparse)): every 4th point of a
//! grid row solved, the three between them interpolated by cubics, then balanced.
//!
//! Along a grid row the mapping is smooth: the rows of the grid are where the rolling
//! shutter's kinks are dense (a timeline entry every 27 source rows at 1080 rows and
//! 2 kHz, each a change of rate: the piecewise slerp bends there), while along a row
//! the source row, and with it the instant, changes only by the row's tilt. So each row
//! is solved at the nodes i₀ + 4c (on the knots, [`super::knots`], or by the exact
//! iteration with a lens) and the points between two nodes come from the cubic through
//! four neighbouring nodes (Lagrange, uniform nodes; t = m/4 of a segment):
//!
//! ```text
//! v(c + m/4) = Σ_a w_a(m) v(c − 1 + a) / 128        interior segment, a = 0 … 3
//! w(1/4) = (−7, 105, 35, −5), w(1/2) = (−8, 72, 72, −8), w(3/4) = (−5, 35, 105, −7)
//! ```
//!
//! and one-sided stencils at the row's ends ([`W_FIRST`], [`W_LAST`]). Every weight is
//! an integer over 128, so a point is four multiply-adds per coordinate.
//!
//! Error and fall-back: a cubic through uniform nodes h apart errs by
//! f⁽⁴⁾(ξ)/24 · Π(t − t_a) h⁴, at most (9/16)/24 ≈ 0.023 (interior) and 1/24 ≈ 0.042
//! (end segment) times h⁴ f⁽⁴⁾ ≈ Δ⁴, the fourth difference of five nodes. So each
//! segment's error is estimated as 3/64 · |Δ⁴| (≥ both factors) of the five nodes around
//! it, and a segment whose estimate exceeds [`TOLERANCE`] (2⁻¹² px), or whose stencil
//! holds a node that is not usable (behind the camera, out of the lens range, not
//! converged), has its three points solved like the nodes: the run-time check, never a
//! silently wrong point. The table records the solves as `MeshStats::iterations` (band
//! evaluations or lookups; an interpolated point counts none).
//!
//! The balancing is [`MeshFit::Balanced`](super::MeshFit::Balanced)'s, with the cell
//! centres of each cell row computed the same way (nodes every 4th centre, cubics
//! between): half the mean bilinear error at the centres of a vertex's cells.
//!
//! Measured against the exact mapping in docs/warp-accuracy.md (within 1/16 px on every
//! case, the lens included).
//!
//! | quantity | format | range | resolution |
//! |---|---|---|---|
//! | node and point coordinates | [`Px`](crate::camera::Px) raw (I16F16) in i32 | ±32768 px | 2⁻¹⁶ px |
//! | weighted sums Σ w v | i64, ×128 | \|·\| < 2³⁸ (\|w\| sum ≤ 152, \|v\| < 2³¹) | — |
//! | fourth differences Δ⁴ | i64, Px raw | \|·\| < 2³⁵ | 2⁻¹⁶ px |
//! | centre errors | Px raw in i32, clamped to ±2²⁸ (±4096 px) | | 2⁻¹⁶ px |

use crate::camera::{Camera, PX_FRAC};
use crate::math::q::sat32;

use super::fast::RowWalker;
use super::knots::{KnotPoint, Knots};
use super::mesh::{check_capacity, MeshGrid, MeshStats, Vertex, VertexStatus};
use super::{FrameWarp, OrientationSource, WarpError};

/// Points per segment: nodes every 4th point of a row.
pub const STEP: usize = 4;

/// The largest estimated interpolation error of a segment that is kept (2⁻¹² px, Px raw);
/// beyond it the segment's points are solved.
pub const TOLERANCE: i64 = 1 << (PX_FRAC - 12);

/// Cubic weights ×128 at m/4 (m = 1, 2, 3) of an interior segment [c, c + 1], nodes
/// c − 1 … c + 2: Lagrange on (−1, 0, 1, 2) at t = m/4.
pub const W_MID: [[i64; 4]; 3] = [[-7, 105, 35, -5], [-8, 72, 72, -8], [-5, 35, 105, -7]];
/// The first segment [0, 1] of a row, nodes 0 … 3 (Lagrange on (0, 1, 2, 3) at t = m/4).
pub const W_FIRST: [[i64; 4]; 3] = [[77, 77, -33, 7], [40, 120, -40, 8], [15, 135, -27, 5]];
/// The last segment [n − 1, n], nodes n − 3 … n (W_FIRST mirrored).
pub const W_LAST: [[i64; 4]; 3] = [[5, -27, 135, 15], [8, -40, 120, 40], [7, -33, 77, 77]];

/// One solved point: its source and whether it may serve as a node of a cubic, with its
/// solve's effort (band evaluations or lookups).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Solved {
    pub(crate) src: [i32; 2],
    pub(crate) converged: bool,
    pub(crate) in_range: bool,
    pub(crate) effort: u8,
}

impl Solved {
    fn usable(&self) -> bool {
        self.converged && self.in_range
    }
}

/// Solves the points of rows: the nodes (node c of a row, consecutive c on one walk)
/// and single points (point i of a row, near source row `hint`, Px raw).
trait RowSolver {
    fn node(&mut self, c: u16, y: i32) -> Solved;
    fn point(&mut self, i: u16, y: i32, hint: i32) -> Solved;
}

/// Where a row's points go.
trait RowOut {
    /// Stores point i (0 ≤ i < len) as solved.
    fn solved(&mut self, i: usize, p: &Solved);
    /// Stores point i as interpolated from usable nodes.
    fn interpolated(&mut self, i: usize, src: [i32; 2]);
    /// Point i's source.
    fn src(&self, i: usize) -> [i32; 2];
    /// Whether point i may serve as a node.
    fn usable(&self, i: usize) -> bool;
}

/// A vertex row of the table.
struct VertexRow<'r> {
    row: &'r mut [Vertex],
    camera: &'r Camera,
    stats: &'r mut MeshStats,
}

impl RowOut for VertexRow<'_> {
    fn solved(&mut self, i: usize, p: &Solved) {
        let status = VertexStatus::classify(self.camera, p.src, p.converged, p.in_range);
        self.stats.record(status, p.effort);
        if let Some(v) = self.row.get_mut(i) {
            *v = Vertex {
                x: p.src[0],
                y: p.src[1],
                status,
            };
        }
    }

    fn interpolated(&mut self, i: usize, src: [i32; 2]) {
        // Between usable nodes: converged and in range; only the frame is looked at.
        let status = VertexStatus::classify(self.camera, src, true, true);
        self.stats.record(status, 0);
        if let Some(v) = self.row.get_mut(i) {
            *v = Vertex {
                x: src[0],
                y: src[1],
                status,
            };
        }
    }

    fn src(&self, i: usize) -> [i32; 2] {
        self.row.get(i).map_or([0; 2], |v| [v.x, v.y])
    }

    fn usable(&self, i: usize) -> bool {
        self.row.get(i).is_some_and(|v| {
            matches!(v.status, VertexStatus::Valid | VertexStatus::OutsideFrame)
        })
    }
}

/// A row of cell-centre sources (the balancing's scratch row). Every centre serves as a
/// node, as every centre enters the balancing whatever its status (the exact and fast
/// fits do the same); a wild one fails the Δ⁴ check of its segments.
struct CentreRow<'r> {
    row: &'r mut [[i32; 2]],
}

impl RowOut for CentreRow<'_> {
    fn solved(&mut self, i: usize, p: &Solved) {
        if let Some(v) = self.row.get_mut(i) {
            *v = p.src;
        }
    }

    fn interpolated(&mut self, i: usize, src: [i32; 2]) {
        if let Some(v) = self.row.get_mut(i) {
            *v = src;
        }
    }

    fn src(&self, i: usize) -> [i32; 2] {
        self.row.get(i).copied().unwrap_or_default()
    }

    fn usable(&self, _i: usize) -> bool {
        true
    }
}

/// The row's node lattice for `n` points: nodes at i₀ + 4c, c = 0 … nc, with
/// i₀ ∈ (−4, 0] chosen so that the last node is the last point (n − 1). `None` when
/// fewer than five nodes fit (the row is then solved point by point).
fn lattice(n: usize) -> Option<(i32, usize)> {
    let last = n.checked_sub(1)? as i64;
    let step = STEP as i64;
    let i0 = -((step - last % step) % step);
    let nc = ((last - i0) / step) as usize;
    (nc >= 4).then_some((i0 as i32, nc))
}

/// Computes the `n` points of row y into `out`: the nodes, then each segment by its
/// cubic or, where the check fails, point by point.
fn sparse_row(n: usize, y: i32, out: &mut impl RowOut, solver: &mut impl RowSolver) {
    let Some((i0, nc)) = lattice(n) else {
        let mut hint = y;
        for i in 0..n {
            let p = solver.point(i as u16, y, hint);
            hint = p.src[1];
            out.solved(i, &p);
        }
        return;
    };
    let step = STEP as i64;
    let at = |c: usize| i0 as i64 + step * c as i64;
    // The nodes; the first may lie before the row (i₀ < 0): kept here.
    let mut before = Solved::default();
    for c in 0..=nc {
        let p = solver.node(c as u16, y);
        match usize::try_from(at(c)) {
            Ok(i) => out.solved(i, &p),
            Err(_) => before = p,
        }
    }
    let node = |out: &dyn RowOut, c: usize| -> ([i32; 2], bool) {
        match usize::try_from(at(c)) {
            Ok(i) => (out.src(i), out.usable(i)),
            Err(_) => (before.src, before.usable()),
        }
    };
    for c in 0..nc {
        // The stencil (four nodes from s) and this segment's weights.
        let (s, w) = if c == 0 {
            (0, &W_FIRST)
        } else if c + 1 == nc {
            (nc - 3, &W_LAST)
        } else {
            (c - 1, &W_MID)
        };
        let stencil: [([i32; 2], bool); 4] = core::array::from_fn(|a| node(out, s + a));
        // Δ⁴ over the five nodes that hold the stencil (nc ≥ 4).
        let s5 = c.saturating_sub(1).min(nc - 4);
        let f: [[i32; 2]; 5] = core::array::from_fn(|a| node(out, s5 + a).0);
        let smooth = (0..2).all(|d| {
            let d4 = f[0][d] as i64 - 4 * f[1][d] as i64 + 6 * f[2][d] as i64
                - 4 * f[3][d] as i64
                + f[4][d] as i64;
            // 3/64 · |Δ⁴| ≤ TOLERANCE.
            3 * d4.unsigned_abs() <= 64 * TOLERANCE as u64
        });
        let interpolate = smooth && stencil.iter().all(|n| n.1);
        let hint = node(out, c).0[1];
        for (m, wm) in w.iter().enumerate() {
            let Ok(i) = usize::try_from(at(c) + 1 + m as i64) else {
                continue;
            };
            if i >= n {
                continue;
            }
            if interpolate {
                let v = |d: usize| {
                    let sum: i64 = (0..4).map(|a| wm[a] * stencil[a].0[d] as i64).sum();
                    // Round to nearest: ⌊(Σ + 64) / 128⌋.
                    sat32((sum + 64) >> 7)
                };
                out.interpolated(i, [v(0), v(1)]);
            } else {
                let p = solver.point(i as u16, y, hint);
                out.solved(i, &p);
            }
        }
    }
}

/// Rows on the knots: a walker over the nodes (pitch 4 cells) and one for single points.
struct OnKnots<'k, 'a, const K: usize> {
    knots: &'k Knots<'a, K>,
    nodes: RowWalker<'k, 'a, K>,
    points: RowWalker<'k, 'a, K>,
}

impl<'k, 'a, const K: usize> OnKnots<'k, 'a, K> {
    /// The walkers for rows of `n` points, `x0` (Px raw) the first point's x, spanning to
    /// `end`.
    fn new(
        knots: &'k Knots<'a, K>,
        n: usize,
        x0: i32,
        y0: i32,
        cell: i32,
        end: [i32; 2],
    ) -> Result<Self, WarpError> {
        let i0 = lattice(n).map_or(0, |l| l.0);
        Ok(Self {
            knots,
            nodes: RowWalker::spanning(knots, [x0 + i0 * cell, y0], cell * STEP as i32, end)?,
            points: RowWalker::spanning(knots, [x0, y0], cell, end)?,
        })
    }
}

fn on_knots((p, moves): (KnotPoint, u32)) -> Solved {
    Solved {
        src: p.src,
        converged: p.converged,
        in_range: p.in_range,
        effort: (moves + 1).min(u8::MAX as u32) as u8,
    }
}

impl<const K: usize> RowSolver for OnKnots<'_, '_, K> {
    fn node(&mut self, c: u16, y: i32) -> Solved {
        on_knots(self.nodes.point(c, y))
    }

    fn point(&mut self, i: u16, y: i32, hint: i32) -> Solved {
        let band = self.knots.band_of_row(hint);
        on_knots(self.points.solve_at(i, y, band))
    }
}

/// Rows by the exact iteration (lens cameras), each node's iteration starting from the
/// node before it; the first error is kept.
struct Exact<'w, 'a, O: ?Sized> {
    warp: &'w FrameWarp<'a, O>,
    /// x of point 0 and of node 0, and the cell (Px raw).
    x0: i32,
    node0: i32,
    cell: i32,
    guess: i32,
    error: Option<WarpError>,
}

impl<O: OrientationSource + ?Sized> Exact<'_, '_, O> {
    fn solve(&mut self, x: i32, y: i32, guess: i32) -> Solved {
        match self.warp.solve(x, y, guess) {
            Ok(p) => Solved {
                src: p.src,
                converged: p.converged,
                in_range: p.in_range,
                effort: p.iterations,
            },
            Err(e) => {
                self.error.get_or_insert(e);
                Solved::default()
            }
        }
    }
}

impl<O: OrientationSource + ?Sized> RowSolver for Exact<'_, '_, O> {
    fn node(&mut self, c: u16, y: i32) -> Solved {
        if c == 0 {
            self.guess = y;
        }
        let x = self.node0 + STEP as i32 * c as i32 * self.cell;
        let p = self.solve(x, y, self.guess);
        self.guess = p.src[1];
        p
    }

    fn point(&mut self, i: u16, y: i32, hint: i32) -> Solved {
        self.solve(self.x0 + i as i32 * self.cell, y, hint)
    }
}

/// The sparse mesh of one frame ([`MeshFit::Sparse`](super::MeshFit::Sparse)) on K
/// knots; with lens distortion the nodes (and the points of failed segments) are solved
/// by the exact iteration instead ([`FrameWarp::solve`]). `scratch` needs 2·cols entries.
pub fn build_sparse<O: OrientationSource + ?Sized, const K: usize>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    grid.check()?;
    if warp.camera.distortion().iter().any(|k| k.to_bits() != 0) {
        let cell = (grid.cell as i32) << PX_FRAC;
        let exact = |half: i32, n: usize| Exact {
            warp,
            x0: half,
            node0: half + lattice(n).map_or(0, |l| l.0) * cell,
            cell,
            guess: 0,
            error: None,
        };
        let cols = grid.cols as usize;
        let (mut v, mut c) = (exact(0, cols), exact(cell / 2, cols - 1));
        let stats = build(grid, warp.camera, out, stride, scratch, &mut v, &mut c)?;
        return match v.error.or(c.error) {
            Some(e) => Err(e),
            None => Ok(stats),
        };
    }
    build_on_knots(&Knots::<K>::new(warp)?, grid, out, stride, scratch)
}

/// [`build_sparse`] on knots the caller already has (pinhole cameras: the lens is not
/// looked at).
pub fn build_on_knots<const K: usize>(
    knots: &Knots<'_, K>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    grid.check()?;
    let cell = (grid.cell as i32) << PX_FRAC;
    let half = cell / 2;
    let (x_last, y_last) = grid.position(grid.cols - 1, grid.rows - 1);
    // The grid is ≤ 16384 px: its positions fit i32 in Px.
    let end = [(x_last as i32) << PX_FRAC, (y_last as i32) << PX_FRAC];
    let cols = grid.cols as usize;
    let mut v = OnKnots::new(knots, cols, 0, 0, cell, end)?;
    let mut c = OnKnots::new(knots, cols - 1, half, half, cell, end)?;
    build(grid, knots.camera(), out, stride, scratch, &mut v, &mut c)
}

/// The vertex rows, then the balancing with the centre rows.
fn build(
    grid: MeshGrid,
    camera: &Camera,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
    vertices: &mut impl RowSolver,
    centres: &mut impl RowSolver,
) -> Result<MeshStats, WarpError> {
    check_capacity(grid, out.len(), stride)?;
    let cell = (grid.cell as i32) << PX_FRAC;
    let cols = grid.cols as usize;
    let mut stats = MeshStats::default();
    for j in 0..grid.rows as usize {
        let Some(row) = out.get_mut(j * stride..j * stride + cols) else {
            break;
        };
        let mut row = VertexRow {
            row,
            camera,
            stats: &mut stats,
        };
        sparse_row(cols, j as i32 * cell, &mut row, vertices);
    }
    let half = cell / 2;
    balance_rows(grid, out, stride, scratch, |j, row| {
        sparse_row(cols - 1, j as i32 * cell + half, &mut CentreRow { row }, centres);
    })?;
    Ok(stats)
}

/// [`MeshFit::Balanced`](super::MeshFit::Balanced)'s move of each vertex by half the
/// mean centre error of its (up to four) cells, with cell row j's centre sources from
/// `centres(j, row)` (written into `row`, cols − 1 entries).
///
/// Cell row j's errors need the unmoved vertex rows j and j + 1, and vertex row j moves
/// once cell rows j − 1 and j are known: two rows of errors are all the memory.
fn balance_rows(
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
    mut centres: impl FnMut(usize, &mut [[i32; 2]]),
) -> Result<(), WarpError> {
    let cols = grid.cols as usize;
    let rows = grid.rows as usize;
    if scratch.len() < 2 * cols {
        return Err(WarpError::MeshTooLarge {
            cols: grid.cols as u32,
            rows: grid.rows as u32,
        });
    }
    let (mut prev, rest) = scratch.split_at_mut(cols);
    let mut cur = &mut rest[..cols];
    // Centre errors beyond ±4096 px (a vertex far off the sensor) are clamped, so that
    // four of them sum in i32.
    const CLAMP: i64 = 1 << 28;
    for j in 0..rows {
        if j + 1 < rows {
            centres(j, &mut cur[..cols - 1]);
            let (top, bottom) = (j * stride, (j + 1) * stride);
            for i in 0..cols - 1 {
                let corner = |k: usize| out.get(k).copied().unwrap_or_default();
                let c = [
                    corner(top + i),
                    corner(top + i + 1),
                    corner(bottom + i),
                    corner(bottom + i + 1),
                ];
                let mean = |f: fn(&Vertex) -> i32| {
                    let s: i64 = c.iter().map(|v| f(v) as i64).sum();
                    (s + 2) >> 2
                };
                if let Some(e) = cur.get_mut(i) {
                    *e = [
                        (e[0] as i64 - mean(|v| v.x)).clamp(-CLAMP, CLAMP) as i32,
                        (e[1] as i64 - mean(|v| v.y)).clamp(-CLAMP, CLAMP) as i32,
                    ];
                }
            }
        }
        let row = out.get_mut(j * stride..j * stride + cols).unwrap_or(&mut []);
        for (i, v) in row.iter_mut().enumerate() {
            let mut sum = [0i32; 2];
            let mut n = 0u32;
            let mut add = |e: Option<&[i32; 2]>| {
                if let Some(e) = e {
                    sum[0] += e[0];
                    sum[1] += e[1];
                    n += 1;
                }
            };
            let left = i.checked_sub(1);
            let right = (i + 1 < cols).then_some(i);
            if j > 0 {
                add(left.and_then(|l| prev.get(l)));
                add(right.and_then(|r| prev.get(r)));
            }
            if j + 1 < rows {
                add(left.and_then(|l| cur.get(l)));
                add(right.and_then(|r| cur.get(r)));
            }
            // n is 1, 2 or 4 cells: the shift of s / 2n, truncated toward zero.
            let d = |s: i32| match n {
                0 => 0,
                1 => s / 2,
                2 => s / 4,
                _ => s / 8,
            };
            v.x = v.x.saturating_add(d(sum[0]));
            v.y = v.y.saturating_add(d(sum[1]));
        }
        core::mem::swap(&mut prev, &mut cur);
    }
    Ok(())
}
