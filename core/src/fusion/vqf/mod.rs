//! A VQF-class orientation filter (after Laidig & Seel, "VQF: Highly Accurate IMU
//! Orientation Estimation with Bias Estimation and Magnetic Disturbance Rejection",
//! Information Fusion 91, 2023), in fixed point, as specified in ALGORITHMS.md § VQF.
//!
//! - gyro strapdown integration: the shared [`Fusion`] driver (midpoint rate minus the
//!   bias estimate, the fused exponential-and-product step with error feedback) keeps q₆ = q_a ⊗ q_g;
//! - inclination: the specific force is rotated into the almost-inertial frame of q_g,
//!   low-passed there by a second-order Butterworth filter (τ_acc), rotated on by the
//!   inclination correction q_a, and q_a (and so q₆) is turned by the shortest arc that
//!   takes that direction to vertical ([`butterworth`]);
//! - gyro bias: a Kalman-filter-like estimate ([`bias`]), measured at rest by the
//!   low-passed gyro ([`rest`]) and in motion by the inclination correction rate;
//! - heading (9D): a scalar offset δ from the magnetometer with disturbance rejection
//!   ([`heading`]).
//!
//! Coefficients (Butterworth, exp(−dt/τ)) are computed once in f64 when the first
//! interval fixes the nominal sample period ([`coeffs`]).

// Fixed-point kernels index several parallel arrays by axis.
#![allow(clippy::needless_range_loop)]

pub mod bias;
pub mod butterworth;
pub mod coeffs;
pub mod heading;
pub mod rest;

use crate::imu::ImuSample;
use crate::math::q::{round_shift, sat32, sat32_all, shr_round, ONE_Q30};
use crate::math::vec3::normalize_raw;
use crate::math::{Accel, Quat, Rate, Vec3, Q30};
use crate::time::Duration;

use super::driver::{Correction, Fusion, FusionParams, Integration};
use super::{FusionError, OrientationFilter, Update};
use crate::math::wide::mul_i32_u32;
use bias::{BiasKf, BIAS_FRAC, P_FRAC};
use butterworth::{step_all, Butterworth, GUARD};
use heading::{Heading, HeadingCoeffs};
use rest::{RestCoeffs, RestDetector};

/// Magnetometer parameters (9D).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MagParams {
    /// Time constant of the heading correction τ_mag (default 8 s).
    pub tau_mag: Duration,
    /// Reject disturbed fields (default true).
    pub rejection: bool,
    /// Low-pass of the current norm and dip τ_cur (default 1/16 s).
    pub current_tau: Duration,
    /// Adaptation of the reference norm and dip τ_ref (default 16 s).
    pub ref_tau: Duration,
    /// Relative norm threshold (default 1/8).
    pub norm_threshold: Q30,
    /// Dip threshold, rad (default 11/64 ≈ 9.85°).
    pub dip_threshold: Q30,
    /// Undisturbed time before the reference adapts (default 0.5 s).
    pub min_undisturbed_time: Duration,
    /// Time of consistent, rotating field to accept a new reference (default 16 s).
    pub new_time: Duration,
    /// Rate needed to count that time, rad/s (default 11/32 ≈ 19.7 °/s).
    pub new_min_gyro: Rate,
    /// Longest rejection (default 64 s).
    pub max_rejection_time: Duration,
}

impl Default for MagParams {
    fn default() -> Self {
        Self {
            tau_mag: Duration::from_millis(8000),
            rejection: true,
            current_tau: Duration::from_micros(62_500),
            ref_tau: Duration::from_millis(16_000),
            norm_threshold: Q30::lit("0.125"),
            dip_threshold: Q30::lit("0.171875"),
            min_undisturbed_time: Duration::from_millis(500),
            new_time: Duration::from_millis(16_000),
            new_min_gyro: Rate::lit("0.34375"),
            max_rejection_time: Duration::from_millis(64_000),
        }
    }
}

