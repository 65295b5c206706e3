//! The continuous parameters of the model, their place in a [`CameraModel`], and which
//! catalog effect owns which of them.
//!
//! Every continuous effect of DESIGN.md's catalog is a group of scalar parameters:
//!
//! | effect | parameters (camera.toml keys) | unit |
//! |---|---|---|
//! | `readout_time` | `readout_time` | s |
//! | `focal_length` | `fx`, `fy` | px |
//! | `principal_point` | `cx`, `cy` | px |
//! | `distortion` | `distortion[0..2]` (k1, k2) | – |
//! | `time_offset` | `time_offset` | s |
//! | `clock_drift` | `clock_drift` | – |
//! | `gyro_bias` | `gyro_bias[0..3]` | rad/s, IMU axes |
//! | `imu_rotation` | `imu_rotation[0..3]` | rad (axis-angle) |
//! | `gyro_scale` | `gyro_scale[0..3]` | – |
//! | `gyro_cross_axis` | `gyro_cross_axis[0..3]` (xy, xz, yz) | – |
//! | `g_sensitivity` | `g_sensitivity[0..3]` | rad/s per m/s² |
//! | `gyro_lowpass` | `gyro_lowpass` | s |
//!
//! `imu_axes` is discrete (a search, [`super::imu_axes`]) and `translation` lies outside
//! the rotation model ([`super::translation`]); neither has parameters here. An effect
//! the model does not state (a `None` key) has its identity value (0).

use crate::dataset::CameraModel;
pub use crate::simulate::effects::Effect;

/// One scalar parameter. The order is the column order of every Jacobian in the lab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    /// Rolling-shutter readout, s.
    Readout,
    /// Focal length x, px.
    Fx,
    /// Focal length y, px.
    Fy,
    /// Principal point x, px.
    Cx,
    /// Principal point y, px.
    Cy,
    /// Radial distortion k1.
    K1,
    /// Radial distortion k2.
    K2,
    /// IMU − camera time offset, s.
    TimeOffset,
    /// Clock drift ε.
    ClockDrift,
    /// Gyro bias, IMU axis 0..3, rad/s.
    Bias(u8),
    /// IMU rotation (axis-angle) component 0..3, rad.
    Rotation(u8),
    /// Gyro scale error of IMU axis 0..3.
    Scale(u8),
    /// Gyro cross-axis term 0..3 = xy, xz, yz.
    Cross(u8),
    /// g-sensitivity of IMU axis 0..3, rad/s per m/s².
    GSens(u8),
    /// Gyro low-pass time constant, s.
    Lowpass,
}

/// Number of continuous parameters.
pub const N_PARAMS: usize = 25;

/// First gyro parameter column (the gyro sensitivities are the last 16 columns).
pub const GYRO_FIRST: usize = 9;

/// Number of gyro parameters (bias, rotation, scale, cross-axis, g-sensitivity, low-pass).
pub const N_GYRO: usize = 16;

impl Param {
    /// Every parameter, in column order.
    pub const ALL: [Param; N_PARAMS] = [
        Param::Readout,
        Param::Fx,
        Param::Fy,
        Param::Cx,
        Param::Cy,
        Param::K1,
        Param::K2,
        Param::TimeOffset,
        Param::ClockDrift,
        Param::Bias(0),
        Param::Bias(1),
        Param::Bias(2),
        Param::Rotation(0),
        Param::Rotation(1),
        Param::Rotation(2),
        Param::Scale(0),
        Param::Scale(1),
        Param::Scale(2),
        Param::Cross(0),
        Param::Cross(1),
        Param::Cross(2),
        Param::GSens(0),
        Param::GSens(1),
        Param::GSens(2),
        Param::Lowpass,
    ];

    /// Column of this parameter.
    pub fn index(self) -> usize {
        match self {
            Param::Readout => 0,
            Param::Fx => 1,
            Param::Fy => 2,
            Param::Cx => 3,
            Param::Cy => 4,
            Param::K1 => 5,
            Param::K2 => 6,
            Param::TimeOffset => 7,
            Param::ClockDrift => 8,
            Param::Bias(i) => 9 + i as usize,
            Param::Rotation(i) => 12 + i as usize,
            Param::Scale(i) => 15 + i as usize,
            Param::Cross(i) => 18 + i as usize,
            Param::GSens(i) => 21 + i as usize,
            Param::Lowpass => 24,
        }
    }

