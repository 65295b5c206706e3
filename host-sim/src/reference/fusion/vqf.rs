//! The VQF-class filter in f64 (ALGORITHMS.md § VQF), written from the equations, never
//! calling the core.
//!
//! Strapdown integration of ω̄ − b̂, then per sample: rest detection on Butterworth
//! low-passes of the gyro and accelerometer; the specific force rotated into the
//! almost-inertial frame of q_g = q_a⁻¹ ⊗ q₆, Butterworth low-passed there (τ_acc) and
//! turned to vertical by the shortest arc, which updates q_a and q₆; a three-state
//! Kalman estimate of the gyro bias from the rest gyro or from the inclination
//! correction rate; and, with a magnetometer, a scalar heading offset δ with
//! magnetic-disturbance rejection, q₉ = exp(δ/2 ẑ) ⊗ q₆.
//!
//! Coefficients are quantised to the grids the core uses (Butterworth 31-bit mantissas, Kalman noise
//! 2⁻³⁰, gains 2⁻³⁰, 1/dt 2⁻³²) so that both implementations run the very same filter;
//! everything on the sample path is plain f64.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use super::initial::initial_orientation;
use super::interval::{IntegrationParams, SampleClock, Step};
use super::{integrate_midpoint, ReferenceFilter, UpdateOutcome};

/// Magnetometer parameters (defaults as in the core).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VqfMagParams {
    /// τ_mag, s (8).
    pub tau_mag: f64,
    /// Reject disturbances (true).
    pub rejection: bool,
    /// τ_cur, s (1/16).
    pub current_tau: f64,
    /// τ_ref, s (16).
    pub ref_tau: f64,
    /// Relative norm threshold (1/8).
    pub norm_threshold: f64,
    /// Dip threshold, rad (11/64).
    pub dip_threshold: f64,
    /// Undisturbed time before the reference adapts, s (0.5).
    pub min_undisturbed_time: f64,
    /// Consistent rotating time for a new reference, s (16).
    pub new_time: f64,
    /// Rate that counts as rotating, rad/s (11/32).
    pub new_min_gyro: f64,
    /// Longest rejection, s (64).
    pub max_rejection_time: f64,
}

impl Default for VqfMagParams {
    fn default() -> Self {
        VqfMagParams {
            tau_mag: 8.0,
            rejection: true,
            current_tau: 0.0625,
            ref_tau: 16.0,
            norm_threshold: 0.125,
            dip_threshold: 0.171875,
            min_undisturbed_time: 0.5,
            new_time: 16.0,
            new_min_gyro: 0.34375,
            max_rejection_time: 64.0,
        }
    }
}

/// VQF parameters (defaults as in the core; see ALGORITHMS.md § VQF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VqfParams {
    /// τ_acc, s (3).
    pub tau_acc: f64,
    /// Nominal sample period, s; `None`: the first interval rounded to 1 µs.
    pub sample_period: Option<f64>,
    /// Bias at rest (true).
    pub rest_bias: bool,
    /// Bias in motion (true).
    pub motion_bias: bool,
    /// σ₀, rad/s (2⁻⁷).
    pub bias_sigma_init: f64,
    /// T_f, s (128).
    pub bias_forgetting_time: f64,
    /// Bias clip, rad/s (2⁻⁵).
    pub bias_clip: f64,
    /// σ_m, rad/s (2⁻⁵).
    pub bias_sigma_motion: f64,
    /// ε (2⁻¹).
    pub bias_vertical_forgetting: f64,
    /// σ_r, rad/s (2⁻¹¹).
    pub bias_sigma_rest: f64,
    /// T_b, s (0.032): the bias estimator runs on blocks of D = 2^⌊log₂(T_b/dt)⌋ samples,
    /// 1 ≤ D ≤ 256.
    pub bias_period: f64,
    /// Stillness before rest, s (1.5).
    pub rest_min_time: f64,
    /// τ_rest, s (0.5).
    pub rest_tau: f64,
    /// Rest gyro threshold, rad/s (9/256).
    pub rest_gyro_threshold: f64,
    /// Rest accelerometer threshold, m/s² (0.5).
    pub rest_accel_threshold: f64,
    /// Use the magnetometer (true).
    pub use_magnetometer: bool,
    /// Magnetometer parameters.
    pub mag: VqfMagParams,
}

