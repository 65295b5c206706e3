//! From the IMU's measurement to the camera's angular velocity (DESIGN.md, "Gyro error
//! model" and "IMU to camera").
//!
//! The sensor model is ω_m = M ω_true + G∘a + b (+ noise), in IMU axes. The core
//! inverts it and rotates into camera axes:
//!
//! ```text
//! ω_c = C (ω_m − G∘a_m − b),   C = R_rot · P · M⁻¹
//! a_c = A a_m,                 A = R_rot · P
//! ```
//!
//! with M = I + diag(gyro_scale) + sym(gyro_cross_axis), P the signed permutation of
//! `imu_axes` and R_rot = exp(imu_rotation). C and A are computed once, in f64, when the
//! calibration is built; the per-sample work is two matrix–vector products in Q30.
//!
//! The optional first-order low-pass of the gyro (`gyro_lowpass` = τ) needs the previous
//! sample, so it is not part of this stateless map: [`Calibration::lowpass`] gives the
//! stateful inverse ([`LowpassInverse`]) to apply after [`Calibration::apply`], in time
//! order. τ is checked here with the rest of the configuration.

use crate::math::q::{round_shift, sat32};
use crate::math::{Accel, Mat3, Quat, Rate, Vec3, Q30};

use super::lowpass::{LowpassError, LowpassInverse};
use super::ImuSample;
use crate::time::Duration;

/// Errors of a calibration that cannot be applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CalibrationError {
    /// `imu_axes` is not three letters naming x, y, z once each.
    BadAxes,
    /// The gyro matrix M is singular or nearly so (|det M| < 0.5).
    SingularGyroMatrix,
    /// A value is NaN or infinite.
    NotFinite,
    /// imu_rotation is larger than π/2 per component (not a small extra rotation).
    RotationTooLarge,
    /// A calibrated matrix entry does not fit Q30's [−2, 2).
    OutOfRange,
    /// gyro_lowpass is not a time constant in [0, 0.1] s.
    Lowpass(LowpassError),
}

impl core::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Lowpass(e) => return write!(f, "{e}"),
            Self::BadAxes => "imu_axes must be three letters naming x, y and z once each (lower case negates)",
            Self::SingularGyroMatrix => "the gyro matrix M = I + diag(gyro_scale) + cross-axis terms is singular (|det M| < 0.5)",
            Self::NotFinite => "a calibration value is NaN or infinite",
            Self::RotationTooLarge => "imu_rotation exceeds pi/2 rad per component (it is a small correction after imu_axes)",
            Self::OutOfRange => "a calibrated matrix entry does not fit the Q30 range [-2, 2)",
        })
    }
}

impl core::error::Error for CalibrationError {}

/// The signed axis permutation P: camera axis c is measured by IMU axis `index[c]`,
/// negated when `negate[c]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ImuAxes {
    index: [u8; 3],
    negate: [bool; 3],
}

impl Default for ImuAxes {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl ImuAxes {
    /// "XYZ": IMU axes are camera axes.
    pub const IDENTITY: Self = Self {
        index: [0, 1, 2],
        negate: [false; 3],
    };

    /// Parses DESIGN.md's letters: "XYZ", "yXz", …; a lower-case letter negates.
    pub fn parse(s: &str) -> Result<Self, CalibrationError> {
        let b = s.as_bytes();
        if b.len() != 3 {
            return Err(CalibrationError::BadAxes);
        }
        let mut index = [0u8; 3];
        let mut negate = [false; 3];
        let mut seen = [false; 3];
        for (c, &ch) in b.iter().enumerate() {
            let (i, neg) = match ch {
                b'X' => (0, false),
                b'Y' => (1, false),
                b'Z' => (2, false),
                b'x' => (0, true),
                b'y' => (1, true),
                b'z' => (2, true),
                _ => return Err(CalibrationError::BadAxes),
            };
            if seen[i as usize] {
                return Err(CalibrationError::BadAxes);
            }
            seen[i as usize] = true;
            index[c] = i;
            negate[c] = neg;
        }
        Ok(Self { index, negate })
    }

