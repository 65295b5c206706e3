//! The camera: intrinsics K, rolling-shutter readout and the radial lens model, checked
//! once and held in the Q formats the warp uses per vertex.
//!
//! Conventions (DESIGN.md): camera x right, y down, z forward; pixel (0, 0) is the centre
//! of the top-left pixel. A point at normalised coordinates (x, y) (z = 1) is seen,
//! through the lens, at
//!
//! ```text
//! r² = x² + y²,   s = 1 + k1 r² + k2 r⁴,   x_d = x s,   y_d = y s
//! pixel = (fx x_d + cx, fy y_d + cy)
//! ```
//!
//! and row y of a frame whose first-read row starts at t_frame is captured at
//! `t_frame + readout_time · y / height` (top to bottom, DESIGN.md) or
//! `t_frame + readout_time · (height − 1 − y) / height` (bottom to top: a sensor mounted
//! upside down, or one that reads from the bottom).
//!
//! | quantity | type | range | resolution | why |
//! |---|---|---|---|---|
//! | pixel coordinates, fx, fy, cx, cy | [`Px`] = `I16F16` | [−32768, 32768) px | 2⁻¹⁶ px ≈ 1.5·10⁻⁵ px | a 4096-px frame with an 8× margin; 4000× finer than the DW100's UQ12.4 |
//! | normalised coordinates x/z, y/z | Q28 in i64 | \|·\| ≤ 2.83 (70.5° off axis) | 3.7·10⁻⁹ (7.5·10⁻⁶ px at f = 2000 px) | keeps every product of the lens polynomial below 2⁶³ |
//! | k1, k2 | [`Q30`] | [−2, 2) | 9.3·10⁻¹⁰ | OpenCV's first two radial terms of real lenses are well inside ±1 |
//! | readout_time | [`Duration`] (ns) | [0, 1 s) | 1 ns | a row of a 1080-row 20 ms readout is 18.5 µs |
//!
//! Undistortion (the inverse of the lens polynomial) is not needed by the warp, which
//! goes output pixel (ideal pinhole) → ray → rotate → distort → source pixel. It is used
//! once, in f64, by [`Camera::new`]: to check that every pixel of the frame is the image
//! of a ray the fixed-point path can represent (the frame corners, undistorted, lie
//! inside the lens model's monotonic range and within 70.5° of the axis).

use crate::math::q::f64_to_raw;
use crate::math::recip::div_i64_u32;
use crate::math::Q30;
use crate::time::{Duration, Instant};

/// Pixel coordinates and focal lengths: `I16F16`, [−32768, 32768) px, resolution 2⁻¹⁶ px.
pub type Px = fixed::types::I16F16;
/// Fraction bits of [`Px`].
pub const PX_FRAC: u32 = 16;
/// Fraction bits of the normalised coordinates x/z, y/z (and of r² and r⁴).
pub const NORM_FRAC: u32 = 28;
/// The largest frame side accepted, px: pixel coordinates of a frame and its margins stay
/// far inside [`Px`]'s range.
pub const MAX_DIMENSION: u32 = 8192;
/// Rows beyond the frame over which row times are extrapolated (see
/// [`Camera::row_time`]).
pub const ROW_TIME_MARGIN: u32 = 64;
/// The largest r² = x² + y² (normalised, undistorted) the warp represents: 8, i.e. rays
/// up to atan(√8) = 70.5° off the optical axis. It bounds the lens polynomial's products
/// (r⁴ ≤ 64) in i64.
pub const MAX_R2: f64 = 8.0;

/// Why a camera cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CameraError {
    /// Width or height is zero.
    ZeroSize,
    /// Width or height exceeds [`MAX_DIMENSION`].
    TooLarge,
    /// A value is NaN or infinite.
    NotFinite,
    /// fx or fy is zero or negative.
    FocalLengthNotPositive,
    /// readout_time is negative.
    ReadoutNegative,
    /// readout_time is not shorter than the frame period (or not below 1 s): rows of
    /// consecutive frames would overlap in time.
    ReadoutTooLong,
    /// A frame corner is more than 70.5° off the optical axis, or outside the range in
    /// which the lens polynomial is monotonic: part of the frame is not the image of any
    /// ray the warp can represent.
    FieldOfViewTooWide,
    /// |k1| or |k2| is not below 2 (the [`Q30`] range).
    DistortionOutOfRange,
}

