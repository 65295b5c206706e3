//! The sparse mesh ([`MeshFit::Sparse`](super::MeshFit::Sparse)): nodes of each grid row
//! solved every 16th point first and refined to every 8th and 4th only where a run-time
//! check says the cubic between them is not good enough; the points between accepted
//! nodes are cubics, then the mesh is balanced.
//!
//! Along a grid row the mapping is smooth: the rows of the grid are where the rolling
//! shutter's kinks are dense (a timeline entry every 27 source rows at 1080 rows and
//! 2 kHz, each a change of rate: the piecewise slerp bends there), while along a row
//! the source row, and with it the instant, changes only by the row's tilt. So each row
//! is solved (on the knots, [`super::knots`], or by the exact iteration with a lens) at
//! the nodes of a lattice i₀ + 4c, c = 0 … n_c, coarse to fine:
//!
//! 1. the level-2 nodes (every 4th lattice node: every 16th point) are solved;
//! 2. at level L = 2, 1, 0 every segment between two level-L nodes (N = 4·2^L points)
//!    that no coarser segment has accepted is checked ([`TOLERANCE`]): if it passes, its
//!    N − 1 points (finer nodes included) are the cubic through four neighbouring
//!    level-L nodes; if it fails, its middle (a level-(L − 1) node) is solved, or at
//!    L = 0 its three points are.
//!
//! After level L every level-(L − 1) node is known (solved, or on an accepted cubic), so
//! the finer checks always have their five nodes. A row too short for five level-2 nodes
//! starts at level 1 or 0 (`Lattice::of`).
//!
//! The cubic through uniform nodes u_a (interior segment [0, 1]: u = −1, 0, 1, 2; the
//! row's first segment 0 … 3; its last −2 … 1) at t = m/N is Σ_a ℓ_a(t) v_a, and
//! 2N³ ℓ_a(m/N) = 2 Π_{b≠a} (m − N u_b) / Π_{b≠a} (u_a − u_b) is an integer for every
//! integer m (the end nodes' denominator 6 divides a product of three consecutive
//! residues mod 3, N being a power of two). So Q(m) = 2N³ · cubic(m/N) is an integer
//! cubic in m, filled by forward differences — three adds per coordinate per point,
//! exact — from its differences at m = 0 ([`FD`]):
//!
//! ```text
//! Q(m+1) = Q(m) + Δ¹(m),   Δ¹(m+1) = Δ¹(m) + Δ²(m),   Δ²(m+1) = Δ²(m) + Δ³
//! v(m) = ⌊(Q(m) + N³) / 2N³⌋        (the shift 3·log₂N + 1, rounded to nearest)
//! ```
//!
//! At N = 4 this is the former 4-tap weights' (−7, 105, 35, −5)/128 … value, bit for bit.
//!
//! Error and the check: a cubic through uniform nodes h apart errs by
//! f⁽⁴⁾(ξ)/24 · Π(t − t_a) h⁴, at most (9/16)/24 ≈ 0.023 (interior) and 1/24 ≈ 0.042
//! (end segment) times h⁴ f⁽⁴⁾ ≈ Δ⁴, the fourth difference of five nodes h apart —
//! whatever h, so the same estimate 3/64 · |Δ⁴| (≥ both factors) of the five level-L
//! nodes around a segment holds at every level. A segment whose estimate exceeds
//! [`TOLERANCE`], or whose five nodes hold one that is not usable (behind the camera,
//! out of the lens range, not converged) or far from the others, is refined, and so is
//! every segment of a level whose row has only five nodes (one window, one estimate for
//! all). The estimate assumes f⁽⁴⁾ does not change sign over the window; where it does
//! — a lens's row through the principal point makes x a quintic about cx — a window's
//! fourth difference is near zero while the cubics beside it err, so with a lens the
//! windows next to a segment's own must pass too (docs/warp-accuracy.md, core test
//! `sparse_mesh_any_motion`). The table records the solves as
//! `MeshStats::iterations` (band evaluations or lookups; an interpolated point counts
//! none).
//!
//! The balancing is [`MeshFit::Balanced`](super::MeshFit::Balanced)'s: half the mean
//! bilinear error at the centres of a vertex's cells. The centre *error* (exact − the
//! mean of the cell's corners: the mapping's curvature over one cell) varies along a row
//! more slowly than the source, so it is refined coarse to fine like the vertex nodes,
//! with linear fills: solved at every [`CENTRE_COARSE`]th (32nd) centre and the last;
//! a segment of 32, then 16 centres is linear unless the second difference of the node
//! errors at either end, at the segment's own pitch, exceeds [`CENTRE_TOLERANCE`] (the
//! linear fill of a smooth error then errs by |Δ²|/8, of a kink between the nodes by
//! |Δ²|), or neither end has one (a short row); else its middle is solved. At every 8th
//! centre ([`CENTRE_STEP`]) a failing segment, or one with no check at either end (a
//! row's last, when no coarser segment took it in), has its centres solved. The middles of
//! each level lie on a walk of their own, so that those of neighbouring failed segments
//! advance the band forms by one add. Where the walks' pitch is 2 f_x or more (cells
//! of f/16 and more) the centre rows take fewer levels.
//!
//! Measured against the exact mapping in docs/warp-accuracy.md (within 1/16 px on every
//! case, the lens included). Cells above 512 px are solved point by point (above 128 px
//! the rows start at level 1 or 0), and a level-0 node pitch (four cells) of 2 f_x or
//! more gets the fast mesh: grids of a few vertices.
//!
//! | quantity | format | range | resolution |
//! |---|---|---|---|
//! | node and point coordinates | [`Px`](crate::camera::Px) raw (I16F16) in i32 | ±32768 px | 2⁻¹⁶ px |
//! | node differences d (x less the output step) | i32, Px raw | \|·\| < 2²⁵ (else refined) | 2⁻¹⁶ px |
//! | fourth differences Δ⁴ | i32, Px raw | \|·\| < 16 · 2²⁵ | 2⁻¹⁶ px |
//! | forward-difference weights ([`FD`]) | i32, ×2N³ | \|·\| < 2²¹ | — |
//! | Q(m) and its differences | i64, Px raw × 2N³ (N ≤ 16: 2¹³) | \|·\| < 2⁴⁸ | 2⁻¹⁶/2N³ px |
//! | centre errors | Px raw in i32, clamped to ±2²⁸ (±4096 px); linear only within ±2²⁴ | | 2⁻¹⁶ px |

