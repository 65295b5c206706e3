//! Orientation knots in source time: the fast warp's model of the readout.
//!
//! K knots at source rows Y_k spread evenly over the rows a frame looks up (rows −M …
//! H − 1 + M, [`Camera::lookup_span`]), each with its capture instant t_k = row_time(Y_k),
//! the sensor rotation R_k = R_wc(t_k)ᵀ R_v (from the output view to the sensor at t_k)
//! and its normalised row η_k = (Y_k − c_y)/f_y. They are looked up once per frame.
//!
//! Between knots k and k + 1 (band k) the sensor ray of the normalised output ray
//! n = K⁻¹ x_out is interpolated linearly in the band's time fraction α ∈ [0, 1]:
//!
//! ```text
//! d(α) = R_k n + α (R_{k+1} − R_k) n
//! ```
//!
//! The timeline itself is a slerp in time; the chord differs from the arc in length (the
//! projection removes it) and in direction only by O(θ³) for the band's angle θ (7 mrad
//! per band at 10 rad/s with 32 bands of a 23.6 ms span). The rolling-shutter constraint
//! — the source row is the row read at the ray's instant, Y(α) = Y_k + α ΔY_k, i.e.
//! d_y/d_z = η_k + α Δη_k — is a quadratic in α whose coefficients are linear in n:
//!
//! ```text
//! A = α B + α² C
//! A = d_y,k − η_k d_z,k,   B = Δη d_z,k + η_k Δd_z − Δd_y,   C = Δη Δd_z
//! ```
//!
//! C/B ≈ Δd_z/d_z is a few 10⁻³, so α = A/(B + αC) = α₀ (1 − u + u²) with α₀ = A/B and
//! u = α₀ C/B, one reciprocal of B ([`recip`]) for both; the neglected u³ is below 10⁻⁷.
//! α₀ outside [0, 1) means the source lies in a neighbouring band. The source pixel is
//! then x = f_x d_x(α)/d_z(α) + c_x and y = Y(α) (pinhole: no lens).
//!
//! Along a mesh row n_y is fixed and n_x grows by cell/f_x per vertex, so every linear
//! form of n — A, B, d_x,k, Δd_x, d_z,k, Δd_z — is forward-differenced: one add each.
//!
//! | quantity | format | range | resolution |
//! |---|---|---|---|
//! | n_x, n_y | Q28 in i32 | \|·\| < 8 (checked per grid) | 3.7·10⁻⁹ |
//! | form coefficients (rows of R_k, η R_k, …) | Q29 in i32 | \|·\| < 4 | 1.9·10⁻⁹ |
//! | forms (accumulators) | Q57 in i64 | \|·\| < 46 (\|coef\| · \|n\| ≤ 4 · 11.4) | 6.9·10⁻¹⁸ |
//! | forms (per-vertex arithmetic: the high word) | Q25 in i32 | \|·\| < 64 | 3·10⁻⁸ (3·10⁻⁵ px at f = 1000 px) |
//! | cell / f_x (the step of n_x) | Q30 in i32 | < 2 (checked) | 9.3·10⁻¹⁰ |
//! | η_k | Q28 in i32 | \|·\| < 8 | 3.7·10⁻⁹ |
//! | α | Q30 in i32 | [0, 1] | 9.3·10⁻¹⁰ |
//! | α₀ = A/B, d_z/B (in `Knots::resolve`) | Q29 in i32 | \|·\| < 4 (saturated beyond) | 1.9·10⁻⁹ |
//! | C/B | Q27 in i32 | clamped to \|·\| ≤ 1/2 (a few 10⁻³ in a band) | 7.5·10⁻⁹ |
//! | u = α₀ C/B, w = 1 − u + u² | Q30 in i32 | u clamped to \|u\| ≤ 1/2, w ∈ [3/4, 7/4] | 9.3·10⁻¹⁰ |

use crate::camera::{Camera, PX_FRAC, ROW_TIME_MARGIN};
use crate::math::q::{round_shift, sat32, shr_round};
use crate::math::recip::recip;
use crate::math::wide::mul_i32;
use crate::math::{Quat, Q30};
use crate::time::{Duration, Instant};

