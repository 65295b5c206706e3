//! Per-strip homographies: S bands of output rows, each with one sensor orientation.
//!
//! Strip s covers output rows [s·H/S, (s+1)·H/S). Its row time is solved like a mesh
//! vertex at the strip's centre (column (W − 1)/2, the middle row of the band), so it is
//! the capture instant of the source row that the band's centre actually comes from, and
//!
//! ```text
//! H_s = K · R_wc(t_s)ᵀ · R_v · K⁻¹        x_src ~ H_s x_out   (pinhole, no lens model)
//! ```
//!
//! A homography cannot hold the radial distortion: hardware that warps by strips applies
//! the lens correction in a stage of its own. Within a strip the row time is held, so the
//! error grows with the strip's duration: at 10 rad/s a strip of 1/S of a 20 ms readout
//! is off by up to 10 rad/s · 10 ms / S, i.e. 100/S px at f = 1000 px; see
//! `docs/warp-accuracy.md` for the measured table.
//!
//! [`Homography`] entries are i64 with a Q format per entry (as AMD's warp descriptors
//! give each coefficient its own Q bits):
//!
//! | entries | meaning | format | range used |
//! |---|---|---|---|
//! | h00 h01 h10 h11 | dimensionless | Q30 | \|h\| < 2³³ |
//! | h02 h12 | px | Q30 | \|h\| < 2¹⁶ px |
//! | h20 h21 | 1/px | Q50 | \|h\| ≤ 1/f ≤ 1 |
//! | h22 | dimensionless | Q30 | ≈ 1 |

use crate::camera::{Camera, PX_FRAC};
use crate::math::q::round_shift;
use crate::math::wide::{mul_i32, mul_i32_u32};
use crate::math::Quat;
use crate::time::Instant;

use super::knots::Knots;
use super::solve::LineStart;
use super::{FrameWarp, OrientationSource, WarpError};

/// Fraction bits of each homography entry, row-major.
pub const HOMOGRAPHY_FRAC: [[u32; 3]; 3] = [[30, 30, 30], [30, 30, 30], [50, 50, 30]];

/// A 3 × 3 homography from output pixels to source pixels (formats in
/// [`HOMOGRAPHY_FRAC`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Homography {
    /// The entries as raw i64, row-major.
    pub m: [[i64; 3]; 3],
}

impl Homography {
    /// K · R · K⁻¹ for the rotation `rel` (R_wc(t)ᵀ R_v), in i64 without a division.
    ///
    /// With n₀ = K⁻¹ (0, 0, 1) = (−c_x/f_x, −c_y/f_y, 1) (the camera's ray of pixel
    /// (0, 0), Q28) and A = R K⁻¹ (columns R₀/f_x, R₁/f_y, R n₀):
    ///
    /// ```text
    /// h00 = R00 + R20 c_x/f_x          h01 = (f_x R01 + c_x R21)/f_y    h02 = f_x A02 + c_x A22
    /// h10 = (f_y R10 + c_y R20)/f_x    h11 = R11 + R21 c_y/f_y          h12 = f_y A12 + c_y A22
    /// h20 = R20/f_x                    h21 = R21/f_y                    h22 = A22
    /// ```
    ///
    /// The camera's part (the ratios f_x/f_y, c/f in Q30 and 1/f as a mantissa and a
    /// shift) is formed first; a strip table forms it once for all its strips.
    pub fn from_rotation(camera: &Camera, rel: Quat) -> Self {
        HomographyBasis::of(camera).homography(rel)
    }

    /// The entries as f64 (exact up to f64 rounding).
    pub fn to_f64(&self) -> [[f64; 3]; 3] {
        core::array::from_fn(|i| {
            core::array::from_fn(|j| self.m[i][j] as f64 / (1u64 << HOMOGRAPHY_FRAC[i][j]) as f64)
        })
    }

    /// Maps an output pixel ([`Px`](crate::camera::Px) raw) to its source pixel
    /// ([`Px`](crate::camera::Px) raw, saturated); `None` when the point maps behind the
    /// camera (w ≤ 0).
    pub fn apply(&self, x: i32, y: i32) -> Option<[i32; 2]> {
        let (x, y) = (x as i128, y as i128);
        let h = self.m.map(|r| r.map(|v| v as i128));
        // Q30·Q16 = Q46 for the numerators, Q50·Q16 = Q66 for w.
        let nx = h[0][0] * x + h[0][1] * y + (h[0][2] << 16);
        let ny = h[1][0] * x + h[1][1] * y + (h[1][2] << 16);
        let w = h[2][0] * x + h[2][1] * y + (h[2][2] << 36);
        if w <= 0 {
            return None;
        }
        // (Q46 << 36) / Q66 = Q16; |n| < 2^80, shifted < 2^116.
        let q = |n: i128| {
            let v = (n << 36) / w;
            v.clamp(i32::MIN as i128, i32::MAX as i128) as i32
        };
        Some([q(nx), q(ny)])
    }
}