use crate::camera::{Camera, PX_FRAC};
use crate::math::wide::mul_i32;

use super::fast::RowWalker;
use super::knots::{KnotPoint, Knots};
use super::mesh::{
    balance_rows, cell_error, check_capacity, corner_mean, MeshGrid, MeshStats, Vertex,
    VertexStatus,
};
use super::{FrameWarp, OrientationSource, WarpError};

/// Points per lattice step: level-0 nodes every 4th point of a row.
pub const STEP: usize = 4;

/// Refinement levels: a level-L segment spans 2^L lattice steps (4, 8, 16 points).
pub const LEVELS: usize = 3;

/// Lattice steps a row may have for the coarse levels (one bit each records the steps
/// that a coarser segment accepted): rows up to 1025 points. Longer rows are solved at
/// level 0 only.
const MASK_BITS: usize = 256;

/// The largest estimated interpolation error of a segment that is kept (2⁻¹⁰ px, Px raw);
/// beyond it the segment is refined. Chosen from measurements (docs/warp-accuracy.md):
/// on the 10 rad/s bench frame the segments it accepts err by at most 0.002 px, and the
/// 1/16-px cases keep their worst case (0.06227 px, as at 2⁻¹² px), while 2⁻⁸ px lets
/// through a segment whose Δ⁴ underestimates a kink (0.18 px of error).
pub const TOLERANCE: i32 = 1 << (PX_FRAC - 10);

/// Which nodes a segment's cubic goes through, relative to the segment [0, 1] (in node
/// steps): the row's first segment, an interior one, the row's last.
const STENCILS: [[i64; 4]; 3] = [[0, 1, 2, 3], [-1, 0, 1, 2], [-2, -1, 0, 1]];
const FIRST: usize = 0;
const MID: usize = 1;
const LAST: usize = 2;

/// The forward differences at m = 0 of 2N³ ℓ_a(m/N), N = `n` points per segment, for the
/// nodes `u`: `[Δ⁰, Δ¹, Δ², Δ³][a]`. Evaluated at compile time; the divisions are exact
/// (module docs), which the assertion checks while compiling.
const fn forward_differences(n: i64, u: [i64; 4]) -> [[i32; 4]; 4] {
    let mut w = [[0i64; 4]; 4];
    let mut m = 0;
    while m < 4 {
        let mut a = 0;
        while a < 4 {
            let (mut num, mut den) = (2i64, 1i64);
            let mut b = 0;
            while b < 4 {
                if b != a {
                    num *= m as i64 - n * u[b];
                    den *= u[a] - u[b];
                }
                b += 1;
            }
            assert!(num % den == 0);
            w[m][a] = num / den;
            a += 1;
        }
        m += 1;
    }
    let mut fd = [[0i32; 4]; 4];
    let mut a = 0;
    while a < 4 {
        fd[0][a] = w[0][a] as i32;
        fd[1][a] = (w[1][a] - w[0][a]) as i32;
        fd[2][a] = (w[2][a] - 2 * w[1][a] + w[0][a]) as i32;
        fd[3][a] = (w[3][a] - 3 * w[2][a] + 3 * w[1][a] - w[0][a]) as i32;
        a += 1;
    }
    fd
}

const fn level_fd(level: usize) -> [[[i32; 4]; 4]; 3] {
    let n = (STEP << level) as i64;
    [
        forward_differences(n, STENCILS[FIRST]),
        forward_differences(n, STENCILS[MID]),
        forward_differences(n, STENCILS[LAST]),
    ]
}

/// The cubics' forward-difference weights ×2N³ per level and stencil (`FIRST`: the
/// row's first segment, `MID`: an interior one, `LAST`: the row's last): `FD[L][s][k][a]` multiplies node a's difference d_a in Δᵏ.
pub const FD: [[[[i32; 4]; 4]; 3]; LEVELS] = [level_fd(0), level_fd(1), level_fd(2)];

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

/// Where walk w of a row puts its node k: point `first + k·pitch` (points of the row).
#[derive(Debug, Clone, Copy, Default)]
struct Walk {
    first: i32,
    pitch: i32,
}

/// Solves the points of rows: the nodes (node k of walk w of a row, consecutive k on
/// one walk cheapest, [`Walk`]) and single points (point i of a row), each near source
/// row `hint` (Px raw).
trait RowSolver {
    fn node(&mut self, walk: usize, k: u16, y: i32, hint: i32) -> Solved;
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

/// A row's node lattice for `n` points: nodes at i₀ + 4c, c = 0 … n_c, the last on the
/// last point (n − 1), with n_c a multiple of 2^top so that the level-`top` nodes
/// (every 2^top-th) end there too, i₀ ∈ (−4·2^top, 0]. The top level is the coarsest of
/// [`LEVELS`] with at least five nodes, whose pitch 4·2^top cells is below 2²⁷ Px raw
/// (the bound of the differences below) and, above level 0, whose steps fit the mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Lattice {
    i0: i32,
    nc: usize,
    top: usize,
}

impl Lattice {
    fn of(n: usize, cell: i32) -> Option<Self> {
        let last = n.checked_sub(1)? as i64;
        (0..LEVELS).rev().find_map(|top| {
            let span = (STEP << top) as i64;
            let i0 = -((span - last % span) % span);
            let nc = ((last - i0) / STEP as i64) as usize;
            let fits = (nc >> top) >= 4
                && (top == 0 || nc <= MASK_BITS)
                && (cell as i64).saturating_mul(span) < 1 << 27;
            fits.then_some(Self {
                i0: i0 as i32,
                nc,
                top,
            })
        })
    }