use super::{FrameWarp, OrientationSource, WarpError};

/// Knots of the default fast warp: 32 bands (error budget in docs/warp-accuracy.md).
pub const DEFAULT_KNOTS: usize = 65;

/// Indices of the six linear forms of a band.
const A: usize = 0;
const B: usize = 1;
const X0: usize = 2;
const DX: usize = 3;
const Z0: usize = 4;
const DZ: usize = 5;

/// Below this d_z (Q25: 1/8) the ray is treated as out of the model's range and d_z is
/// clamped, so the coordinate stays finite (a ray 1/8 in front of a unit normal ray is
/// more than 83° off axis: far outside any frame the camera accepts).
const Z_MIN: i32 = 1 << 22;

/// One knot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Knot {
    /// Source row Y_k, [`Px`](crate::camera::Px) raw.
    pub row: i32,
    /// Its capture instant.
    pub time: Instant,
    /// η_k = (Y_k − c_y)/f_y, Q28.
    pub eta: i32,
    /// R_k = R_wc(t_k)ᵀ R_v as the quaternion q(t_k)* ⊗ q_v. Its matrix enters only the
    /// bands' form coefficients, made once in [`Knots::new`] and kept there.
    pub q: Quat,
}

/// The six linear forms of one band at one output ray and their increments per mesh
/// step (Q57).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Forms {
    f: [i64; 6],
    inc: [i64; 6],
}

impl Forms {
    /// The next vertex along the row: one add per form. The forms stay below 2⁶² for
    /// every vertex of a checked grid; the add saturates rather than wrap beyond it.
    #[inline(always)]
    pub(crate) fn advance(&mut self) {
        // |F| ≤ Σ_c |a_c| |n_c| < 3 · 4 · 8 · 2^57 < 2^62.6 at every point between the
        // grid's checked corners (|n| < 8, |a_c| < 4), and the increments' rounding adds
        // at most one unit per step: the adds cannot overflow, so they need no check.
        for (f, d) in self.f.iter_mut().zip(self.inc) {
            *f = f.wrapping_add(d);
        }
    }
}

/// A point solved on the knots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct KnotPoint {
    /// Source pixel [x, y], [`Px`](crate::camera::Px) raw.
    pub src: [i32; 2],
    /// The band (knots k, k + 1).
    pub band: usize,
    /// Time fraction in the band, Q30.
    pub alpha: i32,
    /// The ray is in front of the camera (d_z ≥ 1/8).
    pub in_range: bool,
    /// The constraint has a solution in the band (B > 0: the image moves more slowly
    /// than the readout) or the source lies beyond the first or last knot, where the
    /// row time is clamped as in [`Camera::row_time`].
    pub converged: bool,
}

/// What [`Knots::resolve`] found.
pub(crate) enum Resolve {
    /// The source lies in band k − 1.
    Down,
    /// The source lies in band k + 1.
    Up,
    /// Solved in this band.
    Solved(KnotPoint),
}

/// Up to K knots over a frame's readout (K ≥ 2).
#[derive(Debug, Clone)]
pub struct Knots<'a, const K: usize> {
    camera: &'a Camera,
    knots: [Knot; K],
    /// Knots in use (2 ≤ len ≤ K).
    len: usize,
    /// Each band's form coefficients ([`coefficients`], Q29), computed once per frame: a
    /// grid row's start and every band move of a point's search take them.
    coef: [[[i32; 3]; 6]; K],
}