/// The camera's part of [`Homography::from_rotation`], formed once per table: the
/// intrinsics (Px raw), the six ratios of intrinsics (Q30) and 1/f_x, 1/f_y as a
/// normalised 32-bit mantissa and a shift.
///
/// The ratios f_x/f_y, c/f are Q30 from the camera's reciprocal focal lengths
/// (2⁶⁰/f raw): each below 8 for a camera whose frame lies within 70.5° of the axis.
/// 1/f multiplies as a normalised 32-bit mantissa and a shift, so every product of a
/// rotation is i32 × i32 (a Cortex-M4's SMULL) wherever its factors fit i32 (ratios
/// below 2: every camera within 63° of the axis), i64 × i64 otherwise — the same
/// values, as no product reaches 2⁶³: no i128, no 64-bit division.
#[derive(Debug, Clone, Copy)]
struct HomographyBasis {
    /// f_x, f_y, c_x, c_y, Px raw.
    k: [i32; 4],
    /// f_x/f_y, f_y/f_x, c_x/f_x, c_y/f_y, c_x/f_y, c_y/f_x (Q30).
    ratios: [i64; 6],
    /// Whether every ratio fits i32.
    ratios_narrow: bool,
    /// 1/f_x, 1/f_y: mantissa in [2³¹, 2³²) and the right shift of v·mantissa to Q50.
    per_f: [(u32, u32); 2],
}

impl HomographyBasis {
    fn of(camera: &Camera) -> Self {
        let k = camera.k_raw();
        let [fx, fy, cx, cy] = k.map(|v| v as i64);
        let inv = camera.inv_f_raw();
        // A ratio v/f (v Px raw) in Q30: v·(2^60/f_raw) >> 30 (|v/f| < 8: below 2^63).
        let ratio = |v: i64, inv: i64| round_shift(v.saturating_mul(inv), 30);
        let ratios = [
            ratio(fx, inv[1]),
            ratio(fy, inv[0]),
            ratio(cx, inv[0]),
            ratio(cy, inv[1]),
            ratio(cx, inv[1]),
            ratio(cy, inv[0]),
        ];
        // R_ij / f in Q50: R (Q30) · 1/f, with 1/f = 2^-16 · inv / 2^44 per px.
        let per_f = inv.map(|inv| {
            let lz = (inv as u64).leading_zeros().min(63);
            // inv < 2^60: lz ≥ 4; mantissa in [2^31, 2^32) and inv ≈ mant · 2^(32 − lz).
            let mant = (((inv as u64) << lz) >> 32) as u32;
            // v·inv·2^-24 = v·mant·2^(8 − lz); f ≥ 1 px puts lz ≥ 19.
            (mant, lz.saturating_sub(8).max(1))
        });
        Self {
            k,
            ratios,
            ratios_narrow: ratios.iter().all(|&r| r == r as i32 as i64),
            per_f,
        }
    }

    /// K · R · K⁻¹ for the rotation `rel` ([`Homography::from_rotation`]).
    fn homography(&self, rel: Quat) -> Homography {
        let r = rel.to_mat3().to_bits();
        let [fx, fy, cx, cy] = self.k;
        let [fx_fy, fy_fx, cx_fx, cy_fy, cx_fy, cy_fx] = self.ratios;
        let narrow = self.ratios_narrow;
        // Q30 · Q30 → Q30: a rotation entry (|·| ≤ 2^30) times a ratio (< 2^33).
        let m = |a: i32, b: i64| {
            let p = if narrow {
                mul_i32(a, b as i32)
            } else {
                (a as i64).saturating_mul(b)
            };
            round_shift(p, 30)
        };
        let per_f = |v: i32, (mant, shift): (u32, u32)| round_shift(mul_i32_u32(v, mant), shift);
        // A_i2 = R_i n₀ in Q30 (n₀ = (−c_x/f_x, −c_y/f_y, 1)).
        let a2: [i64; 3] =
            core::array::from_fn(|i| r[i][2] as i64 - m(r[i][0], cx_fx) - m(r[i][1], cy_fy));
        // f (Px raw, Q16) · A (Q30) = Q46 → Q30 px.
        let f_a = |f: i32, a: i64| {
            let p = if a == a as i32 as i64 {
                mul_i32(f, a as i32)
            } else {
                (f as i64).saturating_mul(a)
            };
            round_shift(p, 16)
        };
        let h = [
            [
                r[0][0] as i64 + m(r[2][0], cx_fx),
                m(r[0][1], fx_fy) + m(r[2][1], cx_fy),
                f_a(fx, a2[0]).saturating_add(f_a(cx, a2[2])),
            ],
            [
                m(r[1][0], fy_fx) + m(r[2][0], cy_fx),
                r[1][1] as i64 + m(r[2][1], cy_fy),
                f_a(fy, a2[1]).saturating_add(f_a(cy, a2[2])),
            ],
            [
                per_f(r[2][0], self.per_f[0]),
                per_f(r[2][1], self.per_f[1]),
                a2[2],
            ],
        ];
        Homography { m: h }
    }
}