    /// The point of lattice node c.
    fn at(&self, c: usize) -> i64 {
        self.i0 as i64 + (STEP * c) as i64
    }

    /// The walks of a row: 0 the level-`top` nodes, j ≥ 1 the middles of the level-
    /// (top − j + 1) segments (the level-(top − j) nodes a refinement solves).
    fn walks(&self) -> [Walk; LEVELS] {
        core::array::from_fn(|j| {
            let coarse = (STEP << self.top) as i32;
            if j == 0 || j > self.top {
                Walk {
                    first: self.i0,
                    pitch: coarse,
                }
            } else {
                let pitch = coarse >> (j - 1);
                Walk {
                    first: self.i0 + pitch / 2,
                    pitch,
                }
            }
        })
    }
}

/// Node displacements farther than this from the window's middle node's (Px raw:
/// 512 px) are not interpolated: the segment is refined. It bounds the arithmetic
/// below (|Δ⁴| < 16 · 2²⁵ and 3 |Δ⁴| < 2³¹ in i32, |Q| < 2⁴⁸ in i64).
const SPREAD: i32 = 1 << 25;

/// A node as a cubic reads it: its source, and whether it may serve (usable and within
/// ±8192 px, Px raw ±2²⁹, so that the differences fit i32).
type Node = ([i32; 2], bool);

/// The lattice nodes of one row while it is built: those inside the row live in the
/// row, those before it (i₀ < 0: at most 2^top − 1 < 4 of them) here.
struct RowNodes<'o, 'r> {
    out: &'o mut VertexRow<'r>,
    lattice: Lattice,
    before: [Node; 4],
}

impl RowNodes<'_, '_> {
    fn node(&self, c: usize) -> Node {
        let (src, usable) = match usize::try_from(self.lattice.at(c)) {
            Ok(i) => (self.out.src(i), self.out.usable(i)),
            Err(_) => self.before.get(c).copied().unwrap_or(([0; 2], false)),
        };
        let bounded = |v: i32| v > -(1 << 29) && v < 1 << 29;
        (src, usable && bounded(src[0]) && bounded(src[1]))
    }

    /// Stores lattice node c as solved.
    fn solved(&mut self, c: usize, p: &Solved) {
        match usize::try_from(self.lattice.at(c)) {
            Ok(i) => self.out.solved(i, p),
            Err(_) => {
                if let Some(b) = self.before.get_mut(c) {
                    *b = (p.src, p.usable());
                }
            }
        }
    }

    /// Keeps point i < 0 (before the row) when it is a lattice node, as interpolated.
    fn before_node(&mut self, i: i64, src: [i32; 2]) {
        let k = i - self.lattice.i0 as i64;
        if k % STEP as i64 == 0 {
            let c = usize::try_from(k / STEP as i64).ok();
            if let Some(b) = c.and_then(|c| self.before.get_mut(c)) {
                *b = (src, true);
            }
        }
    }
}

/// Computes the `n` points of row y into `out`: the level-`top` nodes, then level by
/// level each segment by its cubic or, where the check fails, refined (module docs).
fn sparse_row(n: usize, y: i32, cell: i32, out: &mut VertexRow<'_>, solver: &mut impl RowSolver) {
    let Some(lattice) = Lattice::of(n, cell) else {
        // Too short for five nodes, or cells above 512 px: point by point.
        let mut hint = y;
        for i in 0..n {
            let p = solver.point(i as u16, y, hint);
            hint = p.src[1];
            out.solved(i, &p);
        }
        return;
    };
    let Lattice { nc, top, .. } = lattice;
    let mut nodes = RowNodes {
        out,
        lattice,
        before: [([0; 2], false); 4],
    };
    // The level-top nodes, on walk 0.
    let mut hint = y;
    for k in 0..=nc >> top {
        let p = solver.node(0, k as u16, y, hint);
        hint = p.src[1];
        nodes.solved(k << top, &p);
    }
    // Bit c: lattice step c lies in a segment that a coarser level accepted.
    let mut accepted = [0u32; MASK_BITS / 32];
    let is_accepted =
        |acc: &[u32], c: usize| acc.get(c / 32).is_some_and(|w| w >> (c % 32) & 1 != 0);
    for level in (0..=top).rev() {
        let span = 1usize << level;
        let ncl = nc >> level;
        // The level's node pitch in Px raw (below 2²⁷: [`Lattice::of`]).
        let pitch = cell.wrapping_mul((STEP << level) as i32);
        for cl in 0..ncl {
            let c = cl << level;
            if level < top && is_accepted(&accepted, c) {
                continue;
            }
            // The five level-L nodes around the segment, from s5; the stencil (four of
            // them from s) and its kind.
            let s5 = cl.saturating_sub(1).min(ncl - 4);
            let win: [Node; 5] = core::array::from_fn(|a| nodes.node((s5 + a) << level));
            let (s, kind) = if cl == 0 {
                (0, FIRST)
            } else if cl + 1 == ncl {
                (ncl - 3, LAST)
            } else {
                (cl - 1, MID)
            };
            let so = s - s5;
            // A level with a single window (five nodes: at most four segments) is always
            // refined: its one fourth difference, taken at the row's middle node, stands
            // for every segment there, and where the mapping's fourth derivative changes
            // sign along the row (a lens's k₂ term, a rotation's perspective) it is near
            // zero while the outer segments' cubics err: 0.065 px against the check's
            // 2⁻¹⁰ px on a 32-vertex row of 32-px cells with k₂ = −0.019 (core test
            // `sparse_mesh_any_motion`).
            // With a lens the windows next to the segment's own must pass too: one
            // fourth difference is taken at its window's middle, where f⁽⁴⁾ can change
            // sign — the row through the principal point makes x a quintic about cx — and
            // a neighbour's shows the fifth difference that the cubics beside it feel
            // (0.25 px off the exact mapping without this, where the balanced mesh was
            // 0.005 px; core test `sparse_mesh_any_motion`). Pinhole rows keep the one
            // window: the same test finds no pinhole case that needs it, and it would
            // cost 18 % of the bench frame's sparse mesh.
            let lens = nodes.out.camera.has_distortion();
            let neighbours_pass = !lens
                || [s5.checked_sub(1), Some(s5 + 1).filter(|&n| n + 4 <= ncl)]
                    .into_iter()
                    .flatten()
                    .all(|n| {
                        let w: [Node; 5] = core::array::from_fn(|a| nodes.node((n + a) << level));
                        cubic_differences(&w, pitch).is_some()
                    });
            let fit = if ncl < 5 || !neighbours_pass {
                None
            } else {
                cubic_differences(&win, pitch)
            };
            if let Some(d) = fit {
                // Accepted: its N − 1 points (finer nodes included) on the cubic.
                let seg = Segment {
                    kind,
                    d: [d[so], d[so + 1], d[so + 2], d[so + 3]],
                    mid: win[2].0,
                    base: lattice.at(c),
                    // x's output step from the middle node at the segment's start, Px
                    // raw: |·| ≤ 2 pitches < 2²⁸.
                    lin: ((lattice.at(c) - lattice.at((s5 + 2) << level)) as i32)
                        .wrapping_mul(cell),
                    cell,
                };
                match level {
                    0 => seg.fill::<0>(&mut nodes),
                    1 => seg.fill::<1>(&mut nodes),
                    _ => seg.fill::<2>(&mut nodes),
                }
                if level > 0 {
                    for step in c..c + span {
                        if let Some(w) = accepted.get_mut(step / 32) {
                            *w |= 1 << (step % 32);
                        }
                    }
                }
            } else if level > 0 {
                // Refined: its middle, a level-(L − 1) node, on walk top − L + 1.
                let hint = win[cl - s5].0[1];
                let p = solver.node(top - level + 1, cl as u16, y, hint);
                nodes.solved(c + span / 2, &p);
            } else {
                let hint = win[cl - s5].0[1];
                let base = lattice.at(c);
                for m in 1..STEP as i64 {
                    if let Ok(i) = usize::try_from(base + m) {
                        let p = solver.point(i as u16, y, hint);
                        nodes.out.solved(i, &p);
                    }
                }
            }
        }
    }
}