/// VQF parameters. Defaults are binary fractions (ALGORITHMS.md § VQF lists them and
/// says which were tuned on BROAD).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct VqfParams {
    /// Accelerometer low-pass time constant τ_acc (default 3 s).
    pub tau_acc: Duration,
    /// Nominal sample period; `None`: the first interval rounded to 1 µs.
    pub sample_period: Option<Duration>,
    /// Estimate the bias at rest (default true).
    pub rest_bias: bool,
    /// Estimate the bias in motion (default true).
    pub motion_bias: bool,
    /// Initial bias uncertainty σ₀, rad/s (default 2⁻⁷ ≈ 0.45 °/s).
    pub bias_sigma_init: Rate,
    /// Time in which the bias uncertainty grows from 0 to σ₀ (default 128 s).
    pub bias_forgetting_time: Duration,
    /// Bias limit per axis, rad/s (default 2⁻⁵ ≈ 1.8 °/s).
    pub bias_clip: Rate,
    /// Uncertainty of the motion measurement averaged over 1 s, rad/s (default 2⁻⁵, tuned on
    /// BROAD).
    pub bias_sigma_motion: Rate,
    /// Weight ε of the vertical row relative to the motion rows (default 2⁻¹, tuned on
    /// BROAD).
    pub bias_vertical_forgetting: Q30,
    /// Uncertainty of the rest measurement averaged over 1 s, rad/s (default 2⁻¹¹).
    pub bias_sigma_rest: Rate,
    /// Longest interval between two updates of the bias estimator (default 32 ms): it
    /// runs on the means of blocks of D = 2^⌊log₂(T_b/dt)⌋ samples (1 ≤ D ≤ 256;
    /// `Duration::ZERO` or any T_b below two periods: every sample). ALGORITHMS.md
    /// § VQF, step 4.
    pub bias_period: Duration,
    /// Stillness needed for rest (default 1.5 s).
    pub rest_min_time: Duration,
    /// Rest low-pass time constant (default 0.5 s).
    pub rest_tau: Duration,
    /// Rest gyro threshold, rad/s (default 9/256 ≈ 2 °/s).
    pub rest_gyro_threshold: Rate,
    /// Rest accelerometer threshold, m/s² (default 0.5).
    pub rest_accel_threshold: Accel,
    /// Use the magnetometer when the sample has one (default true).
    pub use_magnetometer: bool,
    /// Magnetometer parameters.
    pub mag: MagParams,
}

impl Default for VqfParams {
    fn default() -> Self {
        Self {
            tau_acc: Duration::from_millis(3000),
            sample_period: None,
            rest_bias: true,
            motion_bias: true,
            bias_sigma_init: Rate::lit("0.0078125"),
            bias_forgetting_time: Duration::from_millis(128_000),
            bias_clip: Rate::lit("0.03125"),
            bias_sigma_motion: Rate::lit("0.03125"),
            bias_vertical_forgetting: Q30::lit("0.5"),
            bias_sigma_rest: Rate::lit("0.00048828125"),
            bias_period: Duration::from_millis(32),
            rest_min_time: Duration::from_millis(1500),
            rest_tau: Duration::from_millis(500),
            rest_gyro_threshold: Rate::lit("0.03515625"),
            rest_accel_threshold: Accel::lit("0.5"),
            use_magnetometer: true,
            mag: MagParams::default(),
        }
    }
}

/// Every coefficient of the sample path, fixed by the nominal period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct VqfCoeffs {
    /// Accelerometer Butterworth b₀, α.
    pub acc_b0: coeffs::Coef,
    /// See `acc_b0`.
    pub acc_alpha: coeffs::Coef,
    /// log₂ D of the bias estimator's block of D samples (0 ..= 8).
    pub bias_shift: u32,
    /// Butterworth b₀, α of τ_acc at the bias estimator's period D·dt.
    pub bias_b0: coeffs::Coef,
    /// See `bias_b0`.
    pub bias_alpha: coeffs::Coef,
    /// Process noise per bias update v = D·dt/T_f (Q30).
    pub v: i64,
    /// Motion row noise w = (σ_m/σ₀)²·(1 s/(D·dt)) (Q30).
    pub w_motion: i64,
    /// Vertical row noise w_motion/ε (Q30).
    pub w_vertical: i64,
    /// Rest row noise (σ_r/σ₀)²·(1 s/(D·dt)) (Q30).
    pub w_rest: i64,
    /// Bias clip, Q45.
    pub clip: i64,
    /// 1/dt in Q32 (1/s).
    pub inv_dt: i64,
    /// Rest detector.
    pub rest: RestCoeffs,
    /// Heading.
    pub heading: HeadingCoeffs,
}

