//! A model's identity: the CRC-32 of the numbers a [`Stabilizer`](super::Stabilizer)
//! runs with — camera, calibration, clock map, frame period — so that the board's
//! start-up log and `gyrowarp firmware-model`, which writes those numbers as the
//! firmware's constants, name the same model. The board computes it from what is in its
//! flash, not from a stored claim.
//!
//! The bytes, in this order, all little-endian (the CRC is [`crc32`](crate::warp::crc32)'s,
//! IEEE 802.3):
//!
//! | field | bytes |
//! |---|---|
//! | width, height (px) | u32 each |
//! | fx, fy, cx, cy (px), readout_time (s) | f64 bits each |
//! | readout direction (0 top to bottom, 1 bottom to top) | u8 |
//! | distortion k1, k2 | f64 bits each |
//! | frame period (s; 0 when unknown) | f64 bits |
//! | gyro matrix, then accel matrix, row-major (Q30 raw) | 9 × i32 each |
//! | gyro bias (Rate raw), g-sensitivity (Q30 raw) | 3 × i32 each |
//! | gyro low-pass τ (ns), time offset (ns), clock drift (Q40 raw) | i64 each |
//! | frame period (µs) | u32 |

use crate::camera::{CameraConfig, ReadoutDirection};
use crate::imu::Calibration;
use crate::timeline::TimeMap;
use crate::warp::crc32::Crc32;

/// The CRC-32 of the model's numbers (the module's byte layout).
pub fn model_id(
    camera: &CameraConfig,
    calibration: &Calibration,
    time_map: &TimeMap,
    frame_period_us: u32,
) -> u32 {
    let mut crc = Crc32::new();
    crc.update(&camera.width.to_le_bytes());
    crc.update(&camera.height.to_le_bytes());
    for v in [
        camera.fx,
        camera.fy,
        camera.cx,
        camera.cy,
        camera.readout_time,
    ] {
        crc.update(&v.to_bits().to_le_bytes());
    }
    crc.update(&[match camera.direction {
        ReadoutDirection::TopToBottom => 0,
        ReadoutDirection::BottomToTop => 1,
    }]);
    for v in camera.distortion {
        crc.update(&v.to_bits().to_le_bytes());
    }
    let period = camera.frame_period.unwrap_or(0.0);
    crc.update(&period.to_bits().to_le_bytes());
    let b = calibration.to_bits();
    for row in b.gyro_matrix.iter().chain(&b.accel_matrix) {
        for v in row {
            crc.update(&v.to_le_bytes());
        }
    }
    for v in b.gyro_bias.iter().chain(&b.g_sensitivity) {
        crc.update(&v.to_le_bytes());
    }
    for v in [
        b.gyro_lowpass_ns,
        time_map.time_offset.nanos(),
        time_map.clock_drift_q40,
    ] {
        crc.update(&v.to_le_bytes());
    }
    crc.update(&frame_period_us.to_le_bytes());
    crc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::CalibrationBits;
    use crate::time::Duration;

    fn camera() -> CameraConfig {
        let mut c = CameraConfig::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5);
        c.readout_time = 0.01;
        c.frame_period = Some(1.0 / 30.0);
        c
    }

    #[test]
    fn every_number_changes_the_id() {
        let (c, cal, t) = (camera(), Calibration::IDENTITY, TimeMap::default());
        let base = model_id(&c, &cal, &t, 33_333);
        assert_eq!(
            base,
            model_id(&camera(), &Calibration::IDENTITY, &t, 33_333)
        );
        let mut ids = [0u32; 12];
        let cams: [fn(&mut CameraConfig); 6] = [
            |c| c.width = 641,
            |c| c.fx = 500.5,
            |c| c.readout_time = 0.0101,
            |c| c.direction = ReadoutDirection::BottomToTop,
            |c| c.distortion = [0.0, 1e-9],
            |c| c.frame_period = None,
        ];
        for (slot, change) in ids.iter_mut().zip(cams) {
            let mut c2 = camera();
            change(&mut c2);
            *slot = model_id(&c2, &cal, &t, 33_333);
        }
        let bits = cal.to_bits();
        let cals = [
            CalibrationBits {
                gyro_matrix: [[1 << 30, 1, 0], [0, 1 << 30, 0], [0, 0, 1 << 30]],
                ..bits
            },
            CalibrationBits {
                gyro_bias: [0, 0, -1],
                ..bits
            },
            CalibrationBits {
                gyro_lowpass_ns: 1,
                ..bits
            },
        ];
        for (slot, b) in ids[6..9].iter_mut().zip(cals) {
            *slot = model_id(&c, &Calibration::from_bits(b), &t, 33_333);
        }
        ids[9] = model_id(
            &c,
            &cal,
            &TimeMap {
                time_offset: Duration::from_nanos(1),
                ..t
            },
            33_333,
        );
        ids[10] = model_id(
            &c,
            &cal,
            &TimeMap {
                clock_drift_q40: -1,
                ..t
            },
            33_333,
        );
        ids[11] = model_id(&c, &cal, &t, 33_334);
        for (i, a) in ids.iter().enumerate() {
            assert_ne!(*a, base, "change {i}");
            for b in &ids[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
