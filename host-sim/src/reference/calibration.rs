//! IMU-to-camera calibration in f64: from a raw gyro/accelerometer sample in IMU axes on
//! the IMU clock to camera-axis rates, following docs/ALGORITHMS.md § Calibration and
//! § Time.
//!
//! The sensor model of DESIGN.md is ω_m = M ω_true + G∘a + b, so the calibration inverts it:
//!
//! ```text
//! ω_imu = M⁻¹ (ω_m − G∘a_m − b)
//! ω_c   = R_rot · P · ω_imu   = C (ω_m − G∘a_m − b),   C = R_rot · P · M⁻¹
//! a_c   = R_rot · P · a_m
//! ```
//!
//! The first-order gyro low-pass of the error model (`gyro_lowpass` = τ) is undone by the
//! filter runs ([`super::run_filter`]) with the first-order inverse u = y + τ ẏ, ẏ by the
//! backward difference of consecutive calibrated samples (the same discretisation as the
//! core's, so that `compare` measures arithmetic, not two approximations); the stateless
//! [`Calibration::apply`] only carries τ ([`Calibration::gyro_lowpass`]).

use std::fmt;
use std::str::FromStr;

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::dataset::CameraModel;

/// A bad `imu_axes` string (DESIGN.md: three letters naming the IMU axis that measures
/// camera x, y, z; a lower-case letter negates it).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ImuAxesError {
    /// The string does not have exactly three characters.
    #[error("imu_axes {0:?} must have exactly three letters (e.g. \"XYZ\", \"yXz\")")]
    WrongLength(String),
    /// A character is not one of x, y, z, X, Y, Z.
    #[error("imu_axes {text:?}: {letter:?} is not an axis letter (x, y, z, upper or lower case)")]
    NotAnAxis {
        /// The whole string.
        text: String,
        /// The offending character.
        letter: char,
    },
    /// An IMU axis is named twice, so the letters are not a permutation of xyz.
    #[error("imu_axes {text:?}: IMU axis {axis:?} is named twice (need a permutation of x, y, z)")]
    Repeated {
        /// The whole string.
        text: String,
        /// The repeated axis, lower case.
        axis: char,
    },
}

/// The signed axis permutation P of `imu_axes`: row c (camera axis x, y, z) has ±1 in
/// the column of the IMU axis named by letter c; lower case negates.
///
/// `"XYZ"` is the identity; `"yXz"` means camera x = −IMU y, camera y = +IMU x,
/// camera z = −IMU z. Every signed permutation is accepted, including improper ones
/// (det P = −1, e.g. `"yXz"` itself): the contract defines P by the letters alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImuAxes {
    /// For camera axis c: the IMU axis index (0 = x, 1 = y, 2 = z) that measures it.
    source: [usize; 3],
    /// For camera axis c: true when the IMU axis is negated (lower-case letter).
    negated: [bool; 3],
}

impl ImuAxes {
    /// The identity mapping `"XYZ"`.
    pub const IDENTITY: ImuAxes = ImuAxes {
        source: [0, 1, 2],
        negated: [false; 3],
    };

    /// The matrix P (ω_cam = P ω_imu before the small rotation R_rot).
    pub fn matrix(&self) -> Matrix3<f64> {
        let mut p = Matrix3::zeros();
        for c in 0..3 {
            p[(c, self.source[c])] = if self.negated[c] { -1.0 } else { 1.0 };
        }
        p
    }

    /// For camera axis `c` (0..3): the IMU axis index measuring it and whether it is negated.
    pub fn source(&self, c: usize) -> (usize, bool) {
        (self.source[c], self.negated[c])
    }
}