impl VqfCoeffs {
    /// The coefficients for parameters `p` and nominal period `dt` (s).
    pub fn new(p: &VqfParams, dt: f64) -> Self {
        use coeffs::{block_shift, butterworth, first_order_gain_q30, quantise, samples_for};
        let secs = |d: Duration| d.as_secs_f64();
        let (acc_b0, acc_alpha) = butterworth(secs(p.tau_acc), dt);
        // The bias estimator's period: D samples.
        let bias_shift = block_shift(secs(p.bias_period), dt);
        let dt_b = dt * (1u32 << bias_shift) as f64;
        let (bias_b0, bias_alpha) = butterworth(secs(p.tau_acc), dt_b);
        let (rb0, ralpha) = butterworth(secs(p.rest_tau), dt);
        let s0 = p.bias_sigma_init.to_num::<f64>();
        let ratio2 = |s: Rate| {
            let r = s.to_num::<f64>() / s0;
            r * r
        };
        let w_motion = quantise(ratio2(p.bias_sigma_motion) / dt_b, P_FRAC);
        let eps = p.bias_vertical_forgetting.to_num::<f64>();
        let th2 = |v: i64| (v.max(0) as u64) * (v.max(0) as u64);
        let m = &p.mag;
        Self {
            acc_b0,
            acc_alpha,
            bias_shift,
            bias_b0,
            bias_alpha,
            v: quantise(dt_b / secs(p.bias_forgetting_time), P_FRAC),
            w_motion,
            w_vertical: quantise(ratio2(p.bias_sigma_motion) / dt_b / eps, P_FRAC),
            w_rest: quantise(ratio2(p.bias_sigma_rest) / dt_b, P_FRAC),
            clip: (p.bias_clip.to_bits().max(0) as i64) << (BIAS_FRAC - 25),
            inv_dt: quantise(1.0 / dt, 32),
            rest: RestCoeffs {
                b0: rb0,
                alpha: ralpha,
                th_gyro2: th2(p.rest_gyro_threshold.to_bits() as i64),
                th_accel2: th2(p.rest_accel_threshold.to_bits() as i64),
                n_rest: samples_for(secs(p.rest_min_time), dt),
                max_lp: (p.bias_clip.to_bits().max(0) as i64) << (BIAS_FRAC - 25),
            },
            heading: HeadingCoeffs {
                k_mag: first_order_gain_q30(secs(m.tau_mag), dt),
                k_cur: first_order_gain_q30(secs(m.current_tau), dt),
                k_ref: first_order_gain_q30(secs(m.ref_tau), dt),
                th_norm: m.norm_threshold.to_bits() as i64,
                th_dip: m.dip_threshold.to_bits() as i64,
                min_gyro2: th2(m.new_min_gyro.to_bits() as i64),
                n_undisturbed: samples_for(secs(m.min_undisturbed_time), dt),
                n_new: samples_for(secs(m.new_time), dt),
                n_max_reject: samples_for(secs(m.max_rejection_time), dt),
                reject: m.rejection,
            },
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
enum Setup {
    Pending(VqfParams),
    Ready(VqfCoeffs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct Flags {
    rest_bias: bool,
    motion_bias: bool,
    use_magnetometer: bool,
    sigma0: Rate,
}

/// The VQF correction: everything beyond the strapdown integration.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct VqfCorrection {
    /// The parameters until the first interval, then the coefficients derived from
    /// them (one or the other: the state stays small enough for a 16 KiB Cortex-M0).
    setup: Setup,
    /// The switches and σ₀ of the parameters, kept after the set-up.
    flags: Flags,
    st: VqfState,
}

/// The filter state proper (apart from the coefficients, so that the sample path can
/// borrow both without copying the coefficients onto the stack).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct VqfState {
    /// Inclination correction q_a (almost-inertial frame to the 6D earth frame).
    q_a: Quat,
    /// Butterworth of the specific force in the almost-inertial frame (Q23 in, Q43 out).
    acc_lp: Option<[Butterworth; 3]>,
    /// Butterworth, at the bias estimator's period, of the block means of the first two
    /// rows of R(q₆) (Q30 in, Q50 out) and of R(q₆)·b̂ (Rate Q25 in, Q45 out).
    r_lp: [Butterworth; 6],
    rb_lp: [Butterworth; 2],
    /// Whether the two low-passes above have been started.
    bias_started: bool,
    /// The current block: the sums of the first two rows of R(q₆) (Q30, |·| ≤ 2^38) and
    /// of the horizontal correction rates ω_c (Q45, saturating), the samples in it and
    /// those with a correction rate.
    block: BiasBlock,
    rest: RestDetector,
    at_rest: bool,
    kf: BiasKf,
    heading: Heading,
}

impl From<VqfParams> for VqfCorrection {
    fn from(p: VqfParams) -> Self {
        Self {
            setup: Setup::Pending(p),
            flags: Flags {
                rest_bias: p.rest_bias,
                motion_bias: p.motion_bias,
                use_magnetometer: p.use_magnetometer,
                sigma0: p.bias_sigma_init,
            },
            st: VqfState {
                q_a: Quat::IDENTITY,
                acc_lp: None,
                r_lp: [Butterworth::default(); 6],
                rb_lp: [Butterworth::default(); 2],
                bias_started: false,
                block: BiasBlock::default(),
                rest: RestDetector::default(),
                at_rest: false,
                kf: BiasKf::new(),
                heading: Heading::default(),
            },
        }
    }
}

/// The shortest rotation taking the unit vector `n` (Q30) to ẑ:
/// normalise([1 + n_z, n_y, −n_x, 0]); 180° about x when n ≈ −ẑ.
///
/// |[1 + n_z, n_y, −n_x]|² = 2(1 + n_z), so halving it gives a near-unit quaternion when
/// the correction is small (every sample but the first few), and the one-Newton-step
/// renormalisation (error < 2⁻³³ relative) replaces the general block-float one.
fn shortest_arc_to_up(n: [i32; 3]) -> Quat {
    let w = ONE_Q30 + n[2] as i64;
    if w < 1074 {
        return Quat::HALF_TURN_X;
    }
    // (2^30 + n_z)/2 etc.: halving a sum of two Q30 values keeps one more bit by doing
    // it in Q31 before the renormalisation's own rounding. (`shr_round`: the operands are
    // far below i64::MAX, where it equals `round_shift`.)
    // z = 0 (a rotation about a horizontal axis): the two products with it below skip
    // the four products of z.
    Quat::renormalize_raw_horizontal([
        shr_round(w, 1),
        shr_round(n[1] as i64, 1),
        shr_round(-(n[0] as i64), 1),
    ])
}

impl VqfCorrection {
    /// The bias estimate b̂ rounded to Rate.
    pub fn bias(&self) -> Vec3<Rate> {
        Vec3::<Rate>::from_bits(self.st.kf.b.map(|b| sat32(round_shift(b, BIAS_FRAC - 25))))
    }

    /// The bias uncertainty: √(max diagonal of P), rad/s.
    pub fn bias_sigma_f64(&self) -> f64 {
        let p = self.st.kf.p[0][0]
            .max(self.st.kf.p[1][1])
            .max(self.st.kf.p[2][2]);
        let s0 = self.flags.sigma0.to_num::<f64>();
        let r = p.max(0) as f64 / (1u64 << P_FRAC) as f64;
        // Host-side diagnostics only; a Newton square root keeps the core free of libm.
        let mut x = if r > 0.0 { r } else { return 0.0 };
        for _ in 0..40 {
            x = 0.5 * (x + r / x);
        }
        x * s0
    }

    /// Whether the last sample was at rest.
    pub fn rest_detected(&self) -> bool {
        self.st.at_rest
    }

    /// The heading state.
    pub fn heading(&self) -> &Heading {
        &self.st.heading
    }

    /// The coefficients, once the first interval has fixed them.
    pub fn coeffs(&self) -> Option<&VqfCoeffs> {
        match &self.setup {
            Setup::Ready(c) => Some(c),
            Setup::Pending(_) => None,
        }
    }

    /// Fixes the coefficients on the first interval (`dt` in Q32 s).
    fn set_up(&mut self, dt: u32) {
        if let Setup::Pending(p) = self.setup {
            let period = match p.sample_period {
                Some(d) => d.as_secs_f64(),
                None => coeffs::nominal_period(dt),
            };
            self.setup = Setup::Ready(VqfCoeffs::new(&p, period));
        }
    }
}

impl VqfState {
    /// The bias update of one sample (ALGORITHMS.md § VQF, step 4): the sample joins the
    /// current block; at the block's end, low-passes of its means of R(q₆) and R(q₆)b̂,
    /// prediction, then the rest rows or the motion rows.
    fn update_bias(&mut self, flags: &Flags, q6: Quat, corr_rate: Option<[i64; 3]>, c: &VqfCoeffs) {
        let r = q6.to_mat3().to_bits();
        let Some(m) = self.block.add(&r, corr_rate, c.bias_shift) else {
            return;
        };
        let first = !self.bias_started;
        self.bias_started = true;
        // b̂ is constant within a block (it changes only here), so the mean of r_i·b̂ over
        // the block is (mean of r_i)·b̂.
        // r_i·b̂ as Rate (Q25): the low-pass adds its 20 guard bits back (Q45).
        // `shr_round` is `round_shift` without the saturating add; the two differ only
        // within 2^19 of i64::MAX, where both saturate to i32::MAX — the same values.
        let r6 = m.r;
        let rb = sat32_all([0, 1].map(|i| {
            shr_round(
                self.kf.project([r6[3 * i], r6[3 * i + 1], r6[3 * i + 2]]),
                GUARD,
            )
        }));
        if first {
            self.r_lp = r6.map(Butterworth::steady);
            self.rb_lp = rb.map(Butterworth::steady);
        } else {
            step_all(&mut self.r_lp, r6, c.bias_b0, c.bias_alpha);
            step_all(&mut self.rb_lp, rb, c.bias_b0, c.bias_alpha);
        }
        self.kf.predict(c.v);
        if self.at_rest && flags.rest_bias {
            let z = self.rest.gyro_lp();
            for (i, &zi) in z.iter().enumerate() {
                self.kf.update_axis(i, zi, c.w_rest);
            }
        } else if let (true, Some(wc)) = (flags.motion_bias, m.corr_rate) {
            for i in 0..2 {
                // As for rb: the same values as `round_shift`.
                let h =
                    sat32_all([0, 1, 2].map(|j| shr_round(self.r_lp[3 * i + j].output(), GUARD)));
                let z = self.rb_lp[i].output().saturating_sub(wc[i]);
                self.kf.update(h, z, c.w_motion);
            }
            // The vertical row measures the current estimate: no pull, but the vertical
            // uncertainty stays bounded, so the horizontal rows cannot move it.
            self.kf.update_covariance(r[2], c.w_vertical);
        }
        self.kf.clamp(c.clip);
    }
}

/// The bias estimator's block of D = 2^shift samples: it runs once per block on the
/// block's means (ALGORITHMS.md § VQF, step 4). A mean over D samples is a boxcar whose
/// nulls lie on the multiples of the block rate 1/(D·dt), exactly the frequencies that
/// would alias to zero in the block rate's low-pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct BiasBlock {
    /// Sums of the first two rows of R(q₆), Q30 (|·| ≤ 2^30 · 256 = 2^38).
    r: [i64; 6],
    /// Sums of the horizontal correction rates ω_c, Q45 (saturating: a sum beyond 2^63
    /// needs rates beyond 2^13 rad/s).
    wc: [i64; 2],
    /// Samples in the block, and those of them with a correction rate (≤ 256).
    n: u16,
    n_wc: u16,
}

/// The means of a completed block.
struct BlockMeans {
    /// First two rows of R(q₆), Q30.
    r: [i32; 6],
    /// Horizontal ω_c over the samples that had one (Q45; `None`: none had).
    corr_rate: Option<[i64; 2]>,
}

impl BiasBlock {
    /// Adds a sample (R(q₆) in Q30, ω_c in Q45); at the block's 2^shift-th sample returns
    /// the block's means and starts the next block.
    fn add(
        &mut self,
        r: &[[i32; 3]; 3],
        corr_rate: Option<[i64; 3]>,
        shift: u32,
    ) -> Option<BlockMeans> {
        for i in 0..6 {
            self.r[i] += r[i / 3][i % 3] as i64;
        }
        if let Some(w) = corr_rate {
            self.wc = [
                self.wc[0].saturating_add(w[0]),
                self.wc[1].saturating_add(w[1]),
            ];
            self.n_wc += 1;
        }
        self.n += 1;
        if (self.n as u32) < 1 << shift {
            return None;
        }
        // The mean: a rounding shift by log₂ D (D = 1: the sample itself). A block with
        // some samples short of ω_c (accelerometer readings at a lower rate) averages
        // those it has, with a truncating division (a Q45 unit at most off).
        let mean = |s: i64| if shift == 0 { s } else { shr_round(s, shift) };
        let r = self.r.map(|s| sat32(mean(s)));
        let corr_rate = match self.n_wc {
            0 => None,
            n if n == self.n => Some(self.wc.map(mean)),
            n => Some(self.wc.map(|s| s / n as i64)),
        };
        *self = Self::default();
        Some(BlockMeans { r, corr_rate })
    }
}

impl Correction for VqfCorrection {
    /// The fused step (the same equation as the exponential then the product, a few
    /// 10⁻⁸ rad apart in rounding; BROAD's means unchanged to 10⁻⁴°): about 110 fewer
    /// instructions per update on a 64-bit host.
    const INTEGRATION: Integration = Integration::StepQ36;

    fn rate_correction(&mut self, _q: Quat, _s: &ImuSample, _dt: u32) -> [i64; 3] {
        // −b̂ in Rate raw units: the driver adds it to the midpoint rate. b̂ is within
        // the clip (< 2^51) here, clamped at the end of every bias update, so the
        // exact `shr_round` is `round_shift` without its saturating add.
        self.st.kf.b.map(|b| -shr_round(b, BIAS_FRAC - 25))
    }

    fn post_step(&mut self, _q_prev: Quat, q_pred: Quat, s: &ImuSample, dt: u32) -> Quat {
        self.set_up(dt);
        let Setup::Ready(c) = &self.setup else {
            return q_pred;
        };
        self.st.step(&self.flags, c, q_pred, s)
    }
}

impl VqfState {
    /// Steps 2–5 of ALGORITHMS.md § VQF for one sample; returns the corrected q₆.
    fn step(&mut self, flags: &Flags, c: &VqfCoeffs, q_pred: Quat, s: &ImuSample) -> Quat {
        self.at_rest = self.rest.update(s.gyro, s.accel, &c.rest);
        let (q6, corr_rate) = match s.accel {
            Some(a) => self.incline(c, q_pred, a),
            None => (q_pred, None),
        };
        if flags.rest_bias || flags.motion_bias {
            self.update_bias(flags, q6, corr_rate, c);
        }
        if let (true, Some(m)) = (flags.use_magnetometer, s.mag) {
            self.heading.update(q6, m, s.gyro, &c.heading);
        }
        q6
    }
}

impl VqfState {
    /// Step 3 (inclination) with an accelerometer reading `a`: the corrected q₆ and the
    /// correction rate ω_c (Q45 rad/s; `None` when the low-passed force is zero).
    fn incline(&mut self, c: &VqfCoeffs, q_pred: Quat, a: Vec3<Accel>) -> (Quat, Option<[i64; 3]>) {
        // q_g is only used to rotate a_k, whose low-pass is normalised below: the product
        // without its renormalisation (a rotation off by below 2⁻²⁶ |a|, about one unit
        // of Accel).
        let q_g = self.q_a.conj().mul_unrenormalized(q_pred);
        let a_i = q_g.rotate(a).to_bits();
        let lp = match self.acc_lp.as_mut() {
            Some(f) => step_all(f, a_i, c.acc_b0, c.acc_alpha),
            None => {
                self.acc_lp = Some(a_i.map(Butterworth::steady));
                a_i.map(|v| (v as i64) << GUARD)
            }
        };
        let Some(n0) = normalize_raw(lp) else {
            return (q_pred, None);
        };
        let n = self.q_a.rotate(Vec3::<Q30>::from_bits(n0)).to_bits();
        let qc = shortest_arc_to_up(n);
        self.q_a = qc.mul(self.q_a);
        // ω_c = 2·log(q_c)/dt: Q30 half angle × Q32 (1/s) = Q62 → ×2 → Q45.
        // q_c is about a horizontal axis (z = 0): the log without z's products.
        let th = qc.log_horizontal().to_bits();
        // q₆ without the product's renormalisation: its norm is 1 to the product's
        // rounding, and the next integration step (`Quat::step_q58`) renormalises it (its
        // Newton term −(|q|² − 1)/2).
        (
            qc.mul_unrenormalized(q_pred),
            Some(th.map(|v| scale_q16(v, c.inv_dt))),
        )
    }
}

/// round(v · x / 2^16) for an i32 `v` and 0 ≤ x < 2^63, saturating: x = x₁·2^32 + x₀,
/// v·x / 2^16 = v·x₁·2^16 + v·x₀ / 2^16 — two 32 × 32-bit products instead of an i128 one.
///
/// Where nothing saturates (x < 2⁴⁷, which holds for any period above 2⁻¹⁵ s: |v·x| <
/// 2⁷⁸, the result below 2⁶²) both partial products are one exact 128-bit product on a
/// 64-bit host: v·x₁·2¹⁶ + ⌊(v·x₀ + 2¹⁵)/2¹⁶⌋ = ⌊(v·x + 2¹⁵)/2¹⁶⌋.
fn scale_q16(v: i32, x: i64) -> i64 {
    #[cfg(target_pointer_width = "64")]
    if (0..1 << 47).contains(&x) {
        return ((v as i128 * x as i128 + (1 << 15)) >> 16) as i64;
    }
    scale_q16_split(v, x)
}

/// [`scale_q16`]'s split form (the 32-bit targets' form; on a 64-bit host only for
/// periods below 2⁻¹⁵ s, out of line there).
#[cfg_attr(target_pointer_width = "64", inline(never))]
fn scale_q16_split(v: i32, x: i64) -> i64 {
    let (x1, x0) = ((x >> 32) as u32, x as u32);
    // |v·x₀| < 2^63: the rounding add cannot overflow.
    let low = (mul_i32_u32(v, x0) + (1 << 15)) >> 16;
    // v·x₁·2^16 saturating. On Armv6-M a shift where it fits (|v·x₁| < 2^47, every
    // period above 2^-15 s), the same value as `saturating_mul(1 << 16)`, which there is
    // a call of `__aeabi_lmul` and an overflow test (measured with the leading-zeros
    // change of `bias`: −127 instructions per VQF update); on the Cortex-M4 the multiply
    // form is the shorter (+12 with the shift).
    let high = mul_i32_u32(v, x1);
    #[cfg(armv6m)]
    let high = if high.unsigned_abs() < 1 << 47 {
        high << 16
    } else {
        high.saturating_mul(1 << 16)
    };
    #[cfg(not(armv6m))]
    let high = high.saturating_mul(1 << 16);
    high.saturating_add(low)
}

/// The VQF-class filter: the shared driver with the VQF correction.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Vqf {
    f: Fusion<VqfCorrection>,
}

impl Vqf {
    /// A filter; the driver's own rest bias is not used (VQF estimates its bias itself),
    /// so `fusion.rest` is ignored.
    pub fn new(fusion: FusionParams, p: VqfParams) -> Self {
        Self {
            f: Fusion::new(
                FusionParams {
                    rest: None,
                    ..fusion
                },
                p.into(),
            ),
        }
    }

