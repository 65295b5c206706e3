//! The effect catalog of DESIGN.md: names, value syntax, allowed ranges, and how each
//! effect changes the true camera or the IMU.
//!
//! On the command line an effect is `KEY=VALUE`, VALUE a number or comma-separated
//! numbers (optionally in brackets), or the axis letters of `imu_axes`:
//!
//! | effect | value | allowed | acts on |
//! |---|---|---|---|
//! | `gyro_bias` | bx,by,bz (rad/s, IMU axes) | each within ±1 | gyro: + b |
//! | `time_offset` | s | within ±0.25 | IMU stamps: t_imu = t_cam (1+ε) + offset |
//! | `readout_time` | s | [0, 1/fps) | rows: t_row = t_frame + readout · y / height |
//! | `focal_length` | f or fx,fy (px) | each in [10, 100000] | true fx, fy |
//! | `principal_point` | cx,cy (px) | inside the image | true cx, cy |
//! | `distortion` | k1,k2 | each within ±2, no fold-over inside the image | true lens |
//! | `imu_rotation` | rx,ry,rz (axis-angle, rad) | norm ≤ 0.5 | ω_c = R_rot P ω_imu |
//! | `gyro_scale` | sx,sy,sz | each within ±0.2 | M = I + diag(s) + … |
//! | `gyro_cross_axis` | xy,xz,yz | each within ±0.1 | symmetric off-diagonals of M |
//! | `clock_drift` | ε | within ±0.001 | IMU clock rate |
//! | `gyro_lowpass` | τ (s) | [0, 0.1] | first-order low-pass of the gyro |
//! | `g_sensitivity` | Gx,Gy,Gz (rad/s per m/s²) | each within ±0.01 | gyro: + G∘a |
//! | `imu_axes` | three letters, e.g. `yXz` | a signed permutation of XYZ | ω_c = R_rot P ω_imu |
//! | `translation` | typical scene depth (m) | [0.1, 10000] | points at finite depth (parallax) |
//!
//! The same keys serve as `--nominal KEY=VALUE` (what camera.toml states); `translation`
//! has no camera.toml key.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Matrix3, Vector3};

use super::camera_model::CameraConfig;
use super::error::SimError;

/// One effect of the catalog.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Effect {
    /// Constant gyro bias b, rad/s, IMU axes.
    GyroBias,
    /// IMU timestamp − camera timestamp of the same instant, s.
    TimeOffset,
    /// Rolling-shutter readout time, s.
    ReadoutTime,
    /// True focal lengths fx, fy, px.
    FocalLength,
    /// True principal point cx, cy, px.
    PrincipalPoint,
    /// True radial distortion [k1, k2].
    Distortion,
    /// Extra IMU-to-camera rotation after the axis mapping, axis-angle, rad.
    ImuRotation,
    /// Gyro scale errors (diagonal of M − I).
    GyroScale,
    /// Gyro axis non-orthogonality (symmetric off-diagonals of M: xy, xz, yz).
    GyroCrossAxis,
    /// IMU clock drift ε.
    ClockDrift,
    /// Time constant of the gyro's first-order low-pass, s.
    GyroLowpass,
    /// Linear-acceleration sensitivity G of the gyro, rad/s per m/s².
    GSensitivity,
    /// Mapping of IMU axes to camera axes.
    ImuAxes,
    /// Scene points at finite depth: parallax from camera translation.
    Translation,
}

impl Effect {
    /// Every effect, in DESIGN.md's order.
    pub const ALL: [Effect; 14] = [
        Effect::GyroBias,
        Effect::TimeOffset,
        Effect::ReadoutTime,
        Effect::FocalLength,
        Effect::PrincipalPoint,
        Effect::Distortion,
        Effect::ImuRotation,
        Effect::GyroScale,
        Effect::GyroCrossAxis,
        Effect::ClockDrift,
        Effect::GyroLowpass,
        Effect::GSensitivity,
        Effect::ImuAxes,
        Effect::Translation,
    ];