    /// P as a matrix of 0 and ±1.
    pub fn matrix_f64(&self) -> [[f64; 3]; 3] {
        let mut p = [[0.0; 3]; 3];
        for c in 0..3 {
            p[c][self.index[c] as usize] = if self.negate[c] { -1.0 } else { 1.0 };
        }
        p
    }
}

/// Calibration values as configured (camera.toml or a fitted model), SI units, f64.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CalibrationConfig {
    /// Gyro bias b, rad/s, IMU axes.
    pub gyro_bias: [f64; 3],
    /// Diagonal of M − I.
    pub gyro_scale: [f64; 3],
    /// Symmetric off-diagonals of M: [xy, xz, yz].
    pub gyro_cross_axis: [f64; 3],
    /// Linear-acceleration sensitivity G, rad/s per m/s², IMU axes.
    pub g_sensitivity: [f64; 3],
    /// The axis mapping P.
    pub imu_axes: ImuAxes,
    /// Extra rotation after P, axis-angle, rad.
    pub imu_rotation: [f64; 3],
    /// Time constant τ of the gyro's first-order low-pass, s (0: none).
    pub gyro_lowpass: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            gyro_bias: [0.0; 3],
            gyro_scale: [0.0; 3],
            gyro_cross_axis: [0.0; 3],
            g_sensitivity: [0.0; 3],
            imu_axes: ImuAxes::IDENTITY,
            imu_rotation: [0.0; 3],
            gyro_lowpass: 0.0,
        }
    }
}

/// The calibration in fixed point, ready for the sample path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Calibration {
    /// C = R_rot · P · M⁻¹ (Q30).
    gyro_matrix: Mat3,
    /// A = R_rot · P (Q30).
    accel_matrix: Mat3,
    /// b in [`Rate`].
    bias: Vec3<Rate>,
    /// G in Q30 (rad/s per m/s²; physical values are ~10⁻⁴, resolution 10⁻⁹).
    g_sensitivity: Vec3<Q30>,
    /// Whether G is non-zero (skips three products per sample when it is).
    has_g: bool,
    /// The low-pass inverse in its initial state (τ in ns, see [`super::lowpass`]).
    lowpass: LowpassInverse,
}

impl Default for Calibration {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Calibration {
    /// The identity calibration: IMU axes are camera axes, no sensor errors.
    pub const IDENTITY: Self = Self {
        gyro_matrix: Mat3::IDENTITY,
        accel_matrix: Mat3::IDENTITY,
        bias: Vec3::<Rate>::ZERO,
        g_sensitivity: Vec3::<Q30>::ZERO,
        has_g: false,
        lowpass: LowpassInverse::OFF,
    };

    /// Builds the fixed-point calibration.
    pub fn new(cfg: &CalibrationConfig) -> Result<Self, CalibrationError> {
        let all = cfg
            .gyro_bias
            .iter()
            .chain(&cfg.gyro_scale)
            .chain(&cfg.gyro_cross_axis)
            .chain(&cfg.g_sensitivity)
            .chain(&cfg.imu_rotation);
        if all.clone().any(|v| !v.is_finite()) {
            return Err(CalibrationError::NotFinite);
        }
        if cfg
            .imu_rotation
            .iter()
            .any(|v| v.abs() > core::f64::consts::FRAC_PI_2)
        {
            return Err(CalibrationError::RotationTooLarge);
        }
        let [sx, sy, sz] = cfg.gyro_scale;
        let [xy, xz, yz] = cfg.gyro_cross_axis;
        let m = [[1.0 + sx, xy, xz], [xy, 1.0 + sy, yz], [xz, yz, 1.0 + sz]];
        let m_inv = inverse3(m).ok_or(CalibrationError::SingularGyroMatrix)?;
        // R_rot from the half-angle vector through the fixed-point exponential map
        // (no libm in a no_std core); its Q30 entries are exact to ~10⁻⁹.
        let half = cfg.imu_rotation.map(|v| v * 0.5);
        let r = Quat::exp(Vec3::<Q30>::from_f64(half)).to_mat3().to_f64();
        let rp = mul3(r, cfg.imu_axes.matrix_f64());
        let c = mul3(rp, m_inv);
        if c.iter().chain(&rp).flatten().any(|v| v.abs() >= 2.0) {
            return Err(CalibrationError::OutOfRange);
        }
        let has_g = cfg.g_sensitivity.iter().any(|&v| v != 0.0);
        let lowpass = LowpassInverse::new(cfg.gyro_lowpass).map_err(CalibrationError::Lowpass)?;
        Ok(Self {
            gyro_matrix: Mat3::from_f64(c),
            accel_matrix: Mat3::from_f64(rp),
            bias: Vec3::<Rate>::from_f64(cfg.gyro_bias),
            g_sensitivity: Vec3::<Q30>::from_f64(cfg.g_sensitivity),
            has_g,
            lowpass,
        })
    }