impl Default for ImuAxes {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl FromStr for ImuAxes {
    type Err = ImuAxesError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let letters: Vec<char> = text.chars().collect();
        if letters.len() != 3 {
            return Err(ImuAxesError::WrongLength(text.to_owned()));
        }
        let mut source = [0usize; 3];
        let mut negated = [false; 3];
        let mut seen = [false; 3];
        for (c, &letter) in letters.iter().enumerate() {
            let (axis, neg) = match letter {
                'X' => (0, false),
                'Y' => (1, false),
                'Z' => (2, false),
                'x' => (0, true),
                'y' => (1, true),
                'z' => (2, true),
                _ => {
                    return Err(ImuAxesError::NotAnAxis {
                        text: text.to_owned(),
                        letter,
                    })
                }
            };
            if seen[axis] {
                return Err(ImuAxesError::Repeated {
                    text: text.to_owned(),
                    axis: ['x', 'y', 'z'][axis],
                });
            }
            seen[axis] = true;
            source[c] = axis;
            negated[c] = neg;
        }
        Ok(ImuAxes { source, negated })
    }
}

impl fmt::Display for ImuAxes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in 0..3 {
            let upper = ['X', 'Y', 'Z'][self.source[c]];
            let letter = if self.negated[c] {
                upper.to_ascii_lowercase()
            } else {
                upper
            };
            write!(f, "{letter}")?;
        }
        Ok(())
    }
}

/// Why a [`CameraModel`] cannot become a [`Calibration`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// `imu_axes` is not a signed permutation of xyz.
    #[error(transparent)]
    ImuAxes(#[from] ImuAxesError),
    /// M = I + diag(gyro_scale) + sym(gyro_cross_axis) has no inverse, so the gyro
    /// model cannot be inverted.
    #[error("gyro matrix M = I + diag(gyro_scale) + sym(gyro_cross_axis) is singular: {0:?}")]
    SingularGyroMatrix([[f64; 3]; 3]),
    /// A value of the model is NaN or infinite.
    #[error("calibration value {0} is not finite")]
    NotFinite(&'static str),
}

/// Camera clock to IMU clock: t_imu = t_cam (1 + clock_drift) + time_offset (DESIGN.md,
/// ALGORITHMS.md § Time). Seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimeMap {
    /// IMU timestamp − camera timestamp of the same instant, s.
    pub time_offset: f64,
    /// Clock drift ε (dimensionless).
    pub clock_drift: f64,
}

impl TimeMap {
    /// t_imu = t_cam (1 + ε) + time_offset.
    pub fn t_imu(&self, t_cam: f64) -> f64 {
        t_cam * (1.0 + self.clock_drift) + self.time_offset
    }

    /// The inverse map: t_cam = (t_imu − time_offset) / (1 + ε).
    pub fn t_cam(&self, t_imu: f64) -> f64 {
        (t_imu - self.time_offset) / (1.0 + self.clock_drift)
    }
}

/// Anything that maps a camera instant to the IMU clock (a [`TimeMap`] or a whole
/// [`Calibration`]).
pub trait ImuClock {
    /// The IMU-clock instant (s) of camera instant `t_cam` (s).
    fn t_imu(&self, t_cam: f64) -> f64;
}

impl ImuClock for TimeMap {
    fn t_imu(&self, t_cam: f64) -> f64 {
        TimeMap::t_imu(self, t_cam)
    }
}

impl ImuClock for Calibration {
    fn t_imu(&self, t_cam: f64) -> f64 {
        self.time.t_imu(t_cam)
    }
}

/// The IMU-to-camera calibration of ALGORITHMS.md, with the combined matrix
/// C = R_rot · P · M⁻¹ computed once. `Default` is the identity calibration (no bias,
/// M = I, `"XYZ"`, no rotation, no time offset or drift).
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    time: TimeMap,
    bias: Vector3<f64>,
    g_sensitivity: Vector3<f64>,
    gyro_matrix: Matrix3<f64>,
    gyro_matrix_inv: Matrix3<f64>,
    axes: ImuAxes,
    rotation: Rotation3<f64>,
    /// R_ci = R_rot · P: IMU axes to camera axes (applied to the accelerometer).
    imu_to_camera: Matrix3<f64>,
    /// C = R_rot · P · M⁻¹ (applied to the bias- and g-corrected gyro).
    combined: Matrix3<f64>,
    /// τ of the gyro's first-order low-pass, s (0: none).
    gyro_lowpass: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            time: TimeMap::default(),
            bias: Vector3::zeros(),
            g_sensitivity: Vector3::zeros(),
            gyro_matrix: Matrix3::identity(),
            gyro_matrix_inv: Matrix3::identity(),
            axes: ImuAxes::IDENTITY,
            rotation: Rotation3::identity(),
            imu_to_camera: Matrix3::identity(),
            combined: Matrix3::identity(),
            gyro_lowpass: 0.0,
        }
    }
}

