//! The output crop mapped into the input frame through the frame's per-row warp.
//!
//! The crop keeps the output inside the frame shrunk by the margin m on each side
//! (DESIGN.md): in pixel coordinates (centres at integers, the frame spans
//! [−0.5, W − 0.5]) the crop rectangle is
//!
//! ```text
//! x ∈ [−0.5 + m W, W − 0.5 − m W],   y ∈ [−0.5 + m H, H − 0.5 − m H]
//! ```
//!
//! Its boundary is sampled — both side edges at `rows` evenly spaced output rows (the
//! strip rows: every one, not only the first and last, because with a rolling shutter
//! each row has its own sensor orientation), the top and bottom edges at `columns`
//! evenly spaced points — and every sample is mapped to its source pixel by
//! [`FrameWarp::solve`]'s per-point row-time iteration, in its secant form as for the
//! mesh. A rotation, the rolling-shutter row map and a monotonic lens are continuous and
//! one-to-one, so the image of the rectangle is the region enclosed by the image of its
//! boundary: when every boundary sample is inside the (convex) frame, so is the crop, up
//! to the curvature of the mapped edges between samples.
//!
//! That curvature is bounded from the samples themselves. A lens's distortion bends the
//! image of a straight edge, and so does the rolling shutter's row map under a turn; on a
//! wide-angle lens the bulge between two samples of the top edge reaches pixels (1.3 px
//! measured at 96° across with k₁ = −0.23 and 9 columns, host test `crop_guarantee`),
//! far beyond the guard. Through three consecutive samples s_{j−1}, s_j, s_{j+1} of one
//! edge (source px, evenly spaced along the output edge) a parabola has the second
//! difference Δ²s_j = s_{j+1} − 2 s_j + s_{j−1}, and between two of its nodes it leaves
//! their chord by at most |Δ²s_j| / 8 (at the middle of the interval). So each sample's
//! signed distance beyond the guarded frame is raised, for the test, by
//! κ_j = max(|Δ²x_j|, |Δ²y_j|) / 8 of every triple it belongs to: the crop fits when
//! max(w_{j−1}, w_j, w_{j+1}) + κ_j ≤ 0 for every triple, as well as w ≤ 0 for every
//! sample. Exact for curves that are quadratic between samples; the guard keeps the
//! headroom for the rest. The top and bottom edges run from corner to corner (the side
//! edges' first and last samples) through their inner points. On a straight edge
//! κ ≈ 0 (rounding) and the test is the plain one.
//!
//! Sample order: the left edge top to bottom (rows), the right edge top to bottom, then
//! the inner points of the top edge and of the bottom edge, left to right. Along each
//! edge the row-time iteration starts from the previous sample's solution.

use crate::camera::{Camera, PX_FRAC};
use crate::math::q::{round_shift, sat32};
use crate::math::Q30;
use crate::warp::{FrameWarp, OrientationSource, SolvedPoint, WarpError};

use super::regions::{Excess, Regions};
use super::{unit_fraction, SmootherError, ONE};

/// The largest number of samples along one edge.
pub const MAX_SAMPLES: u16 = 257;
/// A starting row of [`Crop::evaluate_near`] that is not known (no earlier test).
pub const UNKNOWN: i32 = i32::MIN;
/// The largest crop margin per side, 0.45 in Q30 (rounded down).
pub const MAX_MARGIN: i32 = 483_183_820;

/// How the crop is tested.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CropParams {
    /// The margin per side, a fraction of the width and of the height, in (0, 0.45].
    pub margin: Q30,
    /// The inner region is the crop grown by this fraction of the margin, in [0, 1).
    pub padding: Q30,
    /// Test rows along the side edges (every strip row), 2..=[`MAX_SAMPLES`].
    pub rows: u16,
    /// Test points along the top and bottom edges, 2..=[`MAX_SAMPLES`].
    pub columns: u16,
    /// The guarantee keeps every sample this far inside the frame edge, px (I16F16 raw
    /// bits): the headroom for the curvature between samples and for a warp computed
    /// from orientations a few arcseconds away (the f64 reference).
    pub guard: i32,
}