/// One strip: its rows, its row time and its homography.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Strip {
    /// First output row.
    pub first_row: u16,
    /// Number of output rows.
    pub rows: u16,
    /// The capture instant used for the whole strip.
    pub row_time: Instant,
    /// R_wc(t_s)ᵀ R_v as q(t_s)* ⊗ q_v.
    pub rotation: Quat,
    /// K R K⁻¹.
    pub homography: Homography,
}

/// S strips over the output rows.
#[derive(Debug, Clone)]
pub struct StripTable<const S: usize> {
    strips: [Strip; S],
    height: u16,
}

impl<const S: usize> StripTable<S> {
    /// Builds the S strips of a frame. [`WarpError::StripCount`] when S is 0 or exceeds
    /// the image height.
    ///
    /// Each centre's row time is solved by [`FrameWarp::solve_ray_secant`] (the plain
    /// iteration's fixed point and tolerance), started where the strips above say: the
    /// source row is the output row moved by the shift d = y_src − y extrapolated from
    /// the two strips above (2d₁ − d₂; the one above alone for the second strip), and
    /// the first step uses the slope c = g′ of the strip above. The displacement is
    /// smooth down the frame, so the guess is within a fraction of a pixel and one or two
    /// steps meet the tolerance, where the plain iteration from y itself took one step per
    /// factor c of a shift of tens of px at 10 rad/s (docs/warp-accuracy.md § Cost); the
    /// strip's rotation is the last step's.
    pub fn build<O: OrientationSource + ?Sized>(
        warp: &FrameWarp<'_, O>,
    ) -> Result<Self, WarpError> {
        // The shifts d of the strips above and the slope of the last; the first strip
        // starts at its own row with a plain first step.
        let mut above = LineStart::default();
        Self::build_with(warp, |x, y| {
            let guess = y.saturating_add(above.next(0));
            let (p, c, rel) = warp.solve_ray_secant(warp.output_ray(x, y), guess, above.slope)?;
            above.push(p.src[1].saturating_sub(y), c);
            let rel = match rel {
                Some(r) => r,
                None => warp.relative_rotation(p.row_time)?,
            };
            Ok((p.row_time, rel))
        })
    }

    /// [`Self::build`] with each strip's row time solved on the frame's [`Knots`] (as
    /// the fast mesh solves its vertices) instead of by iteration, and its rotation
    /// interpolated between the band's knots ([`Knots::rotation_of`]): no orientation
    /// lookup.
    pub fn build_on_knots<O: OrientationSource + ?Sized, const K: usize>(
        warp: &FrameWarp<'_, O>,
        knots: &Knots<'_, K>,
    ) -> Result<Self, WarpError> {
        // Each strip's search starts in the band where the strip above found its
        // centre's source (the first at its own row): a band or two further down.
        let mut band = None;
        Self::build_with(warp, |x, y| {
            let start = band.unwrap_or_else(|| knots.band_of_row(y));
            let p = knots.solve(x, y, start).ok_or(WarpError::BadGrid)?;
            band = Some(p.band);
            Ok((knots.time_of(&p), knots.rotation_of(&p)))
        })
    }

    /// The strips with the row time and rotation of each centre from `row_time(x, y)`
    /// (Px raw).
    fn build_with(
        warp: &FrameWarp<'_, impl OrientationSource + ?Sized>,
        mut row_time: impl FnMut(i32, i32) -> Result<(Instant, Quat), WarpError>,
    ) -> Result<Self, WarpError> {
        let cam = warp.camera;
        let h = cam.height() as usize;
        if S == 0 || S > h {
            return Err(WarpError::StripCount);
        }
        let mut strips = [Strip::default(); S];
        let basis = HomographyBasis::of(cam);
        let x_c = ((cam.width() as i32 - 1) << PX_FRAC) / 2;
        for (s, strip) in strips.iter_mut().enumerate() {
            let first = s * h / S;
            let end = (s + 1) * h / S;
            // Middle row of the band in Px: (first + end − 1)/2.
            let y_c = (((first + end) as i32 - 1) << PX_FRAC) / 2;
            let (t, rotation) = row_time(x_c, y_c)?;
            *strip = Strip {
                first_row: first as u16,
                rows: (end - first) as u16,
                row_time: t,
                rotation,
                homography: basis.homography(rotation),
            };
        }
        Ok(Self {
            strips,
            height: h as u16,
        })
    }

