//! The inner region and the outer band, in source-pixel coordinates.
//!
//! The frame spans [−0.5, W − 0.5] × [−0.5, H − 0.5] (pixel edges). With the crop
//! margin m and the padding ρ (a fraction of the margin):
//!
//! ```text
//! band width      b_x = (1 − ρ) m W,   b_y = (1 − ρ) m H
//! inner region    [−0.5 + b_x, W − 0.5 − b_x] × [−0.5 + b_y, H − 0.5 − b_y]
//!                 (the crop rectangle grown by ρ m W, ρ m H on each side)
//! outer band      from the inner region's edge to the frame's edge
//! protrusion ω    of a source point: max over the axes of (distance beyond the inner
//!                 region) / band width — 0 inside, 1 on the frame edge, > 1 beyond
//! ```
//!
//! All values are [`Px`](crate::camera::Px) raw bits (I16F16); ω is Q30 (saturated
//! below 2, i.e. a point two band widths out reads as 2 − 2⁻³⁰).

use crate::camera::{Camera, PX_FRAC};
use crate::math::q::{round_shift, sat32};

/// One source point judged against the regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PointEval {
    /// Protrusion into the outer band, Q30 (0 inside the inner region, 1 at the frame
    /// edge).
    pub protrusion: i32,
    /// Distance beyond the frame edge, [`Px`](crate::camera::Px) raw (0 inside).
    pub overshoot: i32,
    /// Inside the frame shrunk by the guard distance.
    pub fits: bool,
}

/// The frame, the inner region and the band widths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Regions {
    /// Frame edges [x_lo, x_hi, y_lo, y_hi], Px raw.
    pub frame: [i32; 4],
    /// Inner-region edges [x_lo, x_hi, y_lo, y_hi], Px raw.
    pub inner: [i32; 4],
    /// Band widths [b_x, b_y], Px raw (≥ 1).
    pub band: [i32; 2],
    /// The guarantee's distance inside the frame edge, Px raw.
    pub guard: i32,
}

impl Regions {
    /// The regions of `camera` for a margin m and a padding ρ (both Q30 raw, already
    /// checked: 0 < m ≤ 0.45, 0 ≤ ρ < 1) and a guard distance (Px raw, ≥ 0).
    pub fn new(camera: &Camera, margin: i32, padding: i32, guard: i32) -> Self {
        let (w, h) = (camera.width() as i64, camera.height() as i64);
        let half = 1i64 << (PX_FRAC - 1);
        let frame = [-half, (w << PX_FRAC) - half, -half, (h << PX_FRAC) - half];
        // (1 − ρ) m in Q30: both ≤ 1, the product < 2^60.
        let keep = round_shift((super::ONE - padding) as i64 * margin as i64, 30);
        // b = keep · side: side < 2^13 px → Px < 2^29, · keep (< 2^30) < 2^59.
        let band_of = |side: i64| round_shift(keep * (side << PX_FRAC), 30).max(1);
        let band = [band_of(w), band_of(h)];
        let inner = [
            frame[0] + band[0],
            frame[1] - band[0],
            frame[2] + band[1],
            frame[3] - band[1],
        ];
        Self {
            frame: frame.map(sat32),
            inner: inner.map(sat32),
            band: band.map(sat32),
            guard: guard.max(0),
        }
    }

    /// Judges a source point ([`Px`](crate::camera::Px) raw).
    pub fn judge(&self, p: [i32; 2]) -> PointEval {
        let e = self.excess(p);
        PointEval {
            protrusion: self
                .protrusion_of(e.beyond[0], 0)
                .max(self.protrusion_of(e.beyond[1], 1)),
            overshoot: e.overshoot,
            fits: e.fits(),
        }
    }