impl CropParams {
    /// Defaults for margin `m` (Q30): padding 1/64 of the margin, 33 rows (32 strips),
    /// 9 columns, a guard of 1/4 px.
    pub const fn with_margin(margin: Q30) -> Self {
        Self {
            margin,
            padding: Q30::from_bits(1 << 24),
            rows: 33,
            columns: 9,
            guard: 1 << (PX_FRAC - 2),
        }
    }
}

impl Default for CropParams {
    /// A 10 % margin (0.1 in Q30) and [`CropParams::with_margin`]'s defaults.
    fn default() -> Self {
        Self::with_margin(Q30::from_bits(107_374_182))
    }
}

/// The result of testing one orientation's crop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CropEval {
    /// The largest protrusion ω into the outer band (Q30; 0 inside the inner region,
    /// 1 on the frame edge). Only meaningful for a full evaluation.
    pub protrusion: i32,
    /// The largest distance beyond the frame edge, px (I16F16 raw; 0 inside).
    pub overshoot: i32,
    /// Every sample is in range, converged and inside the frame shrunk by the guard.
    pub fits: bool,
    /// Samples evaluated.
    pub samples: u16,
    /// The first sample that did not fit and the source row it was solved at (Px raw),
    /// if any: the guarantee's search tests it first on the next orientation
    /// ([`Crop::sample_worst`]), where it most likely fails again.
    pub failed: Option<(u16, i32)>,
    /// The largest signed distance of a sample beyond the frame shrunk by the guard, Px
    /// raw (> 0 when the crop does not fit, ≤ 0 when it does; over the samples seen;
    /// [`i32::MAX`] when a sample is out of range or did not converge): how far the crop
    /// is from fitting, which the guarantee's search interpolates.
    pub worst: i32,
}

/// A checked crop for one camera: the rectangle, its samples and the regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Crop {
    /// Crop rectangle [x0, x1, y0, y1] in output pixels (Px raw).
    pub rect: [i32; 4],
    /// The frame, inner region and band.
    pub regions: Regions,
    rows: u16,
    columns: u16,
    params: CropParams,
}

impl Crop {
    /// Checks `p` for `camera`.
    pub fn new(camera: &Camera, p: &CropParams) -> Result<Self, SmootherError> {
        let m = p.margin.to_bits();
        if m <= 0 || m > MAX_MARGIN {
            return Err(SmootherError::MarginOutOfRange);
        }
        let rho = p.padding.to_bits();
        if !(0..ONE).contains(&rho) {
            return Err(SmootherError::PaddingOutOfRange);
        }
        if !(2..=MAX_SAMPLES).contains(&p.rows) || !(2..=MAX_SAMPLES).contains(&p.columns) {
            return Err(SmootherError::SampleCount);
        }
        unit_fraction(m)?;
        let (w, h) = (camera.width() as i64, camera.height() as i64);
        let half = 1i64 << (PX_FRAC - 1);
        // m · side in Px: m < 2^30, side << 16 < 2^29: the product < 2^59.
        let mw = round_shift(m as i64 * (w << PX_FRAC), 30);
        let mh = round_shift(m as i64 * (h << PX_FRAC), 30);
        let rect = [
            -half + mw,
            (w << PX_FRAC) - half - mw,
            -half + mh,
            (h << PX_FRAC) - half - mh,
        ]
        .map(|v| v as i32);
        Ok(Self {
            rect,
            regions: Regions::new(camera, m, rho, p.guard),
            rows: p.rows,
            columns: p.columns,
            params: *p,
        })
    }

    /// The parameters.
    pub const fn params(&self) -> &CropParams {
        &self.params
    }

    /// Number of boundary samples: 2 · rows + 2 · (columns − 2).
    pub const fn samples(&self) -> u16 {
        2 * self.rows + 2 * (self.columns - 2)
    }

