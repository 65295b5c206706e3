//! The fast mesh: every vertex and every cell centre from the frame's [`Knots`],
//! forward-differenced along the rows of the grid.
//!
//! The exact mesh ([`super::mesh`]) solves each point's implicit row time by iteration,
//! each step an orientation lookup (a slerp), a rotation and a projection with two 64-bit
//! divisions: about 29 000 instructions per vertex on a Cortex-M4F. Here the K
//! orientation lookups are made once per frame (the knots), and a point costs six adds
//! (the band's linear forms, [`knots`](super::knots)), two reciprocals by a 32-bit
//! division and a Newton step ([`recip`](crate::math::recip)), and a few multiplies.
//! The source row's dependency on the ray (the rolling shutter) is the α of the band's
//! quadratic; a point whose source lies in another band moves the search there (a grid
//! row crosses a few bands), each row starting in the band where the row above began.
//!
//! The fit is [`MeshFit::Balanced`](super::MeshFit::Balanced)'s: each vertex moves by
//! half the mean bilinear error at the centres of its cells, the centres solved on the
//! knots as well (the same walk, half a cell further in x and y).
//!
//! Scope: pinhole cameras (k1 = k2 = 0). With a lens the row constraint is on the
//! distorted row, which this model does not hold; [`build_fast`] then falls back to the
//! exact balanced mesh (docs/warp-accuracy.md).

use crate::camera::{Camera, PX_FRAC};
use crate::math::q::sat32;

use super::knots::{narrow_ray, BandSearch, Forms, KnotPoint, Knots, Resolve};
use super::mesh::{balance, check_capacity, MeshGrid, MeshStats, Vertex, VertexStatus};
use super::{FrameWarp, OrientationSource, WarpError};

/// Walks the points (x₀ + i·cell, y) of one grid row after another on the knots.
pub(crate) struct RowWalker<'k, 'a, const K: usize> {
    knots: &'k Knots<'a, K>,
    camera: Camera,
    /// Output x of point 0 and the pitch, [`Px`](crate::camera::Px) raw.
    x0: i32,
    cell: i32,
    /// n_x's step per point, Q30.
    step: i32,
    /// The band where the previous row started.
    row_band: usize,
    /// The current band, row (y Px raw, n_y Q28; y only for [`Self::point_near`]), next
    /// point index and forms.
    band: usize,
    y: i32,
    ny: i32,
    next: u16,
    forms: Forms,
    /// The band whose increments `forms` holds (`usize::MAX`: none yet): fresh forms
    /// take only their values, and the increments are made when a point is advanced
    /// from (a single point or a band move's intermediate band needs none).
    inc_band: usize,
}

impl<'k, 'a, const K: usize> RowWalker<'k, 'a, K> {
    /// A walker over `grid`'s rows offset by (`x0`, `y0`) ([`Px`](crate::camera::Px)
    /// raw). [`WarpError::BadGrid`] when a point's normalised ray could leave the forms'
    /// range (|n| ≥ 8) or a cell is 2 f_x or wider.
    fn new(knots: &'k Knots<'a, K>, grid: MeshGrid, x0: i32, y0: i32) -> Result<Self, WarpError> {
        let cell = (grid.cell as i32) << PX_FRAC;
        let (x_last, y_last) = grid.position(grid.cols - 1, grid.rows - 1);
        // The grid is ≤ 16384 px, so the positions fit i32 in Px.
        let end = [
            x0 + ((x_last as i32) << PX_FRAC),
            y0 + ((y_last as i32) << PX_FRAC),
        ];
        Self::spanning(knots, [x0, y0], cell, end)
    }

    /// A walker over the points `start` + (i·`pitch`, y) ([`Px`](crate::camera::Px) raw)
    /// whose rows and columns lie between `start` and `end` (the corners bound every
    /// point's ray). [`WarpError::BadGrid`] when a ray could leave the forms' range
    /// (|n| ≥ 8) or the pitch is not in (0, 2 f_x).
    pub(crate) fn spanning(
        knots: &'k Knots<'a, K>,
        start: [i32; 2],
        pitch: i32,
        end: [i32; 2],
    ) -> Result<Self, WarpError> {
        let camera = *knots.camera();
        let [x0, y0] = start;
        let a = camera.ray(x0, y0);
        let b = camera.ray(end[0], end[1]);
        let step = camera.ray(x0.saturating_add(pitch), 0)[0] - camera.ray(x0, 0)[0];
        if [a[0], a[1], b[0], b[1]]
            .iter()
            .any(|n| narrow_ray(*n).is_none())
            || step <= 0
            || step >= 1 << 29
        {
            return Err(WarpError::BadGrid);
        }
        let band = knots.band_of_row(y0);
        Ok(Self {
            knots,
            camera,
            x0,
            cell: pitch,
            // Q28 → Q30: below 2^31.
            step: (step << 2) as i32,
            row_band: band,
            band,
            y: i32::MIN,
            ny: 0,
            next: u16::MAX,
            forms: Forms::default(),
            inc_band: usize::MAX,
        })
    }