/// An accepted segment: its cubic's stencil kind and node differences, the middle
/// node of its window, its first point and x's output step there.
struct Segment {
    kind: usize,
    d: [[i32; 2]; 4],
    mid: [i32; 2],
    base: i64,
    lin: i32,
    cell: i32,
}

impl Segment {
    /// Its N − 1 = 4·2^LEVEL − 1 inner points by forward differences of Q (module docs).
    #[inline(always)]
    fn fill<const LEVEL: usize>(&self, nodes: &mut RowNodes<'_, '_>) {
        let n = (STEP << LEVEL) as i64;
        // Q → d: 2N³ = 2^sh, sh = 3·log₂N + 1; Q(0) carries the rounding N³.
        let sh = 3 * n.trailing_zeros() + 1;
        let Some(fd) = FD.get(LEVEL).and_then(|l| l.get(self.kind)) else {
            return;
        };
        // Σ_a FD[k][a] d_a: |FD| ≤ 2¹⁴, |d| < 2²⁵, four terms: below 2⁴¹.
        let start = |k: usize| -> [i64; 4] {
            core::array::from_fn(|r| {
                let w = fd[r];
                mul_i32(w[0], self.d[0][k])
                    + mul_i32(w[1], self.d[1][k])
                    + mul_i32(w[2], self.d[2][k])
                    + mul_i32(w[3], self.d[3][k])
            })
        };
        // One coordinate's values Q/2N³ + c, point after point: Q and its differences one
        // step on (three adds). The affine part c + m·g (the middle node's coordinate and,
        // for x, the output step g = cell from the middle node) rides in the differences:
        // Q(0) + 2N³·c and Δ¹ + 2N³·g, so that ⌊(Q(m) + 2N³(c + m g)) / 2N³⌋ =
        // ⌊Q(m) / 2N³⌋ + c + m g exactly. The sum stays inside i32: |c| < 2²⁹ (a bounded
        // node), |lin + m g| ≤ 3 pitches < 2²⁹ and |Q/2N³| < 2²⁶ (differences below 2²⁵,
        // Lebesgue constant < 2), so the former saturating adds never acted and the
        // values are the same. One coordinate at a time keeps the state in registers.
        let walk = |k: usize, c: i64, g: i64| {
            let [mut q0, mut q1, mut q2, q3] = start(k);
            q0 += n * n * n + (c << sh);
            q1 += g << sh;
            move || {
                q0 += q1;
                q1 += q2;
                q2 += q3;
                (q0 >> sh) as i32
            }
        };
        let [mx, my] = self.mid;
        let mut step_x = walk(0, mx as i64 + self.lin as i64, self.cell as i64);
        let mut next_y = walk(1, my as i64, 0);
        // Points before the row (i₀ < 0, the row's first segments): only its lattice
        // nodes are kept, for the finer windows.
        let mut m = 1;
        while m < n && self.base + m < 0 {
            let src = [step_x(), next_y()];
            nodes.before_node(self.base + m, src);
            m += 1;
        }
        let out = &mut *nodes.out;
        let (lo, hi) = ((self.base + m) as usize, (self.base + n) as usize);
        let Some(row) = out.row.get_mut(lo..hi) else {
            return;
        };
        for v in row.iter_mut() {
            v.x = step_x();
        }
        // Camera::contains with the bounds hoisted: between usable nodes (converged, in
        // range) only the frame is looked at. x ∈ [−½, W − ½] px as one unsigned compare:
        // x + ½ (wrapping) ≤ W as u32 (a wrapped sum is negative, above W as u32).
        let half = 1i32 << (PX_FRAC - 1);
        let [w, h] = [out.camera.width(), out.camera.height()].map(|d| d << PX_FRAC);
        let inside = |v: i32, d: u32| v.wrapping_add(half) as u32 <= d;
        let mut valid = 0u32;
        for v in row.iter_mut() {
            v.y = next_y();
            let ok = inside(v.x, w) & inside(v.y, h);
            valid += ok as u32;
            v.status = if ok {
                VertexStatus::Valid
            } else {
                VertexStatus::OutsideFrame
            };
        }
        out.stats.valid += valid;
        out.stats.invalid += (hi - lo) as u32 - valid;
    }
}