    /// The VQF state beyond the orientation.
    pub fn correction(&self) -> &VqfCorrection {
        self.f.correction()
    }

    /// The default VQF with the shared parameters `fusion`, both of its bias estimators
    /// on exactly when `fusion.rest` is (the filter of `AnyFilter::with_params`).
    pub fn with_fusion(fusion: FusionParams) -> Self {
        let bias = fusion.rest.is_some();
        Self::new(
            fusion,
            VqfParams {
                rest_bias: bias,
                motion_bias: bias,
                ..VqfParams::default()
            },
        )
    }

    /// The 6D orientation (gyro + accelerometer; arbitrary heading).
    pub fn orientation_6d(&self) -> Quat {
        self.f.orientation()
    }

    /// The 9D orientation exp(δ/2 ẑ) ⊗ q₆ (equal to q₆ before any magnetometer reading).
    pub fn orientation_9d(&self) -> Quat {
        let h = self.f.correction().heading();
        if h.started() {
            h.rotation().mul(self.f.orientation())
        } else {
            self.f.orientation()
        }
    }
}

impl OrientationFilter for Vqf {
    fn update(&mut self, s: &ImuSample) -> Result<Update, FusionError> {
        self.f.update(s)
    }

    /// The 9D orientation when a magnetometer has been read, else the 6D one.
    fn orientation(&self) -> Quat {
        self.orientation_9d()
    }