    /// The catalog name (the key in camera.toml and on the command line).
    pub fn name(self) -> &'static str {
        match self {
            Effect::GyroBias => "gyro_bias",
            Effect::TimeOffset => "time_offset",
            Effect::ReadoutTime => "readout_time",
            Effect::FocalLength => "focal_length",
            Effect::PrincipalPoint => "principal_point",
            Effect::Distortion => "distortion",
            Effect::ImuRotation => "imu_rotation",
            Effect::GyroScale => "gyro_scale",
            Effect::GyroCrossAxis => "gyro_cross_axis",
            Effect::ClockDrift => "clock_drift",
            Effect::GyroLowpass => "gyro_lowpass",
            Effect::GSensitivity => "g_sensitivity",
            Effect::ImuAxes => "imu_axes",
            Effect::Translation => "translation",
        }
    }

    /// The effect of a catalog name.
    pub fn from_name(name: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The value syntax, in words.
    pub fn syntax(self) -> &'static str {
        match self {
            Effect::GyroBias => "bx,by,bz in rad/s",
            Effect::TimeOffset => "a time in s",
            Effect::ReadoutTime => "a time in s",
            Effect::FocalLength => "f or fx,fy in px",
            Effect::PrincipalPoint => "cx,cy in px",
            Effect::Distortion => "k1,k2",
            Effect::ImuRotation => "rx,ry,rz (axis-angle) in rad",
            Effect::GyroScale => "sx,sy,sz",
            Effect::GyroCrossAxis => "xy,xz,yz",
            Effect::ClockDrift => "a dimensionless ε",
            Effect::GyroLowpass => "a time constant in s",
            Effect::GSensitivity => "Gx,Gy,Gz in rad/s per m/s²",
            Effect::ImuAxes => "three axis letters such as XYZ or yXz (lower case negates)",
            Effect::Translation => "a typical scene depth in m",
        }
    }

    /// The allowed range, in words.
    pub fn allowed(self) -> &'static str {
        match self {
            Effect::GyroBias => "each component within ±1 rad/s",
            Effect::TimeOffset => "within ±0.25 s",
            Effect::ReadoutTime => "[0, frame period 1/fps) s",
            Effect::FocalLength => "each in [10, 100000] px",
            Effect::PrincipalPoint => "cx in [0, width−1], cy in [0, height−1] px",
            Effect::Distortion => {
                "k1, k2 each within ±2 and 1 + 3k1 r² + 5k2 r⁴ > 0 up to the image corner"
            }
            Effect::ImuRotation => "rotation angle |r| ≤ 0.5 rad",
            Effect::GyroScale => "each component within ±0.2",
            Effect::GyroCrossAxis => "each component within ±0.1",
            Effect::ClockDrift => "within ±0.001 (±1000 ppm)",
            Effect::GyroLowpass => "[0, 0.1] s",
            Effect::GSensitivity => "each component within ±0.01 rad/s per m/s²",
            Effect::ImuAxes => {
                "a signed permutation of X, Y, Z: each axis letter once, lower case negates"
            }
            Effect::Translation => "[0.1, 10000] m",
        }
    }

    /// Does the effect act on the IMU (as opposed to the camera or the scene)?
    pub fn is_imu(self) -> bool {
        !matches!(
            self,
            Effect::ReadoutTime
                | Effect::FocalLength
                | Effect::PrincipalPoint
                | Effect::Distortion
                | Effect::Translation
        )
    }
}

impl fmt::Display for Effect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Effect {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        Effect::from_name(s).ok_or_else(|| SimError::UnknownEffect {
            name: s.to_string(),
            valid: Effect::ALL.map(|e| e.name()).join(", "),
        })
    }
}

/// Values of catalog effects; `None` = not set. Used twice: for the true world
/// (`--effect`) and for what camera.toml states (`--nominal`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Effects {
    /// Gyro bias b, rad/s, IMU axes.
    pub gyro_bias: Option<[f64; 3]>,
    /// Time offset, s.
    pub time_offset: Option<f64>,
    /// Readout time, s.
    pub readout_time: Option<f64>,
    /// Focal lengths [fx, fy], px.
    pub focal_length: Option<[f64; 2]>,
    /// Principal point [cx, cy], px.
    pub principal_point: Option<[f64; 2]>,
    /// Radial distortion [k1, k2].
    pub distortion: Option<[f64; 2]>,
    /// IMU rotation (axis-angle), rad.
    pub imu_rotation: Option<[f64; 3]>,
    /// Gyro scale errors.
    pub gyro_scale: Option<[f64; 3]>,
    /// Gyro cross-axis terms [xy, xz, yz].
    pub gyro_cross_axis: Option<[f64; 3]>,
    /// Clock drift ε.
    pub clock_drift: Option<f64>,
    /// Gyro low-pass time constant, s.
    pub gyro_lowpass: Option<f64>,
    /// Gyro g-sensitivity, rad/s per m/s².
    pub g_sensitivity: Option<[f64; 3]>,
    /// IMU axis letters.
    pub imu_axes: Option<String>,
    /// Typical scene depth, m (points at finite depth).
    pub translation: Option<f64>,
}

