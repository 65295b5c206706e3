//! Horizon lock: the virtual camera's roll (and optionally its pitch) follows the gravity
//! direction of the fusion, so that the horizon stays level through banked turns.
//!
//! The orientations the smoother reads are the camera's motion (the strapdown gyro,
//! [`crate::fusion::CameraMotion`]), whose world frame is not exactly gravity-aligned;
//! the source tells where up is in it, up_w ([`OrientationSource::up`](crate::warp::OrientationSource::up): the fusion's
//! estimate, ẑ for a gravity-aligned source). The up direction seen by the virtual camera
//! is u = R_vᵀ up_w. The camera is level in roll when its x axis is horizontal,
//! u_x = 0 (with u_y < 0: up is −y, the top of the image):
//!
//! ```text
//! roll:   φ = atan2(u_x, −u_y),           v ← v ⊗ exp([0, 0, φ/2])    (about camera z)
//! pitch:  χ = atan2(u_z, −u_y) after it,  v ← v ⊗ exp([−χ/2, 0, 0])   (about camera x)
//! ```
//!
//! after which u = [0, −|u|, 0] for the full lock. Looking straight up or down
//! (u_x = u_y = 0) the roll is undefined and left as it is. The lock runs before the crop
//! guarantee ([`super::bell`]): when the level view would show pixels from outside the
//! frame, the guarantee moves it toward the physical orientation, so the horizon is
//! level only as far as the margin allows (about 8° of roll for a 10 % crop at 16:9: a
//! 15° bank is levelled to 6.78°, `host-sim/tests/stabilize.rs`).

use crate::math::q::sat32;
use crate::math::trig::atan2_q30;
use crate::math::{Quat, Vec3, Q30};

/// What the horizon lock holds level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum HorizonLock {
    /// Nothing (the filter's orientation as it is).
    #[default]
    Off,
    /// The roll: the image's horizontal stays level.
    Roll,
    /// Roll and pitch: the optical axis stays horizontal too.
    RollPitch,
}

impl HorizonLock {
    /// Levels `v` (R_v, camera to world) against the world's up direction `up` (Q30,
    /// unit, in the same world frame as `v`).
    pub fn apply(self, v: Quat, up: Vec3<Q30>) -> Quat {
        if self == Self::Off {
            return v;
        }
        let u = v.conj().rotate(up).to_bits();
        let v = if u[0] == 0 && u[1] == 0 {
            v
        } else {
            // atan2 returns Q30 rad in (−π, π]; the half angle fits Q30's ±2.
            let phi = atan2_q30(u[0], sat32(-(u[1] as i64)));
            v.mul(Quat::exp(Vec3::<Q30>::from_bits([0, 0, (phi / 2) as i32])))
        };
        if self == Self::Roll {
            return v;
        }
        let u = v.conj().rotate(up).to_bits();
        if u[1] == 0 && u[2] == 0 {
            return v;
        }
        let chi = atan2_q30(u[2], sat32(-(u[1] as i64)));
        v.mul(Quat::exp(Vec3::<Q30>::from_bits([(-chi / 2) as i32, 0, 0])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera looking north, level (x east, y down, z north), then rolled and pitched.
    fn level_north() -> Quat {
        // Columns x → east, y → down, z → north: a rotation of −90° about x.
        Quat::exp(Vec3::<Q30>::from_f64([
            -core::f64::consts::FRAC_PI_4,
            0.0,
            0.0,
        ]))
    }

    fn z() -> Vec3<Q30> {
        crate::timeline::UP
    }

    fn rot(axis: [f64; 3], angle: f64) -> Quat {
        Quat::exp(Vec3::<Q30>::from_f64(axis.map(|a| a * angle / 2.0)))
    }

    #[test]
    fn roll_and_pitch_are_levelled_and_heading_kept() {
        let base = level_north();
        let up = base.up_in_body().to_f64();
        assert!((up[1] + 1.0).abs() < 1e-8, "{up:?}");
        // Rolled by 20° and pitched up by 10°.
        let v = base
            .mul(rot([1.0, 0.0, 0.0], 0.17))
            .mul(rot([0.0, 0.0, 1.0], 0.35));
        let r = HorizonLock::Roll.apply(v, z()).up_in_body().to_f64();
        assert!(r[0].abs() < 1e-8 && r[1] < 0.0, "{r:?}");
        // Pitch kept: the up vector still has its z component.
        assert!((r[2] - 0.17f64.sin()).abs() < 1e-6, "{r:?}");
        let rp = HorizonLock::RollPitch.apply(v, z());
        let u = rp.up_in_body().to_f64();
        assert!(u[0].abs() < 1e-8 && u[2].abs() < 1e-8 && (u[1] + 1.0).abs() < 1e-8);
        // The levelled camera still looks north (heading kept): its z axis in the world.
        let fwd = rp.rotate(Vec3::<Q30>::from_f64([0.0, 0.0, 1.0])).to_f64();
        assert!((fwd[1] - 1.0).abs() < 1e-8, "{fwd:?}");
        assert_eq!(HorizonLock::Off.apply(v, z()), v);
        // Already level: unchanged to rounding.
        let l = HorizonLock::RollPitch.apply(base, z()).to_f64();
        let b = base.to_f64();
        for i in 0..4 {
            assert!((l[i] - b[i]).abs() < 1e-8);
        }
    }

    /// The same view in a world frame turned by C (the motion's frame, whose up is C ẑ):
    /// the lock gives C times the lock in the gravity-aligned frame.
    #[test]
    fn an_up_direction_in_a_turned_frame_levels_alike() {
        let c = rot([0.6, -0.8, 0.0], 0.05);
        let up = c.rotate(z());
        let v = level_north()
            .mul(rot([1.0, 0.0, 0.0], 0.1))
            .mul(rot([0.0, 0.0, 1.0], 0.3));
        for lock in [HorizonLock::Roll, HorizonLock::RollPitch] {
            let want = c.mul(lock.apply(v, z())).to_f64();
            let got = lock.apply(c.mul(v), up).to_f64();
            let dot: f64 = (0..4).map(|i| want[i] * got[i]).sum();
            assert!(1.0 - dot.abs() < 1e-14, "{lock:?}: {want:?} vs {got:?}");
        }
    }
}