/// The differences of five nodes `win` (pitch apart, Px raw) from the middle one, x less
/// the output's own step (the displacement's differences: small for any rotation, and
/// Lagrange weights reproduce the linear part exactly), when the cubic through them
/// passes the check: all usable, within [`SPREAD`] of the middle node, and
/// 3/64 · |Δ⁴| ≤ [`TOLERANCE`] for both coordinates, Δ⁴ = Σ (1, −4, 6, −4, 1) d (the
/// coefficients sum to zero and cancel the linear part).
fn cubic_differences(win: &[Node; 5], pitch: i32) -> Option<[[i32; 2]; 5]> {
    if !win.iter().all(|n| n.1) {
        return None;
    }
    let mid = win[2].0;
    // |v|, |mid| < 2²⁹ and |lin| ≤ 2·pitch < 2²⁸: every difference is below
    // 2³⁰ + 2²⁸ < 2³¹.
    let within = |v: i32| (v as u32).wrapping_add(SPREAD as u32) < 2 * SPREAD as u32;
    let mut d = [[0i32; 2]; 5];
    let mut lin = pitch.wrapping_mul(-2);
    for (da, node) in d.iter_mut().zip(win) {
        let vx = node.0[0] - mid[0] - lin;
        let vy = node.0[1] - mid[1];
        if !(within(vx) && within(vy)) {
            return None;
        }
        *da = [vx, vy];
        lin = lin.wrapping_add(pitch);
    }
    let d4 = |k: usize| d[0][k] - 4 * d[1][k] + 6 * d[2][k] - 4 * d[3][k] + d[4][k];
    // 3/64 · |Δ⁴| ≤ TOLERANCE (|Δ⁴| < 2²⁹ by SPREAD: 3 |Δ⁴| < 2³¹).
    let bound = 64 * TOLERANCE as u32;
    (3 * d4(0).unsigned_abs() <= bound && 3 * d4(1).unsigned_abs() <= bound).then_some(d)
}

/// Rows on the knots: a walker per walk ([`Walk`]) and one for single points.
struct OnKnots<'k, 'a, const K: usize> {
    knots: &'k Knots<'a, K>,
    walks: [RowWalker<'k, 'a, K>; LEVELS],
    points: RowWalker<'k, 'a, K>,
}