fn parse_numbers(effect: Effect, value: &str) -> Result<Vec<f64>, SimError> {
    let err = || SimError::Parse {
        name: effect.name().to_string(),
        input: value.to_string(),
        expected: effect.syntax().to_string(),
    };
    let v = value.trim();
    let v = v.strip_prefix('[').unwrap_or(v);
    let v = v.strip_suffix(']').unwrap_or(v);
    v.split(',')
        .map(|s| match s.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(err()),
        })
        .collect()
}

fn parse_array<const N: usize>(effect: Effect, value: &str) -> Result<[f64; N], SimError> {
    let v = parse_numbers(effect, value)?;
    v.try_into().map_err(|_| SimError::Parse {
        name: effect.name().to_string(),
        input: value.to_string(),
        expected: effect.syntax().to_string(),
    })
}

/// The signed permutation P of `imu_axes` (DESIGN.md): row c has ±1 in the column of
/// the IMU axis named by letter c; lower case negates. "XYZ" is the identity.
pub fn imu_axes_matrix(axes: &str) -> Result<Matrix3<f64>, SimError> {
    let err = || SimError::range("imu_axes", format!("\"{axes}\""), Effect::ImuAxes.allowed());
    let letters: Vec<char> = axes.chars().collect();
    if letters.len() != 3 {
        return Err(err());
    }
    let mut p = Matrix3::zeros();
    let mut used = [false; 3];
    for (row, &c) in letters.iter().enumerate() {
        let col = match c.to_ascii_uppercase() {
            'X' => 0,
            'Y' => 1,
            'Z' => 2,
            _ => return Err(err()),
        };
        if used[col] {
            return Err(err());
        }
        used[col] = true;
        p[(row, col)] = if c.is_ascii_uppercase() { 1.0 } else { -1.0 };
    }
    Ok(p)
}

fn check_each(effect: Effect, v: &[f64], lo: f64, hi: f64) -> Result<(), SimError> {
    if v.iter().all(|x| (lo..=hi).contains(x)) {
        Ok(())
    } else {
        Err(SimError::range(
            effect.name(),
            format!("{v:?}"),
            effect.allowed(),
        ))
    }
}

impl Effects {
    /// Parses `KEY=VALUE` and sets that effect; returns which one.
    pub fn set(&mut self, assignment: &str) -> Result<Effect, SimError> {
        let (key, value) = assignment.split_once('=').ok_or_else(|| SimError::Parse {
            name: "effect".to_string(),
            input: assignment.to_string(),
            expected: format!(
                "KEY=VALUE with KEY one of {}",
                Effect::ALL.map(|e| e.name()).join(", ")
            ),
        })?;
        let effect: Effect = key.trim().parse()?;
        self.set_value(effect, value)?;
        Ok(effect)
    }

    /// Parses `value` and sets `effect`.
    pub fn set_value(&mut self, effect: Effect, value: &str) -> Result<(), SimError> {
        let scalar = |v: &str| parse_array::<1>(effect, v).map(|a| a[0]);
        match effect {
            Effect::GyroBias => self.gyro_bias = Some(parse_array(effect, value)?),
            Effect::TimeOffset => self.time_offset = Some(scalar(value)?),
            Effect::ReadoutTime => self.readout_time = Some(scalar(value)?),
            Effect::FocalLength => {
                let v = parse_numbers(effect, value)?;
                self.focal_length = Some(match v[..] {
                    [f] => [f, f],
                    [fx, fy] => [fx, fy],
                    _ => {
                        return Err(SimError::Parse {
                            name: effect.name().to_string(),
                            input: value.to_string(),
                            expected: effect.syntax().to_string(),
                        })
                    }
                });
            }
            Effect::PrincipalPoint => self.principal_point = Some(parse_array(effect, value)?),
            Effect::Distortion => self.distortion = Some(parse_array(effect, value)?),
            Effect::ImuRotation => self.imu_rotation = Some(parse_array(effect, value)?),
            Effect::GyroScale => self.gyro_scale = Some(parse_array(effect, value)?),
            Effect::GyroCrossAxis => self.gyro_cross_axis = Some(parse_array(effect, value)?),
            Effect::ClockDrift => self.clock_drift = Some(scalar(value)?),
            Effect::GyroLowpass => self.gyro_lowpass = Some(scalar(value)?),
            Effect::GSensitivity => self.g_sensitivity = Some(parse_array(effect, value)?),
            Effect::ImuAxes => {
                let v = value.trim().trim_matches('"').to_string();
                imu_axes_matrix(&v)?;
                self.imu_axes = Some(v);
            }
            Effect::Translation => self.translation = Some(scalar(value)?),
        }
        Ok(())
    }