    /// The strips, top to bottom.
    pub fn strips(&self) -> &[Strip] {
        &self.strips
    }

    /// The strip that holds output row `y` (clamped to the image).
    pub fn strip_for_row(&self, y: u32) -> Option<&Strip> {
        let h = self.height as usize;
        let y = (y as usize).min(h.saturating_sub(1));
        // Strip s holds rows [s·H/S, (s+1)·H/S): s = ⌊(y·S + S − 1)/H⌋ can overshoot by
        // one at a boundary, so step back while the strip starts after y.
        let mut s = ((y * S) / h.max(1)).min(S.saturating_sub(1));
        while s > 0
            && self
                .strips
                .get(s)
                .is_some_and(|st| st.first_row as usize > y)
        {
            s -= 1;
        }
        while self
            .strips
            .get(s)
            .is_some_and(|st| (st.first_row as usize + st.rows as usize) <= y)
        {
            s += 1;
        }
        self.strips.get(s)
    }

    /// The source pixel of output pixel (x, y) ([`Px`](crate::camera::Px) raw) by the
    /// homography of its strip (no lens model).
    pub fn map(&self, x: i32, y: i32) -> Option<[i32; 2]> {
        let row = (y.max(0) as u32 + (1 << (PX_FRAC - 1))) >> PX_FRAC;
        self.strip_for_row(row)?.homography.apply(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::{Vec3, Q30};
    use crate::timeline::TimelineError;
    use crate::warp::FnSource;
    use core::cell::Cell;

    #[test]
    fn strips_start_from_the_strip_above_and_keep_the_plain_iterations_row_times() {
        let mut c = CameraConfig::pinhole(1280, 720, 1000.0, 1000.0, 639.5, 359.5);
        c.readout_time = 0.02;
        let cam = Camera::new(&c).unwrap();
        let t0 = Instant::from_secs_f64(0.99);
        for rate in [0.0, 1.0, 10.0, -10.0] {
            // Orientation lookups counted: a rotation at `rate` rad/s about an oblique
            // axis (mostly pitch, the axis that moves the source rows).
            let lookups = Cell::new(0u32);
            let src = FnSource(|t: Instant| -> Result<Quat, TimelineError> {
                lookups.set(lookups.get() + 1);
                let h = 0.5 * rate * (t.as_secs_f64() - 1.0) / 1.29;
                Ok(Quat::exp(Vec3::<Q30>::from_f64([h, -0.7 * h, 0.4 * h])))
            });
            let v = Quat::exp(Vec3::<Q30>::from_f64([0.01, -0.02, 0.005]));
            let warp = FrameWarp::new(&cam, t0, v, &src);
            let table = StripTable::<32>::build(&warp).unwrap();
            let used = lookups.replace(0);
            // The plain iteration from each centre's own row, as the strips were built
            // before: the same fixed point to within the tolerance.
            let x_c = (1279 << PX_FRAC) / 2;
            for s in table.strips() {
                let y_c = ((2 * s.first_row as i32 + s.rows as i32 - 1) << PX_FRAC) / 2;
                let plain = warp.solve(x_c, y_c, y_c).unwrap();
                assert!(plain.converged);
                // A row of this readout lasts 27.8 µs: 2⁻¹⁰ px of row is 27 ns.
                let dt = (plain.row_time - s.row_time).nanos().abs();
                assert!(dt <= 60, "{rate}: strip at {}: {dt} ns", s.first_row);
            }
            // Before: the plain iteration and one more lookup for each strip's rotation.
            let plain = lookups.get() + 32;
            // Measured: 64 lookups at 0 and 1 rad/s, 75 and 67 at ±10 rad/s (the
            // rotation is the last step's), against 96, 160, 279 and 302 before.
            assert!(2 * used <= 5 * 32, "{rate}: {used} lookups");
            if rate != 0.0 {
                assert!(used < plain, "{rate}: {used} against {plain}");
            }
            if rate.abs() >= 10.0 {
                assert!(3 * used < plain, "{rate}: {used} against {plain}");
            }
        }
    }
}