    fn gyro_bias(&self) -> Vec3<Rate> {
        self.f.correction().bias()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(t: f64, g: [f64; 3], a: [f64; 3]) -> ImuSample {
        ImuSample::from_f64(t, g, Some(a), None)
    }

    #[test]
    fn learns_a_bias_at_rest_and_levels_a_tilt() {
        let mut f = Vqf::new(FusionParams::default(), VqfParams::default());
        let b = [0.01, -0.005, 0.003];
        let tilt = 10f64.to_radians();
        let a = [0.0, 9.81 * tilt.sin(), 9.81 * tilt.cos()];
        for k in 0..20_000 {
            f.update(&still(k as f64 * 0.0035, b, a)).unwrap();
        }
        let est = f.gyro_bias().to_f64();
        for i in 0..3 {
            assert!((est[i] - b[i]).abs() < 2e-4, "{est:?}");
        }
        let up = f.orientation().up_in_body().to_f64();
        let an = [0.0, tilt.sin(), tilt.cos()];
        let err = (0..3).map(|i| (up[i] - an[i]).abs()).fold(0.0, f64::max);
        assert!(err < 1e-3, "{up:?}");
        assert!(f.correction().rest_detected());
    }

    /// A camera turning at 0.5 rad/s about a fixed tilted body axis (so that every bias
    /// component has a horizontal part at times), its gyro off by a constant bias; no
    /// rest; samples `dt` apart, an accelerometer reading every `accel_every`th one.
    /// Returns the bias error (rad/s, per axis) after `secs`.
    fn motion_bias_error(p: VqfParams, secs: f64, dt: f64, accel_every: usize) -> [f64; 3] {
        let mut f = Vqf::new(FusionParams::default(), p);
        let b = [0.01, -0.008, 0.005];
        let n = [0.3f64, 0.5, 0.8];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let u = n.map(|v| v / len);
        let w = u.map(|v| 0.5 * v);
        for k in 0..(secs / dt) as usize {
            let t = k as f64 * dt;
            // R(t)ᵀ ẑ g with q = [cos(θ/2), sin(θ/2) û]: rotate ẑ by q* (v + 2c(e × v) +
            // 2e × (e × v), e = −sin(θ/2) û).
            let (sh, ch) = (0.25 * t).sin_cos();
            let e = u.map(|v| -sh * v);
            let cross = |a: [f64; 3], b: [f64; 3]| {
                [
                    a[1] * b[2] - a[2] * b[1],
                    a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0],
                ]
            };
            let z = [0.0, 0.0, 1.0];
            let c1 = cross(e, z);
            let c2 = cross(e, c1);
            let a = [0, 1, 2].map(|i| 9.81 * (z[i] + 2.0 * ch * c1[i] + 2.0 * c2[i]));
            let g = [0, 1, 2].map(|i| w[i] + b[i]);
            let a = (k % accel_every == 0).then_some(a);
            f.update(&ImuSample::from_f64(t, g, a, None)).unwrap();
        }
        let est = f.gyro_bias().to_f64();
        [0, 1, 2].map(|i| est[i] - b[i])
    }