impl Default for VqfParams {
    fn default() -> Self {
        VqfParams {
            tau_acc: 3.0,
            sample_period: None,
            rest_bias: true,
            motion_bias: true,
            bias_sigma_init: 0.0078125,
            bias_forgetting_time: 128.0,
            bias_clip: 0.03125,
            bias_sigma_motion: 0.03125,
            bias_vertical_forgetting: 0.5,
            bias_sigma_rest: 0.00048828125,
            bias_period: 0.032,
            rest_min_time: 1.5,
            rest_tau: 0.5,
            rest_gyro_threshold: 0.03515625,
            rest_accel_threshold: 0.5,
            use_magnetometer: true,
            mag: VqfMagParams::default(),
        }
    }
}

fn grid(x: f64, frac: i32) -> f64 {
    (x * 2f64.powi(frac)).round() / 2f64.powi(frac)
}

/// Whole samples of period `dt` spanning `t` (at least one).
fn samples_for(t: f64, dt: f64) -> u32 {
    let n = t / dt;
    let w = n.floor();
    let w = if w < n - 1e-9 { w + 1.0 } else { w };
    (w.max(1.0)).min(u32::MAX as f64) as u32
}

/// x on the grid of 31-bit mantissas (the core's `Coef`): doubled to [2³⁰, 2³¹),
/// rounded, scaled back.
fn mantissa31(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    let (mut y, mut e) = (x, 0);
    while y < 1_073_741_824.0 && e < 62 {
        y *= 2.0;
        e += 1;
    }
    (y + 0.5).floor() / 2f64.powi(e)
}

/// Butterworth (b₀, α) of the difference form, on the 31-bit mantissa grid.
pub fn butterworth_coeffs(tau: f64, dt: f64) -> (f64, f64) {
    let s2 = std::f64::consts::SQRT_2;
    let half = s2 / tau * dt / 2.0;
    if !(half > 0.0 && half < 1.5) {
        return (0.25, 2.0);
    }
    let k = half.tan();
    let norm = 1.0 / (1.0 + s2 * k + k * k);
    (
        mantissa31(k * k * norm),
        mantissa31((4.0 * k * k + 2.0 * s2 * k) * norm),
    )
}

/// One Butterworth channel in the difference form v += b₀(x + 2x₁ + x₂ − 4y₂) − α v;
/// y += v.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Butter {
    x1: f64,
    x2: f64,
    y1: f64,
    v1: f64,
}

impl Butter {
    fn steady(x: f64) -> Self {
        Butter {
            x1: x,
            x2: x,
            y1: x,
            v1: 0.0,
        }
    }
    fn step(&mut self, x: f64, (b0, alpha): (f64, f64)) -> f64 {
        let y2 = self.y1 - self.v1;
        let d = b0 * (x + 2.0 * self.x1 + self.x2 - 4.0 * y2) - alpha * self.v1;
        self.v1 += d;
        self.y1 += self.v1;
        self.x2 = self.x1;
        self.x1 = x;
        self.y1
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Coeffs {
    acc: (f64, f64),
    rest: (f64, f64),
    /// Samples per bias block D, and τ_acc's Butterworth at the block period D·dt.
    block: u32,
    bias_lp: (f64, f64),
    v: f64,
    w_motion: f64,
    w_vertical: f64,
    w_rest: f64,
    inv_dt: f64,
    n_rest: u32,
    k_mag: f64,
    k_cur: f64,
    k_ref: f64,
    n_undisturbed: u32,
    n_new: u32,
    n_max_reject: u32,
}

impl Coeffs {
    fn new(p: &VqfParams, dt: f64) -> Self {
        let r2 = |s: f64| (s / p.bias_sigma_init).powi(2);
        let gain = |tau: f64| {
            if tau <= 0.0 {
                1.0
            } else {
                grid(1.0 - (-dt / tau).exp(), 30)
            }
        };
        let m = &p.mag;
        // D: the largest power of two up to 256 whose D samples span at most T_b.
        let mut block = 1u32;
        while block < 256 && (2 * block) as f64 * dt <= p.bias_period * (1.0 + 1e-9) {
            block *= 2;
        }
        let dt_b = dt * block as f64;
        Coeffs {
            acc: butterworth_coeffs(p.tau_acc, dt),
            rest: butterworth_coeffs(p.rest_tau, dt),
            block,
            bias_lp: butterworth_coeffs(p.tau_acc, dt_b),
            v: grid(dt_b / p.bias_forgetting_time, 30),
            w_motion: grid(r2(p.bias_sigma_motion) / dt_b, 30),
            w_vertical: grid(
                r2(p.bias_sigma_motion) / dt_b / p.bias_vertical_forgetting,
                30,
            ),
            w_rest: grid(r2(p.bias_sigma_rest) / dt_b, 30),
            inv_dt: grid(1.0 / dt, 32),
            n_rest: samples_for(p.rest_min_time, dt),
            k_mag: gain(m.tau_mag),
            k_cur: gain(m.current_tau),
            k_ref: gain(m.ref_tau),
            n_undisturbed: samples_for(m.min_undisturbed_time, dt),
            n_new: samples_for(m.new_time, dt),
            n_max_reject: samples_for(m.max_rejection_time, dt),
        }
    }
}

/// The magnetometer heading state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Heading {
    delta: f64,
    n: u32,
    cur: Option<[f64; 2]>,
    reference: [f64; 2],
    candidate: [f64; 2],
    cand_n: u32,
    undisturbed_n: u32,
    reject_n: u32,
    disturbed: bool,
}

fn wrap(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut a = a % two_pi;
    if a > std::f64::consts::PI {
        a -= two_pi;
    } else if a <= -std::f64::consts::PI {
        a += two_pi;
    }
    a
}

impl Heading {
    fn close(a: [f64; 2], b: [f64; 2], m: &VqfMagParams) -> bool {
        (a[0] - b[0]).abs() < b[0] * m.norm_threshold && (a[1] - b[1]).abs() < m.dip_threshold
    }