    /// Output pixel of sample `i` (Px raw) and whether it starts a new edge.
    pub fn sample(&self, i: u16) -> Option<([i32; 2], bool)> {
        let [x0, x1, y0, y1] = self.rect.map(|v| v as i64);
        // a + ⌊(b − a) k / (n − 1)⌋ with 32-bit divisions only: b − a = q (n − 1) + r, so
        // the floor is q k + ⌊r k / (n − 1)⌋ (0 ≤ b − a < 2^31, r k < 2^16).
        let lerp = |a: i64, b: i64, k: u16, n: u16| {
            let (d, n1, k) = ((b - a).max(0) as u32, (n as u32).max(2) - 1, k as u32);
            let (q, r) = (d / n1, d % n1);
            (a + q as i64 * k as i64 + (r * k / n1) as i64) as i32
        };
        let (r, c) = (self.rows, self.columns);
        if i < r {
            Some(([x0 as i32, lerp(y0, y1, i, r)], i == 0))
        } else if i < 2 * r {
            let k = i - r;
            Some(([x1 as i32, lerp(y0, y1, k, r)], k == 0))
        } else if i < 2 * r + (c - 2) {
            let k = i - 2 * r + 1;
            Some(([lerp(x0, x1, k, c), y0 as i32], k == 1))
        } else if i < self.samples() {
            let k = i - 2 * r - (c - 2) + 1;
            Some(([lerp(x0, x1, k, c), y1 as i32], k == 1))
        } else {
            None
        }
    }

    /// Maps every sample through `warp` into `out` (source pixels, Px raw) and returns
    /// the evaluation; `out` may be shorter than [`Self::samples`] (the rest is not
    /// stored).
    pub fn map<O: OrientationSource + ?Sized>(
        &self,
        warp: &FrameWarp<'_, O>,
        out: &mut [[i32; 2]],
    ) -> Result<CropEval, WarpError> {
        self.run(warp, Stop::Never, &mut [], |i, p| {
            if let Some(o) = out.get_mut(i as usize) {
                *o = p;
            }
        })
    }

    /// Tests the crop of `warp`'s virtual orientation: every sample (`full`), or up to
    /// the first one that does not fit (`!full`: then `protrusion` covers only the
    /// samples seen).
    pub fn evaluate<O: OrientationSource + ?Sized>(
        &self,
        warp: &FrameWarp<'_, O>,
        full: bool,
    ) -> Result<CropEval, WarpError> {
        self.evaluate_near(warp, full, &mut [])
    }

    /// [`Self::evaluate`] of an orientation near one tested before: `rows` holds the
    /// source rows the samples were solved at then (sample i at `rows[i]`, for the
    /// samples it has room for; [`UNKNOWN`] where there was none) and receives this
    /// test's. Each sample's row-time
    /// iteration starts at its old row moved by the shift its predecessor on the edge
    /// just showed (the change of orientation moves neighbouring samples alike), which
    /// is much closer than the edge's extrapolation when the orientations are close (the
    /// guarantee's later halvings). The verdict is [`Self::evaluate`]'s: only the starting
    /// rows differ, and the iteration stops at the same tolerance.
    pub fn evaluate_near<O: OrientationSource + ?Sized>(
        &self,
        warp: &FrameWarp<'_, O>,
        full: bool,
        rows: &mut [i32],
    ) -> Result<CropEval, WarpError> {
        let stop = if full { Stop::Never } else { Stop::Misfit };
        self.run(warp, stop, rows, |_, _| {})
    }

    /// The crop's protrusion ω (Q30): the largest over every sample, as
    /// [`Self::evaluate`] with `full`, but the test stops at the first sample whose ω
    /// saturates (two band widths beyond the inner region: nothing can be larger).
    /// `rows` as in [`Self::evaluate_near`] (empty: no earlier test).
    pub fn protrusion_near<O: OrientationSource + ?Sized>(
        &self,
        warp: &FrameWarp<'_, O>,
        rows: &mut [i32],
    ) -> Result<i32, WarpError> {
        Ok(self.run(warp, Stop::Saturated, rows, |_, _| {})?.protrusion)
    }