impl<'a, const K: usize> Knots<'a, K> {
    /// Looks up the knots of a frame: at the first and last row of the lookup span and
    /// at every breakpoint of the source in between (a timeline's entries: between them
    /// its slerp turns at a constant rate, which the chord follows to O(θ³)) when they
    /// fit in K; else K knots spread evenly. [`WarpError::StripCount`] when K < 2 or the
    /// span is shorter than K − 1 rows.
    pub fn new<O: OrientationSource + ?Sized>(warp: &FrameWarp<'a, O>) -> Result<Self, WarpError> {
        let cam = warp.camera;
        let m = ROW_TIME_MARGIN as i64;
        let first = -m << PX_FRAC;
        let span = (cam.height() as i64 - 1 + 2 * m) << PX_FRAC;
        let last = first + span;
        let bands = K as i64 - 1;
        if K < 2 || span < bands << PX_FRAC {
            return Err(WarpError::StripCount);
        }
        let mut rows = [0i32; K];
        let len = match breakpoint_rows(warp, first as i32, last as i32, &mut rows) {
            Some(n) => n,
            None => {
                for (k, row) in rows.iter_mut().enumerate() {
                    // Rows below 2^14 px: the sum fits i32.
                    *row = (first + (k as i64 * span + bands / 2) / bands) as i32;
                }
                K
            }
        };
        let mut knots = [Knot::default(); K];
        for (knot, &row) in knots.iter_mut().zip(&rows).take(len) {
            let time = cam.row_time(warp.t_frame, row);
            let q = warp.relative_rotation(time)?;
            // (Y − c_y)/f_y in Q28, as the camera's own output rays; |η| < 8 for rows of
            // a checked camera and its margin (70.5° ↔ 2.83), so the narrowing is exact.
            let eta = sat32(cam.ray(0, row)[1]);
            *knot = Knot { row, time, eta, q };
        }
        // Band k's coefficients from the matrices R_k and R_{k+1}, each made once.
        let mut coef = [[[0; 3]; 6]; K];
        let mut lo = knots.first().copied().unwrap_or_default();
        let mut r_lo = lo.q.to_mat3().to_bits();
        for (hi, slot) in knots
            .iter()
            .skip(1)
            .zip(&mut coef)
            .take(len.saturating_sub(1))
        {
            let r_hi = hi.q.to_mat3().to_bits();
            *slot = coefficients(&lo, hi, r_lo, r_hi);
            (lo, r_lo) = (*hi, r_hi);
        }
        Ok(Self {
            camera: cam,
            knots,
            len,
            coef,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &'a Camera {
        self.camera
    }

    /// The knots in use, first row first.
    pub fn knots(&self) -> &[Knot] {
        self.knots.get(..self.len).unwrap_or(&[])
    }

    /// The band whose knot rows hold row `y` (Px raw), clamped to the bands: the start
    /// of a search (sources lie near their output row).
    pub fn band_of_row(&self, y: i32) -> usize {
        // The last knot whose row is at most y (binary search over increasing rows).
        let k = self.knots().partition_point(|k| k.row <= y);
        k.saturating_sub(1).min(self.len.saturating_sub(2))
    }

    /// The band's forms at normalised ray (n_x, n_y) (Q28), with increments for a step of
    /// n_x by `step` (Q30).
    ///
    /// k is a band (k ≤ len − 2) for every caller: the searches start at
    /// [`Self::band_of_row`] and move within the bands; a k beyond takes the last band's
    /// coefficients.
    pub(crate) fn forms(&self, k: usize, nx: i32, ny: i32, step: i32) -> Forms {
        let mut f = Forms::default();
        self.values_into(&mut f, k, nx, ny);
        self.increments_into(&mut f, k, step);
        f
    }

    /// The coefficients of band k (a k beyond the bands: the last band's).
    #[inline(always)]
    fn coef_of(&self, k: usize) -> Option<&[[i32; 3]; 6]> {
        self.coef.get(k.min(self.len.saturating_sub(2)))
    }

    /// The forms' values of [`Self::forms`] alone (its increments left as they are:
    /// a point that is not advanced from needs none).
    pub(crate) fn values_into(&self, out: &mut Forms, k: usize, nx: i32, ny: i32) {
        if let Some(c) = self.coef_of(k) {
            let one = 1i64 << 28;
            // Q29 · Q28 = Q57; each product ≤ 2^62 and the constant term ≤ 2^59, so
            // a_x n_x + a_z (below 2^62 + 2^59) needs no check; the sum is a·n ≤ |a||n| <
            // 2^62 for a checked grid, and the one saturating add clamps anything beyond.
            out.f = c
                .map(|a| (mul_i32(a[0], nx) + a[2] as i64 * one).saturating_add(mul_i32(a[1], ny)));
        }
    }

    /// The forms' increments of [`Self::forms`] alone: band k's for a step of n_x by
    /// `step` (Q30).
    pub(crate) fn increments_into(&self, out: &mut Forms, k: usize, step: i32) {
        if let Some(c) = self.coef_of(k) {
            // Q29 · Q30 = Q59 → Q57 (below 2^61: the rounding add needs no check).
            out.inc = c.map(|a| shr_round(mul_i32(a[0], step), 2));
        }
    }

    /// Solves the constraint in band k from its forms, or says which neighbour holds the
    /// source. `settle` forbids moving on (after the search has turned back), so the
    /// band's clamped solution is taken.
    ///
    /// i32 arithmetic with constant shifts: every product is one 32 × 32 → 64-bit
    /// multiply shifted by a constant ([`mul_i32`]), and the two divisions (by B and by
    /// d_z) normalise the dividend by the divisor's own leading zeros l before the
    /// product with the reciprocal's mantissa (1/v = m · 2^−(63−l), [`recip`]), so that
    /// a / v = (a · 2^s) · m · 2^−(63−l+s) has a shift independent of l. A dividend that
    /// the normalisation would overflow is beyond the quotient's range (stated at each
    /// use) and saturates instead.
    pub(crate) fn resolve(&self, k: usize, forms: &Forms, settle: bool) -> Resolve {
        let hi = |v: i64| (v >> 32) as i32;
        let f = &forms.f;
        let (a, b) = (hi(f[A]), hi(f[B]));
        let (x0, dx, z0, dz) = (hi(f[X0]), hi(f[DX]), hi(f[Z0]), hi(f[DZ]));
        let Some(lo) = self.knots.get(k) else {
            return Resolve::Down;
        };
        let up = self.knots.get(k + 1).unwrap_or(lo);
        let last_band = self.len.saturating_sub(2);
        let one = 1i32 << 30;
        // x·y / 2^s for i32 factors (the product below 2^62 is exact): floored, or
        // rounded to nearest (the bias add cannot overflow below 2^62).
        let mul_floor = |x: i32, y: i32, s: u32| mul_i32(x, y) >> s;
        let mul = |x: i32, y: i32, s: u32| (mul_i32(x, y) + (1 << (s - 1))) >> s;
        let d_eta = up.eta.saturating_sub(lo.eta);
        // α (Q30), whether it solves the constraint, whether y must come from the
        // projection (the time is clamped at the first or last knot).
        // B (Q25) is taken below 2^30 (B < 32: far beyond any band, whose B is about
        // Δη ≈ 10⁻²), so its leading zeros are l ≥ 2 and the dividends shift by l − 2.
        let (alpha, converged, project_y) = match recip(b.clamp(0, (1 << 30) - 1) as u32) {
            None => (0, false, true),
            Some((m, sh)) => {
                // s = l − 2 with l = 63 − sh ∈ [2, 31]: B ∈ [2^(31−l), 2^(32−l)).
                let s = 61u32.saturating_sub(sh);
                // m' = ⌊m/2⌋ ∈ [2^30, 2^31), an i32 (the dropped bit is 2^−31 relative).
                let m = (m >> 1) as i32;
                // x / B in Q29 for |x| < 2B, else saturated (|x/B| ≥ 1): x·2^s <
                // 2^(33−l+l−2) = 2^31 fits i32, and x/B · 2^29 = x·2^s · m · 2^(29 − sh − s)
                // = x·2^s · m · 2^−32 = x·2^s · m' · 2^−31, below 2^62 / 2^31 = 2^31.
                let over_b = |x: i32| -> i32 {
                    let xs = x.wrapping_shl(s);
                    if xs >> s != x {
                        return if x < 0 { i32::MIN } else { i32::MAX };
                    }
                    mul_floor(xs, m, 31) as i32
                };
                // α₀ = A/B, Q29 (|α₀| < 4).
                let a0 = over_b(a);
                // Clearly in a neighbour (the correction below moves α by far less than
                // 1/16 for a band of a few mrad): move on before correcting.
                let margin = 1i32 << 25;
                if !settle && a0 < -margin && k > 0 {
                    return Resolve::Down;
                }
                if !settle && a0 >= (one >> 1) + margin && k < last_band {
                    return Resolve::Up;
                }
                // u = α₀ C/B with C = Δη Δd_z: d_z/B (Q29) clamped to |·| ≤ 1 (it is
                // Δd_z/B ≈ 0.4 in a band), C/B = Δη · d_z/B (Q28 · Q29 → Q27, |·| < 8)
                // clamped to |·| ≤ 1/2 (a few 10⁻³ in a band), so |u| < 2 (Q30: i32), and
                // u clamped to |u| ≤ 1/2 (the series below holds only for |u| ≪ 1).
                let dzb = over_b(dz).clamp(-(1 << 29), (1 << 29) - 1);
                let cb = (mul_floor(d_eta, dzb, 30) as i32).clamp(-(1 << 26), (1 << 26) - 1);
                let u = (mul_floor(a0, cb, 26) as i32).clamp(-(1 << 29), (1 << 29) - 1);
                // α = α₀ (1 − u + u²); w ∈ [3/4, 7/4] (|u| ≤ 1/2), u² ≤ 1/4: i32.
                let w = one - u + mul_floor(u, u, 30) as i32;
                // Q29 · Q30 → Q30; |α₀ w| < 4 · 7/4: i64.
                let alpha = mul_floor(a0, w, 29);
                if alpha < 0 && k > 0 && !settle {
                    return Resolve::Down;
                }
                if alpha >= one as i64 && k < last_band && !settle {
                    return Resolve::Up;
                }
                if alpha < 0 {
                    // Before the first knot, or settled on a knot after the search turned
                    // back: the instant of the band's first knot.
                    (0, true, k == 0)
                } else if alpha > one as i64 {
                    (one, true, k >= last_band)
                } else {
                    (alpha as i32, true, false)
                }
            }
        };
        // v0 + α dv, both Q25; α ∈ [0, 1] so |α dv| ≤ |dv| < 2^31.
        let lerp = |v0: i32, dv: i32| v0.saturating_add(mul(alpha, dv, 30) as i32);
        let z = lerp(z0, dz);
        let in_range = z >= Z_MIN;
        // d_z ∈ [1/8, 16) (Q25: [2^22, 2^29)); |d| < 12 for |n| < 8 and a rotation, so
        // the upper clamp never acts on a ray of a checked grid.
        let z = z.clamp(Z_MIN, (1 << 29) - 1);
        let x = lerp(x0, dx);
        let [fx, fy, cx, cy] = self.camera.k_raw();
        // 1/z = m · 2^−sh with l = 63 − sh ∈ [3, 9] and m' = ⌊m/2⌋ as for B: v/z in Q28
        // = v·2^(l−3) · m' · 2^−31 (v·2^(l−3) fits i32 when |v/z| < 8, since
        // z ≥ 2^(31−l); else saturated to ±8: 8 focal lengths off axis, far outside any
        // frame). 1/z exists: z ≥ Z_MIN > 0.
        let (zm, zsh) = recip(z as u32).unwrap_or((1 << 31, 31 + 25));
        let zs = 60u32.saturating_sub(zsh);
        let zm = (zm >> 1) as i32;
        let pixel = |v: i32, f: i32, c: i32| {
            let vs = v.wrapping_shl(zs);
            let vn = if vs >> zs != v {
                if v < 0 {
                    i32::MIN
                } else {
                    i32::MAX
                }
            } else {
                mul_floor(vs, zm, 31) as i32
            };
            // f (Px raw) · v/z (Q28) → Px raw.
            sat32(mul(f, vn, 28) + c as i64)
        };
        let src_x = pixel(x, fx, cx);
        let src_y = if project_y {
            // d_y(α) = d_y,k + α Δd_y with d_y,k = A + η_k d_z,k and
            // Δd_y = Δη d_z,k + η_k Δd_z − B (the definitions of A and B).
            let dy0 = a as i64 + mul(lo.eta, z0, 28);
            let ddy = mul(d_eta, z0, 28) + mul(lo.eta, dz, 28) - b as i64;
            pixel(lerp(sat32(dy0), sat32(ddy)), fy, cy)
        } else {
            lo.row
                .saturating_add(mul(alpha, up.row.saturating_sub(lo.row), 30) as i32)
        };
        Resolve::Solved(KnotPoint {
            src: [src_x, src_y],
            band: k,
            alpha,
            in_range,
            converged,
        })
    }

    /// Solves the source of output pixel (x, y) ([`Px`](crate::camera::Px) raw) on the
    /// knots, starting the band search at `band`. `None` when the pixel's normalised ray
    /// is beyond the forms' range (|n| ≥ 8).
    pub fn solve(&self, x: i32, y: i32, band: usize) -> Option<KnotPoint> {
        let [nx, ny, _] = self.camera.ray(x, y);
        let (nx, ny) = (narrow_ray(nx)?, narrow_ray(ny)?);
        let mut k = band.min(self.len.saturating_sub(2));
        let mut search = BandSearch::default();
        loop {
            let forms = self.forms(k, nx, ny, 0);
            match self.resolve(k, &forms, search.settled::<K>()) {
                Resolve::Solved(p) => return Some(p),
                Resolve::Down => k = search.step(k, -1),
                Resolve::Up => k = search.step(k, 1),
            }
        }
    }

    /// The sensor rotation R_wc(t)ᵀ R_v at a solved point's instant, from its band's
    /// knots: nlerp(q_k, q_{k+1}, α). Between two knots on the timeline's entries the
    /// timeline itself is the slerp of the same two orientations (q_v multiplies both on
    /// the right), and nlerp's angle differs from slerp's by O(φ³) for the half-angle φ
    /// between the knots: about 10⁻⁹ rad for a band of 5 mrad (10 rad/s, 0.5 ms), while
    /// the lookup it replaces is a search, a log and an exp.
    pub fn rotation_of(&self, p: &KnotPoint) -> Quat {
        let lo = self.knots.get(p.band).copied().unwrap_or_default();
        let up = self.knots.get(p.band + 1).copied().unwrap_or(lo);
        lo.q.nlerp(up.q, Q30::from_bits(p.alpha))
    }

    /// The capture instant of a solved point: t_k + α (t_{k+1} − t_k).
    pub fn time_of(&self, p: &KnotPoint) -> Instant {
        let lo = self.knots.get(p.band).copied().unwrap_or_default();
        let up = self.knots.get(p.band + 1).copied().unwrap_or(lo);
        let dt = up.time.duration_since(lo.time).nanos();
        // |dt| < 1 s < 2^30 ns, α ≤ 2^30: the product is below 2^60.
        lo.time + Duration::from_nanos(round_shift(dt * p.alpha as i64, 30))
    }
}

/// The form coefficients (Q29) of the band between knots `lo` and `hi`, whose
/// rotations have the matrices `p` and `q` (Q30, row-major), for n = (n_x, n_y, 1):
/// A, B, d_x,k, Δd_x, d_z,k, Δd_z.
fn coefficients(lo: &Knot, hi: &Knot, p: [[i32; 3]; 3], q: [[i32; 3]; 3]) -> [[i32; 3]; 6] {
    let d_eta = hi.eta as i64 - lo.eta as i64;
    // η (Q28) · R (Q30) = Q58 → Q29. |η| < 8 and |R| ≤ 1: below 2^61.
    let eta_times = |e: i64, v: i32| round_shift(e * v as i64, 29);
    core::array::from_fn(|form| {
        core::array::from_fn(|c| {
            let (p1, p2) = (p[1][c] as i64, p[2][c] as i64);
            let (q1, q2) = (q[1][c] as i64, q[2][c] as i64);
            // Q30 → Q29 for the plain rows.
            let half = |v: i64| round_shift(v, 1);
            let v = match form {
                A => half(p1) - eta_times(lo.eta as i64, p[2][c]),
                B => {
                    eta_times(d_eta, p[2][c]) + eta_times(lo.eta as i64, sat32(q2 - p2))
                        - half(q1 - p1)
                }
                X0 => half(p[0][c] as i64),
                DX => half(q[0][c] as i64 - p[0][c] as i64),
                Z0 => half(p2),
                _ => half(q2 - p2),
            };
            // |v| < 4 · 2^29 for every form (|R| ≤ 1, |η| < 3 within a camera's field).
            sat32(v)
        })
    })
}

/// The rows of the source's breakpoints inside (first, last), with first and last,
/// into `rows`: how many, or `None` when the source tells none or they do not fit.
fn breakpoint_rows<O: OrientationSource + ?Sized>(
    warp: &FrameWarp<'_, O>,
    first: i32,
    last: i32,
    rows: &mut [i32],
) -> Option<usize> {
    let cam = warp.camera;
    let (ta, tb) = (
        cam.row_time(warp.t_frame, first),
        cam.row_time(warp.t_frame, last),
    );
    let (lo, hi) = (ta.min(tb), ta.max(tb));
    let cap = rows.len().checked_sub(2)?;
    let mut times = [Instant::ZERO; 64];
    let n = warp
        .source
        .breakpoints(lo, hi, times.get_mut(..cap.min(64))?)?;
    if n == 0 {
        return None;
    }
    // row = (t − t_frame)/readout · H rows (top to bottom), or H − 1 minus that.
    let readout = cam.readout_time().nanos();
    let (m, sh) = recip(u32::try_from(readout).ok()?)?;
    let h = (cam.height() as i64) << PX_FRAC;
    let row_of = |t: Instant| {
        // dt < readout + margin < 2^31 ns; dt·m < 2^63; the fraction Q30 is below 2.
        let dt = t.duration_since(warp.t_frame).nanos().min(i32::MAX as i64);
        let frac = round_shift(dt * m as i64, sh - 30);
        let rows = round_shift(frac.saturating_mul(h), 30);
        match cam.direction() {
            crate::camera::ReadoutDirection::TopToBottom => rows,
            crate::camera::ReadoutDirection::BottomToTop => h - (1 << PX_FRAC) - rows,
        }
    };
    let mut len = 0;
    let mut put = |row: i64| -> Option<()> {
        let prev = if len == 0 {
            i64::MIN
        } else {
            *rows.get(len - 1)? as i64
        };
        // Strictly increasing, inside the span (the last knot comes at the end).
        if row > prev && (len == 0 || row < last as i64) {
            *rows.get_mut(len)? = row as i32;
            len += 1;
        }
        Some(())
    };
    put(first as i64)?;
    let inner = times.get(..n)?;
    if cam.direction() == crate::camera::ReadoutDirection::TopToBottom {
        for &t in inner {
            put(row_of(t))?;
        }
    } else {
        for &t in inner.iter().rev() {
            put(row_of(t))?;
        }
    }
    *rows.get_mut(len)? = last;
    Some(len + 1)
}

/// The band search of one point: moves between bands until the solution is inside
/// one; after turning back (the neighbours disagree by rounding at their shared knot) or
/// K moves it settles, taking the band's clamped solution, which is that knot.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BandSearch {
    /// Band moves so far.
    pub(crate) moves: u32,
    last: i8,
    turned: bool,
}

impl BandSearch {
    /// Whether the next resolve must settle.
    #[inline(always)]
    pub(crate) fn settled<const K: usize>(&self) -> bool {
        self.turned || self.moves > K as u32
    }

    /// Moves from band k by `dir` (±1) and returns the new band.
    #[inline(always)]
    pub(crate) fn step(&mut self, k: usize, dir: i8) -> usize {
        self.turned |= self.last == -dir;
        self.last = dir;
        self.moves += 1;
        if dir < 0 {
            k.saturating_sub(1)
        } else {
            k + 1
        }
    }
}

/// A normalised ray component (Q28, i64) as i32 when |n| < 8.
pub(crate) fn narrow_ray(n: i64) -> Option<i32> {
    i32::try_from(n).ok()
}