    fn update(
        &mut self,
        q6: &UnitQuaternion<f64>,
        mag: Vector3<f64>,
        gyro: Vector3<f64>,
        c: &Coeffs,
        m: &VqfMagParams,
    ) {
        let norm = mag.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return;
        }
        let me = q6 * mag;
        let dip = me.z.atan2(me.x.hypot(me.y));
        let target = me.x.atan2(me.y);
        let now = [norm, dip];
        let lp = |x: f64, t: f64, k: f64| x + k * (t - x);
        let cur = match self.cur {
            None => {
                self.reference = now;
                now
            }
            Some(p) => [lp(p[0], now[0], c.k_cur), lp(p[1], now[1], c.k_cur)],
        };
        self.cur = Some(cur);
        if !m.rejection || Self::close(cur, self.reference, m) {
            self.disturbed = false;
            self.undisturbed_n = self.undisturbed_n.saturating_add(1);
            self.reject_n = 0;
            self.cand_n = 0;
            if self.undisturbed_n >= c.n_undisturbed {
                self.reference = [
                    lp(self.reference[0], cur[0], c.k_ref),
                    lp(self.reference[1], cur[1], c.k_ref),
                ];
            }
        } else {
            self.disturbed = true;
            self.undisturbed_n = 0;
            self.reject_n = self.reject_n.saturating_add(1);
            if self.cand_n == 0 || !Self::close(cur, self.candidate, m) {
                self.candidate = cur;
                self.cand_n = 1;
            } else {
                self.candidate = [
                    lp(self.candidate[0], cur[0], c.k_ref),
                    lp(self.candidate[1], cur[1], c.k_ref),
                ];
                if gyro.norm_squared() >= m.new_min_gyro * m.new_min_gyro {
                    self.cand_n = self.cand_n.saturating_add(1);
                }
            }
            if self.cand_n >= c.n_new {
                self.reference = self.candidate;
                self.cand_n = 0;
                self.disturbed = false;
            }
        }
        if !self.disturbed || self.reject_n > c.n_max_reject {
            self.n = self.n.saturating_add(1);
            // 1/n on the 2⁻³⁰ grid, rounded as the core does: ⌊(2³⁰ + ⌊n/2⌋)/n⌋.
            let n = self.n as u64;
            let inv_n = (((1u64 << 30) + n / 2) / n) as f64 / 2f64.powi(30);
            let k = c.k_mag.max(inv_n);
            self.delta = wrap(self.delta + k * wrap(target - self.delta));
        }
    }
}

