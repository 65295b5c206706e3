//! The fusion demo: the firmware's sample path on the synthetic stream, with a check.
//!
//! Per sample, as the IMU interrupt of a real board would do it:
//!
//! ```text
//! timer_us ─TimerExtender32→ Instant ─┐
//! counts (i16) ───────────────────────┴→ RawSample ─scaled()→ ImuSample
//!     ─Calibration::apply→ camera axes ─→ gyro │ Mahony │ Madgwick │ VQF
//! ```
//!
//! and then, because the stream's truth is known, each filter's tilt error: the angle
//! between its up direction R_wcᵀ ẑ and the true one. Tilt is what the accelerometer can
//! correct; heading is not observable without a magnetometer and is not compared.

use core::fmt;

use gyrowarp_core::fusion::{
    FilterKind, FusionParams, GyroIntegrator, Madgwick, MadgwickParams, Mahony, MahonyParams,
    NoCorrection, OrientationFilter, Vqf,
};
use gyrowarp_core::imu::{Calibration, ImuSample, RawSample};
use gyrowarp_core::math::trig::atan2_q30;
use gyrowarp_core::math::{Quat, Rate, Vec3, Q30};
use gyrowarp_core::time::{Instant, TimerExtender32};

use crate::synthetic::{ConingParams, ConingStream};

/// Number of filters the demo runs side by side (all of [`FilterKind::ALL`]).
pub const FILTERS: usize = FilterKind::ALL.len();

/// Demo settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DemoConfig {
    /// The synthetic stream.
    pub stream: ConingParams,
    /// A report every this many samples (≥ 1).
    pub report_every: u32,
    /// Whether the filters estimate the gyro bias at rest.
    pub rest_bias: bool,
    /// Samples that the QEMU variant runs before it checks and exits.
    pub run_samples: u64,
    /// Largest acceptable tilt error per filter over the run, arcsec, in the order of
    /// [`FilterKind::ALL`].
    pub tilt_limit_arcsec: [u32; FILTERS],
}

impl Default for DemoConfig {
    /// 8 s rest + 5 s coning at 1 kHz, a report every 0.25 s, rest bias on.
    ///
    /// The tilt limits are regression bounds, about 1.5× what the filters reach on this
    /// stream (the stream and the core are deterministic, so the numbers are the same on
    /// every target: gyro 1446″, Mahony 519″, Madgwick 304″, VQF 594″ when written). Where they come
    /// from:
    /// - gyro: no tilt correction, so the horizontal bias |b_xy| = 1.9·10⁻³ rad/s drifts
    ///   the tilt until rest detection has learned it, ≈ |b_xy|·(1.5 s + τ_b = 2 s)
    ///   = 6.7·10⁻³ rad ≈ 1390″ — all of it during the rest phase;
    /// - Mahony: during the rest, before the bias is learned, the bias pulls the estimate
    ///   off by up to |b_xy|/k_p ≈ 790″ (reached partly, then decays);
    /// - Madgwick: during the coning it holds a steady ≈ 230″ — ω·dt of the tilt motion
    ///   (1.09 rad/s × 1 ms = 225″), because its gradient compares q_{k−1} with a_k, as in
    ///   Madgwick's formulation;
    /// - VQF: before rest detection has learned the bias, its inclination correction
    ///   (τ_acc = 3 s) lets the bias tilt the estimate by up to |b_xy|·τ_acc; the first
    ///   1.5 s of rest plus the learning reach ≈ 590″ of that.
    fn default() -> Self {
        Self {
            stream: ConingParams::default(),
            report_every: 250,
            rest_bias: true,
            run_samples: 13_000,
            tilt_limit_arcsec: [2000, 800, 500, 900],
        }
    }
}

/// One filter's state at a report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FilterReport {
    /// Which filter.
    pub kind: FilterKind,
    /// Its orientation R_wc.
    pub q: Quat,
    /// Its online gyro-bias estimate.
    pub gyro_bias: Vec3<Rate>,
    /// Tilt error at this sample, arcsec.
    pub tilt_arcsec: u32,
    /// Largest tilt error so far, arcsec.
    pub max_tilt_arcsec: u32,
    /// Samples the filter rejected so far (non-increasing time: should stay 0).
    pub rejected: u32,
}

