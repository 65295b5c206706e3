//! A deterministic synthetic IMU stream in integers: rest, then coning.
//!
//! Coning is the classic test motion of strapdown integration (the body axis sweeps a
//! cone while the attitude never stops changing), and it has a closed form. With the
//! half-cone angle θ, the cone frequency f, Ω = 2πf and the phase φ = Ω·t, the true
//! orientation R_wc is the rotation by θ about the horizontal axis n = (cos φ, sin φ, 0):
//!
//! ```text
//! q(t)  = [cos θ/2, sin θ/2 · cos φ, sin θ/2 · sin φ, 0]
//! ω_c   = 2 q* ⊗ q̇   = Ω · (−sin θ sin φ,  sin θ cos φ,  cos θ − 1)    (rad/s, camera axes)
//! up_c  = R_wcᵀ ẑ     =     (−sin θ sin φ,  sin θ cos φ,  cos θ)        (unit, camera axes)
//! north_c = R_wcᵀ ŷ   = (sin φ cos φ (1 − cos θ),  cos θ + sin²φ (1 − cos θ),  −sin θ cos φ)
//! a_c   = g · up_c                                                      (specific force)
//! ```
//!
//! (R_wcᵀ is the rotation by −θ about n: v cos θ − (n × v) sin θ + n (n·v)(1 − cos θ),
//! Rodrigues' formula, for v = ẑ and v = ŷ; the world is ENU, y north.) A magnetometer
//! in a uniform field m_W = (0, H, Z) reads m_c = H·north_c + Z·up_c
//! ([`ConingSample::mag_ut`]).
//!
//! The stream first holds q(0) still for `rest_samples` (so that rest detection can
//! learn the gyro bias), then cones. The IMU measures in camera axes (identity
//! mounting), in counts of its full-scale setting:
//!
//! ```text
//! gyro  = round(ω_c · 32768 / (FS_dps · π/180)) + bias + noise
//!       = round(x · f · 360 · 32768 / FS_dps) + bias + noise     (x: the unit-free vector above)
//! accel = round(up_c · 32768 / FS_g) + noise
//! ```
//!
//! π cancels in the gyro scale, so the counts follow from integers and the Q30 sine
//! below, exactly and identically on every target. Everything saturates to i16, as the
//! sensor does at full scale.

use gyrowarp_core::imu::{AccelRange, GyroRange};
use gyrowarp_core::math::trig::HALF_PI_Q30;
use gyrowarp_core::math::{Vec3, Q30};

/// 1.0 in Q30.
const ONE: i64 = 1 << 30;

/// (sin, cos) of a phase given in turns (2³² = one full turn), both in Q30.
///
/// The phase is folded into [0, π/4] by quadrant and complement, then both functions
/// are Taylor series in Horner form (sin to x⁹, cos to x¹⁰): the truncation error is
/// below 2·10⁻⁹ at π/4, and the Q30 roundings add a few units of 2⁻³⁰. No division
/// table, no float: the same bits on a Cortex-M0 as on the host.
pub fn sin_cos_q30(phase: u32) -> (i32, i32) {
    let quadrant = phase >> 30;
    let r = phase & ((1 << 30) - 1); // angle within the quadrant; 2^30 = π/2
    let fold = r > (1 << 29);
    let r = if fold { (1 << 30) - r } else { r };
    // r < 2^30 and π/2 < 2^31 in Q30: the product is < 2^61.
    let x = (r as i64 * HALF_PI_Q30 + (1 << 29)) >> 30; // Q30 rad, ≤ π/4
    let x2 = (x * x) >> 30;
    let horner = |denominators: &[i64]| {
        denominators
            .iter()
            .fold(ONE, |t, d| ONE - ((x2 * t) >> 30) / d)
    };
    // sin x = x(1 − x²/6(1 − x²/20(1 − x²/42(1 − x²/72)))),
    // cos x = 1 − x²/2(1 − x²/12(1 − x²/30(1 − x²/56(1 − x²/90)))).
    let s = (x * horner(&[72, 42, 20, 6])) >> 30;
    let c = horner(&[90, 56, 30, 12, 2]);
    let (s, c) = if fold { (c, s) } else { (s, c) };
    let (s, c) = match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    };
    (s as i32, c as i32)
}