/// Filter `vqf` in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct VqfFilter {
    clock: SampleClock,
    p: VqfParams,
    c: Option<Coeffs>,
    q6: UnitQuaternion<f64>,
    q_a: UnitQuaternion<f64>,
    acc_lp: Option<[Butter; 3]>,
    r_lp: Option<([Butter; 6], [Butter; 2])>,
    /// The current bias block: Σ of the first two rows of R(q₆), samples in it, Σ of the
    /// horizontal correction rates and how many samples had one.
    block_r: [f64; 6],
    block_n: u32,
    block_wc: [f64; 2],
    block_n_wc: u32,
    rest_gyro: Option<[Butter; 3]>,
    rest_acc: Option<[Butter; 3]>,
    still_n: u32,
    at_rest: bool,
    bias: Vector3<f64>,
    /// P/σ₀².
    p_mat: Matrix3<f64>,
    heading: Heading,
}

impl VqfFilter {
    /// A filter that has seen no sample; `integration` as for the other filters, except
    /// that its rest detector is not used (VQF estimates its own bias).
    pub fn new(integration: IntegrationParams, p: VqfParams) -> Self {
        VqfFilter {
            clock: SampleClock::new(IntegrationParams {
                rest: None,
                ..integration
            }),
            p,
            c: None,
            q6: UnitQuaternion::identity(),
            q_a: UnitQuaternion::identity(),
            acc_lp: None,
            r_lp: None,
            block_r: [0.0; 6],
            block_n: 0,
            block_wc: [0.0; 2],
            block_n_wc: 0,
            rest_gyro: None,
            rest_acc: None,
            still_n: 0,
            at_rest: false,
            bias: Vector3::zeros(),
            p_mat: Matrix3::identity(),
            heading: Heading::default(),
        }
    }

    /// The 6D orientation (arbitrary heading).
    pub fn orientation_6d(&self) -> UnitQuaternion<f64> {
        self.q6
    }