fn finite3(v: [f64; 3], name: &'static str) -> Result<Vector3<f64>, CalibrationError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(CalibrationError::NotFinite(name))
    }
}

fn finite(v: f64, name: &'static str) -> Result<f64, CalibrationError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CalibrationError::NotFinite(name))
    }
}

/// M = I + diag(scale) + sym(cross), cross = [xy, xz, yz] placed symmetrically.
pub fn gyro_matrix(scale: [f64; 3], cross: [f64; 3]) -> Matrix3<f64> {
    let [sx, sy, sz] = scale;
    let [xy, xz, yz] = cross;
    Matrix3::new(
        1.0 + sx,
        xy,
        xz, //
        xy,
        1.0 + sy,
        yz, //
        xz,
        yz,
        1.0 + sz,
    )
}

impl Calibration {
    /// The calibration described by the effect keys of a camera model; absent keys take
    /// their neutral value (zero bias, unit M, `"XYZ"`, no rotation, no offset or drift).
    pub fn from_camera_model(model: &CameraModel) -> Result<Self, CalibrationError> {
        let axes = match &model.imu_axes {
            Some(text) => text.parse::<ImuAxes>()?,
            None => ImuAxes::IDENTITY,
        };
        let time = TimeMap {
            time_offset: finite(model.time_offset.unwrap_or(0.0), "time_offset")?,
            clock_drift: finite(model.clock_drift.unwrap_or(0.0), "clock_drift")?,
        };
        let bias = finite3(model.gyro_bias.unwrap_or([0.0; 3]), "gyro_bias")?;
        let g_sensitivity = finite3(model.g_sensitivity.unwrap_or([0.0; 3]), "g_sensitivity")?;
        let scale = finite3(model.gyro_scale.unwrap_or([0.0; 3]), "gyro_scale")?;
        let cross = finite3(model.gyro_cross_axis.unwrap_or([0.0; 3]), "gyro_cross_axis")?;
        let rotation_vec = finite3(model.imu_rotation.unwrap_or([0.0; 3]), "imu_rotation")?;
        let tau = finite(model.gyro_lowpass.unwrap_or(0.0), "gyro_lowpass")?;
        let mut cal = Self::from_parts(
            time,
            bias,
            g_sensitivity,
            gyro_matrix(scale.into(), cross.into()),
            axes,
            rotation_vec,
        )?;
        cal.gyro_lowpass = tau;
        Ok(cal)
    }

    /// τ of the gyro's first-order low-pass that the filter runs undo, s.
    pub fn gyro_lowpass(&self) -> f64 {
        self.gyro_lowpass
    }

    /// A calibration from its parts: time map, gyro bias b (rad/s, IMU axes),
    /// g-sensitivity G (rad/s per m/s², per IMU axis), gyro matrix M, axis mapping P and
    /// the axis-angle vector of R_rot (rad; rotation by |r| about r/|r|).
    pub fn from_parts(
        time: TimeMap,
        bias: Vector3<f64>,
        g_sensitivity: Vector3<f64>,
        gyro_matrix: Matrix3<f64>,
        axes: ImuAxes,
        imu_rotation: Vector3<f64>,
    ) -> Result<Self, CalibrationError> {
        let gyro_matrix_inv = gyro_matrix
            .try_inverse()
            .filter(|inv| inv.iter().all(|x| x.is_finite()))
            .ok_or_else(|| CalibrationError::SingularGyroMatrix(gyro_matrix.into()))?;
        // R_rot = exp([r]×): the rotation by angle |r| about r/|r| (Rodrigues). In the
        // contract's half-angle quaternion notation that is exp(r / 2).
        let rotation = Rotation3::new(imu_rotation);
        let imu_to_camera = rotation.matrix() * axes.matrix();
        let combined = imu_to_camera * gyro_matrix_inv;
        Ok(Calibration {
            time,
            bias,
            g_sensitivity,
            gyro_matrix,
            gyro_matrix_inv,
            axes,
            rotation,
            imu_to_camera,
            combined,
            gyro_lowpass: 0.0,
        })
    }