    /// Sample `i` alone under `warp`, its row-time iteration started at source row
    /// `guess` (Px raw): its signed distance beyond the guarded frame
    /// ([`CropEval::worst`]: positive when it does not fit; [`i32::MAX`] for an index
    /// beyond [`Self::samples`], a ray out of range or an iteration that did not
    /// converge). A quick rejection before a whole [`Self::evaluate`]: a positive
    /// distance means the crop does not fit (up to the rounding of the different starting
    /// row), while ≤ 0 proves nothing — only a whole evaluation ever accepts an
    /// orientation, so the guarantee is exactly that of [`Self::evaluate`].
    pub fn sample_worst<O: OrientationSource + ?Sized>(
        &self,
        warp: &FrameWarp<'_, O>,
        i: u16,
        guess: i32,
    ) -> Result<i32, WarpError> {
        let Some(([x, y], _)) = self.sample(i) else {
            return Ok(i32::MAX);
        };
        let (s, _, _) = warp.solve_ray_secant(warp.output_ray(x, y), guess, 0)?;
        Ok(distance(&s, &self.regions.excess(s.src)))
    }

    /// The boundary walk. Starting rows: along an edge, the linear extrapolation of the
    /// last two samples' source rows (the samples are evenly spaced, so 2 s₁ − s₀), or
    /// the last one moved by the output step when only one is known; with `rows`, the
    /// sample's row of the last test moved by the shift of its predecessor (see
    /// [`Self::evaluate_near`]). The secant slope carries along the edge
    /// ([`FrameWarp::solve_ray_secant`]). ω is taken from the largest distance beyond
    /// the inner region per axis ([`Regions::excess`]), one division per axis.
    fn run<O: OrientationSource + ?Sized>(
        &self,
        warp: &FrameWarp<'_, O>,
        stop: Stop,
        rows: &mut [i32],
        mut each: impl FnMut(u16, [i32; 2]),
    ) -> Result<CropEval, WarpError> {
        let mut e = CropEval {
            fits: true,
            worst: i32::MIN,
            ..CropEval::default()
        };
        let mut beyond = [0i64; 2];
        // (output y, source y, the previous source y on this edge) of the last sample,
        // its shift from the last test, and the secant slope.
        let mut prev: Option<(i32, i32, Option<i32>)> = None;
        // The shifts of the last two samples on this edge from the last test.
        let mut shift: (Option<i64>, Option<i64>) = (None, None);
        let mut slope = 0i32;
        let mut curvature = Curvature::new(self.rows, self.columns);
        for i in 0..self.samples() {
            let Some(([x, y], new_edge)) = self.sample(i) else {
                break;
            };
            if new_edge {
                prev = None;
                shift = (None, None);
            }
            let old = rows.get(i as usize).copied().filter(|&r| r != UNKNOWN);
            let guess = match (old, shift, prev) {
                (Some(r), (Some(d1), Some(d0)), _) => sat32(r as i64 + 2 * d1 - d0),
                (Some(r), (Some(d), None), _) => sat32(r as i64 + d),
                (_, _, Some((_, s1, Some(s0)))) => sat32(2 * s1 as i64 - s0 as i64),
                (_, _, Some((py, s1, None))) => sat32(s1 as i64 + y as i64 - py as i64),
                (Some(r), (None, _), None) => r,
                (None, _, None) => y,
            };
            let (s, c, _) = warp.solve_ray_secant(warp.output_ray(x, y), guess, slope)?;
            slope = c;
            let sy = s.src[1];
            shift = match old {
                Some(r) => (Some(sy as i64 - r as i64), shift.0),
                None => (None, None),
            };
            if let Some(r) = rows.get_mut(i as usize) {
                *r = sy;
            }
            prev = Some((y, sy, prev.map(|p| p.1)));
            each(i, s.src);
            let j = self.regions.excess(s.src);
            e.samples += 1;
            for (b, &v) in beyond.iter_mut().zip(&j.beyond) {
                *b = (*b).max(v);
            }
            e.overshoot = e.overshoot.max(j.overshoot);
            // Positive exactly when the sample is out of range, did not converge or lies
            // outside the guarded frame.
            let w = curvature.bound(i, new_edge, [s.src[0], s.src[1], distance(&s, &j)]);
            e.worst = e.worst.max(w);
            if w > 0 {
                e.fits = false;
                if e.failed.is_none() {
                    e.failed = Some((i, sy));
                }
                if stop == Stop::Misfit {
                    break;
                }
            }
            if stop == Stop::Saturated
                && (self.regions.saturates(beyond[0], 0) || self.regions.saturates(beyond[1], 1))
            {
                break;
            }
        }
        e.protrusion = self
            .regions
            .protrusion_of(beyond[0], 0)
            .max(self.regions.protrusion_of(beyond[1], 1));
        Ok(e)
    }
}