    /// The parameter's name as a camera.toml key (with the element for arrays).
    pub fn key(self) -> String {
        match self {
            Param::Readout => "readout_time".into(),
            Param::Fx => "fx".into(),
            Param::Fy => "fy".into(),
            Param::Cx => "cx".into(),
            Param::Cy => "cy".into(),
            Param::K1 => "distortion[0]".into(),
            Param::K2 => "distortion[1]".into(),
            Param::TimeOffset => "time_offset".into(),
            Param::ClockDrift => "clock_drift".into(),
            Param::Bias(i) => format!("gyro_bias[{i}]"),
            Param::Rotation(i) => format!("imu_rotation[{i}]"),
            Param::Scale(i) => format!("gyro_scale[{i}]"),
            Param::Cross(i) => format!("gyro_cross_axis[{i}]"),
            Param::GSens(i) => format!("g_sensitivity[{i}]"),
            Param::Lowpass => "gyro_lowpass".into(),
        }
    }

    /// The value of this parameter in `m` (0 for a key the model does not state).
    pub fn get(self, m: &CameraModel) -> f64 {
        let a3 = |v: &Option<[f64; 3]>, i: u8| v.map_or(0.0, |a| a[i as usize]);
        match self {
            Param::Readout => m.readout_time,
            Param::Fx => m.fx,
            Param::Fy => m.fy,
            Param::Cx => m.cx,
            Param::Cy => m.cy,
            Param::K1 => m.distortion.map_or(0.0, |d| d[0]),
            Param::K2 => m.distortion.map_or(0.0, |d| d[1]),
            Param::TimeOffset => m.time_offset.unwrap_or(0.0),
            Param::ClockDrift => m.clock_drift.unwrap_or(0.0),
            Param::Bias(i) => a3(&m.gyro_bias, i),
            Param::Rotation(i) => a3(&m.imu_rotation, i),
            Param::Scale(i) => a3(&m.gyro_scale, i),
            Param::Cross(i) => a3(&m.gyro_cross_axis, i),
            Param::GSens(i) => a3(&m.g_sensitivity, i),
            Param::Lowpass => m.gyro_lowpass.unwrap_or(0.0),
        }
    }

    /// Sets this parameter in `m` (an unstated key becomes stated).
    pub fn set(self, m: &mut CameraModel, v: f64) {
        fn s3(slot: &mut Option<[f64; 3]>, i: u8, v: f64) {
            slot.get_or_insert([0.0; 3])[i as usize] = v;
        }
        match self {
            Param::Readout => m.readout_time = v,
            Param::Fx => m.fx = v,
            Param::Fy => m.fy = v,
            Param::Cx => m.cx = v,
            Param::Cy => m.cy = v,
            Param::K1 => m.distortion.get_or_insert([0.0; 2])[0] = v,
            Param::K2 => m.distortion.get_or_insert([0.0; 2])[1] = v,
            Param::TimeOffset => m.time_offset = Some(v),
            Param::ClockDrift => m.clock_drift = Some(v),
            Param::Bias(i) => s3(&mut m.gyro_bias, i, v),
            Param::Rotation(i) => s3(&mut m.imu_rotation, i, v),
            Param::Scale(i) => s3(&mut m.gyro_scale, i, v),
            Param::Cross(i) => s3(&mut m.gyro_cross_axis, i, v),
            Param::GSens(i) => s3(&mut m.g_sensitivity, i, v),
            Param::Lowpass => m.gyro_lowpass = Some(v),
        }
    }
}

/// An effect of the catalog as the lab handles it: the simulator's catalog
/// ([`Effect`]: names, syntax, ranges), with the lab's parameters below.
pub type LabEffect = Effect;

impl Effect {
    /// The effects with continuous parameters, which the lab fits (all but `imu_axes`
    /// and `translation`, the last two of [`Effect::ALL`]).
    pub const CONTINUOUS: [Effect; 12] = {
        // The first 12 of the catalog's order; the two discrete ones close it.
        let mut out = [Effect::GyroBias; 12];
        let mut i = 0;
        while i < 12 {
            out[i] = Effect::ALL[i];
            i += 1;
        }
        out
    };