impl<'k, 'a, const K: usize> OnKnots<'k, 'a, K> {
    /// The walkers for rows whose point 0 is at `x0` (Px raw), `walks` of points `cell`
    /// apart, spanning to `end`.
    fn new(
        knots: &'k Knots<'a, K>,
        [x0, y0]: [i32; 2],
        walks: [Walk; LEVELS],
        cell: i32,
        end: [i32; 2],
    ) -> Result<Self, WarpError> {
        let walker = |w: Walk| {
            RowWalker::spanning(
                knots,
                [x0.saturating_add(w.first.saturating_mul(cell)), y0],
                cell.saturating_mul(w.pitch),
                end,
            )
        };
        let [a, b, c] = walks;
        Ok(Self {
            knots,
            walks: [walker(a)?, walker(b)?, walker(c)?],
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
    fn node(&mut self, walk: usize, k: u16, y: i32, hint: i32) -> Solved {
        match self.walks.get_mut(walk) {
            // Walk 0 visits every node of a row in order.
            Some(w) if walk == 0 => on_knots(w.point(k, y)),
            Some(w) => on_knots(w.point_near(k, y, hint)),
            None => Solved::default(),
        }
    }

    fn point(&mut self, i: u16, y: i32, hint: i32) -> Solved {
        let band = self.knots.band_of_row(hint);
        on_knots(self.points.solve_at(i, y, band))
    }
}

/// Rows by the exact iteration (lens cameras) in its secant form
/// ([`FrameWarp::solve_ray_secant`]), each node's starting from the hint with the slope
/// of the point solved before it; the first error is kept.
struct Exact<'w, 'a, O: ?Sized> {
    warp: &'w FrameWarp<'a, O>,
    /// x of point 0 and the cell (Px raw); the walks.
    x0: i32,
    cell: i32,
    walks: [Walk; LEVELS],
    /// c = g′ of the last point solved (Q16).
    slope: i32,
    error: Option<WarpError>,
}

impl<O: OrientationSource + ?Sized> Exact<'_, '_, O> {
    fn solve(&mut self, x: i32, y: i32, guess: i32) -> Solved {
        let ray = self.warp.output_ray(x, y);
        match self.warp.solve_ray_secant(ray, guess, self.slope) {
            Ok((p, c, _)) => {
                self.slope = c;
                Solved {
                    src: p.src,
                    converged: p.converged,
                    in_range: p.in_range,
                    effort: p.iterations,
                }
            }
            Err(e) => {
                self.error.get_or_insert(e);
                Solved::default()
            }
        }
    }
}

impl<O: OrientationSource + ?Sized> RowSolver for Exact<'_, '_, O> {
    fn node(&mut self, walk: usize, k: u16, y: i32, hint: i32) -> Solved {
        let w = self.walks.get(walk).copied().unwrap_or_default();
        let i = w.first.saturating_add(w.pitch.saturating_mul(k as i32));
        let x = self.x0.saturating_add(i.saturating_mul(self.cell));
        self.solve(x, y, hint)
    }

    fn point(&mut self, i: u16, y: i32, hint: i32) -> Solved {
        self.solve(self.x0 + i as i32 * self.cell, y, hint)
    }
}

/// The sparse mesh of one frame ([`MeshFit::Sparse`](super::MeshFit::Sparse)) on K
/// knots; with lens distortion the nodes (and the points of failed segments) are solved
/// by the exact iteration instead ([`FrameWarp::solve_ray_secant`]). `scratch` needs
/// 2·cols entries.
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
        let exact = |x0: i32, walks: [Walk; LEVELS]| Exact {
            warp,
            x0,
            cell,
            walks,
            slope: 0,
            error: None,
        };
        let (mut v, mut c) = (exact(0, vertex_walks(grid)), exact(cell / 2, CENTRE_WALKS));
        let stats = build(
            grid,
            warp.camera,
            out,
            stride,
            scratch,
            &mut v,
            (&mut c, CENTRE_LEVELS),
        )?;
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
    // A pitch of 2 f_x or more is beyond the walker (cells of f/8 and more, a grid of a
    // few vertices): the fast mesh then. The centre rows take as many refinement levels
    // as their walks' pitch allows (the coarsest, 32 cells, needs cells below f/16).
    let centres = (1..=CENTRE_LEVELS).rev().find_map(|levels| {
        let walks = centre_walks(levels);
        let c = OnKnots::new(knots, [half, half], walks, cell, end).ok()?;
        Some((c, levels))
    });
    match (
        OnKnots::new(knots, [0, 0], vertex_walks(grid), cell, end),
        centres,
    ) {
        (Ok(mut v), Some((mut c, levels))) => build(
            grid,
            knots.camera(),
            out,
            stride,
            scratch,
            &mut v,
            (&mut c, levels),
        ),
        _ => super::fast::build_on_knots(knots, grid, out, stride, scratch),
    }
}

/// The walks of the vertex rows of `grid` ([`Lattice::walks`]; any walk when the rows
/// are solved point by point).
fn vertex_walks(grid: MeshGrid) -> [Walk; LEVELS] {
    let cell = (grid.cell as i32) << PX_FRAC;
    Lattice::of(grid.cols as usize, cell).map_or(CENTRE_WALKS, |l| l.walks())
}

/// The centre rows' walks with `levels` refinement levels (1 ≤ levels ≤
/// [`CENTRE_LEVELS`]): 0 every (8·2^(levels − 1))th centre, j ≥ 1 the middles of the
/// level-(levels − j) segments (with three levels: centres 32k, 16 + 32k, 8 + 16k).
const fn centre_walks(levels: usize) -> [Walk; LEVELS] {
    let levels = if levels == 0 {
        1
    } else if levels > CENTRE_LEVELS {
        CENTRE_LEVELS
    } else {
        levels
    };
    let coarse = (CENTRE_STEP << (levels - 1)) as i32;
    let mut w = [Walk {
        first: 0,
        pitch: coarse,
    }; LEVELS];
    let mut j = 1;
    while j < LEVELS && j < levels {
        let pitch = coarse >> (j - 1);
        w[j] = Walk {
            first: pitch / 2,
            pitch,
        };
        j += 1;
    }
    w
}

/// Any walks, for rows solved point by point.
const CENTRE_WALKS: [Walk; LEVELS] = centre_walks(CENTRE_LEVELS);

/// The vertex rows, then the balancing with the centre rows (their solver and its
/// refinement levels, [`centre_walks`]).
fn build(
    grid: MeshGrid,
    camera: &Camera,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
    vertices: &mut impl RowSolver,
    (centres, centre_levels): (&mut impl RowSolver, usize),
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
        centre_errors(
            j as i32 * cell + half,
            top,
            bottom,
            row,
            centres,
            centre_levels,
        );
        Ok(())
    })?;
    Ok(stats)
}

/// The fine centre pitch: where a coarse segment ([`CENTRE_COARSE`]) fails its check,
/// its middle is solved and its two halves, [`CENTRE_STEP`] centres each, are checked the
/// same way; the centre *error* (exact − bilinear, the curvature of the mapping over a
/// cell) varies slowly along a row, more slowly than the source.
pub const CENTRE_STEP: usize = 8;

/// Centre refinement levels: level L's segments span [`CENTRE_STEP`]·2^L centres
/// (8, 16, 32); the top level's nodes ([`CENTRE_COARSE`]) are solved first.
pub const CENTRE_LEVELS: usize = 3;

/// Centre nodes every 32nd cell (and the last): the coarse segments.
pub const CENTRE_COARSE: usize = CENTRE_STEP << (CENTRE_LEVELS - 1);
// The linear fills of full segments shift by log2(2 · segment).
const _: () = assert!(CENTRE_STEP.is_power_of_two());

/// Fine steps (of [`CENTRE_STEP`] centres) whose acceptance by a coarser segment is
/// recorded: rows up to 1024 centres. Beyond, the finer levels check (and fill) again
/// what a coarser one accepted: more work, the same kind of result.
const CENTRE_MASK_BITS: usize = 128;

/// The largest second difference of the node errors around a segment (at its own
/// pitch, coarse or fine) for which the errors between are interpolated linearly (Px
/// raw, 2⁻⁸ px: the linear interpolation of a smooth error then errs by at most
/// |Δ²|/8 = 2⁻¹¹ px in a centre error, half of it in a vertex; a kink between the nodes
/// by at most |Δ²|).
pub const CENTRE_TOLERANCE: i32 = 1 << (PX_FRAC - 8);