/// The curvature bound along the boundary walk (module docs): one per walk, fed every
/// sample in order. Not generic, so the walk's instances share it. A sample is
/// [x, y, w]: its source pixel (Px raw) and its signed distance beyond the guarded frame.
#[derive(Debug, Clone, Copy, Default)]
struct Curvature {
    rows: u16,
    columns: u16,
    /// The edge's last two samples, oldest first, and how many the edge has had.
    window: [[i32; 3]; 2],
    seen: u16,
    /// The side edges' ends, which close the top and bottom edges: top left, bottom
    /// left, top right, bottom right.
    corners: [[i32; 3]; 4],
}

impl Curvature {
    fn new(rows: u16, columns: u16) -> Self {
        Self {
            rows,
            columns,
            ..Self::default()
        }
    }

    /// Sample `i` (starting an edge: `new_edge`): the largest of its own distance and
    /// the bounds of the triples it completes — its own and, after the last inner point
    /// of the top or bottom edge, the one the edge's right corner completes.
    fn bound(&mut self, i: u16, new_edge: bool, sample: [i32; 3]) -> i32 {
        let (r, inner) = (self.rows, self.columns - 2);
        if new_edge {
            self.seen = 0;
            // The top and bottom edges start at their left corner.
            if i == 2 * r {
                self.push(self.corners[0]);
            } else if i == 2 * r + inner {
                self.push(self.corners[1]);
            }
        }
        let corner = match i {
            0 => 0,
            _ if i == r - 1 => 1,
            _ if i == r => 2,
            _ if i == 2 * r - 1 => 3,
            _ => 4,
        };
        if let Some(c) = self.corners.get_mut(corner) {
            *c = sample;
        }
        let mut w = sample[2].max(self.push(sample));
        if inner > 0 && i == 2 * r + inner - 1 {
            w = w.max(self.push(self.corners[2]));
        } else if inner > 0 && i == 2 * r + 2 * inner - 1 {
            w = w.max(self.push(self.corners[3]));
        }
        w
    }

    /// Takes the edge's next sample; with two before it, returns the bound of the triple
    /// they make, max(w_{j−1}, w_j, w_{j+1}) + ⌈max(|Δ²x_j|, |Δ²y_j|) / 8⌉ (Px raw;
    /// [`i32::MAX`] stays [`i32::MAX`]), else [`i32::MIN`].
    fn push(&mut self, s: [i32; 3]) -> i32 {
        let [a, b] = self.window;
        let bound = if self.seen >= 2 {
            // |Δ²| < 2^34: no overflow in i64.
            let d2 = |k: usize| (s[k] as i64 - 2 * b[k] as i64 + a[k] as i64).abs();
            let kappa = (d2(0).max(d2(1)) + 7) >> 3;
            sat32(a[2].max(b[2]).max(s[2]) as i64 + kappa)
        } else {
            i32::MIN
        };
        self.window = [b, s];
        self.seen = self.seen.saturating_add(1);
        bound
    }
}

/// A solved sample's signed distance beyond the guarded frame ([`CropEval::worst`]):
/// [`i32::MAX`] when its ray is out of range or its iteration did not converge.
fn distance(s: &SolvedPoint, e: &Excess) -> i32 {
    if s.in_range && s.converged {
        sat32(e.worst)
    } else {
        i32::MAX
    }
}