    /// A fresh inverse of the gyro's low-pass (τ = `gyro_lowpass`), to apply to the
    /// calibrated samples in time order; [`LowpassInverse::OFF`] when τ = 0.
    pub fn lowpass(&self) -> LowpassInverse {
        self.lowpass
    }

    /// The gyro matrix C (Q30).
    pub fn gyro_matrix(&self) -> Mat3 {
        self.gyro_matrix
    }

    /// Applies the calibration: a sample in IMU axes becomes one in camera axes.
    /// The magnetometer, when present, is rotated like the accelerometer.
    pub fn apply(&self, s: &ImuSample) -> ImuSample {
        let mut w = s.gyro.saturating_sub(self.bias);
        if let (true, Some(a)) = (self.has_g, s.accel) {
            // G∘a: Q30 × Q23 = Q53 → Rate Q25 by >> 28; |G| < 2, |a| < 256 so the
            // product is < 2^62.
            let g = self.g_sensitivity.to_bits();
            let ab = a.to_bits();
            let ga = Vec3::<Rate>::from_bits(
                [0, 1, 2].map(|i| sat32(round_shift(g[i] as i64 * ab[i] as i64, 28))),
            );
            w = w.saturating_sub(ga);
        }
        ImuSample {
            t: s.t,
            gyro: self.gyro_matrix.mul_vec(w),
            accel: s.accel.map(|a| self.accel_matrix.mul_vec(a)),
            mag: s.mag.map(|m| self.accel_matrix.mul_vec(m)),
        }
    }

    /// Applies only the gyro part to a rate (used where no sample is at hand).
    pub fn apply_rate(&self, w: Vec3<Rate>) -> Vec3<Rate> {
        self.gyro_matrix.mul_vec(w.saturating_sub(self.bias))
    }

    /// Rotates an accelerometer vector into camera axes.
    pub fn apply_accel(&self, a: Vec3<Accel>) -> Vec3<Accel> {
        self.accel_matrix.mul_vec(a)
    }
}

impl Calibration {
    /// Gyro bias in rad/s (as configured, quantised to [`Rate`]).
    pub fn gyro_bias(&self) -> Vec3<Rate> {
        self.bias
    }

    /// The calibration as its raw fixed-point values, to be compiled into firmware as a
    /// constant ([`Calibration::from_bits`]): `gyrowarp firmware-model` runs
    /// [`Calibration::new`] on the host, with its f64 arithmetic and checks, and writes
    /// these.
    pub const fn to_bits(&self) -> CalibrationBits {
        CalibrationBits {
            gyro_matrix: self.gyro_matrix.to_bits(),
            accel_matrix: self.accel_matrix.to_bits(),
            gyro_bias: self.bias.to_bits(),
            g_sensitivity: self.g_sensitivity.to_bits(),
            gyro_lowpass_ns: self.lowpass.tau().nanos(),
        }
    }