    #[test]
    fn the_block_estimator_learns_a_bias_in_motion_as_the_per_sample_one() {
        let every_sample = VqfParams {
            bias_period: Duration::ZERO,
            ..VqfParams::default()
        };
        let per_sample = motion_bias_error(every_sample, 300.0, 0.0035, 1);
        // Default: blocks of 8 samples (28 ms at 286 Hz).
        let block = motion_bias_error(VqfParams::default(), 300.0, 0.0035, 1);
        let norm = |e: [f64; 3]| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        // The bias was 0.0138 rad/s; after 300 s both have learnt it to 3.1·10⁻⁴ rad/s
        // (measured), and the two estimates are 1.2·10⁻⁷ rad/s apart.
        assert!(norm(per_sample) < 5e-4, "{per_sample:?}");
        assert!(norm(block) < 5e-4, "{block:?}");
        let d = [0, 1, 2].map(|i| block[i] - per_sample[i]);
        assert!(norm(d) < 1e-5, "{d:?}");
        // Accelerometer readings at a third of the rate (not what the filter is tuned for:
        // its low-passes count accelerometer samples): blocks average the correction rates
        // they have. Measured: 5.5·10⁻³ rad/s left of the 0.0138, against 8.2·10⁻³ for the
        // per-sample estimator, which updates on the readings alone.
        let sparse = motion_bias_error(VqfParams::default(), 300.0, 0.0035, 3);
        let sparse1 = motion_bias_error(every_sample, 300.0, 0.0035, 3);
        assert!(norm(sparse) < 7e-3, "{sparse:?}");
        assert!(norm(sparse) <= norm(sparse1), "{sparse:?} {sparse1:?}");
        // 8 kHz: blocks of the largest D, 256 (32 ms), against every sample, over 60 s
        // (measured: 5.5·10⁻³ rad/s left for both, 4.3·10⁻⁶ rad/s apart).
        let fast = motion_bias_error(VqfParams::default(), 60.0, 1.25e-4, 1);
        let fast1 = motion_bias_error(every_sample, 60.0, 1.25e-4, 1);
        let d = [0, 1, 2].map(|i| fast[i] - fast1[i]);
        assert!(norm(fast) < 0.5 * 0.0138, "{fast:?}");
        assert!(norm(d) < 1e-5, "{d:?}");
    }