impl core::fmt::Display for CameraError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::ZeroSize => "the image width and height must be at least one pixel",
            Self::TooLarge => "the image width and height must be at most 8192 pixels",
            Self::NotFinite => "a camera value is NaN or infinite",
            Self::FocalLengthNotPositive => "fx and fy must be positive (pixels)",
            Self::ReadoutNegative => "readout_time must not be negative",
            Self::ReadoutTooLong => {
                "readout_time must be shorter than the frame period (and than 1 s)"
            }
            Self::FieldOfViewTooWide => {
                "part of the frame is more than 70.5 degrees off the optical axis, or beyond the range where the lens polynomial 1 + k1 r^2 + k2 r^4 is monotonic"
            }
            Self::DistortionOutOfRange => "distortion k1 and k2 must lie in (-2, 2)",
        })
    }
}

impl core::error::Error for CameraError {}

/// The order in which the sensor reads its rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ReadoutDirection {
    /// Row 0 first (DESIGN.md's convention).
    #[default]
    TopToBottom,
    /// Row height − 1 first.
    BottomToTop,
}

/// A camera as configured, in f64 (camera.toml's units: px, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraConfig {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// Time from the first-read row to the last-read row's start, times height/(height−1)
    /// (DESIGN.md: row y at t + readout_time · y / height), s.
    pub readout_time: f64,
    /// Which row is read first.
    pub direction: ReadoutDirection,
    /// Radial distortion [k1, k2] on normalised coordinates.
    pub distortion: [f64; 2],
    /// The frame period, s, when known: the readout must be shorter.
    pub frame_period: Option<f64>,
}

impl CameraConfig {
    /// A pinhole camera with a top-to-bottom readout and no distortion.
    pub fn pinhole(width: u32, height: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
            readout_time: 0.0,
            direction: ReadoutDirection::TopToBottom,
            distortion: [0.0; 2],
            frame_period: None,
        }
    }
}

/// A checked camera in fixed point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Camera {
    width: u16,
    height: u16,
    /// fx, fy, cx, cy in [`Px`] raw bits.
    k: [i32; 4],
    /// 2⁶⁰ / fx and 2⁶⁰ / fy as raw i64 (1/px in Q44 after the Px scale is removed).
    inv_f: [i64; 2],
    readout: Duration,
    direction: ReadoutDirection,
    /// k1, k2 in Q30.
    dist: [i32; 2],
    /// The largest r² (Q28) at which the lens polynomial is still monotonic, capped at
    /// [`MAX_R2`].
    r2_max: i64,
}

/// 2⁶⁰, the numerator of the reciprocal focal lengths.
const INV_F_ONE: i64 = 1 << 60;

