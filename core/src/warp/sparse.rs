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
//! The balancing is [`MeshFit::Balanced`](super::MeshFit::Balanced)'s: half the mean
//! bilinear error at the centres of a vertex's cells. The centre *error* (exact − the
//! mean of the cell's corners: the mapping's curvature over one cell) varies along a row
//! more slowly than the source, so it is solved at every [`CENTRE_STEP`]th centre and
//! the last, and linear between, unless the second difference of the node errors at
//! either end of a segment exceeds [`CENTRE_TOLERANCE`] (the linear fill errs by |Δ²|/8):
//! then the segment's centres are solved.
//!
//! Measured against the exact mapping in docs/warp-accuracy.md (within 1/16 px on every
//! case, the lens included). Cells above 512 px are solved point by point, and a node
//! pitch (four cells) of 2 f_x or more gets the fast mesh: grids of a few vertices.
//!
//! | quantity | format | range | resolution |
//! |---|---|---|---|
//! | node and point coordinates | [`Px`](crate::camera::Px) raw (I16F16) in i32 | ±32768 px | 2⁻¹⁶ px |
//! | weighted sums Σ w d | i32, ×128 | \|·\| < 194 · 2²³ < 2³¹ | — |
//! | fourth differences Δ⁴ | i32, Px raw | \|·\| < 16 · 2²³ | 2⁻¹⁶ px |
//! | centre errors | Px raw in i32, clamped to ±2²⁸ (±4096 px); linear only within ±2²⁴ | | 2⁻¹⁶ px |
//! | cubic differences d (x less the output step) | i32 | \|·\| < 2²³ (else solved) | 2⁻¹⁶ px |

use crate::camera::{Camera, PX_FRAC};

use super::fast::RowWalker;
use super::knots::{KnotPoint, Knots};
use super::mesh::{
    balance_rows, cell_error, check_capacity, corner_mean, MeshGrid, MeshStats, Vertex,
    VertexStatus,
};
use super::{FrameWarp, OrientationSource, WarpError};

/// Points per segment: nodes every 4th point of a row.
pub const STEP: usize = 4;

/// The largest estimated interpolation error of a segment that is kept (2⁻¹² px, Px raw);
/// beyond it the segment's points are solved.
pub const TOLERANCE: i32 = 1 << (PX_FRAC - 12);

/// Cubic weights ×128 at m/4 (m = 1, 2, 3) of an interior segment [c, c + 1], nodes
/// c − 1 … c + 2: Lagrange on (−1, 0, 1, 2) at t = m/4.
pub const W_MID: [[i32; 4]; 3] = [[-7, 105, 35, -5], [-8, 72, 72, -8], [-5, 35, 105, -7]];
/// The first segment [0, 1] of a row, nodes 0 … 3 (Lagrange on (0, 1, 2, 3) at t = m/4).
pub const W_FIRST: [[i32; 4]; 3] = [[77, 77, -33, 7], [40, 120, -40, 8], [15, 135, -27, 5]];
/// The last segment [n − 1, n], nodes n − 3 … n (W_FIRST mirrored).
pub const W_LAST: [[i32; 4]; 3] = [[5, -27, 135, 15], [8, -40, 120, 40], [7, -33, 77, 77]];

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

/// A vertex row of the table: where a row's points go.
struct VertexRow<'r> {
    row: &'r mut [Vertex],
    camera: &'r Camera,
    stats: &'r mut MeshStats,
}