/// When the boundary walk may stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    /// Every sample.
    Never,
    /// At the first sample that does not fit.
    Misfit,
    /// At the first sample whose ω saturates.
    Saturated,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::{Quat, Vec3};
    use crate::time::Instant;
    use crate::timeline::TimelineError;
    use crate::warp::FnSource;

    fn camera() -> Camera {
        let mut c = CameraConfig::pinhole(1280, 720, 900.0, 900.0, 639.5, 359.5);
        c.readout_time = 0.02;
        Camera::new(&c).unwrap()
    }

    #[test]
    fn bad_parameters_are_errors() {
        let cam = camera();
        let ok = CropParams::default();
        assert!(Crop::new(&cam, &ok).is_ok());
        let with = |f: fn(&mut CropParams)| {
            let mut p = ok;
            f(&mut p);
            Crop::new(&cam, &p).err()
        };
        assert_eq!(
            with(|p| p.margin = Q30::ZERO),
            Some(SmootherError::MarginOutOfRange)
        );
        assert_eq!(
            with(|p| p.margin = Q30::from_num(0.46)),
            Some(SmootherError::MarginOutOfRange)
        );
        assert_eq!(
            with(|p| p.margin = Q30::from_num(-0.1)),
            Some(SmootherError::MarginOutOfRange)
        );
        assert!(with(|p| p.margin = Q30::from_bits(MAX_MARGIN)).is_none());
        assert_eq!(
            with(|p| p.padding = Q30::ONE),
            Some(SmootherError::PaddingOutOfRange)
        );
        assert_eq!(with(|p| p.rows = 1), Some(SmootherError::SampleCount));
        assert_eq!(with(|p| p.columns = 300), Some(SmootherError::SampleCount));
    }

    /// The curvature bound on a walk of 3 rows and 4 columns (samples: left edge 0–2,
    /// right edge 3–5, top inner 6–7, bottom inner 8–9). Straight edges keep each sample's
    /// own distance; the top edge, bulging 16 raw units above its corners' chord through
    /// its two inner points (Δ²y = 16 at both, κ = 2), fails by 1 at its last inner
    /// point, whose own distance is −1, and after it closes on the top-right corner.
    #[test]
    fn the_curvature_bound_closes_the_top_edge_on_its_corners() {
        let mut c = Curvature::new(3, 4);
        let w = -100;
        let walk: [([i32; 2], i32, bool); 10] = [
            ([0, 0], w, true),
            ([0, 50], w, false),
            ([0, 100], w, false),
            ([30, 0], w, true),
            ([30, 50], w, false),
            ([30, 100], w, false),
            ([10, -16], w, true),
            ([20, -16], -1, false),
            ([10, 100], w, true),
            ([20, 100], w, false),
        ];
        let got: std::vec::Vec<i32> = walk
            .iter()
            .enumerate()
            .map(|(i, &([x, y], d, edge))| c.bound(i as u16, edge, [x, y, d]))
            .collect();
        // Sample 6 has only the top-left corner before it; 7 completes (top left, 6, 7)
        // and, closing the edge, (6, 7, top right): max(−100, −100, −1) + 2 = 1. The side
        // and bottom edges are straight: their triples add κ = 0.
        assert_eq!(got, [w, w, w, w, w, w, w, 1, w, w]);
    }

    #[test]
    fn samples_cover_every_row_of_both_edges() {
        let crop = Crop::new(&camera(), &CropParams::default()).unwrap();
        assert_eq!(crop.samples(), 2 * 33 + 2 * 7);
        let px = |v: f64| (v * 65536.0).round() as i32;
        // 10 %: x in [127.5, 1151.5], y in [71.5, 647.5].
        assert_eq!(crop.rect, [px(127.5), px(1151.5), px(71.5), px(647.5)]);
        assert_eq!(crop.sample(0), Some(([px(127.5), px(71.5)], true)));
        assert_eq!(crop.sample(32), Some(([px(127.5), px(647.5)], false)));
        assert_eq!(crop.sample(33), Some(([px(1151.5), px(71.5)], true)));
        assert_eq!(crop.sample(34).unwrap().0[1], px(71.5 + 18.0));
        assert_eq!(crop.sample(66), Some(([px(127.5 + 128.0), px(71.5)], true)));
        assert_eq!(
            crop.sample(79),
            Some(([px(1151.5 - 128.0), px(647.5)], false))
        );
        assert_eq!(crop.sample(80), None);
    }

    /// A constant pitch rate: the crop, mapped through the rolling shutter, is stretched
    /// or compressed vertically; a virtual orientation off by a few degrees of yaw moves
    /// it sideways. The test sees both, at every strip row.
    #[test]
    fn rolling_shutter_and_offsets_are_seen_at_every_row() {
        let cam = camera();
        let crop = Crop::new(&cam, &CropParams::default()).unwrap();
        let pitch = |rate: f64| {
            FnSource(move |t: Instant| -> Result<Quat, TimelineError> {
                // Angle zero at t = 1 s (the half angle must stay inside Q30's ±2).
                Ok(Quat::exp(Vec3::<Q30>::from_f64([
                    0.5 * rate * (t.as_secs_f64() - 1.0),
                    0.0,
                    0.0,
                ])))
            })
        };
        let t0 = Instant::from_secs_f64(1.0);
        // At rest, virtual = physical: the crop maps onto itself, ω = 0.
        let src = pitch(0.0);
        let v = Quat::IDENTITY;
        let warp = FrameWarp::new(&cam, t0, v, &src);
        let e = crop.evaluate(&warp, true).unwrap();
        assert!(e.fits && e.protrusion == 0 && e.overshoot == 0, "{e:?}");
        // Yaw by 5°: the right edge (x_n = 0.569) moves by 900 (tan(0.517 + 0.087) − 0.569)
        // = 111 px, beyond the 16 px of padding into the 112-px band (ω ≈ 0.85), still
        // inside the frame.
        let yaw = Quat::exp(Vec3::<Q30>::from_f64([0.0, 0.5 * 5f64.to_radians(), 0.0]));
        let warp = FrameWarp::new(&cam, t0, v.mul(yaw), &src);
        let e = crop.evaluate(&warp, true).unwrap();
        assert!(e.fits, "{e:?}");
        let w = e.protrusion as f64 / (1u64 << 30) as f64;
        assert!(w > 0.75 && w < 0.9, "{w}");
        // 10° of yaw leaves the frame by ~100 px.
        let yaw = Quat::exp(Vec3::<Q30>::from_f64([0.0, 0.5 * 10f64.to_radians(), 0.0]));
        let warp = FrameWarp::new(&cam, t0, v.mul(yaw), &src);
        let e = crop.evaluate(&warp, true).unwrap();
        assert!(!e.fits && e.overshoot > 80 << 16, "{e:?}");
        // Pitching up at 10 rad/s (the image moves down, with the readout):
        // 576 crop rows need 576 / (1 − 0.25) = 768 source rows: infeasible at any
        // orientation. The virtual orientation is the physical one at the middle row.
        let src = pitch(10.0);
        let t_mid = cam.row_time(t0, 359 << 16);
        let v = src.orientation_at(t_mid).unwrap();
        let warp = FrameWarp::new(&cam, t0, v, &src);
        let mut out = [[0i32; 2]; 80];
        let e = crop.map(&warp, &mut out).unwrap();
        let rows = |i: usize| out[i][1] as f64 / 65536.0;
        let span = rows(32) - rows(0);
        assert!(!e.fits, "{e:?}");
        assert!((span - 576.0).abs() > 100.0, "span {span}");
        // ... and every intermediate row lies between its neighbours (monotone).
        for i in 1..33 {
            assert!((rows(i) - rows(i - 1)) * span.signum() > 0.0);
        }
        // Pitching the other way compresses the crop: it fits.
        let src = pitch(-10.0);
        let v = src.orientation_at(t_mid).unwrap();
        let warp = FrameWarp::new(&cam, t0, v, &src);
        let e = crop.evaluate(&warp, true).unwrap();
        assert!(e.fits, "{e:?}");
    }
}