impl Camera {
    /// Checks `c` and converts it to fixed point.
    pub fn new(c: &CameraConfig) -> Result<Self, CameraError> {
        if c.width == 0 || c.height == 0 {
            return Err(CameraError::ZeroSize);
        }
        if c.width > MAX_DIMENSION || c.height > MAX_DIMENSION {
            return Err(CameraError::TooLarge);
        }
        let values = [
            c.fx,
            c.fy,
            c.cx,
            c.cy,
            c.readout_time,
            c.distortion[0],
            c.distortion[1],
        ];
        if values.iter().any(|v| !v.is_finite()) || c.frame_period.is_some_and(|p| !p.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        // fx below one pixel would make 1/fx overflow its Q format and is no camera.
        if c.fx < 1.0 || c.fy < 1.0 {
            return Err(CameraError::FocalLengthNotPositive);
        }
        if c.readout_time < 0.0 {
            return Err(CameraError::ReadoutNegative);
        }
        if c.readout_time >= 1.0 || c.frame_period.is_some_and(|p| c.readout_time >= p) {
            return Err(CameraError::ReadoutTooLong);
        }
        let [k1, k2] = c.distortion;
        if k1.abs() >= 2.0 || k2.abs() >= 2.0 {
            return Err(CameraError::DistortionOutOfRange);
        }
        // The lens polynomial r_d = r (1 + k1 r² + k2 r⁴) is monotonic while
        // 1 + 3 k1 u + 5 k2 u² > 0 (u = r²): the smallest positive root bounds u.
        let u_fold = smallest_positive_root(5.0 * k2, 3.0 * k1, 1.0).unwrap_or(f64::INFINITY);
        let u_max = u_fold.min(MAX_R2);
        // Undistort the frame corners (one-time, f64): each must come from a ray with
        // r² < u_max. Corners are the pixel edges, half a pixel beyond the centres.
        let (w, h) = (c.width as f64, c.height as f64);
        for (x, y) in [
            (-0.5, -0.5),
            (w - 0.5, -0.5),
            (-0.5, h - 0.5),
            (w - 0.5, h - 0.5),
        ] {
            let (xd, yd) = ((x - c.cx) / c.fx, (y - c.cy) / c.fy);
            let rd = sqrt(xd * xd + yd * yd);
            match undistort_radius(rd, k1, k2, sqrt(u_max)) {
                Some(r) if r * r < u_max => {}
                _ => return Err(CameraError::FieldOfViewTooWide),
            }
        }
        let px = |v: f64| f64_to_raw(v, PX_FRAC);
        let k = [px(c.fx), px(c.fy), px(c.cx), px(c.cy)];
        Ok(Self {
            width: c.width as u16,
            height: c.height as u16,
            k,
            inv_f: [INV_F_ONE / k[0] as i64, INV_F_ONE / k[1] as i64],
            readout: Duration::from_secs_f64(c.readout_time),
            direction: c.direction,
            dist: [f64_to_raw(k1, 30), f64_to_raw(k2, 30)],
            r2_max: (u_max * (1u64 << NORM_FRAC) as f64) as i64,
        })
    }

    /// Image width, px.
    pub const fn width(&self) -> u32 {
        self.width as u32
    }

    /// Image height, px.
    pub const fn height(&self) -> u32 {
        self.height as u32
    }

    /// fx, fy, cx, cy as [`Px`].
    pub fn intrinsics(&self) -> [Px; 4] {
        self.k.map(Px::from_bits)
    }

    /// fx, fy, cx, cy as raw [`Px`] bits.
    pub(crate) const fn k_raw(&self) -> [i32; 4] {
        self.k
    }

    /// 2⁶⁰ / f_x and 2⁶⁰ / f_y for the raw [`Px`] focal lengths (1/f per px in Q44).
    pub(crate) const fn inv_f_raw(&self) -> [i64; 2] {
        self.inv_f
    }

    /// The readout time.
    pub const fn readout_time(&self) -> Duration {
        self.readout
    }

    /// The readout direction.
    pub const fn direction(&self) -> ReadoutDirection {
        self.direction
    }

    /// k1, k2 in [`Q30`].
    pub fn distortion(&self) -> [Q30; 2] {
        self.dist.map(Q30::from_bits)
    }

    /// Whether the lens bends rays (k1 or k2 not zero): the knot-based meshes hold for
    /// pinhole cameras only.
    pub fn has_distortion(&self) -> bool {
        self.dist.iter().any(|&k| k != 0)
    }

    /// The capture instant of (fractional) row `y` ([`Px`] raw bits) of a frame whose
    /// first-read row starts at `t_frame`: DESIGN.md's t_frame + readout·y/height.
    ///
    /// Rows beyond the frame (the source of an output pixel near the edge can lie
    /// outside) are extrapolated linearly up to [`ROW_TIME_MARGIN`] rows and clamped
    /// there. The extrapolation keeps the mapping smooth across the frame edge, so a
    /// mesh cell that straddles it interpolates as well as any other (a clamp at the edge
    /// itself would put a kink of the rolling-shutter stretch 1/(1 − c) there: 1.4 px of
    /// bilinear error at 10 rad/s); the outer clamp bounds the instants a frame needs,
    /// [`Self::lookup_span`].
    pub fn row_time(&self, t_frame: Instant, y: i32) -> Instant {
        let h = self.height as i64;
        let y = self.timed_row(y);
        let rows = match self.direction {
            ReadoutDirection::TopToBottom => y,
            ReadoutDirection::BottomToTop => ((h - 1) << PX_FRAC) - y,
        };
        // readout < 1 s < 2^30 ns and |rows| < 2^14 · 2^16: the product is below 2^60; the
        // divisor H·2^16 ≤ 2^29 (`div_i64_u32`: no 64-bit division on a Cortex-M).
        let dt = div_i64_u32(self.readout.nanos() * rows, (h << PX_FRAC) as u32);
        t_frame + Duration::from_nanos(dt)
    }

    /// The earliest and latest instants a warp of the frame starting at `t_frame` looks
    /// up: the row times of rows −[`ROW_TIME_MARGIN`] and height − 1 + [`ROW_TIME_MARGIN`].
    /// The orientation source must cover this span.
    pub fn lookup_span(&self, t_frame: Instant) -> (Instant, Instant) {
        let h = self.height as i32;
        let m = ROW_TIME_MARGIN as i32;
        let a = self.row_time(t_frame, -m << PX_FRAC);
        let b = self.row_time(t_frame, (h - 1 + m) << PX_FRAC);
        (a.min(b), a.max(b))
    }

    /// Row `y` ([`Px`] raw) clamped to the rows [`Self::row_time`] extrapolates to,
    /// [−[`ROW_TIME_MARGIN`], H − 1 + [`ROW_TIME_MARGIN`]]: rows that clamp alike have
    /// the same instant.
    pub fn timed_row(&self, y: i32) -> i64 {
        let m = (ROW_TIME_MARGIN as i64) << PX_FRAC;
        (y as i64).clamp(-m, (((self.height as i64) - 1) << PX_FRAC) + m)
    }

    /// The instants of the first-read and the last-read rows.
    pub fn readout_span(&self, t_frame: Instant) -> (Instant, Instant) {
        let h = self.height as i64;
        let last = self.readout.nanos() * (h - 1) / h;
        (t_frame, t_frame + Duration::from_nanos(last))
    }

    /// The instant of row 0 (the top row), whichever the readout direction.
    pub fn top_row_time(&self, t_frame: Instant) -> Instant {
        self.row_time(t_frame, 0)
    }

    /// The output ray of pixel (x, y) ([`Px`] raw): K⁻¹ [x, y, 1] as raw i64 with
    /// [`NORM_FRAC`] fraction bits. Never overflows: |x − cx| < 2³² raw and 2⁶⁰/f < 2⁴⁴.
    pub(crate) fn ray(&self, x: i32, y: i32) -> [i64; 3] {
        // (Δ·2^16)·(2^60/(f·2^16)) = (Δ/f)·2^60, shifted by 32 to Q28. For pixels of the
        // frame and its mesh margin |Δ/f| < 4, so the product is below 2^62; the
        // saturating multiply turns anything larger into a clamp, never a wrap.
        let n = |p: i32, c: i32, inv: i64| {
            round_shift_i64((p as i64 - c as i64).saturating_mul(inv), 32)
        };
        [
            n(x, self.k[2], self.inv_f[0]),
            n(y, self.k[3], self.inv_f[1]),
            1 << NORM_FRAC,
        ]
    }

    /// Projects a camera-frame direction (raw Q30 unit vector) through the lens to a
    /// source pixel ([`Px`] raw bits), returning whether the ray is inside the range the
    /// lens model covers (in front, within 70.5° of the axis, inside the monotonic range).
    ///
    /// Out-of-range rays still get finite, continuous coordinates: z is clamped to 1/3
    /// and r² to the model's limit, so that interpolation next to a frame edge stays sane.
    pub(crate) fn project(&self, d: [i32; 3]) -> ([i32; 2], bool) {
        let mut in_range = true;
        let z_min = (1i64 << 30) / 3;
        let mut z = d[2] as i64;
        if z < z_min {
            z = z_min;
            in_range = false;
        }
        // x/z in Q28: |d| ≤ 2^30 (unit vector), z ≥ 2^30/3, so |x/z| < 3·2^28 < 2^30.
        // z ∈ [2^30/3, 2^30]: a 32-bit divisor (`div_i64_u32`: no 64-bit division on a
        // Cortex-M).
        let xn = div_i64_u32((d[0] as i64) << NORM_FRAC, z as u32);
        let yn = div_i64_u32((d[1] as i64) << NORM_FRAC, z as u32);
        // r² in Q28: each square < 2^60.
        let mut r2 = round_shift_i64(xn * xn, NORM_FRAC) + round_shift_i64(yn * yn, NORM_FRAC);
        if r2 > self.r2_max {
            r2 = self.r2_max;
            in_range = false;
        }
        // s = 1 + r² (k1 + k2 r²) in Q24: r² ≤ 8 is < 2^27 in Q24, k < 2^31 (Q30):
        // k2·r² < 2^58 → Q24 < 2^28; (k1 + ·) < 2^29; · r² < 2^56 → Q24 < 2^32.
        let r2_24 = round_shift_i64(r2, NORM_FRAC - 24);
        let t = round_shift_i64(self.dist[1] as i64 * r2_24, 30);
        let inner = round_shift_i64(self.dist[0] as i64, 30 - 24) + t;
        let s = (1i64 << 24) + round_shift_i64(inner * r2_24, 24);
        // x_d = x s in Q28: |x| < 2^30, |s| < 2^32 → product < 2^62.
        let xd = round_shift_i64(xn.saturating_mul(s), 24);
        let yd = round_shift_i64(yn.saturating_mul(s), 24);
        // pixel = f x_d + c in Px: f < 2^31 raw (Q16), x_d < 2^36 (Q28): saturate.
        let px = |f: i32, n: i64, c: i32| {
            let v = round_shift_i64((f as i64).saturating_mul(n), NORM_FRAC);
            sat32_i64(v.saturating_add(c as i64))
        };
        (
            [px(self.k[0], xd, self.k[2]), px(self.k[1], yd, self.k[3])],
            in_range,
        )
    }

    /// Whether a source pixel ([`Px`] raw) lies on the sensor: within the pixel edges
    /// [−0.5, width − 0.5] × [−0.5, height − 0.5].
    ///
    /// In i32 (a per-vertex test): a dimension ≤ [`MAX_DIMENSION`] = 2¹³ px is below
    /// 2²⁹ in Px raw.
    pub fn contains(&self, p: [i32; 2]) -> bool {
        let half = 1i32 << (PX_FRAC - 1);
        let inside = |v: i32, n: u16| v >= -half && v <= ((n as i32) << PX_FRAC) - half;
        inside(p[0], self.width) && inside(p[1], self.height)
    }
}

#[inline(always)]
fn round_shift_i64(x: i64, s: u32) -> i64 {
    if s == 0 {
        x
    } else {
        crate::math::q::round_shift(x, s)
    }
}

#[inline(always)]
fn sat32_i64(x: i64) -> i32 {
    crate::math::q::sat32(x)
}

/// The smallest positive root of a u² + b u + c (c > 0), if any.
fn smallest_positive_root(a: f64, b: f64, c: f64) -> Option<f64> {
    if a == 0.0 {
        return if b < 0.0 { Some(-c / b) } else { None };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = sqrt(disc);
    let roots = [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)];
    roots
        .into_iter()
        .filter(|r| *r > 0.0)
        .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.min(r))))
}