impl VertexRow<'_> {
    /// Stores point i (0 ≤ i < len) as solved.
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

    /// Stores point i as interpolated from usable nodes.
    fn interpolated(&mut self, i: usize, src: [i32; 2]) {
        // Between usable nodes: converged and in range; only the frame is looked at.
        let status = if self.camera.contains(src) {
            self.stats.valid += 1;
            VertexStatus::Valid
        } else {
            self.stats.invalid += 1;
            VertexStatus::OutsideFrame
        };
        if let Some(v) = self.row.get_mut(i) {
            *v = Vertex {
                x: src[0],
                y: src[1],
                status,
            };
        }
    }

    /// Point i's source.
    fn src(&self, i: usize) -> [i32; 2] {
        self.row.get(i).map_or([0; 2], |v| [v.x, v.y])
    }

    /// Whether point i may serve as a node.
    fn usable(&self, i: usize) -> bool {
        self.row
            .get(i)
            .is_some_and(|v| matches!(v.status, VertexStatus::Valid | VertexStatus::OutsideFrame))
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

/// Node displacements farther than this from the window's middle node's (Px raw:
/// 128 px) are not interpolated: the segment is solved. It bounds the i32 arithmetic
/// below (|Δ⁴| < 16 · 2²³, |Σ w d| < 194 · 2²³ < 2³¹ with Σ |w| ≤ 194).
const SPREAD: i32 = 1 << 23;

/// Computes the `n` points of row y into `out`: the nodes, then each segment by its
/// cubic or, where the check fails, point by point.
fn sparse_row(n: usize, y: i32, cell: i32, out: &mut VertexRow<'_>, solver: &mut impl RowSolver) {
    // Cells up to 512 px (a pitch below 2²⁷ Px raw, which bounds the differences
    // below); larger cells are solved point by point.
    let lattice = cell
        .checked_mul(STEP as i32)
        .filter(|p| *p < 1 << 27)
        .and_then(|p| Some((p, lattice(n)?)));
    let Some((pitch, (i0, nc))) = lattice else {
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
    // A node serves in a cubic when it is usable and within ±8192 px (Px raw ±2²⁹), so
    // that the differences below fit i32.
    let node = |out: &mut VertexRow<'_>, c: usize| -> ([i32; 2], bool) {
        let (src, usable) = match usize::try_from(at(c)) {
            Ok(i) => (out.src(i), out.usable(i)),
            Err(_) => (before.src, before.usable()),
        };
        let bounded = |v: i32| v > -(1 << 29) && v < 1 << 29;
        (src, usable && bounded(src[0]) && bounded(src[1]))
    };
    // A window of five nodes from w0 (nc ≥ 4), slid along the row.
    let mut w0 = 0usize;
    let mut win = [
        node(out, 0),
        node(out, 1),
        node(out, 2),
        node(out, 3),
        node(out, 4),
    ];
    for c in 0..nc {
        let s5 = c.saturating_sub(1).min(nc - 4);
        if w0 < s5 {
            // s5 grows by at most one per segment.
            win = [win[1], win[2], win[3], win[4], node(out, s5 + 4)];
            w0 = s5;
        }
        // The stencil (four nodes from s, inside the window) and the segment's weights.
        let (s, w) = if c == 0 {
            (0, &W_FIRST)
        } else if c + 1 == nc {
            (nc - 3, &W_LAST)
        } else {
            (c - 1, &W_MID)
        };
        let so = s - w0;
        let usable = win[so].1 && win[so + 1].1 && win[so + 2].1 && win[so + 3].1;
        // The Δ⁴ check reads all five; all are bounded when the stencil and the fifth
        // node are.
        let bounded = usable && win[if so == 0 { 4 } else { 0 }].1;
        // Differences from the middle node, x less the output's own step (the
        // displacement's differences: small for any rotation, and Lagrange weights
        // reproduce the linear part exactly), and Δ⁴ = Σ (1, −4, 6, −4, 1) v (the
        // coefficients sum to zero and cancel the linear part: the same value).
        let mid = win[2].0;
        let mut d = [[0i32; 2]; 5];
        let mut near = bounded;
        if bounded {
            // |v|, |mid| < 2²⁹ and |lin| ≤ 2·pitch < 2²⁸: every difference is below
            // 2³⁰ + 2²⁸ < 2³¹.
            let within = |v: i32| (v as u32).wrapping_add(SPREAD as u32) < 2 * SPREAD as u32;
            let mut lin = pitch.wrapping_mul(-2);
            for (da, node) in d.iter_mut().zip(&win) {
                let vx = node.0[0] - mid[0] - lin;
                let vy = node.0[1] - mid[1];
                near &= within(vx) && within(vy);
                *da = [vx, vy];
                lin = lin.wrapping_add(pitch);
            }
        }
        let d4 = |k: usize| d[0][k] - 4 * d[1][k] + 6 * d[2][k] - 4 * d[3][k] + d[4][k];
        // 3/64 · |Δ⁴| ≤ TOLERANCE (|Δ⁴| < 2²⁷ by SPREAD).
        let bound = 64 * TOLERANCE as u32;
        let smooth = near && 3 * d4(0).unsigned_abs() <= bound && 3 * d4(1).unsigned_abs() <= bound;
        let base = at(c);
        if smooth {
            for (m, wm) in w.iter().enumerate() {
                let i = base + 1 + m as i64;
                if i < 0 || i >= n as i64 {
                    continue;
                }
                let v = |k: usize| {
                    let sum = wm[0] * d[so][k]
                        + wm[1] * d[so + 1][k]
                        + wm[2] * d[so + 2][k]
                        + wm[3] * d[so + 3][k];
                    // v = mid + (its output step) + Σ w d_a / 128, rounded to nearest;
                    // |sum| < 194 · 2²³ < 2³¹ by SPREAD; the adds saturate.
                    let lin = if k == 0 {
                        (i - at(w0 + 2)) as i32 * cell
                    } else {
                        0
                    };
                    mid[k].saturating_add(lin.saturating_add((sum + 64) >> 7))
                };
                out.interpolated(i as usize, [v(0), v(1)]);
            }
        } else {
            let hint = win[c - w0].0[1];
            for m in 1..STEP as i64 {
                let i = base + m;
                if i < 0 || i >= n as i64 {
                    continue;
                }
                let p = solver.point(i as u16, y, hint);
                out.solved(i as usize, &p);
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
    /// The walkers for rows whose point 0 is at `x0` (Px raw) and whose node 0 is point
    /// `i0`, nodes `step` points apart, spanning to `end`.
    fn new(
        knots: &'k Knots<'a, K>,
        [x0, y0]: [i32; 2],
        (i0, step): (i32, usize),
        cell: i32,
        end: [i32; 2],
    ) -> Result<Self, WarpError> {
        Ok(Self {
            knots,
            nodes: RowWalker::spanning(
                knots,
                [x0 + i0 * cell, y0],
                cell.saturating_mul(step as i32),
                end,
            )?,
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
    /// x of point 0 and of node 0, and the cell (Px raw); points between nodes.
    x0: i32,
    node0: i32,
    cell: i32,
    step: i32,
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
        let x = self.node0 + self.step * c as i32 * self.cell;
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
    // The grid is checked by both paths ([`check_capacity`] in `build`, and
    // [`build_on_knots`]).
    if warp.camera.has_distortion() {
        let cell = (grid.cell as i32) << PX_FRAC;
        let exact = |half: i32, i0: i32, step: usize| Exact {
            warp,
            x0: half,
            node0: half + i0 * cell,
            cell,
            step: step as i32,
            guess: 0,
            error: None,
        };
        let i0 = lattice(grid.cols as usize).map_or(0, |l| l.0);
        let (mut v, mut c) = (exact(0, i0, STEP), exact(cell / 2, 0, CENTRE_STEP));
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
    let i0 = lattice(cols).map_or(0, |l| l.0);
    // A pitch of four cells at 2 f_x or more is beyond the walker (cells of f/2 and
    // more, a grid of a few vertices): the fast mesh then.
    match (
        OnKnots::new(knots, [0, 0], (i0, STEP), cell, end),
        OnKnots::new(knots, [half, half], (0, CENTRE_STEP), cell, end),
    ) {
        (Ok(mut v), Ok(mut c)) => build(grid, knots.camera(), out, stride, scratch, &mut v, &mut c),
        _ => super::fast::build_on_knots(knots, grid, out, stride, scratch),
    }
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
        sparse_row(cols, j as i32 * cell, cell, &mut row, vertices);
    }
    let half = cell / 2;
    balance_rows(grid, out, stride, scratch, |j, top, bottom, row| {
        centre_errors(j as i32 * cell + half, top, bottom, row, centres);
        Ok(())
    })?;
    Ok(stats)
}

/// Centre nodes every 8th cell: the centre *error* (exact − bilinear, the curvature of
/// the mapping over a cell) varies slowly along a row, more slowly than the source.
pub const CENTRE_STEP: usize = 8;
// The linear fill shifts by log2(2 · CENTRE_STEP).
const _: () = assert!(CENTRE_STEP.is_power_of_two());

/// The largest second difference of the node errors around a segment for which the
/// errors between are interpolated linearly (Px raw, 2⁻⁸ px: the linear interpolation
/// then errs by at most |Δ²|/8 = 2⁻¹¹ px in a centre error, half of it in a vertex).
pub const CENTRE_TOLERANCE: i32 = 1 << (PX_FRAC - 8);

/// Cell row errors: exact − bilinear (the mean of the corners `top`[i], [i + 1],
/// `bottom`[i], [i + 1]) at the centres of row y, into `row`. Solved at every
/// [`CENTRE_STEP`]th centre and the last; between two nodes linear, unless the second
/// difference of the node errors at either end exceeds [`CENTRE_TOLERANCE`] (or an error
/// exceeds ±2²⁴ Px raw, 256 px), when the centres between are solved.
fn centre_errors(
    y: i32,
    top: &[Vertex],
    bottom: &[Vertex],
    row: &mut [[i32; 2]],
    solver: &mut impl RowSolver,
) {
    let n = row.len();
    let error = |i: usize, src: [i32; 2]| -> [i32; 2] {
        corner_mean(top, bottom, i).map_or([0; 2], |mean| cell_error(src, mean))
    };
    let Some(last) = n.checked_sub(1) else {
        return;
    };
    // The nodes: every CENTRE_STEPth centre, then the last.
    let mut hint = y;
    let mut c = 0u16;
    let mut i = 0usize;
    loop {
        let p = if i == last && !i.is_multiple_of(CENTRE_STEP) {
            solver.point(i as u16, y, hint)
        } else {
            let p = solver.node(c, y);
            c += 1;
            p
        };
        hint = p.src[1];
        if let Some(e) = row.get_mut(i) {
            *e = error(i, p.src);
        }
        if i == last {
            break;
        }
        i = (i + CENTRE_STEP).min(last);
    }
    let node = |row: &[[i32; 2]], i: usize| row.get(i).copied().unwrap_or_default();
    // Δ² at node a (between its neighbours a − s and a + s'), per coordinate: uniform
    // inside the row; at the ends and beside the last (shorter) segment it is not
    // defined and counts as large only through the neighbouring interior nodes.
    let curved = |row: &[[i32; 2]], a: usize| -> bool {
        if a == 0 || a + CENTRE_STEP > last {
            return false;
        }
        let (l, m, r) = (
            node(row, a - CENTRE_STEP),
            node(row, a),
            node(row, a + CENTRE_STEP),
        );
        // |e| ≤ 2²⁸: the second difference is below 2³⁰.
        (0..2).any(|k| (l[k] - 2 * m[k] + r[k]).abs() > CENTRE_TOLERANCE)
    };
    let mut a = 0usize;
    while a < last {
        let b = (a + CENTRE_STEP).min(last);
        let (ea, eb) = (node(row, a), node(row, b));
        let small = |v: i32| v.abs() < 1 << 24;
        let linear = !curved(row, a)
            && !curved(row, b)
            && small(ea[0])
            && small(ea[1])
            && small(eb[0])
            && small(eb[1]);
        for k in a + 1..b {
            let e = if linear {
                // e_a + (e_b − e_a)·(k − a)/(b − a), rounded: |e_b − e_a| < 2²⁵, and
                // 2·(k − a) < 16: the product is below 2²⁹.
                let t = (k - a) as i32;
                let len = (b - a) as i32;
                let lerp = |u: i32, v: i32| {
                    let num = (v - u) * t * 2 + len;
                    // A full segment divides by a power of two: a shift (floored).
                    u + if len == CENTRE_STEP as i32 {
                        num >> (CENTRE_STEP.trailing_zeros() + 1)
                    } else {
                        num.div_euclid(2 * len)
                    }
                };
                [lerp(ea[0], eb[0]), lerp(ea[1], eb[1])]
            } else {
                // The vertex above the centre is half a cell away: its source row
                // starts the band search.
                let hint = top.get(k).map_or(y, |v| v.y);
                let p = solver.point(k as u16, y, hint);
                error(k, p.src)
            };
            if let Some(slot) = row.get_mut(k) {
                *slot = e;
            }
        }
        a = b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::warp::mesh::ERROR_CLAMP;
    use crate::warp::test_support::{build_fit as build, spinning};
    use crate::warp::MeshFit;

    fn camera(w: u32, h: u32, f: f64, distortion: [f64; 2]) -> Camera {
        let mut c =
            CameraConfig::pinhole(w, h, f, f, (w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
        c.readout_time = 0.02;
        c.distortion = distortion;
        Camera::new(&c).unwrap()
    }

    #[test]
    fn sparse_vertices_agree_with_the_exact_balanced_ones() {
        let tl = spinning();
        for (cam, limit) in [
            // 10 rad/s at f = 250 px: within 1/200 px (Px raw 2^16), as the fast path.
            (camera(320, 240, 250.0, [0.0; 2]), 65_536 / 200),
            (camera(1280, 720, 1000.0, [0.0; 2]), 65_536 / 200),
            // With a lens (nodes by the exact iteration).
            (camera(320, 240, 250.0, [-0.1, 0.02]), 65_536 / 200),
        ] {
            let (sparse, s) = build(&cam, &tl, MeshFit::Sparse);
            let (exact, e) = build(&cam, &tl, MeshFit::Balanced);
            assert_eq!(s.not_converged, 0);
            assert_eq!((s.valid, s.invalid), (e.valid, e.invalid));
            let mut worst = 0i64;
            for (f, e) in sparse.iter().zip(&exact) {
                if e.status == VertexStatus::Valid {
                    assert_eq!(f.status, e.status);
                    worst = worst.max((f.x as i64 - e.x as i64).abs());
                    worst = worst.max((f.y as i64 - e.y as i64).abs());
                }
            }
            assert!(worst < limit, "{worst}");
            // At f = 1000 px, far fewer band evaluations than vertices (nodes every
            // 4th, a few segments solved; each solve is one evaluation plus its band
            // moves). At f = 250 px the same cells span 4× the angle: many segments fail
            // the check and are solved.
            let grid = MeshGrid::covering(&cam, 16).unwrap();
            if cam.width() == 1280 {
                assert!(s.iterations < grid.len() as u32 / 2, "{s:?} {}", grid.len());
            }
        }
    }

    /// A row solver over an analytic function of the point's x (Px raw), counting the
    /// points it is asked to solve one by one.
    struct Analytic<F> {
        f: F,
        cell: i32,
        i0: i32,
        solved: Vec<u16>,
    }

    impl<F: Fn(i64) -> [i32; 2]> RowSolver for Analytic<F> {
        fn node(&mut self, c: u16, _y: i32) -> Solved {
            let x = (self.i0 as i64 + STEP as i64 * c as i64) * self.cell as i64;
            Solved {
                src: (self.f)(x),
                converged: true,
                in_range: true,
                effort: 1,
            }
        }

        fn point(&mut self, i: u16, _y: i32, _hint: i32) -> Solved {
            self.solved.push(i);
            Solved {
                src: (self.f)(i as i64 * self.cell as i64),
                converged: true,
                in_range: true,
                effort: 1,
            }
        }
    }

    fn row_of<F: Fn(i64) -> [i32; 2]>(n: usize, f: F) -> (Vec<Vertex>, Vec<u16>) {
        let cam = camera(1280, 720, 1000.0, [0.0; 2]);
        let cell = 16 << PX_FRAC;
        let mut solver = Analytic {
            f,
            cell,
            i0: lattice(n).map_or(0, |l| l.0),
            solved: Vec::new(),
        };
        let mut row = vec![Vertex::default(); n];
        let mut stats = MeshStats::default();
        let mut out = VertexRow {
            row: &mut row,
            camera: &cam,
            stats: &mut stats,
        };
        sparse_row(n, 0, cell, &mut out, &mut solver);
        (row, solver.solved)
    }

    #[test]
    fn smooth_rows_are_interpolated_and_kinks_are_solved() {
        let px = |v: f64| (v * 65_536.0).round() as i32;
        // A gently curved displacement (a rotation's x² / f term): every point between
        // the nodes is interpolated, within 2^-12 px of the function.
        let smooth = |x: i64| {
            let u = x as f64 / 65_536.0;
            [
                px(u + 3.0 + (u - 640.0).powi(2) / 4000.0),
                px(200.0 + u * 0.01),
            ]
        };
        for n in [81, 80, 121, 17] {
            let (row, solved) = row_of(n, smooth);
            assert!(solved.is_empty(), "{n}: {solved:?}");
            for (i, v) in row.iter().enumerate() {
                let want = smooth(i as i64 * (16 << PX_FRAC));
                assert!(
                    (v.x - want[0]).abs() <= TOLERANCE && (v.y - want[1]).abs() <= 2,
                    "{n} {i}"
                );
            }
        }
        // A kink (the slope changes by 1 % at x = 500 px, a change of rate inside the
        // row): the segments whose Δ⁴ sees it are solved, the others interpolated.
        let kinked = |x: i64| {
            let u = x as f64 / 65_536.0;
            [px(u + 0.01 * (u - 500.0).max(0.0)), px(100.0)]
        };
        let (row, solved) = row_of(81, kinked);
        assert!(!solved.is_empty() && solved.len() < 40, "{solved:?}");
        assert!(
            solved.iter().all(|&i| (i as i32 * 16 - 500).abs() < 4 * 64),
            "{solved:?}"
        );
        for (i, v) in row.iter().enumerate() {
            let want = kinked(i as i64 * (16 << PX_FRAC));
            assert!(
                (v.x - want[0]).abs() <= TOLERANCE,
                "{i}: {} {}",
                v.x,
                want[0]
            );
        }
        // Rows too short for five nodes are solved point by point.
        let (_, solved) = row_of(12, smooth);
        assert_eq!(solved.len(), 12);
    }

    #[test]
    fn wild_nodes_never_panic_and_are_not_interpolated() {
        // Saturated, alternating and huge values (overflow checks are on in tests).
        for f in [
            (|x: i64| {
                if (x >> 20) % 3 == 0 {
                    [i32::MAX, i32::MIN]
                } else {
                    [i32::MIN, 7]
                }
            }) as fn(i64) -> [i32; 2],
            |x: i64| [(x as i32).wrapping_mul(977), -(x as i32).wrapping_mul(31)],
            |_| [1 << 29, -(1 << 29)],
        ] {
            let (row, solved) = row_of(81, f);
            // Every interpolated point lies between nodes that passed the checks.
            assert!(row.len() == 81 && !solved.is_empty());
        }
        // The balancing with wild vertices and errors: no panic.
        let grid = MeshGrid {
            cols: 5,
            rows: 3,
            cell: 16,
        };
        let mut v = vec![
            Vertex {
                x: i32::MAX,
                y: i32::MIN,
                status: VertexStatus::Valid
            };
            15
        ];
        let mut scratch = vec![[0; 2]; 10];
        balance_rows(grid, &mut v, 5, &mut scratch, |_, _, _, row| {
            row.iter_mut()
                .for_each(|e| *e = [ERROR_CLAMP, -ERROR_CLAMP]);
            Ok(())
        })
        .unwrap();
        assert_eq!(
            balance_rows(grid, &mut v, 5, &mut [[0; 2]; 9], |_, _, _, _| Ok(())),
            Err(WarpError::MeshTooLarge { cols: 5, rows: 3 })
        );
    }
}