    /// The forms of band k at point i of the current row. Not inlined: it runs at a row's
    /// start and on a band move only, and inlined its ray (loop-invariant in
    /// [`Self::point`]'s band search) was hoisted into every point.
    /// Written in place (a returned `Forms` is copied twice, 96 bytes each).
    #[inline(never)]
    fn forms_at(&mut self, k: usize, i: u16) {
        let nx = sat32(self.camera.ray(self.x0 + i as i32 * self.cell, 0)[0]);
        self.knots.values_into(&mut self.forms, k, nx, self.ny);
    }

    /// The next point along the row: the forms one step on, with the current band's
    /// increments (made now if the forms are fresh from another band).
    #[inline(always)]
    fn advance(&mut self) {
        if self.inc_band != self.band {
            self.knots
                .increments_into(&mut self.forms, self.band, self.step);
            self.inc_band = self.band;
        }
        self.forms.advance();
    }

    /// Point i of row y (Px raw). Consecutive calls along a row (i = 0, 1, …) advance
    /// the forms by one add each; any other call starts the forms afresh.
    pub(crate) fn point(&mut self, i: u16, y: i32) -> (KnotPoint, u32) {
        if i == 0 || i != self.next {
            if i == 0 {
                self.y = y;
                self.ny = sat32(self.camera.ray(0, y)[1]);
                self.band = self.row_band;
            }
            self.forms_at(self.band, i);
        } else {
            self.advance();
        }
        let found = self.search(i);
        if i == 0 {
            self.row_band = self.band;
        }
        found
    }

    /// Point i of row y (Px raw), advancing the forms by one add when the previous call
    /// was point i − 1 of the same row, else starting them afresh with the band search
    /// at the band of source row `hint` (Px raw): a walk that visits only some of a
    /// row's points (the sparse mesh's refinement nodes).
    pub(crate) fn point_near(&mut self, i: u16, y: i32, hint: i32) -> (KnotPoint, u32) {
        if i == self.next && y == self.y {
            self.advance();
        } else {
            self.y = y;
            self.ny = sat32(self.camera.ray(0, y)[1]);
            self.band = self.knots.band_of_row(hint);
            self.forms_at(self.band, i);
        }
        self.search(i)
    }

    /// Point i of row y (Px raw) on its own, its band search starting at `band`: fresh
    /// forms (a point between two solved ones, whose band is the left one's). The next
    /// [`Self::point`] call starts afresh too.
    pub(crate) fn solve_at(&mut self, i: u16, y: i32, band: usize) -> (KnotPoint, u32) {
        self.ny = sat32(self.camera.ray(0, y)[1]);
        self.band = band;
        self.forms_at(band, i);
        let found = self.search(i);
        self.next = u16::MAX;
        found
    }

    /// The band search from the current band and forms at point i.
    fn search(&mut self, i: u16) -> (KnotPoint, u32) {
        let mut search = BandSearch::default();
        let p = loop {
            match self
                .knots
                .resolve(self.band, &self.forms, search.settled::<K>())
            {
                Resolve::Solved(p) => break p,
                Resolve::Down => self.band = search.step(self.band, -1),
                Resolve::Up => self.band = search.step(self.band, 1),
            }
            self.forms_at(self.band, i);
        };
        self.next = i.wrapping_add(1);
        (p, search.moves)
    }
}

/// Builds the vertices on `grid` into `out` (rows `stride` apart) from `knots`,
/// unbalanced.
fn vertices_on_knots<const K: usize>(
    knots: &Knots<'_, K>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
) -> Result<MeshStats, WarpError> {
    check_capacity(grid, out.len(), stride)?;
    let cam = *knots.camera();
    let mut walk = RowWalker::new(knots, grid, 0, 0)?;
    let cell = (grid.cell as i32) << PX_FRAC;
    let mut stats = MeshStats::default();
    for j in 0..grid.rows {
        for i in 0..grid.cols {
            let (p, moves) = walk.point(i, j as i32 * cell);
            let status = VertexStatus::classify(&cam, p.src, p.converged, p.in_range);
            // "Iterations" here: band evaluations.
            stats.record(status, (moves + 1).min(u8::MAX as u32) as u8);
            if let Some(v) = out.get_mut(j as usize * stride + i as usize) {
                *v = Vertex {
                    x: p.src[0],
                    y: p.src[1],
                    status,
                };
            }
        }
    }
    Ok(stats)
}