    /// The 9D orientation exp(δ/2 ẑ) ⊗ q₆ (q₆ before any magnetometer reading).
    pub fn orientation_9d(&self) -> UnitQuaternion<f64> {
        if self.heading.cur.is_some() {
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.heading.delta) * self.q6
        } else {
            self.q6
        }
    }

    /// Whether the last sample was at rest.
    pub fn rest_detected(&self) -> bool {
        self.at_rest
    }

    /// Whether the magnetic field is judged disturbed.
    pub fn mag_disturbed(&self) -> bool {
        self.heading.disturbed
    }

    fn rest_update(&mut self, gyro: Vector3<f64>, accel: Option<Vector3<f64>>, c: &Coeffs) {
        let step3 = |f: &mut [Butter; 3], x: Vector3<f64>| -> f64 {
            (0..3)
                .map(|i| (x[i] - f[i].step(x[i], c.rest)).powi(2))
                .sum()
        };
        let p = &self.p;
        let still_g = match self.rest_gyro.as_mut() {
            Some(f) => {
                step3(f, gyro) < p.rest_gyro_threshold.powi(2)
                    && f.iter().all(|b| b.y1.abs() <= p.bias_clip)
            }
            None => {
                self.rest_gyro = Some([0, 1, 2].map(|i| Butter::steady(gyro[i])));
                true
            }
        };
        let still_a = match (accel, self.rest_acc.as_mut()) {
            (Some(a), Some(f)) => step3(f, a) < p.rest_accel_threshold.powi(2),
            (Some(a), None) => {
                self.rest_acc = Some([0, 1, 2].map(|i| Butter::steady(a[i])));
                true
            }
            (None, _) => true,
        };
        self.still_n = if still_g && still_a {
            self.still_n.saturating_add(1)
        } else {
            0
        };
        self.at_rest = self.still_n >= c.n_rest;
    }

    fn kf_update(&mut self, h: Vector3<f64>, z: f64, w: f64) {
        let g = self.p_mat * h;
        let s = h.dot(&g) + w;
        if s <= 0.0 {
            return;
        }
        let k = g / s;
        self.bias += k * (z - h.dot(&self.bias));
        self.p_mat -= k * g.transpose();
        // Keep P exactly symmetric, as the core does (upper triangle mirrored).
        for i in 0..3 {
            for j in 0..i {
                self.p_mat[(i, j)] = self.p_mat[(j, i)];
            }
        }
    }

    fn bias_update(&mut self, corr_rate: Option<Vector3<f64>>, c: &Coeffs) {
        let r = self.q6.to_rotation_matrix().into_inner();
        // The sample joins the block; the estimator runs at the block's end, on its means.
        for i in 0..6 {
            self.block_r[i] += r[(i / 3, i % 3)];
        }
        if let Some(w) = corr_rate {
            self.block_wc[0] += w[0];
            self.block_wc[1] += w[1];
            self.block_n_wc += 1;
        }
        self.block_n += 1;
        if self.block_n < c.block {
            return;
        }
        let n = self.block_n as f64;
        let r_mean: [f64; 6] = self.block_r.map(|v| v / n);
        let wc = (self.block_n_wc > 0).then(|| {
            let m = self.block_n_wc as f64;
            [self.block_wc[0] / m, self.block_wc[1] / m]
        });
        (self.block_r, self.block_n, self.block_wc, self.block_n_wc) = ([0.0; 6], 0, [0.0; 2], 0);
        // b̂ is constant within the block: the mean of r_i·b̂ is (mean r_i)·b̂.
        let rb = [0, 1].map(|i| {
            Vector3::new(r_mean[3 * i], r_mean[3 * i + 1], r_mean[3 * i + 2]).dot(&self.bias)
        });
        let (r_lp, rb_lp) = match self.r_lp.as_mut() {
            Some((rl, bl)) => {
                for i in 0..6 {
                    rl[i].step(r_mean[i], c.bias_lp);
                }
                for i in 0..2 {
                    bl[i].step(rb[i], c.bias_lp);
                }
                (*rl, *bl)
            }
            None => {
                let rl: [Butter; 6] = std::array::from_fn(|i| Butter::steady(r_mean[i]));
                let bl = [Butter::steady(rb[0]), Butter::steady(rb[1])];
                self.r_lp = Some((rl, bl));
                (rl, bl)
            }
        };
        for i in 0..3 {
            self.p_mat[(i, i)] = (self.p_mat[(i, i)] + c.v).min(1.0);
        }
        if self.at_rest && self.p.rest_bias {
            let z = self.rest_gyro.map_or([0.0; 3], |f| f.map(|b| b.y1));
            for (i, zi) in z.into_iter().enumerate() {
                let mut h = Vector3::zeros();
                h[i] = 1.0;
                self.kf_update(h, zi, c.w_rest);
            }
        } else if let (true, Some(wc)) = (self.p.motion_bias, wc) {
            for i in 0..2 {
                let h = Vector3::new(r_lp[3 * i].y1, r_lp[3 * i + 1].y1, r_lp[3 * i + 2].y1);
                self.kf_update(h, rb_lp[i].y1 - wc[i], c.w_motion);
            }
            // The vertical row measures the current estimate: no pull, but a bounded
            // vertical uncertainty, so the horizontal rows cannot move it.
            let hv = r.row(2).transpose();
            let zv = hv.dot(&self.bias);
            self.kf_update(hv, zv, c.w_vertical);
        }
        let clip = self.p.bias_clip;
        self.bias = self.bias.map(|b| b.clamp(-clip, clip));
    }

    fn post_step(
        &mut self,
        dt: f64,
        gyro: Vector3<f64>,
        accel: Option<Vector3<f64>>,
        mag: Option<Vector3<f64>>,
    ) {
        let c = match self.c {
            Some(c) => c,
            None => {
                let period = self
                    .p
                    .sample_period
                    .unwrap_or_else(|| ((dt * 1e6).round().max(1.0)) / 1e6);
                let c = Coeffs::new(&self.p, period);
                self.c = Some(c);
                c
            }
        };
        self.rest_update(gyro, accel, &c);
        let mut corr_rate = None;
        if let Some(a) = accel {
            let q_g = self.q_a.inverse() * self.q6;
            let a_i = q_g * a;
            let lp = match self.acc_lp.as_mut() {
                Some(f) => Vector3::new(
                    f[0].step(a_i.x, c.acc),
                    f[1].step(a_i.y, c.acc),
                    f[2].step(a_i.z, c.acc),
                ),
                None => {
                    self.acc_lp = Some([0, 1, 2].map(|i| Butter::steady(a_i[i])));
                    a_i
                }
            };
            let nrm = lp.norm();
            if nrm > 0.0 && nrm.is_finite() {
                let n = self.q_a * (lp / nrm);
                let w = 1.0 + n.z;
                let qc = if w < 1e-6 {
                    UnitQuaternion::from_quaternion(Quaternion::new(0.0, 1.0, 0.0, 0.0))
                } else {
                    UnitQuaternion::from_quaternion(Quaternion::new(w, n.y, -n.x, 0.0))
                };
                self.q_a = qc * self.q_a;
                self.q6 = qc * self.q6;
                corr_rate = Some(qc.scaled_axis() * c.inv_dt);
            }
        }
        if self.p.rest_bias || self.p.motion_bias {
            self.bias_update(corr_rate, &c);
        }
        if let (true, Some(m)) = (self.p.use_magnetometer, mag) {
            let mp = self.p.mag;
            self.heading.update(&self.q6, m, gyro, &c, &mp);
        }
    }
}

