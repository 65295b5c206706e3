//! The synthetic IMU stream of `benches/vqf.rs` and `examples/vqf_count.rs`: gyro
//! (rad/s), accelerometer (m/s²) and magnetometer (µT) samples `DT` apart, `N` of them,
//! slow sinusoids so that every branch of the filter runs as in motion.

use gyrowarp_core::imu::ImuSample;

/// The sample interval, s.
pub const DT: f64 = 0.0035;
/// The samples in one pass (the callers loop over them).
pub const N: usize = 4096;

/// (gyro, accelerometer, magnetometer) at t = k·DT, k = 0 … N − 1.
pub fn samples() -> Vec<([f64; 3], [f64; 3], [f64; 3])> {
    (0..N)
        .map(|k| {
            let t = k as f64 * DT;
            let g = [
                0.3 * (1.1 * t).sin(),
                -0.2 * (0.7 * t).cos(),
                0.5 * (0.3 * t).sin(),
            ];
            let a = [0.4 * (2.0 * t).sin(), 0.3, 9.8];
            let m = [20.0 * t.cos(), 20.0 * t.sin(), -40.0];
            (g, a, m)
        })
        .collect()
}

/// The same samples as the core's [`ImuSample`]s, with the magnetometer when `mag`.
pub fn core_samples(data: &[([f64; 3], [f64; 3], [f64; 3])], mag: bool) -> Vec<ImuSample> {
    data.iter()
        .enumerate()
        .map(|(k, (g, a, m))| ImuSample::from_f64(k as f64 * DT, *g, Some(*a), mag.then_some(*m)))
        .collect()
}