/// Integer division rounded to nearest, halves away from zero (d > 0).
fn div_round(n: i64, d: i64) -> i64 {
    if n >= 0 {
        (n + d / 2) / d
    } else {
        (n - d / 2) / d
    }
}

fn sat16(x: i64) -> i16 {
    x.clamp(i16::MIN as i64, i16::MAX as i64) as i16
}

/// Q30 × Q30 → Q30, truncated.
fn mul30(a: i64, b: i64) -> i64 {
    (a * b) >> 30
}

/// Parameters of the synthetic stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConingParams {
    /// Sample period in µs (1000: a 1 kHz output data rate).
    pub period_us: u32,
    /// Reading of the 32-bit µs timer at the first sample. The default starts 5 s before
    /// the timer wraps (2³² µs = 71.6 min) so that every run crosses the wrap.
    pub timer_start_us: u32,
    /// Samples at rest (holding q(0)) before the coning starts.
    pub rest_samples: u32,
    /// Half-cone angle θ in millidegrees (≤ 90 000).
    pub cone_angle_mdeg: u32,
    /// Cone frequency f in mHz (≤ 100 000: keeps the count arithmetic in i64).
    pub cone_freq_mhz: u32,
    /// Gyro full-scale setting.
    pub gyro_range: GyroRange,
    /// Accelerometer full-scale setting.
    pub accel_range: AccelRange,
    /// Constant gyro bias in counts (what rest detection should learn).
    pub gyro_bias_counts: [i16; 3],
    /// Half-width of the uniform noise in counts, on every axis of both sensors.
    pub noise_counts: u16,
    /// Seed of the noise generator (xorshift32; 0 is replaced by 1).
    pub seed: u32,
}

impl Default for ConingParams {
    /// 1 kHz, 8 s at rest (rest detection needs 1.5 s to decide, then learns with a
    /// 2 s time constant), then a 10° cone at 1 Hz (|ω| ≈ 63 °/s) with a ±250 °/s gyro
    /// and a ±4 g accelerometer; bias ≈ (0.092, −0.061, 0.038) °/s; noise ±3 counts
    /// (0.023 °/s, 0.37 mg).
    fn default() -> Self {
        Self {
            period_us: 1000,
            timer_start_us: u32::MAX - 5_000_000 + 1,
            rest_samples: 8000,
            cone_angle_mdeg: 10_000,
            cone_freq_mhz: 1000,
            gyro_range: GyroRange::Dps250,
            accel_range: AccelRange::G4,
            gyro_bias_counts: [12, -8, 5],
            noise_counts: 3,
            seed: 0x2545_f491,
        }
    }
}

/// One sample of the stream: what the IMU delivers, and the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConingSample {
    /// Index of the sample from the start of the stream.
    pub index: u64,
    /// Reading of the free-running 32-bit µs timer (wraps).
    pub timer_us: u32,
    /// Gyro counts (camera axes = IMU axes).
    pub gyro: [i16; 3],
    /// Accelerometer counts.
    pub accel: [i16; 3],
    /// The true up direction in camera axes, R_wcᵀ ẑ, unit, Q30.
    pub up: Vec3<Q30>,
    /// The true north direction in camera axes, R_wcᵀ ŷ (ENU: y north), unit, Q30.
    pub north: Vec3<Q30>,
}

