//! Horizon lock in f64 (the core's `smoother::horizon`): u = R_vᵀ up_w (up_w the world's
//! up direction in the orientations' frame: ẑ when they are gravity-aligned, the
//! fusion's estimate when they are the camera's motion); roll about camera z
//! by φ = atan2(u_x, −u_y), then (optionally) pitch about camera x by −χ,
//! χ = atan2(u_z, −u_y).

use nalgebra::{UnitQuaternion, Vector3};

/// What the lock holds level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Horizon {
    /// Nothing.
    #[default]
    Off,
    /// Roll.
    Roll,
    /// Roll and pitch.
    RollPitch,
}

impl Horizon {
    /// Levels v against the up direction `up_w` (unit, v's world frame).
    pub fn apply(self, v: UnitQuaternion<f64>, up_w: &Vector3<f64>) -> UnitQuaternion<f64> {
        if self == Horizon::Off {
            return v;
        }
        let up = |q: &UnitQuaternion<f64>| q.inverse() * up_w;
        let u = up(&v);
        let v = if u.x == 0.0 && u.y == 0.0 {
            v
        } else {
            v * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), u.x.atan2(-u.y))
        };
        if self == Horizon::Roll {
            return v;
        }
        let u = up(&v);
        if u.y == 0.0 && u.z == 0.0 {
            return v;
        }
        v * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -u.z.atan2(-u.y))
    }
}