/// Cell row errors: exact − bilinear (the mean of the corners `top`[i], [i + 1],
/// `bottom`[i], [i + 1]) at the centres of row y, into `row`. Solved at every
/// [`CENTRE_COARSE`]th centre and the last; level by level (32, 16 centres) a segment
/// that no coarser one accepted is linear between its nodes unless the second
/// difference of the node errors at either end exceeds [`CENTRE_TOLERANCE`] (or an
/// error exceeds ±2²⁴ Px raw, 256 px); then its middle is solved. At the fine pitch
/// [`CENTRE_STEP`] a segment failing the same check is solved centre by centre.
fn centre_errors(
    y: i32,
    top: &[Vertex],
    bottom: &[Vertex],
    row: &mut [[i32; 2]],
    solver: &mut impl RowSolver,
    levels: usize,
) {
    let n = row.len();
    let error = |i: usize, src: [i32; 2]| -> [i32; 2] {
        corner_mean(top, bottom, i).map_or([0; 2], |mean| cell_error(src, mean))
    };
    let Some(last) = n.checked_sub(1) else {
        return;
    };
    // The coarse nodes: every `coarse_pitch`th centre, then the last.
    let coarse_pitch = CENTRE_STEP << levels.clamp(1, CENTRE_LEVELS).saturating_sub(1);
    let mut hint = y;
    let mut c = 0u16;
    let mut i = 0usize;
    loop {
        let p = if i == last && !i.is_multiple_of(coarse_pitch) {
            solver.point(i as u16, y, hint)
        } else {
            let p = solver.node(0, c, y, hint);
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
        i = (i + coarse_pitch).min(last);
    }
    let node = |row: &[[i32; 2]], i: usize| row.get(i).copied().unwrap_or_default();
    let small = |e: [i32; 2]| e[0].abs() < 1 << 24 && e[1].abs() < 1 << 24;
    // The fine check: Δ² at node a (between a − 8 and a + 8), per coordinate: uniform
    // inside the row; at the ends and beside the last (shorter) segment it is not defined
    // and counts as large only through the neighbouring interior nodes.
    let curved = |row: &[[i32; 2]], a: usize| -> bool {
        let s = CENTRE_STEP;
        if a < s || a + s > last {
            return false;
        }
        let (l, m, r) = (node(row, a - s), node(row, a), node(row, a + s));
        // |e| ≤ 2²⁸: the second difference is below 2³⁰.
        (0..2).any(|k| (l[k] - 2 * m[k] + r[k]).abs() > CENTRE_TOLERANCE)
    };
    // As at the coarse levels, a segment neither of whose ends has a check (a row's last,
    // when no coarser segment took it in, and every one of a row under 17 centres) is not
    // linear: its centres are solved one by one. (Filled unchecked, the centre errors of short rows on wide
    // lenses put the sparse mesh up to 0.13 px further off the exact mapping than the
    // balanced one; core test `sparse_mesh_any_motion`.)
    let defined = |a: usize| a >= CENTRE_STEP && a + CENTRE_STEP <= last;
    let linear = |row: &[[i32; 2]], a: usize, b: usize| -> bool {
        (defined(a) || defined(b))
            && !curved(row, a)
            && !curved(row, b)
            && small(node(row, a))
            && small(node(row, b))
    };
    // The coarse check at node a of pitch s: Δ² of the errors at a − s, a and
    // r = min(a + s, last) (the row's last segment, L = r − a, may be shorter), scaled
    // to the pitch: 2s·((e_r − e_a)·s − (e_a − e_l)·L) / (L (s + L)), which is
    // e_r − 2e_a + e_l for L = s; compared without the division (|e| ≤ 2²⁸, s ≤ 32:
    // below 2³⁶ in i64). `None` at the row's ends.
    let coarse_curved = |row: &[[i32; 2]], a: usize, s: usize| -> Option<bool> {
        if a < s || a >= last {
            return None;
        }
        let r = (a + s).min(last);
        let (l, m, e) = (node(row, a - s), node(row, a), node(row, r));
        let tol = CENTRE_TOLERANCE;
        Some(if r - a == s {
            (l[0] - 2 * m[0] + e[0]).abs() > tol || (l[1] - 2 * m[1] + e[1]).abs() > tol
        } else {
            let (s, len) = (s as i64, (r - a) as i64);
            let d2 = |k: usize| {
                let (l, m, e) = (l[k] as i64, m[k] as i64, e[k] as i64);
                (2 * s * ((e - m) * s - (m - l) * len)).abs()
            };
            let bound = tol as i64 * len * (s + len);
            d2(0) > bound || d2(1) > bound
        })
    };
    // A coarse segment is linear when neither end's check fails and one of them at least
    // is defined (a row too short for any would otherwise pass unchecked: it is refined
    // and checked at the finer pitches).
    let coarse = |row: &[[i32; 2]], a: usize, b: usize, s: usize| match (
        coarse_curved(row, a, s),
        coarse_curved(row, b, s),
    ) {
        (Some(true), _) | (_, Some(true)) | (None, None) => false,
        _ => small(node(row, a)) && small(node(row, b)),
    };
    // The errors strictly between a and b: e_a + ⌊((e_b − e_a)·2t + len) / 2·len⌋, the
    // numerator one add per centre (|e_b − e_a| < 2²⁵, 2t < 2·len ≤ 64 and len ≤ 32:
    // below 2³¹), the division a shift for a full segment (a power of two).
    let fill = |row: &mut [[i32; 2]], a: usize, b: usize| {
        let (ea, eb) = (node(row, a), node(row, b));
        let len = (b - a) as i32;
        let d = [2 * (eb[0] - ea[0]), 2 * (eb[1] - ea[1])];
        let mut num = [len, len];
        let slots = row.get_mut(a + 1..b).unwrap_or_default();
        if (len as u32).is_power_of_two() {
            let sh = len.trailing_zeros() + 1;
            for slot in slots {
                num = [num[0] + d[0], num[1] + d[1]];
                *slot = [ea[0] + (num[0] >> sh), ea[1] + (num[1] >> sh)];
            }
        } else {
            for slot in slots {
                num = [num[0] + d[0], num[1] + d[1]];
                *slot = [
                    ea[0] + num[0].div_euclid(2 * len),
                    ea[1] + num[1].div_euclid(2 * len),
                ];
            }
        }
    };
    // Bit f: fine step f (centres 8f … 8f + 8) lies in a segment that a coarser level
    // accepted.
    let mut accepted = [0u32; CENTRE_MASK_BITS / 32];
    let is_accepted =
        |acc: &[u32], f: usize| acc.get(f / 32).is_some_and(|w| w >> (f % 32) & 1 != 0);
    // The coarse levels: each segment linear (its fine steps marked), or its middle
    // solved (every node of the next level is then known: solved, or on a linear
    // segment).
    for level in (1..levels.min(CENTRE_LEVELS)).rev() {
        let s = CENTRE_STEP << level;
        let mut a = 0usize;
        while a < last {
            let b = (a + s).min(last);
            if !is_accepted(&accepted, a / CENTRE_STEP) {
                if coarse(row, a, b, s) {
                    fill(row, a, b);
                    for f in a / CENTRE_STEP..b.div_ceil(CENTRE_STEP) {
                        if let Some(w) = accepted.get_mut(f / 32) {
                            *w |= 1 << (f % 32);
                        }
                    }
                } else if b - a > s / 2 {
                    // Its middle, on the level's walk of middles (consecutive ones
                    // advance the walk's forms by one add).
                    let m = a + s / 2;
                    let hint = top.get(m).map_or(y, |v| v.y);
                    let p = solver.node(levels - level, (a / s) as u16, y, hint);
                    if let Some(slot) = row.get_mut(m) {
                        *slot = error(m, p.src);
                    }
                }
            }
            a = b;
        }
    }
    // The fine pitch: linear, or solved centre by centre.
    let mut c = 0usize;
    while c < last {
        let d = (c + CENTRE_STEP).min(last);
        if !is_accepted(&accepted, c / CENTRE_STEP) {
            if linear(row, c, d) {
                fill(row, c, d);
            } else {
                for k in c + 1..d {
                    // The vertex above a centre is half a cell away: its source row
                    // starts the band search of a centre solved on its own.
                    let hint = top.get(k).map_or(y, |v| v.y);
                    let p = solver.point(k as u16, y, hint);
                    if let Some(slot) = row.get_mut(k) {
                        *slot = error(k, p.src);
                    }
                }
            }
        }
        c = d;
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
            (camera(1280, 720, 1000.0, [-0.1, 0.02]), 65_536 / 200),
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
            if cam.width() == 1280 && !cam.has_distortion() {
                assert!(s.iterations < grid.len() as u32 / 2, "{s:?} {}", grid.len());
            }
            // With a lens every node is an exact solve, in its secant form from the hint:
            // measured 3,922 lookups for the 3,726 vertices (7,735 by the plain
            // iteration). The exact vertices take 5,005 lookups without the lens and
            // 6,877 with it (17,010 and 16,673 by the plain iteration).
            if cam.width() == 1280 {
                assert!(e.iterations < 2 * grid.len() as u32, "{e:?}");
            }
            if cam.width() == 1280 && cam.has_distortion() {
                assert!(s.iterations < 5_000, "{s:?}");
            }
        }
    }

    /// A row solver over an analytic function of the point's x (Px raw), counting the
    /// points it is asked to solve one by one.
    struct Analytic<F> {
        f: F,
        cell: i32,
        walks: [Walk; LEVELS],
        solved: Vec<u16>,
        /// Nodes solved on the refinement walks: (walk, k).
        refined: Vec<(usize, u16)>,
    }

    impl<F: Fn(i64) -> [i32; 2]> RowSolver for Analytic<F> {
        fn node(&mut self, walk: usize, k: u16, _y: i32, _hint: i32) -> Solved {
            let w = self.walks[walk];
            if walk > 0 {
                self.refined.push((walk, k));
            }
            let x = (w.first as i64 + w.pitch as i64 * k as i64) * self.cell as i64;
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

    /// The row of n points of f, the points solved one by one and the refinement nodes.
    type Row = (Vec<Vertex>, Vec<u16>, Vec<(usize, u16)>);

    fn row_of<F: Fn(i64) -> [i32; 2]>(n: usize, f: F) -> Row {
        let cam = camera(1280, 720, 1000.0, [0.0; 2]);
        let cell = 16 << PX_FRAC;
        let mut solver = Analytic {
            f,
            cell,
            walks: Lattice::of(n, cell).map_or([Walk::default(); LEVELS], |l| l.walks()),
            solved: Vec::new(),
            refined: Vec::new(),
        };
        let mut row = vec![Vertex::default(); n];
        let mut stats = MeshStats::default();
        let mut out = VertexRow {
            row: &mut row,
            camera: &cam,
            stats: &mut stats,
        };
        sparse_row(n, 0, cell, &mut out, &mut solver);
        (row, solver.solved, solver.refined)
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
            let (row, solved, refined) = row_of(n, smooth);
            if n == 17 {
                // Five level-0 nodes: one window for the whole row, so every segment is
                // solved point by point, however smooth.
                assert_eq!(solved, [1, 2, 3, 5, 6, 7, 9, 10, 11, 13, 14, 15], "{n}");
                assert!(refined.is_empty(), "{n}: {refined:?}");
            } else {
                // A quadratic: every level-2 cubic is exact.
                assert!(
                    solved.is_empty() && refined.is_empty(),
                    "{n}: {solved:?} {refined:?}"
                );
            }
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
        let (row, solved, refined) = row_of(81, kinked);
        assert!(!solved.is_empty() && solved.len() < 40, "{solved:?}");
        // Every level-2 window (1024 of the row's 1280 px) sees the kink: their five
        // middles are solved; of the ten level-1 segments only those whose window
        // (512 px) reaches x = 500 px are refined: 5 + 5 of the 15 finer nodes.
        assert_eq!(
            refined.iter().filter(|r| r.0 == 1).count(),
            5,
            "{refined:?}"
        );
        assert_eq!(refined.len(), 10, "{refined:?}");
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
        let (_, solved, _) = row_of(12, smooth);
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
            let (row, solved, _) = row_of(81, f);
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