impl ReferenceFilter for VqfFilter {
    fn update(
        &mut self,
        t: f64,
        gyro_c: Vector3<f64>,
        accel_c: Option<Vector3<f64>>,
        mag_c: Option<Vector3<f64>>,
    ) -> UpdateOutcome {
        match self.clock.step(t, gyro_c, accel_c) {
            Step::First => {
                self.q6 = initial_orientation(accel_c);
                UpdateOutcome::Initialised
            }
            Step::Rejected => UpdateOutcome::Rejected,
            Step::Gap => UpdateOutcome::Gap,
            Step::Interval { dt, omega_bar } => {
                // ω̄ is the bias-free midpoint (or the newest rate, for interval-mean
                // samples): the VQF bias b̂ of the previous step is taken off here.
                self.q6 = integrate_midpoint(&self.q6, omega_bar - self.bias, dt);
                self.post_step(dt, gyro_c, accel_c, mag_c);
                UpdateOutcome::Integrated
            }
        }
    }

    /// The 9D orientation once a magnetometer reading was used, else the 6D one.
    fn orientation(&self) -> UnitQuaternion<f64> {
        self.orientation_9d()
    }

    fn bias(&self) -> Vector3<f64> {
        self.bias
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_a_bias_at_rest_and_levels_a_tilt() {
        let mut f = VqfFilter::new(IntegrationParams::default(), VqfParams::default());
        let b = Vector3::new(0.01, -0.005, 0.003);
        let tilt = 10f64.to_radians();
        let a = Vector3::new(0.0, tilt.sin(), tilt.cos()) * 9.81;
        for k in 0..20_000 {
            f.update(k as f64 * 0.0035, b, Some(a), None);
        }
        assert!((f.bias() - b).norm() < 2e-4, "{:?}", f.bias());
        let up = f.orientation().inverse() * Vector3::z();
        assert!((up - a.normalize()).norm() < 1e-3);
        assert!(f.rest_detected());
    }

    #[test]
    fn butterworth_difference_form_is_the_bilinear_biquad() {
        let (b0, alpha) = butterworth_coeffs(3.0, 0.0035);
        let (a1, a2) = (alpha - 2.0, 1.0 - alpha + 4.0 * b0);
        let mut f = Butter::steady(0.0);
        let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..5000 {
            let x = (k as f64 * 0.003).sin() + 1.0;
            let y = f.step(x, (b0, alpha));
            let yd = b0 * (x + 2.0 * x1 + x2) - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, x, y1, yd);
            assert!((y - yd).abs() < 1e-9);
        }
    }
}

#[cfg(test)]
mod motion_tests {
    use super::*;

    #[test]
    fn learns_a_horizontal_bias_while_turning() {
        // The body turns at 0.5 rad/s about the vertical (not rest); the gyro has a bias.
        let b = Vector3::new(0.01, -0.006, 0.0);
        let p = VqfParams {
            rest_bias: false,
            ..VqfParams::default()
        };
        let mut f = VqfFilter::new(IntegrationParams::default(), p);
        let dt = 0.0035;
        let w = Vector3::new(0.0, 0.0, 0.5);
        for k in 0..60_000 {
            let t = k as f64 * dt;
            f.update(t, w + b, Some(Vector3::new(0.0, 0.0, 9.81)), None);
            if k % 10000 == 0 {
                eprintln!("t={t:.0} bias {:?}", f.bias().as_slice());
            }
        }
        assert!((f.bias() - b).norm() < 1e-3, "{:?}", f.bias());
    }
}