/// The fast mesh of one frame ([`MeshFit::Fast`](super::MeshFit::Fast)) on K knots:
/// vertices and cell centres on the knots, balanced. `scratch` needs 2·cols entries. A
/// camera with lens distortion gets the exact balanced mesh (see the module docs).
pub fn build_fast<O: OrientationSource + ?Sized, const K: usize>(
    warp: &FrameWarp<'_, O>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    grid.check()?;
    if warp.camera.has_distortion() {
        return super::mesh::build_exact_balanced(warp, grid, out, stride, scratch);
    }
    build_on_knots(&Knots::<K>::new(warp)?, grid, out, stride, scratch)
}

/// [`build_fast`] on knots the caller already has (a frame's strips and mesh share
/// them); pinhole cameras (the lens is not looked at).
pub fn build_on_knots<const K: usize>(
    knots: &Knots<'_, K>,
    grid: MeshGrid,
    out: &mut [Vertex],
    stride: usize,
    scratch: &mut [[i32; 2]],
) -> Result<MeshStats, WarpError> {
    let stats = vertices_on_knots(knots, grid, out, stride)?;
    let half = ((grid.cell as i32) << PX_FRAC) / 2;
    let mut centres = RowWalker::new(knots, grid, half, half)?;
    balance(grid, out, stride, scratch, |i, _, _, y, _| {
        Ok(centres.point(i, y).0.src)
    })?;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::Quat;
    use crate::time::Instant;
    use crate::warp::test_support::{build_fit as build, spinning};
    use crate::warp::MeshFit;

    fn camera(distortion: [f64; 2]) -> Camera {
        let mut c = CameraConfig::pinhole(320, 240, 250.0, 250.0, 159.5, 119.5);
        c.readout_time = 0.02;
        c.distortion = distortion;
        Camera::new(&c).unwrap()
    }

    #[test]
    fn knots_sit_on_the_timeline_entries() {
        let cam = camera([0.0; 2]);
        let tl = spinning();
        let warp = FrameWarp::new(&cam, Instant::from_secs_f64(0.1), Quat::IDENTITY, &tl);
        let knots = Knots::<65>::new(&warp).unwrap();
        let (a, b) = cam.lookup_span(warp.t_frame);
        let inside = (0..100)
            .map(|k| Instant::from_secs_f64(0.09 + k as f64 * 0.0005))
            .filter(|t| *t > a && *t < b)
            .count();
        let k = knots.knots();
        assert_eq!(k.len(), inside + 2);
        assert_eq!((k[0].time, k[k.len() - 1].time), (a, b));
        for knot in &k[1..k.len() - 1] {
            // Each inner knot within 100 ns of an entry (a row of 240 is 83 µs).
            let off = (knot.time.nanos() - 90_000_000).rem_euclid(500_000);
            assert!(off.min(500_000 - off) < 100, "{knot:?}");
        }
    }

    #[test]
    fn fast_vertices_agree_with_the_exact_balanced_ones() {
        let cam = camera([0.0; 2]);
        let tl = spinning();
        let (fast, s) = build(&cam, &tl, MeshFit::Fast);
        let (exact, _) = build(&cam, &tl, MeshFit::Balanced);
        assert_eq!(s.not_converged, 0);
        let mut worst = 0i64;
        for (f, e) in fast.iter().zip(&exact) {
            if e.status == VertexStatus::Valid {
                assert_eq!(f.status, e.status);
                worst = worst.max((f.x as i64 - e.x as i64).abs());
                worst = worst.max((f.y as i64 - e.y as i64).abs());
            }
        }
        // 10 rad/s at f = 250 px: within 1/200 px (Px raw 2^16).
        assert!(worst < 65_536 / 200, "{worst}");
        // One band evaluation per vertex, and a few band moves per row.
        let grid = MeshGrid::covering(&cam, 16).unwrap();
        assert!(s.iterations < 2 * grid.len() as u32, "{s:?}");
    }

    #[test]
    fn a_lens_gets_the_exact_balanced_mesh() {
        let cam = camera([-0.1, 0.02]);
        let tl = spinning();
        assert_eq!(
            build(&cam, &tl, MeshFit::Fast).0,
            build(&cam, &tl, MeshFit::Balanced).0
        );
    }
}