    /// A source point's distances beyond the inner region per axis, its overshoot and
    /// whether it fits: [`Self::judge`] without the division of ω. ω is non-decreasing in
    /// the distance, so the largest ω of many points is [`Self::protrusion_of`] the
    /// largest distance per axis — one division per axis instead of one per point.
    pub fn excess(&self, p: [i32; 2]) -> Excess {
        let mut e = Excess {
            beyond: [0; 2],
            overshoot: 0,
            worst: i64::MIN,
        };
        let g = self.guard as i64;
        for (axis, &pv) in p.iter().enumerate() {
            let v = pv as i64;
            let (lo, hi) = (self.frame[2 * axis] as i64, self.frame[2 * axis + 1] as i64);
            let (ilo, ihi) = (self.inner[2 * axis] as i64, self.inner[2 * axis + 1] as i64);
            // |v| < 2^31 and the edges are i32: every difference is below 2^32.
            e.beyond[axis] = (ilo - v).max(v - ihi).max(0);
            e.worst = e.worst.max((lo + g - v).max(v - (hi - g)));
        }
        // The distance beyond the frame itself is the guarded one less the guard:
        // max(lo − v, v − hi) = max(lo + g − v, v − (hi − g)) − g.
        e.overshoot = sat32((e.worst - g).max(0));
        e
    }

    /// ω (Q30) of a distance `beyond` the inner region along `axis` (0: x, 1: y), Px raw:
    /// beyond / b rounded, 0 inside, saturated to 2 − 2⁻³⁰ from two band widths on.
    pub fn protrusion_of(&self, beyond: i64, axis: usize) -> i32 {
        if beyond <= 0 {
            // Inside the inner region ω is 0 without the 64-bit division.
            return 0;
        }
        let b = self.band(axis);
        // Anything beyond 2 band widths reads as 2: then the distance is below 2 b < 2^30
        // and the shifted numerator below 2^60.
        let w = ((beyond.min(2 * b) << 30) + b / 2) / b;
        w.min(i32::MAX as i64) as i32
    }

    /// Whether a distance `beyond` along `axis` already saturates ω (two band widths).
    pub fn saturates(&self, beyond: i64, axis: usize) -> bool {
        beyond >= 2 * self.band(axis)
    }

    /// The band width b along `axis`, Px raw (at least 1: ω divides by it).
    fn band(&self, axis: usize) -> i64 {
        self.band.get(axis).copied().unwrap_or(1).max(1) as i64
    }
}

/// A source point against the regions, before ω's division ([`Regions::excess`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Excess {
    /// Distance beyond the inner region per axis [x, y], Px raw (0 inside).
    pub beyond: [i64; 2],
    /// Distance beyond the frame edge, Px raw (0 inside).
    pub overshoot: i32,
    /// The signed distance beyond the frame shrunk by the guard (the largest over the
    /// four edges), Px raw: > 0 exactly when the point does not fit, negative inside.
    pub worst: i64,
}

impl Excess {
    /// Inside the frame shrunk by the guard distance (`worst` ≤ 0).
    pub fn fits(&self) -> bool {
        self.worst <= 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;

    #[test]
    fn band_inner_region_and_protrusion() {
        let cam = Camera::new(&CameraConfig::pinhole(
            1280, 720, 900.0, 900.0, 639.5, 359.5,
        ))
        .unwrap();
        // m = 0.125, ρ = 0.5: band 80 × 45 px.
        let r = Regions::new(&cam, 1 << 27, 1 << 29, 1 << 14);
        assert_eq!(r.band, [80 << 16, 45 << 16]);
        assert_eq!(r.inner[0], (80 << 16) - (1 << 15));
        let px = |v: f64| (v * 65536.0) as i32;
        let centre = r.judge([px(639.5), px(359.5)]);
        assert_eq!(
            centre,
            PointEval {
                protrusion: 0,
                overshoot: 0,
                fits: true
            }
        );
        // Halfway into the left band.
        let e = r.judge([px(-0.5 + 40.0), px(359.5)]);
        assert_eq!(e.protrusion, 1 << 29);
        assert!(e.fits);
        // On the frame edge: ω = 1 but inside the guard it does not fit.
        let e = r.judge([px(-0.5), px(359.5)]);
        assert_eq!(e.protrusion, 1 << 30);
        assert!(!e.fits);
        // Beyond the bottom edge by 3 px.
        let e = r.judge([px(600.0), px(719.5 + 3.0)]);
        assert_eq!(e.overshoot, 3 << 16);
        assert!(e.protrusion > 1 << 30);
        // Far outside saturates at 2.
        let e = r.judge([i32::MIN, 0]);
        assert_eq!(e.protrusion, i32::MAX);
    }
}