/// The state of every filter after a report interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Report {
    /// Samples processed so far.
    pub samples: u64,
    /// Instant of the last sample (extended IMU clock).
    pub t: Instant,
    /// Wraps of the 32-bit µs timer so far.
    pub timer_wraps: u32,
    /// One entry per filter, in the order of [`FilterKind::ALL`].
    pub filters: [FilterReport; FILTERS],
}

/// Column names of the text form of a [`Report`], one line per filter: the sample
/// count, the instant in ms on the extended IMU clock, the filter, the raw Q30 bits of
/// its quaternion R_wc, the tilt error now and so far (arcsec), and rejected samples.
///
/// The numbers are integers straight from the fixed-point state, so the text is the
/// same on every target and on the host: a byte comparison between runs is a
/// bit-exactness test.
pub const REPORT_HEADER: &str =
    "samples t_ms filter qw qx qy qz tilt_arcsec max_tilt_arcsec rejected";

impl fmt::Display for Report {
    /// One line per filter (columns as in [`REPORT_HEADER`]), no trailing newline.
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ms = self.t.nanos() / 1_000_000;
        for (i, f) in self.filters.iter().enumerate() {
            if i > 0 {
                out.write_str("\n")?;
            }
            let [w, x, y, z] = f.q.to_bits();
            write!(
                out,
                "{} {} {} {} {} {} {} {} {} {}",
                self.samples,
                ms,
                f.kind.name(),
                w,
                x,
                y,
                z,
                f.tilt_arcsec,
                f.max_tilt_arcsec,
                f.rejected
            )?;
        }
        Ok(())
    }
}

/// The outcome of a run for one filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verdict {
    /// Which filter.
    pub kind: FilterKind,
    /// Largest tilt error over the run, arcsec.
    pub max_tilt_arcsec: u32,
    /// Its limit, arcsec.
    pub limit_arcsec: u32,
    /// Rejected samples.
    pub rejected: u32,
}

impl Verdict {
    /// Within the limit and nothing rejected.
    pub fn ok(&self) -> bool {
        self.max_tilt_arcsec <= self.limit_arcsec && self.rejected == 0
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            out,
            "{}: max tilt {}\" (limit {}\"), rejected {}: {}",
            self.kind.name(),
            self.max_tilt_arcsec,
            self.limit_arcsec,
            self.rejected,
            if self.ok() { "ok" } else { "FAIL" }
        )
    }
}

/// The filters of [`FilterKind::ALL`], each in its own type: an `[AnyFilter; 4]` would
/// give every slot the largest variant's size (VQF's 1.2 KiB), and the micro:bit has
/// 16 KiB of RAM.
#[derive(Debug, Clone)]
struct Filters {
    gyro: GyroIntegrator,
    mahony: Mahony,
    madgwick: Madgwick,
    vqf: Vqf,
}

impl Filters {
    /// The filters of `AnyFilter::with_params` for each kind.
    fn new(p: FusionParams) -> Self {
        Self {
            gyro: GyroIntegrator::new(p, NoCorrection),
            mahony: Mahony::new(p, MahonyParams::default().into()),
            madgwick: Madgwick::new(p, MadgwickParams::default().into()),
            vqf: Vqf::with_fusion(p),
        }
    }

    /// The filters in the order of [`FilterKind::ALL`] (a test checks the order).
    fn all(&self) -> [&dyn OrientationFilter; FILTERS] {
        [&self.gyro, &self.mahony, &self.madgwick, &self.vqf]
    }

    /// [`Filters::all`], mutable.
    fn all_mut(&mut self) -> [&mut dyn OrientationFilter; FILTERS] {
        [
            &mut self.gyro,
            &mut self.mahony,
            &mut self.madgwick,
            &mut self.vqf,
        ]
    }
}

/// The demo: stream, clock, calibration and the four filters.
#[derive(Debug, Clone)]
pub struct FusionDemo {
    config: DemoConfig,
    stream: ConingStream,
    clock: TimerExtender32,
    calibration: Calibration,
    filters: Filters,
    tilt: [u32; FILTERS],
    max_tilt: [u32; FILTERS],
    rejected: [u32; FILTERS],
    samples: u64,
    t: Instant,
}