    /// Calibrates one sample (IMU axes, rad/s and m/s²) to camera axes:
    /// ω_c = C (ω_m − G∘a_m − b) and a_c = R_rot P a_m. Without an accelerometer the
    /// g-sensitivity term is skipped and a_c is `None`.
    pub fn apply(&self, gyro: [f64; 3], accel: Option<[f64; 3]>) -> ([f64; 3], Option<[f64; 3]>) {
        let (w, a) = self.apply_vec(Vector3::from(gyro), accel.map(Vector3::from));
        (w.into(), a.map(Into::into))
    }

    /// [`Calibration::apply`] on nalgebra vectors.
    pub fn apply_vec(
        &self,
        gyro: Vector3<f64>,
        accel: Option<Vector3<f64>>,
    ) -> (Vector3<f64>, Option<Vector3<f64>>) {
        // Bias and g-sensitivity are physical errors of the IMU's own axes, so they are
        // removed in IMU axes, before M⁻¹ and the axis mapping.
        let mut corrected = gyro - self.bias;
        if let Some(a) = accel {
            corrected -= self.g_sensitivity.component_mul(&a);
        }
        let omega_c = self.combined * corrected;
        let accel_c = accel.map(|a| self.imu_to_camera * a);
        (omega_c, accel_c)
    }

    /// t_imu = t_cam (1 + clock_drift) + time_offset.
    pub fn t_imu(&self, t_cam: f64) -> f64 {
        self.time.t_imu(t_cam)
    }

    /// The camera-to-IMU time map.
    pub fn time_map(&self) -> TimeMap {
        self.time
    }

    /// Gyro bias b, rad/s, IMU axes.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// g-sensitivity G, rad/s per m/s², per IMU axis.
    pub fn g_sensitivity(&self) -> Vector3<f64> {
        self.g_sensitivity
    }

    /// The gyro matrix M = I + diag(gyro_scale) + sym(gyro_cross_axis).
    pub fn gyro_matrix(&self) -> Matrix3<f64> {
        self.gyro_matrix
    }

    /// M⁻¹.
    pub fn gyro_matrix_inv(&self) -> Matrix3<f64> {
        self.gyro_matrix_inv
    }

    /// The axis mapping P.
    pub fn axes(&self) -> ImuAxes {
        self.axes
    }

    /// R_rot, the small extra rotation after the axis mapping.
    pub fn rotation(&self) -> Rotation3<f64> {
        self.rotation
    }

    /// R_rot · P: IMU axes to camera axes (what the accelerometer goes through).
    pub fn imu_to_camera(&self) -> Matrix3<f64> {
        self.imu_to_camera
    }

    /// C = R_rot · P · M⁻¹: what the bias- and g-corrected gyro goes through.
    pub fn combined_matrix(&self) -> Matrix3<f64> {
        self.combined
    }
}

impl TryFrom<&CameraModel> for Calibration {
    type Error = CalibrationError;