    /// The scalar parameters of this effect (empty for `imu_axes` and `translation`).
    pub fn params(self) -> &'static [Param] {
        match self {
            LabEffect::GyroBias => &[Param::Bias(0), Param::Bias(1), Param::Bias(2)],
            LabEffect::TimeOffset => &[Param::TimeOffset],
            LabEffect::ReadoutTime => &[Param::Readout],
            LabEffect::FocalLength => &[Param::Fx, Param::Fy],
            LabEffect::PrincipalPoint => &[Param::Cx, Param::Cy],
            LabEffect::Distortion => &[Param::K1, Param::K2],
            LabEffect::ImuRotation => &[Param::Rotation(0), Param::Rotation(1), Param::Rotation(2)],
            LabEffect::GyroScale => &[Param::Scale(0), Param::Scale(1), Param::Scale(2)],
            LabEffect::GyroCrossAxis => &[Param::Cross(0), Param::Cross(1), Param::Cross(2)],
            LabEffect::ClockDrift => &[Param::ClockDrift],
            LabEffect::GyroLowpass => &[Param::Lowpass],
            LabEffect::GSensitivity => &[Param::GSens(0), Param::GSens(1), Param::GSens(2)],
            LabEffect::ImuAxes | LabEffect::Translation => &[],
        }
    }

    /// Scalar or array in the JSON/TOML model (the schema: vector effects are
    /// arrays, focal_length and principal_point are their two keys).
    pub fn is_vector(self) -> bool {
        matches!(
            self,
            LabEffect::GyroBias
                | LabEffect::ImuRotation
                | LabEffect::GyroScale
                | LabEffect::GyroCrossAxis
                | LabEffect::GSensitivity
                | LabEffect::Distortion
        )
    }

    /// A realistic size of the effect for one parameter, in that parameter's unit: an
    /// effect whose 1σ uncertainty from a recording exceeds this is not observable there.
    /// Focal length and principal point are relative to the focal length (fractions).
    pub fn typical_size(self) -> f64 {
        match self {
            LabEffect::GyroBias => 0.01,
            LabEffect::TimeOffset => 0.01,
            LabEffect::ReadoutTime => 0.01,
            LabEffect::FocalLength => 0.03,
            LabEffect::PrincipalPoint => 0.02,
            LabEffect::Distortion => 0.05,
            LabEffect::ImuRotation => 0.02,
            LabEffect::GyroScale => 0.02,
            LabEffect::GyroCrossAxis => 0.01,
            LabEffect::ClockDrift => 2e-4,
            LabEffect::GyroLowpass => 0.003,
            LabEffect::GSensitivity => 1e-3,
            LabEffect::ImuAxes | LabEffect::Translation => f64::INFINITY,
        }
    }
}

/// The values of an effect's parameters in the model schema: `{"fx": …, "fy": …}` for
/// focal_length, `{"cx": …, "cy": …}` for principal_point, an array for the vector
/// effects and a number for the scalar ones.
pub fn effect_json(e: LabEffect, values: &[f64]) -> serde_json::Map<String, serde_json::Value> {
    let mut m = serde_json::Map::new();
    match e {
        LabEffect::FocalLength => {
            m.insert("fx".into(), values[0].into());
            m.insert("fy".into(), values[1].into());
        }
        LabEffect::PrincipalPoint => {
            m.insert("cx".into(), values[0].into());
            m.insert("cy".into(), values[1].into());
        }
        _ if e.is_vector() => {
            m.insert(e.name().into(), values.to_vec().into());
        }
        _ => {
            if let Some(v) = values.first() {
                m.insert(e.name().into(), (*v).into());
            }
        }
    }
    m
}

/// The columns of a set of effects, in column order.
pub fn columns(effects: &[LabEffect]) -> Vec<Param> {
    let mut v: Vec<Param> = effects
        .iter()
        .flat_map(|e| e.params().iter().copied())
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The effects listed in a model's `fitted` (names the lab does not know are ignored:
/// the dataset reader has already rejected them).
pub fn fitted_effects(m: &CameraModel) -> Vec<LabEffect> {
    m.fitted
        .iter()
        .filter_map(|n| LabEffect::from_name(n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_continuous_effects_are_all_but_the_two_discrete_ones() {
        assert_eq!(Effect::ALL[12..], [Effect::ImuAxes, Effect::Translation]);
        assert!(Effect::CONTINUOUS.iter().all(|e| !e.params().is_empty()));
    }

    #[test]
    fn indices_follow_all_and_set_get_round_trip() {
        let mut m = CameraModel::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5, 0.0);
        for (i, p) in Param::ALL.iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(
                p.get(&m),
                if (1..=4).contains(&i) { p.get(&m) } else { 0.0 }
            );
            p.set(&mut m, 0.001 * (i as f64 + 1.0));
            assert_eq!(p.get(&m), 0.001 * (i as f64 + 1.0), "{}", p.key());
        }
        assert_eq!(Param::Bias(0).index(), GYRO_FIRST);
        assert_eq!(Param::Lowpass.index(), GYRO_FIRST + N_GYRO - 1);
        let all: usize = LabEffect::CONTINUOUS.iter().map(|e| e.params().len()).sum();
        assert_eq!(all, N_PARAMS);
        for e in LabEffect::ALL {
            assert_eq!(LabEffect::from_name(e.name()), Some(e));
            assert!(crate::dataset::EFFECTS.contains(&e.name()), "{e}");
        }
    }
}