impl FusionDemo {
    /// A demo with the given settings.
    pub fn new(config: DemoConfig) -> Self {
        Self {
            config,
            stream: ConingStream::new(config.stream),
            clock: TimerExtender32::new(),
            // The IMU is mounted in camera axes without errors; a fitted model
            // (`Calibration::new`) would go here.
            calibration: Calibration::IDENTITY,
            filters: Filters::new(FusionParams::with_rest_bias(config.rest_bias)),
            tilt: [0; FILTERS],
            max_tilt: [0; FILTERS],
            rejected: [0; FILTERS],
            samples: 0,
            t: Instant::ZERO,
        }
    }

    /// The settings.
    pub fn config(&self) -> &DemoConfig {
        &self.config
    }

    /// Samples processed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Processes one sample through every filter.
    pub fn step(&mut self) {
        let Some((imu, up)) = self.next_sample() else {
            return; // the stream is endless
        };
        for (i, f) in self.filters.all_mut().into_iter().enumerate() {
            if f.update(&imu).is_err() {
                self.rejected[i] = self.rejected[i].saturating_add(1);
            }
            self.tilt[i] = tilt_arcsec(f.orientation(), up);
            self.max_tilt[i] = self.max_tilt[i].max(self.tilt[i]);
        }
        self.samples += 1;
    }

    /// The next sample of the stream through the clock and the calibration, and the
    /// true up direction with it.
    fn next_sample(&mut self) -> Option<(ImuSample, Vec3<Q30>)> {
        let s = self.stream.next()?;
        let p = self.stream.params();
        let raw = RawSample {
            t: self.clock.extend(s.timer_us),
            gyro: s.gyro,
            accel: s.accel,
            gyro_range: p.gyro_range,
            accel_range: p.accel_range,
        };
        self.t = raw.t;
        Some((self.calibration.apply(&raw.scaled()), s.up))
    }

    /// Runs `report_every` samples and reports.
    pub fn next_report(&mut self) -> Report {
        for _ in 0..self.config.report_every.max(1) {
            self.step();
        }
        self.report()
    }

    /// The current state.
    pub fn report(&self) -> Report {
        let filters = self.filters.all();
        Report {
            samples: self.samples,
            t: self.t,
            timer_wraps: self.clock.wraps(),
            filters: core::array::from_fn(|i| FilterReport {
                kind: FilterKind::ALL[i],
                q: filters[i].orientation(),
                gyro_bias: filters[i].gyro_bias(),
                tilt_arcsec: self.tilt[i],
                max_tilt_arcsec: self.max_tilt[i],
                rejected: self.rejected[i],
            }),
        }
    }

    /// Each filter's result against its limit.
    pub fn verdicts(&self) -> [Verdict; FILTERS] {
        core::array::from_fn(|i| Verdict {
            kind: FilterKind::ALL[i],
            max_tilt_arcsec: self.max_tilt[i],
            limit_arcsec: self.config.tilt_limit_arcsec[i],
            rejected: self.rejected[i],
        })
    }
}

/// Runs the demo for `config.run_samples` and writes its text report to `out`: the
/// [`REPORT_HEADER`], a [`Report`] every `report_every` samples, the number of timer
/// wraps, one [`Verdict`] per filter, and `fusion-demo-qemu: PASS` or `FAIL`. Returns
/// whether every check passed: each filter within its limit, nothing rejected, and the
/// 32-bit timer wrapped exactly as often as the stream's timestamps say it must.
///
/// The QEMU binary writes this over semihosting; the host produces the same bytes
/// (a unit test below compares the two when .ci/run hands it the QEMU output).
pub fn run_text<W: fmt::Write>(config: DemoConfig, out: &mut W) -> Result<bool, fmt::Error> {
    let mut demo = FusionDemo::new(config);
    writeln!(out, "{REPORT_HEADER}")?;
    while demo.samples() < config.run_samples {
        writeln!(out, "{}", demo.next_report())?;
    }
    let wraps = demo.report().timer_wraps;
    let want_wraps = expected_timer_wraps(&config.stream, demo.samples());
    writeln!(out, "timer wraps: {wraps} (expected {want_wraps})")?;
    let mut ok = wraps == want_wraps;
    for v in demo.verdicts() {
        writeln!(out, "{v}")?;
        ok &= v.ok();
    }
    writeln!(
        out,
        "fusion-demo-qemu: {}",
        if ok { "PASS" } else { "FAIL" }
    )?;
    Ok(ok)
}