    /// The calibration from its raw values, in a constant: no f64 arithmetic on the
    /// target. Every bit pattern is a calibration the sample path can run (its products
    /// saturate); τ is clamped to the low-pass inverse's range.
    pub const fn from_bits(b: CalibrationBits) -> Self {
        let g = b.g_sensitivity;
        Self {
            gyro_matrix: Mat3::from_bits(b.gyro_matrix),
            accel_matrix: Mat3::from_bits(b.accel_matrix),
            bias: Vec3::<Rate>::from_bits(b.gyro_bias),
            g_sensitivity: Vec3::<Q30>::from_bits(g),
            has_g: g[0] != 0 || g[1] != 0 || g[2] != 0,
            lowpass: LowpassInverse::from_tau(Duration::from_nanos(b.gyro_lowpass_ns)),
        }
    }
}

/// A [`Calibration`]'s raw fixed-point values ([`Calibration::to_bits`],
/// [`Calibration::from_bits`]).
///
/// | field | format | range | resolution |
/// |---|---|---|---|
/// | `gyro_matrix` C = R_rot · P · M⁻¹, row-major | [`Q30`] raw | [−2, 2) | 2⁻³⁰ |
/// | `accel_matrix` A = R_rot · P, row-major | [`Q30`] raw | [−2, 2) | 2⁻³⁰ |
/// | `gyro_bias` b, IMU axes | [`Rate`] raw (I7F25) | [−64, 64) rad/s | 3.0·10⁻⁸ rad/s |
/// | `g_sensitivity` G, IMU axes | [`Q30`] raw | [−2, 2) rad/s per m/s² | 9.3·10⁻¹⁰ |
/// | `gyro_lowpass_ns` τ | ns | [0, 10⁸] (0.1 s) | 1 ns |
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CalibrationBits {
    /// C = R_rot · P · M⁻¹, Q30 raw, rows.
    pub gyro_matrix: [[i32; 3]; 3],
    /// A = R_rot · P, Q30 raw, rows.
    pub accel_matrix: [[i32; 3]; 3],
    /// b, [`Rate`] raw.
    pub gyro_bias: [i32; 3],
    /// G, Q30 raw.
    pub g_sensitivity: [i32; 3],
    /// τ of the gyro's first-order low-pass, ns (0: none).
    pub gyro_lowpass_ns: i64,
}

fn mul3(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

/// Inverse of a 3×3 matrix by cofactors; `None` when |det| < 0.5 (a gyro matrix is
/// within a few percent of the identity, so anything near singular is a configuration
/// error, not a sensor).
fn inverse3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let cof = [
        [c(1, 1, 2, 2), -c(1, 0, 2, 2), c(1, 0, 2, 1)],
        [-c(0, 1, 2, 2), c(0, 0, 2, 2), -c(0, 0, 2, 1)],
        [c(0, 1, 1, 2), -c(0, 0, 1, 2), c(0, 0, 1, 1)],
    ];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    if det.is_nan() || det.abs() < 0.5 {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            inv[i][j] = cof[j][i] / det;
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(g: [f64; 3], a: [f64; 3]) -> ImuSample {
        ImuSample::from_f64(0.0, g, Some(a), None)
    }

    #[test]
    fn axes_parse_and_map() {
        let p = ImuAxes::parse("yXz").unwrap().matrix_f64();
        assert_eq!(p, [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]);
        for bad in ["XXZ", "XY", "XYZW", "abc", "xyq"] {
            assert_eq!(ImuAxes::parse(bad), Err(CalibrationError::BadAxes), "{bad}");
        }
        let cal = Calibration::new(&CalibrationConfig {
            imu_axes: ImuAxes::parse("yXz").unwrap(),
            ..Default::default()
        })
        .unwrap();
        let out = cal.apply(&sample([1.0, 2.0, 3.0], [0.0, 0.0, 9.0]));
        assert_eq!(out.gyro.to_f64(), [-2.0, 1.0, -3.0]);
        assert_eq!(out.accel.unwrap().to_f64(), [0.0, 0.0, -9.0]);
    }

    #[test]
    fn inverts_the_sensor_model() {
        let cfg = CalibrationConfig {
            gyro_bias: [0.01, -0.02, 0.005],
            gyro_scale: [0.02, -0.01, 0.03],
            gyro_cross_axis: [0.004, -0.002, 0.001],
            g_sensitivity: [1e-4, -2e-4, 5e-5],
            ..Default::default()
        };
        let cal = Calibration::new(&cfg).unwrap();
        let w_true = [0.7, -1.3, 2.1];
        let a = [1.0, -2.0, 9.5];
        let [sx, sy, sz] = cfg.gyro_scale;
        let [xy, xz, yz] = cfg.gyro_cross_axis;
        let m = [[1.0 + sx, xy, xz], [xy, 1.0 + sy, yz], [xz, yz, 1.0 + sz]];
        let meas: [f64; 3] = core::array::from_fn(|i| {
            m[i][0] * w_true[0]
                + m[i][1] * w_true[1]
                + m[i][2] * w_true[2]
                + cfg.g_sensitivity[i] * a[i]
                + cfg.gyro_bias[i]
        });
        let out = cal.apply(&sample(meas, a)).gyro.to_f64();
        for i in 0..3 {
            assert!((out[i] - w_true[i]).abs() < 2e-7, "{out:?}");
        }
    }

    #[test]
    fn imu_rotation_rotates_about_its_axis() {
        let cal = Calibration::new(&CalibrationConfig {
            imu_rotation: [0.0, 0.0, 0.1],
            ..Default::default()
        })
        .unwrap();
        let out = cal.apply(&sample([1.0, 0.0, 0.0], [0.0; 3])).gyro.to_f64();
        assert!((out[0] - 0.1f64.cos()).abs() < 1e-7 && (out[1] - 0.1f64.sin()).abs() < 1e-7);
    }

    #[test]
    fn rejects_bad_configurations() {
        let bad = |cfg: CalibrationConfig| Calibration::new(&cfg).unwrap_err();
        assert_eq!(
            bad(CalibrationConfig {
                gyro_scale: [-1.0, 0.0, 0.0],
                ..Default::default()
            }),
            CalibrationError::SingularGyroMatrix
        );
        assert_eq!(
            bad(CalibrationConfig {
                gyro_bias: [f64::NAN, 0.0, 0.0],
                ..Default::default()
            }),
            CalibrationError::NotFinite
        );
        assert_eq!(
            bad(CalibrationConfig {
                imu_rotation: [2.0, 0.0, 0.0],
                ..Default::default()
            }),
            CalibrationError::RotationTooLarge
        );
        assert_eq!(
            bad(CalibrationConfig {
                gyro_lowpass: 0.5,
                ..Default::default()
            }),
            CalibrationError::Lowpass(LowpassError::OutOfRange)
        );
        let cal = Calibration::new(&CalibrationConfig {
            gyro_lowpass: 0.004,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(cal.lowpass().tau().nanos(), 4_000_000);
    }

    #[test]
    fn bits_round_trip_and_clamp_the_lowpass() {
        let cal = Calibration::new(&CalibrationConfig {
            gyro_bias: [0.01, -0.02, 0.005],
            gyro_scale: [0.02, -0.01, 0.03],
            g_sensitivity: [0.0, -2e-4, 0.0],
            imu_axes: ImuAxes::parse("yXz").unwrap(),
            imu_rotation: [0.05, -0.02, 0.3],
            gyro_lowpass: 0.004,
            ..Default::default()
        })
        .unwrap();
        let bits = cal.to_bits();
        assert_eq!(Calibration::from_bits(bits), cal);
        assert_eq!(bits.gyro_lowpass_ns, 4_000_000);
        // yXz: camera x = −IMU y, so A's first row is (0, −1, 0) rotated by R_rot.
        assert!(bits.accel_matrix[0][1] < -(1 << 29), "{bits:?}");
        assert_eq!(
            Calibration::from_bits(Calibration::IDENTITY.to_bits()),
            Calibration::IDENTITY
        );
        // G = 0 skips the G products; any non-zero entry turns them on.
        let g = CalibrationBits {
            g_sensitivity: [0, 0, 1],
            ..Calibration::IDENTITY.to_bits()
        };
        assert!(Calibration::from_bits(g).has_g && !Calibration::IDENTITY.has_g);
        // τ out of range is clamped, never a panic.
        for (ns, want) in [(-5, 0), (i64::MIN, 0), (i64::MAX, MAX_TAU_NS), (7, 7)] {
            let b = CalibrationBits {
                gyro_lowpass_ns: ns,
                ..bits
            };
            assert_eq!(Calibration::from_bits(b).lowpass().tau().nanos(), want);
        }
    }

    const MAX_TAU_NS: i64 = super::super::lowpass::MAX_TAU.nanos();
}