/// The undistorted radius r with r (1 + k1 r² + k2 r⁴) = rd on [0, r_max], by bisection
/// (the function is increasing there); `None` when rd is beyond the image of r_max.
fn undistort_radius(rd: f64, k1: f64, k2: f64, r_max: f64) -> Option<f64> {
    let f = |r: f64| r * (1.0 + k1 * r * r + k2 * r * r * r * r);
    if f(r_max) <= rd {
        return None;
    }
    let (mut lo, mut hi) = (0.0, r_max);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < rd {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// √x for x ≥ 0 by Newton's method (core has no f64::sqrt).
fn sqrt(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let mut r = if x > 1.0 { x } else { 1.0 };
    for _ in 0..200 {
        let n = 0.5 * (r + x / r);
        if n >= r {
            break;
        }
        r = n;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> CameraConfig {
        let mut c = CameraConfig::pinhole(1920, 1080, 1000.0, 1000.0, 959.5, 539.5);
        c.readout_time = 0.02;
        c.frame_period = Some(1.0 / 30.0);
        c
    }

    #[test]
    fn out_of_range_cameras_are_errors() {
        let e = |f: fn(&mut CameraConfig)| {
            let mut c = cfg();
            f(&mut c);
            Camera::new(&c).err()
        };
        assert_eq!(e(|_| {}), None);
        assert_eq!(e(|c| c.width = 0), Some(CameraError::ZeroSize));
        assert_eq!(e(|c| c.height = 9000), Some(CameraError::TooLarge));
        assert_eq!(e(|c| c.fx = 0.0), Some(CameraError::FocalLengthNotPositive));
        assert_eq!(
            e(|c| c.fy = -500.0),
            Some(CameraError::FocalLengthNotPositive)
        );
        assert_eq!(e(|c| c.cx = f64::NAN), Some(CameraError::NotFinite));
        assert_eq!(
            e(|c| c.readout_time = -0.001),
            Some(CameraError::ReadoutNegative)
        );
        assert_eq!(
            e(|c| c.readout_time = 0.04),
            Some(CameraError::ReadoutTooLong)
        );
        assert_eq!(
            e(|c| {
                c.frame_period = None;
                c.readout_time = 1.0
            }),
            Some(CameraError::ReadoutTooLong)
        );
        assert_eq!(
            e(|c| c.distortion = [2.5, 0.0]),
            Some(CameraError::DistortionOutOfRange)
        );
        // 1920 px at f = 200 px: the corners are 79° off axis.
        assert_eq!(
            e(|c| {
                c.fx = 200.0;
                c.fy = 200.0
            }),
            Some(CameraError::FieldOfViewTooWide)
        );
        // A strong barrel whose polynomial folds before the frame corner.
        assert_eq!(
            e(|c| c.distortion = [-0.6, 0.0]),
            Some(CameraError::FieldOfViewTooWide)
        );
    }

    #[test]
    fn row_times_follow_design_md_and_extrapolate_then_clamp() {
        let cam = Camera::new(&cfg()).unwrap();
        let t0 = Instant::from_nanos(1_000_000_000);
        let px = |y: f64| (y * 65536.0) as i32;
        assert_eq!(cam.row_time(t0, 0), t0);
        // Row 540: 20 ms · 540/1080 = 10 ms.
        assert_eq!(cam.row_time(t0, px(540.0)).nanos(), 1_010_000_000);
        // Row 1079.5 (half a row below the last centre): 20 ms · 1079.5/1080.
        assert_eq!(
            cam.row_time(t0, px(1079.5)).nanos(),
            1_000_000_000 + 19_990_740
        );
        // Beyond the frame: extrapolated by 64 rows, then clamped.
        assert_eq!(cam.row_time(t0, px(-10.0)).nanos(), 1_000_000_000 - 185_185);
        assert_eq!(cam.row_time(t0, px(-500.0)), cam.row_time(t0, px(-64.0)));
        let (a, b) = cam.lookup_span(t0);
        assert_eq!(a, cam.row_time(t0, px(-64.0)));
        assert_eq!(b, cam.row_time(t0, px(1079.0 + 64.0)));
        // Bottom to top: row 1079 is read first.
        let mut c = cfg();
        c.direction = ReadoutDirection::BottomToTop;
        let cam = Camera::new(&c).unwrap();
        assert_eq!(cam.row_time(t0, px(1079.0)), t0);
        assert_eq!(cam.row_time(t0, 0).nanos(), 1_000_000_000 + 19_981_481);
        assert_eq!(cam.top_row_time(t0), cam.row_time(t0, 0));
    }

    #[test]
    fn projection_is_the_pinhole_plus_the_lens() {
        let mut c = cfg();
        c.distortion = [-0.1, 0.02];
        let cam = Camera::new(&c).unwrap();
        // Ray (0.3, −0.2, 1), normalised.
        let n = (0.3f64 * 0.3 + 0.04 + 1.0).sqrt();
        let d = [0.3 / n, -0.2 / n, 1.0 / n].map(|v| (v * (1u64 << 30) as f64).round() as i32);
        let (p, ok) = cam.project(d);
        assert!(ok);
        let r2 = 0.13;
        let s = 1.0 - 0.1 * r2 + 0.02 * r2 * r2;
        let want = [1000.0 * 0.3 * s + 959.5, -1000.0 * 0.2 * s + 539.5];
        for k in 0..2 {
            assert!(
                (p[k] as f64 / 65536.0 - want[k]).abs() < 2e-4,
                "{p:?} {want:?}"
            );
        }
        // Behind the camera: marked, and still finite.
        let (_, ok) = cam.project([0, 0, -(1 << 30)]);
        assert!(!ok);
        assert!(cam.contains([-(1 << 15), (1079 << 16) + (1 << 15)]));
        assert!(!cam.contains([-(1 << 15) - 1, 0]));
    }
}