    #[test]
    fn the_split_rate_product_is_the_wide_one() {
        for &v in &[0, 1, -1, 12_345, -987_654, i32::MAX, i32::MIN] {
            for &x in &[0i64, 1, 3_000 << 32, (1 << 42) + 12_345, i64::MAX] {
                let wide = (v as i128 * x as i128 + (1 << 15)) >> 16;
                let want = wide.clamp(i64::MIN as i128, i64::MAX as i128) as i64;
                let got = scale_q16(v, x);
                // Exact wherever the result fits; saturated (to within the rounding of
                // the low part) where it does not.
                assert!((got as i128 - want as i128).abs() <= 1 << 16, "{v}·{x}");
                if wide.abs() < 1 << 62 {
                    assert_eq!(got, want, "{v}·{x}");
                }
            }
        }
    }

    #[test]
    fn heading_follows_the_magnetometer() {
        let mut f = Vqf::new(FusionParams::default(), VqfParams::default());
        let yaw = 40f64.to_radians();
        let m = [20.0 * yaw.sin(), 20.0 * yaw.cos(), -40.0];
        for k in 0..5_000 {
            let s =
                ImuSample::from_f64(k as f64 * 0.0035, [0.0; 3], Some([0.0, 0.0, 9.81]), Some(m));
            f.update(&s).unwrap();
        }
        let q = f.orientation_9d().to_f64();
        let heading = 2.0 * q[3].atan2(q[0]);
        assert!((heading - yaw).abs() < 1e-3, "{}", heading.to_degrees());
    }
}
#[cfg(test)]
mod size {
    /// The firmware demo keeps one `AnyFilter` per kind (each as large as this) on a
    /// 16 KiB Cortex-M0; keep the VQF state from creeping up. Measured on the host: 1,272 B
    /// (the 64-bit hosts' wide coefficient forms add 64 B that a Cortex-M does not
    /// carry; the driver's cached interval and fused-step remainders 72 B; the bias
    /// estimator's block sums and its low-pass coefficients 112 B); the
    /// micro:bit run of `fusion-demo-qemu` in CI is the check that it still fits there.
    #[test]
    fn the_filter_state_stays_small() {
        let n = core::mem::size_of::<super::Vqf>();
        assert!(n <= 1280, "Vqf is {n} bytes");
    }
}