impl ConingSample {
    /// A magnetometer's reading in a uniform field with horizontal (north) component
    /// `h_ut` and vertical (up) component `z_ut`, both in µT: H·north + Z·up as
    /// [`Gauss`](gyrowarp_core::math::Gauss) raw units (2⁻²⁰ µT), no noise. |H|, |Z| ≤ 2047 µT:
    /// each product is below 2^11 · 2^30, the sum below 2^42.
    pub fn mag_ut(&self, h_ut: i16, z_ut: i16) -> [i32; 3] {
        let (n, u) = (self.north.to_bits(), self.up.to_bits());
        // (µT · Q30) >> 10 = µT · 2^20: Gauss raw, rounded.
        core::array::from_fn(|i| {
            let m = h_ut as i64 * n[i] as i64 + z_ut as i64 * u[i] as i64;
            ((m + (1 << 9)) >> 10) as i32
        })
    }
}

/// The stream: an endless iterator of [`ConingSample`]s.
#[derive(Debug, Clone)]
pub struct ConingStream {
    p: ConingParams,
    /// (sin θ, cos θ) in Q30.
    sin_theta: i64,
    cos_theta: i64,
    index: u64,
    rng: u32,
}

impl ConingStream {
    /// A stream with the given parameters.
    pub fn new(p: ConingParams) -> Self {
        // θ as a phase: mdeg · 2^32 / 360 000.
        let theta = ((p.cone_angle_mdeg.min(90_000) as u64) << 32) / 360_000;
        let (s, c) = sin_cos_q30(theta as u32);
        Self {
            p,
            sin_theta: s as i64,
            cos_theta: c as i64,
            index: 0,
            rng: if p.seed == 0 { 1 } else { p.seed },
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ConingParams {
        &self.p
    }

    /// The cone phase φ at sample `index` in turns (2³² = one turn); 0 during the rest.
    fn phase(&self, index: u64) -> u32 {
        let Some(k) = index.checked_sub(self.p.rest_samples as u64) else {
            return 0;
        };
        // Turns = k · period · f = k · period_us · f_mHz / 10^9. Keep the fraction of a
        // turn exactly: n < 10^9 < 2^30, so n << 32 < 2^62.
        const TURN: u64 = 1_000_000_000;
        let f = self.p.cone_freq_mhz.min(100_000) as u64;
        let step = (self.p.period_us as u64 * f) % TURN;
        // Both factors are below 10^9: the product is below 2^60.
        let n = (k % TURN) * step % TURN;
        ((n << 32) / TURN) as u32
    }

    /// Uniform noise in [−noise_counts, noise_counts] (Marsaglia's xorshift32).
    fn noise(&mut self) -> i64 {
        let n = self.p.noise_counts as u32;
        if n == 0 {
            return 0;
        }
        let mut x = self.rng;
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        self.rng = x;
        (x % (2 * n + 1)) as i64 - n as i64
    }
}

impl Iterator for ConingStream {
    type Item = ConingSample;

    fn next(&mut self) -> Option<ConingSample> {
        let index = self.index;
        self.index += 1;
        let coning = index >= self.p.rest_samples as u64;
        let (sin_phi, cos_phi) = sin_cos_q30(self.phase(index));
        let (sp, cp) = (sin_phi as i64, cos_phi as i64);
        // The unit-free direction vector shared by ω/Ω and up (Q30).
        let ux = -mul30(self.sin_theta, sp);
        let uy = mul30(self.sin_theta, cp);
        let up = [ux, uy, self.cos_theta];
        // R_wcᵀ ŷ (module docs): 1 − cos θ once; |components| ≤ 1 in Q30.
        let vers = ONE - self.cos_theta;
        let north = [
            mul30(mul30(sp, cp), vers),
            self.cos_theta + mul30(mul30(sp, sp), vers),
            -mul30(cp, self.sin_theta),
        ];

        // Gyro: x · f_mHz · 360 / (1000 · FS_dps · 2^15) counts for x in Q30 (the 2^30 of
        // Q30 and the 32768 counts of full scale leave 2^15). |x| ≤ 2^30, f ≤ 10^5:
        // the numerator is < 2^56.
        let rate = if coning {
            [ux, uy, self.cos_theta - ONE]
        } else {
            [0; 3]
        };
        let f = self.p.cone_freq_mhz.min(100_000) as i64;
        let gyro_den = 1000 * self.p.gyro_range.dps() as i64 * (1 << 15);
        let mut gyro = [0i16; 3];
        for (i, g) in gyro.iter_mut().enumerate() {
            let counts = div_round(rate[i] * f * 360, gyro_den);
            *g = sat16(counts + self.p.gyro_bias_counts[i] as i64 + self.noise());
        }

        // Accelerometer: up · 32768 / FS_g counts, i.e. up_q30 / (FS_g · 2^15).
        let accel_den = self.p.accel_range.g() as i64 * (1 << 15);
        let mut accel = [0i16; 3];
        for (i, a) in accel.iter_mut().enumerate() {
            *a = sat16(div_round(up[i], accel_den) + self.noise());
        }

        let timer_us = self
            .p
            .timer_start_us
            .wrapping_add((index as u32).wrapping_mul(self.p.period_us));
        Some(ConingSample {
            index,
            timer_us,
            gyro,
            accel,
            up: Vec3::<Q30>::from_bits(up.map(|v| v as i32)),
            north: Vec3::<Q30>::from_bits(north.map(|v| v as i32)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn sine_matches_f64_over_the_whole_turn() {
        let mut worst = 0.0f64;
        for k in 0..=4096u64 {
            // Include the fold and quadrant boundaries and odd phases in between.
            let phase = ((k << 32) / 4096).min(u32::MAX as u64) as u32;
            for p in [phase, phase.wrapping_add(12_345_679)] {
                let a = p as f64 / 2f64.powi(32) * 2.0 * PI;
                let (s, c) = sin_cos_q30(p);
                let es = (s as f64 / 2f64.powi(30) - a.sin()).abs();
                let ec = (c as f64 / 2f64.powi(30) - a.cos()).abs();
                worst = worst.max(es).max(ec);
            }
        }
        assert!(worst < 5e-9, "worst sin/cos error {worst:e}");
    }

    /// The counts of the closed-form model, in f64.
    fn model(p: &ConingParams, index: u64) -> ([f64; 3], [f64; 3]) {
        let theta = (p.cone_angle_mdeg as f64 / 1000.0).to_radians();
        let omega = 2.0 * PI * p.cone_freq_mhz as f64 / 1000.0;
        let k = index.saturating_sub(p.rest_samples as u64) as f64;
        let phi = omega * k * p.period_us as f64 * 1e-6;
        let up = [
            -theta.sin() * phi.sin(),
            theta.sin() * phi.cos(),
            theta.cos(),
        ];
        let w = if index >= p.rest_samples as u64 {
            [up[0] * omega, up[1] * omega, (theta.cos() - 1.0) * omega]
        } else {
            [0.0; 3]
        };
        let per_rad_s = 32768.0 / (p.gyro_range.dps() as f64).to_radians();
        let per_g = 32768.0 / p.accel_range.g() as f64;
        (w.map(|v| v * per_rad_s), up.map(|v| v * per_g))
    }

    #[test]
    fn counts_follow_the_closed_form() {
        let p = ConingParams {
            noise_counts: 0,
            gyro_bias_counts: [0; 3],
            ..ConingParams::default()
        };
        let mut max_g = 0i16;
        for s in ConingStream::new(p).take(13_000) {
            let (g, a) = model(&p, s.index);
            for i in 0..3 {
                // Rounded to the nearest count: within half a count plus the Q30 error.
                assert!((s.gyro[i] as f64 - g[i]).abs() <= 0.5 + 1e-3, "{s:?} {g:?}");
                assert!(
                    (s.accel[i] as f64 - a[i]).abs() <= 0.5 + 1e-3,
                    "{s:?} {a:?}"
                );
                max_g = max_g.max(s.gyro[i].abs());
            }
            let up = s.up.to_f64();
            let n = (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt();
            assert!((n - 1.0).abs() < 1e-8);
        }
        // 2π · sin 10° rad/s at ±250 °/s is 8194 counts: the motion is really there.
        assert!((8190..=8198).contains(&max_g), "{max_g}");
    }

    #[test]
    fn north_and_the_magnetometer_follow_the_rotation() {
        // R_wc from the quaternion q = [cos θ/2, sin θ/2 cos φ, sin θ/2 sin φ, 0] in f64:
        // its second row is R_wcᵀ ŷ (north in camera axes), its last R_wcᵀ ẑ (up).
        let p = ConingParams::default();
        let theta = (p.cone_angle_mdeg as f64 / 1000.0).to_radians();
        let omega = 2.0 * PI * p.cone_freq_mhz as f64 / 1000.0;
        for s in ConingStream::new(p).skip(7_990).take(1_500) {
            let k = s.index.saturating_sub(p.rest_samples as u64) as f64;
            let phi = omega * k * p.period_us as f64 * 1e-6;
            let (w, x, y) = (
                (theta / 2.0).cos(),
                (theta / 2.0).sin() * phi.cos(),
                (theta / 2.0).sin() * phi.sin(),
            );
            // R = I + 2w[v]× + 2[v]×², v = (x, y, 0): the second row of R is R_wcᵀ ŷ.
            let north = [2.0 * x * y, 1.0 - 2.0 * x * x, -2.0 * w * x];
            let up = [-2.0 * w * y, 2.0 * w * x, 1.0 - 2.0 * (x * x + y * y)];
            let (n, u) = (s.north.to_f64(), s.up.to_f64());
            for i in 0..3 {
                assert!((n[i] - north[i]).abs() < 1e-8, "{n:?} {north:?}");
                assert!((u[i] - up[i]).abs() < 1e-8, "{u:?} {up:?}");
            }
            let dot: f64 = (0..3).map(|i| n[i] * u[i]).sum();
            assert!(dot.abs() < 1e-8);
            // 25 µT north, 43 µT down: |m| = √(25² + 43²) µT, within 1e-5 µT.
            let m = s.mag_ut(25, -43).map(|v| v as f64 / 2f64.powi(20));
            let norm = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
            assert!((norm - (25f64 * 25.0 + 43.0 * 43.0).sqrt()).abs() < 1e-5);
            for i in 0..3 {
                assert!((m[i] - (25.0 * north[i] - 43.0 * up[i])).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn bias_and_noise_are_bounded_and_deterministic() {
        let p = ConingParams::default();
        let still = ConingParams {
            noise_counts: 0,
            gyro_bias_counts: [0; 3],
            ..p
        };
        let a: Vec<_> = ConingStream::new(p).take(2000).collect();
        let b: Vec<_> = ConingStream::new(p).take(2000).collect();
        assert_eq!(a, b);
        let clean: Vec<_> = ConingStream::new(still).take(2000).collect();
        let mut sum = [0i64; 3];
        for (n, c) in a.iter().zip(&clean) {
            for (i, s) in sum.iter_mut().enumerate() {
                let d = (n.gyro[i] - c.gyro[i]) as i64 - p.gyro_bias_counts[i] as i64;
                assert!(d.abs() <= 3);
                assert!((n.accel[i] - c.accel[i]).abs() <= 3);
                *s += d;
            }
        }
        // Zero-mean noise: the mean of 2000 uniform ±3 draws is within ±0.2 (≈ 4σ).
        assert!(sum.iter().all(|s| s.abs() < 400), "{sum:?}");
    }

    #[test]
    fn timer_wraps_during_the_default_run() {
        let p = ConingParams::default();
        let mut s = ConingStream::new(p);
        let first = s.next().unwrap().timer_us;
        let wraps = s
            .take(9999)
            .map(|x| x.timer_us)
            .fold((first, 0), |(last, n), t| (t, n + (t < last) as u32))
            .1;
        assert_eq!(wraps, 1);
    }
}