    fn try_from(model: &CameraModel) -> Result<Self, Self::Error> {
        Calibration::from_camera_model(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn model() -> CameraModel {
        CameraModel {
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 500.0,
            cx: 319.5,
            cy: 239.5,
            readout_time: 0.0,
            time_offset: None,
            clock_drift: None,
            gyro_bias: None,
            gyro_scale: None,
            gyro_cross_axis: None,
            imu_axes: None,
            imu_rotation: None,
            gyro_lowpass: None,
            g_sensitivity: None,
            distortion: None,
            fitted: Vec::new(),
        }
    }

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) {
        for i in 0..3 {
            assert!((a[i] - b[i]).abs() <= tol, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn default_is_identity() {
        let cal = Calibration::default();
        let (w, a) = cal.apply([0.1, -0.2, 0.3], Some([1.0, 2.0, 9.0]));
        assert_eq!(w, [0.1, -0.2, 0.3]);
        assert_eq!(a, Some([1.0, 2.0, 9.0]));
        assert_eq!(cal, Calibration::from_camera_model(&model()).unwrap());
    }

    #[test]
    fn imu_axes_y_big_x_z_maps_as_documented() {
        // "yXz": camera x = −IMU y, camera y = +IMU x, camera z = −IMU z.
        let axes: ImuAxes = "yXz".parse().unwrap();
        assert_eq!(axes.to_string(), "yXz");
        let mut m = model();
        m.imu_axes = Some("yXz".into());
        let cal = Calibration::from_camera_model(&m).unwrap();
        let (w, a) = cal.apply([1.0, 2.0, 3.0], Some([4.0, 5.0, 6.0]));
        assert_eq!(w, [-2.0, 1.0, -3.0]);
        assert_eq!(a, Some([-5.0, 4.0, -6.0]));
        assert_eq!(
            axes.matrix(),
            Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
        );
        // Another permutation: camera x = IMU z, y = IMU x, z = −IMU y.
        let axes: ImuAxes = "ZXy".parse().unwrap();
        assert_eq!(
            axes.matrix() * Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(3.0, 1.0, -2.0)
        );
    }

    #[test]
    fn bad_imu_axes_are_errors() {
        assert!(matches!(
            "XY".parse::<ImuAxes>(),
            Err(ImuAxesError::WrongLength(_))
        ));
        assert!(matches!(
            "XYZX".parse::<ImuAxes>(),
            Err(ImuAxesError::WrongLength(_))
        ));
        assert!(matches!(
            "".parse::<ImuAxes>(),
            Err(ImuAxesError::WrongLength(_))
        ));
        assert!(matches!(
            "XYW".parse::<ImuAxes>(),
            Err(ImuAxesError::NotAnAxis { letter: 'W', .. })
        ));
        assert!(matches!(
            "XxZ".parse::<ImuAxes>(),
            Err(ImuAxesError::Repeated { axis: 'x', .. })
        ));
        let mut m = model();
        m.imu_axes = Some("XYY".into());
        assert!(matches!(
            Calibration::from_camera_model(&m),
            Err(CalibrationError::ImuAxes(ImuAxesError::Repeated { .. }))
        ));
    }

    #[test]
    fn gyro_matrix_inverse_undoes_scale_and_cross_axis() {
        let scale = [0.02, -0.03, 0.05];
        let cross = [0.004, -0.002, 0.006];
        let mut m = model();
        m.gyro_scale = Some(scale);
        m.gyro_cross_axis = Some(cross);
        let cal = Calibration::from_camera_model(&m).unwrap();
        let mm = cal.gyro_matrix();
        // The matrix is laid out as documented: diagonal 1 + scale, [xy, xz, yz] symmetric.
        assert_eq!(mm[(0, 0)], 1.02);
        assert_eq!(mm[(1, 1)], 1.0 - 0.03);
        assert_eq!(mm[(0, 1)], 0.004);
        assert_eq!(mm[(1, 0)], 0.004);
        assert_eq!(mm[(0, 2)], -0.002);
        assert_eq!(mm[(2, 0)], -0.002);
        assert_eq!(mm[(1, 2)], 0.006);
        assert_eq!(mm[(2, 1)], 0.006);
        let truth = Vector3::new(0.7, -1.1, 2.3);
        let measured = mm * truth;
        // Pure scale on x: 1.02 · 0.7 (+ cross terms) — check a hand-computed component.
        assert!((measured.x - (1.02 * 0.7 + 0.004 * -1.1 - 0.002 * 2.3)).abs() < 1e-15);
        let (w, _) = cal.apply(measured.into(), None);
        close(w, truth.into(), 1e-14);
        // A pure diagonal scale inverts to the reciprocal.
        let mut m = model();
        m.gyro_scale = Some([1.0, 0.0, -0.5]); // M = diag(2, 1, 0.5)
        let cal = Calibration::from_camera_model(&m).unwrap();
        let (w, _) = cal.apply([2.0, 3.0, 4.0], None);
        close(w, [1.0, 3.0, 8.0], 1e-15);
    }

    #[test]
    fn singular_gyro_matrix_is_an_error() {
        let mut m = model();
        m.gyro_scale = Some([-1.0, 0.0, 0.0]);
        assert!(matches!(
            Calibration::from_camera_model(&m),
            Err(CalibrationError::SingularGyroMatrix(_))
        ));
    }

    #[test]
    fn imu_rotation_rotates_vectors() {
        // 90° about camera z after the mapping: x → y, y → −x.
        let mut m = model();
        m.imu_rotation = Some([0.0, 0.0, FRAC_PI_2]);
        let cal = Calibration::from_camera_model(&m).unwrap();
        let (w, a) = cal.apply([1.0, 0.0, 0.0], Some([0.0, 1.0, 0.0]));
        close(w, [0.0, 1.0, 0.0], 1e-15);
        close(a.unwrap(), [-1.0, 0.0, 0.0], 1e-15);
        // Rotation applied after the axis mapping: "yXz" then 90° about z.
        m.imu_axes = Some("yXz".into());
        let cal = Calibration::from_camera_model(&m).unwrap();
        // P [1,2,3] = [−2, 1, −3]; Rz(90°) [−2, 1, −3] = [−1, −2, −3].
        let (w, _) = cal.apply([1.0, 2.0, 3.0], None);
        close(w, [-1.0, -2.0, -3.0], 1e-15);
        // A small rotation about an oblique axis: angle |r|, Rodrigues' formula.
        let r = Vector3::new(0.01, -0.02, 0.03);
        let mut m = model();
        m.imu_rotation = Some(r.into());
        let cal = Calibration::from_camera_model(&m).unwrap();
        let v = Vector3::new(0.3, 0.5, -0.8);
        let th = r.norm();
        let k = r / th;
        let expected = v * th.cos() + k.cross(&v) * th.sin() + k * k.dot(&v) * (1.0 - th.cos());
        let (w, _) = cal.apply(v.into(), None);
        close(w, expected.into(), 1e-15);
    }

    #[test]
    fn bias_and_g_sensitivity_are_removed_in_imu_axes_before_the_mapping() {
        let mut m = model();
        m.gyro_bias = Some([0.01, 0.02, 0.03]);
        m.g_sensitivity = Some([0.001, 0.0, -0.002]);
        m.gyro_scale = Some([0.1, 0.0, 0.0]);
        m.imu_axes = Some("ZXY".into()); // camera x = IMU z, y = IMU x, z = IMU y
        let cal = Calibration::from_camera_model(&m).unwrap();
        let accel = [1.0, 2.0, 9.0];
        let truth_imu = [0.5, -0.25, 0.125];
        // ω_m = M ω + G∘a + b.
        let meas = [
            1.1 * truth_imu[0] + 0.001 * accel[0] + 0.01,
            truth_imu[1] + 0.02,
            truth_imu[2] - 0.002 * accel[2] + 0.03,
        ];
        let (w, a) = cal.apply(meas, Some(accel));
        close(w, [truth_imu[2], truth_imu[0], truth_imu[1]], 1e-15);
        assert_eq!(a, Some([9.0, 1.0, 2.0]));
        // Without an accelerometer the G term is skipped.
        let (w, a) = cal.apply([0.01 + 1.1, 0.02, 0.03], None);
        close(w, [0.0, 1.0, 0.0], 1e-15);
        assert_eq!(a, None);
    }

    #[test]
    fn time_map_applies_offset_and_drift() {
        let mut m = model();
        m.time_offset = Some(0.25);
        m.clock_drift = Some(1e-4);
        let cal = Calibration::from_camera_model(&m).unwrap();
        assert!((cal.t_imu(100.0) - (100.0 * 1.0001 + 0.25)).abs() < 1e-12);
        assert!((cal.time_map().t_cam(cal.t_imu(37.5)) - 37.5).abs() < 1e-12);
        assert_eq!(ImuClock::t_imu(&cal, 0.0), 0.25);
    }

    #[test]
    fn non_finite_values_are_rejected() {
        let mut m = model();
        m.gyro_bias = Some([f64::NAN, 0.0, 0.0]);
        assert!(matches!(
            Calibration::from_camera_model(&m),
            Err(CalibrationError::NotFinite("gyro_bias"))
        ));
    }
}