    /// Is `effect` set?
    pub fn is_set(&self, effect: Effect) -> bool {
        match effect {
            Effect::GyroBias => self.gyro_bias.is_some(),
            Effect::TimeOffset => self.time_offset.is_some(),
            Effect::ReadoutTime => self.readout_time.is_some(),
            Effect::FocalLength => self.focal_length.is_some(),
            Effect::PrincipalPoint => self.principal_point.is_some(),
            Effect::Distortion => self.distortion.is_some(),
            Effect::ImuRotation => self.imu_rotation.is_some(),
            Effect::GyroScale => self.gyro_scale.is_some(),
            Effect::GyroCrossAxis => self.gyro_cross_axis.is_some(),
            Effect::ClockDrift => self.clock_drift.is_some(),
            Effect::GyroLowpass => self.gyro_lowpass.is_some(),
            Effect::GSensitivity => self.g_sensitivity.is_some(),
            Effect::ImuAxes => self.imu_axes.is_some(),
            Effect::Translation => self.translation.is_some(),
        }
    }

    /// The effects that are set, in catalog order.
    pub fn set_effects(&self) -> Vec<Effect> {
        Effect::ALL
            .into_iter()
            .filter(|&e| self.is_set(e))
            .collect()
    }

    /// Checks the ranges that do not depend on the camera (the camera effects are
    /// checked on the resulting camera by [`CameraConfig::validate`]).
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(b) = &self.gyro_bias {
            check_each(Effect::GyroBias, b, -1.0, 1.0)?;
        }
        if let Some(x) = self.time_offset {
            check_each(Effect::TimeOffset, &[x], -0.25, 0.25)?;
        }
        if let Some(f) = &self.focal_length {
            check_each(Effect::FocalLength, f, 10.0, 1e5)?;
        }
        if let Some(k) = &self.distortion {
            check_each(Effect::Distortion, k, -2.0, 2.0)?;
        }
        if let Some(r) = &self.imu_rotation {
            let n = Vector3::from(*r).norm();
            if n > 0.5 {
                return Err(SimError::range(
                    "imu_rotation",
                    format!("{r:?} (angle {n:.3} rad)"),
                    Effect::ImuRotation.allowed(),
                ));
            }
        }
        if let Some(s) = &self.gyro_scale {
            check_each(Effect::GyroScale, s, -0.2, 0.2)?;
        }
        if let Some(c) = &self.gyro_cross_axis {
            check_each(Effect::GyroCrossAxis, c, -0.1, 0.1)?;
        }
        if let Some(x) = self.clock_drift {
            check_each(Effect::ClockDrift, &[x], -1e-3, 1e-3)?;
        }
        if let Some(x) = self.gyro_lowpass {
            check_each(Effect::GyroLowpass, &[x], 0.0, 0.1)?;
        }
        if let Some(g) = &self.g_sensitivity {
            check_each(Effect::GSensitivity, g, -0.01, 0.01)?;
        }
        if let Some(a) = &self.imu_axes {
            imu_axes_matrix(a)?;
        }
        if let Some(d) = self.translation {
            check_each(Effect::Translation, &[d], 0.1, 1e4)?;
        }
        Ok(())
    }

    /// `base` with the camera effects (readout_time, focal_length, principal_point,
    /// distortion) that are set here applied.
    pub fn apply_to_camera(&self, base: &CameraConfig) -> CameraConfig {
        let mut c = base.clone();
        if let Some(r) = self.readout_time {
            c.readout_time = r;
        }
        if let Some([fx, fy]) = self.focal_length {
            c.fx = fx;
            c.fy = fy;
        }
        if let Some([cx, cy]) = self.principal_point {
            c.cx = cx;
            c.cy = cy;
        }
        if let Some(k) = self.distortion {
            c.distortion = k;
        }
        c
    }

    /// Gyro matrix M = I + diag(gyro_scale) + sym(gyro_cross_axis) (DESIGN.md).
    pub fn gyro_matrix(&self) -> Matrix3<f64> {
        let s = self.gyro_scale.unwrap_or([0.0; 3]);
        let [xy, xz, yz] = self.gyro_cross_axis.unwrap_or([0.0; 3]);
        Matrix3::new(
            1.0 + s[0],
            xy,
            xz, //
            xy,
            1.0 + s[1],
            yz, //
            xz,
            yz,
            1.0 + s[2],
        )
    }

    /// R_ci = R_rot · P: ω_c = R_ci ω_imu (identity when neither effect is set).
    pub fn imu_to_camera(&self) -> Result<Matrix3<f64>, SimError> {
        let p = imu_axes_matrix(self.imu_axes.as_deref().unwrap_or("XYZ"))?;
        let r = nalgebra::Rotation3::new(Vector3::from(self.imu_rotation.unwrap_or([0.0; 3])));
        Ok(r.into_inner() * p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_assignments() {
        let mut e = Effects::default();
        assert_eq!(
            e.set("gyro_bias=0.01,-0.02,0.005").unwrap(),
            Effect::GyroBias
        );
        assert_eq!(e.gyro_bias, Some([0.01, -0.02, 0.005]));
        e.set("focal_length=910").unwrap();
        assert_eq!(e.focal_length, Some([910.0, 910.0]));
        e.set("distortion=[-0.1, 0.02]").unwrap();
        assert_eq!(e.distortion, Some([-0.1, 0.02]));
        e.set("imu_axes=yXz").unwrap();
        assert_eq!(
            e.set_effects(),
            vec![
                Effect::GyroBias,
                Effect::FocalLength,
                Effect::Distortion,
                Effect::ImuAxes
            ]
        );
        let err = e.set("gyro_bias=0.1,0.2").unwrap_err().to_string();
        assert!(err.contains("bx,by,bz"), "{err}");
        let err = e.set("jitter=1").unwrap_err().to_string();
        assert!(
            err.contains("jitter") && err.contains("gyro_bias") && err.contains("translation"),
            "{err}"
        );
        let err = e.set("time_offset").unwrap_err().to_string();
        assert!(err.contains("KEY=VALUE"), "{err}");
        let err = e.set("imu_axes=XXZ").unwrap_err().to_string();
        assert!(err.contains("signed permutation"), "{err}");
    }

    #[test]
    fn ranges_are_reported() {
        let mut e = Effects::default();
        e.set("time_offset=0.5").unwrap();
        let err = e.validate().unwrap_err().to_string();
        assert!(
            err.contains("time_offset") && err.contains("±0.25"),
            "{err}"
        );
        let mut e = Effects::default();
        e.set("gyro_lowpass=-0.01").unwrap();
        assert!(e.validate().unwrap_err().to_string().contains("[0, 0.1]"));
        let mut e = Effects::default();
        e.set("imu_rotation=0.4,0.4,0").unwrap();
        assert!(e.validate().unwrap_err().to_string().contains("0.5 rad"));
    }

    #[test]
    fn axes_and_gyro_matrix() {
        let p = imu_axes_matrix("yXz").unwrap();
        // camera x = −imu y, camera y = +imu x, camera z = −imu z
        let w_imu = Vector3::new(1.0, 2.0, 3.0);
        assert_eq!(p * w_imu, Vector3::new(-2.0, 1.0, -3.0));
        assert_eq!(imu_axes_matrix("XYZ").unwrap(), Matrix3::identity());
        let mut e = Effects::default();
        e.set("gyro_scale=0.01,0.02,0.03").unwrap();
        e.set("gyro_cross_axis=0.001,0.002,0.003").unwrap();
        let m = e.gyro_matrix();
        assert_eq!(m, m.transpose());
        assert_eq!(m[(0, 1)], 0.001);
        assert_eq!(m[(0, 2)], 0.002);
        assert_eq!(m[(1, 2)], 0.003);
        assert_eq!(m[(2, 2)], 1.03);
    }
}