/// How often the 32-bit µs timer wraps between the first of `samples` and the last.
fn expected_timer_wraps(p: &ConingParams, samples: u64) -> u32 {
    let last = p.timer_start_us as u64 + samples.saturating_sub(1) * p.period_us as u64;
    (last >> 32) as u32
}

/// Angle between the estimated up direction R_wcᵀ ẑ of `q` and the true `up`
/// (unit, Q30), in arcsec, rounded: atan2(|u × v|, u · v), well conditioned at small
/// angles where acos of the dot product is not.
pub fn tilt_arcsec(q: Quat, up: Vec3<Q30>) -> u32 {
    let est = q.up_in_body();
    // |u × v| ≤ 1 (+ a few Q30 units) for unit vectors: the square root fits i32.
    let sin = est
        .cross(up)
        .norm_squared_raw()
        .isqrt()
        .min(i32::MAX as u64) as i32;
    let cos = (est.dot_q60(up) >> 30).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    let angle = atan2_q30(sin, cos).max(0); // Q30 rad in [0, π]

    // 1 rad = 206 264.806″; angle < 2^32, so the product is < 2^50.
    ((angle * 206_265 + (1 << 29)) >> 30) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrowarp_core::fusion::AnyFilter;

    #[test]
    fn the_filters_are_those_of_any_filter_in_kind_order() {
        // Filters::all's order is FilterKind::ALL's, and each filter is AnyFilter's of
        // its kind: the same orientation after the same samples.
        assert_eq!(
            FilterKind::ALL,
            [
                FilterKind::Gyro,
                FilterKind::Mahony,
                FilterKind::Madgwick,
                FilterKind::Vqf
            ]
        );
        let mut demo = FusionDemo::new(DemoConfig::default());
        let mut any = FilterKind::ALL.map(|k| AnyFilter::new(k, DemoConfig::default().rest_bias));
        let mut source = FusionDemo::new(DemoConfig::default());
        for _ in 0..500 {
            demo.step();
            let (imu, _) = source.next_sample().unwrap();
            for f in any.iter_mut() {
                f.update(&imu).unwrap();
            }
        }
        for (f, a) in demo.filters.all().iter().zip(&any) {
            assert_eq!(f.orientation(), a.orientation());
        }
    }

    #[test]
    fn tilt_of_known_rotations() {
        let up = Vec3::<Q30>::from_f64([0.0, 0.0, 1.0]);
        assert_eq!(tilt_arcsec(Quat::IDENTITY, up), 0);
        // 1° about x: 3600″; heading (about z) does not count.
        for (axis, want) in [([1.0, 0.0, 0.0], 3600), ([0.0, 0.0, 1.0], 0)] {
            let h = 0.5f64.to_radians();
            let q = Quat::from_f64([
                h.cos(),
                axis[0] * h.sin(),
                axis[1] * h.sin(),
                axis[2] * h.sin(),
            ])
            .unwrap();
            let got = tilt_arcsec(q, up) as i64;
            assert!((got - want).abs() <= 1, "{axis:?}: {got}");
        }
        // Upside down: 180° = 648 000″.
        let q = Quat::from_f64([0.0, 1.0, 0.0, 0.0]).unwrap();
        assert!((tilt_arcsec(q, up) as i64 - 648_000).abs() <= 1);
    }

    fn run(config: DemoConfig) -> (FusionDemo, Report) {
        let mut demo = FusionDemo::new(config);
        let mut last = demo.report();
        while demo.samples() < config.run_samples {
            last = demo.next_report();
        }
        (demo, last)
    }

    #[test]
    fn default_run_passes_its_own_check() {
        let (demo, last) = run(DemoConfig::default());
        assert_eq!(last.samples, 13_000);
        assert_eq!(last.timer_wraps, 1);
        // 7999 periods of 1 ms after the first sample, which maps to its timer reading.
        let t0 = (u32::MAX - 5_000_000 + 1) as i64 * 1000;
        assert_eq!(last.t.nanos(), t0 + 12_999_000_000);
        for v in demo.verdicts() {
            assert!(v.ok(), "{v:?}");
        }
        // The filters really moved: the cone tilts the camera by 10° = 36 000″ from
        // level, and every estimate has followed it (within its own tilt error).
        for f in &last.filters {
            let level = tilt_arcsec(f.q, Vec3::<Q30>::from_f64([0.0, 0.0, 1.0]));
            assert!((34_000..38_000).contains(&level), "{f:?}: {level}");
        }
    }

    #[test]
    fn text_report_has_one_line_per_filter_with_every_column() {
        let mut demo = FusionDemo::new(DemoConfig::default());
        let text = format!("{}", demo.next_report());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), FILTERS);
        let columns = REPORT_HEADER.split(' ').count();
        for (line, kind) in lines.iter().zip(FilterKind::ALL) {
            let fields: Vec<&str> = line.split(' ').collect();
            assert_eq!(fields.len(), columns, "{line}");
            assert_eq!(fields[0], "250");
            assert_eq!(fields[2], kind.name());
            // 249 ms after the first sample, which is 5 s before the µs timer wraps.
            assert_eq!(
                fields[1],
                ((u32::MAX as i64 - 5_000_000 + 1) / 1000 + 249).to_string()
            );
        }
    }

    #[test]
    fn text_run_passes_and_says_so() {
        let mut text = String::new();
        assert_eq!(run_text(DemoConfig::default(), &mut text), Ok(true));
        let lines: Vec<&str> = text.lines().collect();
        // Header, 13 000 / 250 = 52 reports of 3 lines, wraps, 3 verdicts, the result.
        assert_eq!(lines.len(), 1 + 52 * FILTERS + 1 + FILTERS + 1);
        assert_eq!(lines[0], REPORT_HEADER);
        assert_eq!(lines[1 + 52 * FILTERS], "timer wraps: 1 (expected 1)");
        assert_eq!(*lines.last().unwrap(), "fusion-demo-qemu: PASS");
        // A limit that cannot be met turns the verdict.
        let strict = DemoConfig {
            tilt_limit_arcsec: [0; FILTERS],
            ..DemoConfig::default()
        };
        assert_eq!(run_text(strict, &mut String::new()), Ok(false));
    }

    /// The firmware's bit-exactness check: .ci/run runs `fusion-demo-qemu` on every
    /// QEMU board and then this test with `GYROWARP_QEMU_OUTPUT` naming the output
    /// files (separated by `:`). Their text, less the `#` board lines, must be byte for
    /// byte what the host computes.
    #[test]
    #[ignore = "needs GYROWARP_QEMU_OUTPUT (run by .ci/run after the QEMU runs)"]
    fn qemu_output_is_bit_identical_to_the_host() {
        let mut host = String::new();
        assert_eq!(run_text(DemoConfig::default(), &mut host), Ok(true));
        crate::qemu_check::compare_with_host("GYROWARP_QEMU_OUTPUT", &host);
    }

    #[test]
    fn accelerometer_correction_beats_pure_integration_without_rest_bias() {
        // Without rest detection the bias (≈ 0.1 °/s) is never learned: the gyro
        // integrator drifts, Mahony and Madgwick hold the tilt from the accelerometer.
        let config = DemoConfig {
            rest_bias: false,
            ..DemoConfig::default()
        };
        let (_, last) = run(config);
        let [gyro, mahony, madgwick, vqf] = last.filters.map(|f| f.tilt_arcsec);
        assert!(
            gyro > 2 * mahony.max(madgwick).max(vqf),
            "{gyro} {mahony} {madgwick} {vqf}"
        );
    }

    #[test]
    fn rest_detection_learns_the_stream_bias() {
        let (_, last) = run(DemoConfig::default());
        let counts_per_rad_s = 32768.0 / 250f64.to_radians();
        let want = ConingParams::default()
            .gyro_bias_counts
            .map(|c| c as f64 / counts_per_rad_s);
        for f in &last.filters {
            let b = f.gyro_bias.to_f64();
            for i in 0..3 {
                // Within a fifth of the bias (≈ 0.3 mrad/s): learned, not just nonzero.
                assert!(
                    (b[i] - want[i]).abs() < 0.2 * want[i].abs(),
                    "{f:?} vs {want:?}"
                );
            }
        }
    }
}
