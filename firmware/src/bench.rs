//! The on-target benchmark: what runs between the marker stores that
//! `firmware/qemu-plugin/insn_count.c` counts under QEMU (driven by `firmware/bench.sh`).
//!
//! A store to [`MARKS`]`[2r]` opens region r, a store to `MARKS[2r + 1]` closes it; the
//! plugin sums the guest instructions executed in between, per region, with the number
//! of closes and the smallest and largest single count. [`measure`] wraps one piece of
//! work in its region ([`measure_on`]: the work on inputs made opaque before the region
//! opens); the work's input and output go through [`black_box`], and compiler fences
//! keep the compiler from moving memory accesses across the markers, so the counted
//! instructions are the work's own plus a constant marker overhead that the empty
//! region [`EMPTY`] measures (bench.sh subtracts it). The marker is inlined everywhere,
//! so that overhead is the same in every region: one store.
//!
//! The scenario ([`run_filters`], [`run_frames`]) is plain no_std Rust: the bench binary
//! runs it on the target, the unit tests run it on the host (where the markers are
//! ordinary stores that nobody watches). The `ahrs` peer runs only in the binary (its
//! dependency is target-only); its regions are declared here so that one table names
//! every region.

use core::fmt;
use core::hint::black_box;
use core::sync::atomic::{compiler_fence, AtomicU8, Ordering};

use fixed::types::I16F16;
use gyrowarp_core::camera::{Camera, CameraConfig, CameraError};
use gyrowarp_core::fusion::{
    AnyFilter, FilterKind, FixedRateMahony, MahonyParams, OrientationFilter,
};
use gyrowarp_core::imu::{Calibration, ImuSample, RawSample};
use gyrowarp_core::math::{Gauss, Quat, Vec3, Q30};
use gyrowarp_core::pipeline::{stream_gwmt, MeshSource};
use gyrowarp_core::smoother::{Bell, BellParams, CropParams};
use gyrowarp_core::time::{Duration, Instant, TimerExtender32};
use gyrowarp_core::timeline::{TimeMap, Timeline};
use gyrowarp_core::warp::{
    fast, mesh, sparse, FrameWarp, Knots, MeshFit, MeshGrid, OrientationSource, StripTable, Vertex,
    DEFAULT_KNOTS,
};

use crate::synthetic::{ConingParams, ConingSample, ConingStream};

/// The marker array whose address the plugin watches (bench.sh reads it from the ELF's
/// symbol table: `gyrowarp_firmware::bench::MARKS`).
pub static MARKS: [AtomicU8; 256] = [const { AtomicU8::new(0) }; 256];

/// A counted region: its id (0..128), name, and what one close of it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Region {
    /// Marker index: opened by `MARKS[2·id]`, closed by `MARKS[2·id + 1]`.
    pub id: u8,
    /// Name in the table.
    pub name: &'static str,
    /// What one close counts: `update` (one IMU sample) or `frame`.
    pub per: &'static str,
}

impl fmt::Display for Region {
    /// `region <id> <name> <per>`, the line the bench binary prints for bench.sh.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "region {} {} {}", self.id, self.name, self.per)
    }
}

const fn region(id: u8, name: &'static str, per: &'static str) -> Region {
    Region { id, name, per }
}

/// Nothing between the markers: the marker overhead.
pub const EMPTY: Region = region(0, "empty", "call");
/// Raw counts → scaled sample → calibration (the sample path before the filter).
pub const SAMPLE_PATH: Region = region(1, "sample_path", "update");
/// One core filter update at rest (rest detection on), per [`FilterKind::ALL`].
pub const FILTER_REST: [Region; 4] = [
    region(2, "gyro_rest", "update"),
    region(3, "mahony_rest", "update"),
    region(4, "madgwick_rest", "update"),
    region(11, "vqf_rest", "update"),
];
/// One core filter update in motion (coning; rest detection on), per [`FilterKind::ALL`].
pub const FILTER_MOTION: [Region; 4] = [
    region(5, "gyro", "update"),
    region(6, "mahony", "update"),
    region(7, "madgwick", "update"),
    VQF,
];
/// The VQF filter's update in motion (the fourth of [`FilterKind::ALL`]).
pub const VQF: Region = region(8, "vqf", "update");
/// The `ahrs` crate's f32 `Madgwick::update_imu` (the peer).
pub const AHRS_MADGWICK: Region = region(9, "ahrs_madgwick_f32", "update");
/// The `ahrs` crate's f32 `Mahony::update_imu` (the peer).
pub const AHRS_MAHONY: Region = region(10, "ahrs_mahony_f32", "update");
/// Mahony with rest detection off, in motion: a comparison row for the `ahrs` peer,
/// which has no rest detector (the headline [`FILTER_MOTION`] row is the default
/// configuration, rest detection on).
pub const MAHONY_NO_REST: Region = region(12, "mahony_norest", "update");
/// VQF with a magnetometer reading at every sample (9D: the heading correction with its
/// disturbance rejection on top of [`VQF`]'s 6D update), in motion: a uniform field of
/// 25 µT north and 43 µT down, read in camera axes ([`ConingSample::mag_ut`](crate::synthetic::ConingSample::mag_ut)).
pub const VQF_9D: Region = region(13, "vqf_9d", "update");
/// [`FixedRateMahony::step`], the core's Mahony at the ODR's fixed period on one FIFO
/// sample (no time handling, no rest detector: what the `ahrs` peer's `update_imu` does),
/// at rest and in motion.
pub const MAHONY_FIXED_RATE: Region = region(14, "mahony_fixed_rate", "update");
/// [`MAHONY_FIXED_RATE`] at the `ahrs` peer's own gains (k_p = 0.5, k_i = 0: no integral
/// term, which the step then skips), at rest and in motion: the like-for-like row.
pub const MAHONY_FIXED_RATE_P: Region = region(15, "mahony_fixed_rate_p", "update");
/// The synthetic field of [`VQF_9D`], µT: horizontal (north) and vertical (up).
pub const FIELD_UT: (i16, i16) = (25, -43);
/// The frame's orientation knots in source time ([`Knots::new`], [`DEFAULT_KNOTS`]
/// lookups), shared by the strips and the fast mesh.
pub const KNOTS: Region = region(22, "knots", "frame");
/// 32 strip homographies, row times on the knots ([`StripTable::build_on_knots`]).
pub const STRIPS: Region = region(17, "strips_32", "frame");
/// 32 strip homographies, row times by the exact iteration ([`StripTable::build`]).
pub const STRIPS_EXACT: Region = region(24, "strips_32_exact", "frame");
/// The 16-px mesh on the knots ([`fast::build_on_knots`], `MeshFit::Fast`).
pub const MESH_FAST: Region = region(23, "mesh_16px_fast", "frame");
/// The 16-px mesh on the knots, every 16th point of a row solved, refined to every 8th
/// and 4th where the check fails, cubics between ([`sparse::build_on_knots`],
/// `MeshFit::Sparse`): the on-target default.
pub const MESH_SPARSE: Region = region(25, "mesh_16px_sparse", "frame");
/// [`KNOTS`], [`STRIPS`] and [`MESH_SPARSE`] at a moderate rotation
/// ([`FrameBench::moderate_rate`], what a hovering drone sees), same frame geometry: the
/// sparse mesh's refinement, and so its cost, depends on the motion.
pub const MODERATE: [Region; 3] = [
    region(26, "knots_1rad", "frame"),
    region(27, "strips_32_1rad", "frame"),
    region(28, "mesh_16px_sparse_1rad", "frame"),
];
/// The SpeedyBee board's frame ([`board_camera`]: 640 × 480, 16 strips, GWMT tables of
/// 64-px cells, 99 vertices) on the frame bench's timeline, at [`FrameBench::rate`] and at
/// [`FrameBench::moderate_rate`]: the Stabilizer's 16 strips ([`StripTable::build`]), a
/// fresh frame's GWMT table streamed with its exact vertices ([`stream_gwmt`],
/// `MeshSource::Exact`: a row-time solve per vertex) and, as the board sent it before and
/// still sends a fallback, with the strips' vertices (`MeshSource::Strips`); each stream
/// includes the bytes' CRC-32, the sink only counts them.
pub const BOARD: [[Region; 3]; 2] = [
    [
        region(29, "board_strips_16", "frame"),
        region(30, "board_gwmt_exact", "frame"),
        region(31, "board_gwmt_strips", "frame"),
    ],
    [
        region(32, "board_strips_16_1rad", "frame"),
        region(33, "board_gwmt_exact_1rad", "frame"),
        region(34, "board_gwmt_strips_1rad", "frame"),
    ],
];
/// The 16-px mesh, exact vertices balanced by a solve per cell (`MeshFit::Balanced`).
pub const MESH_BALANCED: Region = region(18, "mesh_16px_balanced", "frame");
/// The 16-px mesh, exact fit.
pub const MESH_EXACT: Region = region(19, "mesh_16px_exact", "frame");
/// The smoother's per-frame step: the core's Bell et al. filter ([`Bell::update`], zero
/// lookahead, 10 % crop per side), as `gyrowarp warp --smoother bell` runs it.
pub const SMOOTHER: Region = region(20, "smoother", "frame");
/// A whole frame: smoother + knots + 32 strips + sparse 16-px mesh.
pub const FRAME: Region = region(21, "frame_total", "frame");

/// Every region, in table order.
pub const REGIONS: [Region; 34] = [
    EMPTY,
    SAMPLE_PATH,
    FILTER_REST[0],
    FILTER_REST[1],
    FILTER_REST[2],
    FILTER_REST[3],
    FILTER_MOTION[0],
    FILTER_MOTION[1],
    FILTER_MOTION[2],
    VQF,
    AHRS_MADGWICK,
    AHRS_MAHONY,
    MAHONY_NO_REST,
    MAHONY_FIXED_RATE,
    MAHONY_FIXED_RATE_P,
    VQF_9D,
    SMOOTHER,
    KNOTS,
    STRIPS,
    STRIPS_EXACT,
    MESH_FAST,
    MESH_SPARSE,
    MESH_BALANCED,
    MESH_EXACT,
    FRAME,
    MODERATE[0],
    MODERATE[1],
    MODERATE[2],
    BOARD[0][0],
    BOARD[0][1],
    BOARD[0][2],
    BOARD[1][0],
    BOARD[1][1],
    BOARD[1][2],
];

/// The marker store of region `index / 2`, between compiler fences. Inlined: as a call
/// (which the compiler chose in the long scenario functions) it put its return and the
/// next call's set-up, about 8 instructions on the M4F, inside every region, which
/// [`EMPTY`] (where it was inlined) did not measure.
#[inline(always)]
fn mark(index: usize) {
    compiler_fence(Ordering::SeqCst);
    MARKS[index & 0xff].store(1, Ordering::Relaxed);
    compiler_fence(Ordering::SeqCst);
}

/// Runs `f` inside region `r`: opens it, runs `f`, passes the result through
/// [`black_box`] and closes it.
#[inline(always)]
pub fn measure<T>(r: Region, f: impl FnOnce() -> T) -> T {
    mark(2 * r.id as usize);
    let out = black_box(f());
    mark(2 * r.id as usize + 1);
    out
}

/// [`measure`] for work on `args` (the filter and its sample, by reference): they pass
/// through [`black_box`] before the region opens, so that the region holds the call with
/// its arguments in registers, not the stores and loads that make them opaque.
#[inline(always)]
pub fn measure_on<A, T>(r: Region, args: A, f: impl FnOnce(A) -> T) -> T {
    let args = black_box(args);
    measure(r, || f(args))
}

/// The filter scenario: the synthetic stream ([`ConingStream`]) shortened to
/// `rest_samples` of rest, then coning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FilterBench {
    /// The stream (its `rest_samples` is the rest phase).
    pub stream: ConingParams,
    /// Samples not measured at the start (initialisation, rest detection settling).
    pub warmup: u32,
    /// Updates measured per phase and filter.
    pub measured: u32,
}

impl Default for FilterBench {
    /// 1 kHz; samples 0–499 unmeasured, 500–1499 measured at rest, 1500–1999 (coning
    /// starts at 1500) unmeasured, 2000–2999 measured in motion.
    fn default() -> Self {
        Self {
            stream: ConingParams {
                rest_samples: 1500,
                ..ConingParams::default()
            },
            warmup: 500,
            measured: 1000,
        }
    }
}

impl FilterBench {
    /// Total samples of the run.
    pub fn samples(&self) -> u32 {
        self.stream.rest_samples + self.warmup + self.measured
    }

    /// The phase region set of sample `k`: rest, motion, or none (not measured).
    pub fn phase(&self, k: u32) -> Option<&'static [Region; 4]> {
        let rest = self.stream.rest_samples;
        if k >= self.warmup && k < self.warmup + self.measured && k < rest {
            Some(&FILTER_REST)
        } else if k >= rest + self.warmup && k < rest + self.warmup + self.measured {
            Some(&FILTER_MOTION)
        } else {
            None
        }
    }
}

/// What [`run_filters`] leaves behind, to print (so the work cannot be optimised away,
/// and so that the run on the target can be compared with the host).
#[derive(Debug, Clone)]
pub struct FilterOutcome {
    /// Final orientation per core filter, in the order of [`FilterKind::ALL`].
    pub q: [Quat; 4],
    /// Final orientation of Mahony without rest detection ([`MAHONY_NO_REST`]).
    pub q_mahony_no_rest: Quat,
    /// Final orientation of the fixed-rate Mahony ([`MAHONY_FIXED_RATE`]).
    pub q_mahony_fixed_rate: Quat,
    /// Final orientation of the fixed-rate Mahony at k_i = 0 ([`MAHONY_FIXED_RATE_P`]).
    pub q_mahony_fixed_rate_p: Quat,
    /// Rejected samples over all filters (should be 0).
    pub rejected: u32,
}

/// The fixed-rate Mahony at the stream's period with the gains `p`: the default ones
/// (the `ahrs` peer's k_p = 0.5; k_i = 2⁻⁷, within its bound k_p·limit/2), or the peer's
/// own (k_i = 0).
fn fixed_rate_mahony(cfg: FilterBench, p: MahonyParams) -> FixedRateMahony {
    let period = Duration::from_micros(cfg.stream.period_us as i64);
    // These gains at a 1 kHz stream are within every bound of `FixedRateMahony::new`.
    match FixedRateMahony::new(p, period, Duration::from_millis(100)) {
        Ok(f) => f,
        Err(_) => panic!("the bench stream's period is outside the fixed-rate filter's range"),
    }
}

/// The `ahrs` peer's Mahony gains: k_p = 0.5 (the core's default), k_i = 0.
const PEER_MAHONY: MahonyParams = MahonyParams {
    ki: I16F16::ZERO,
    ..MahonyParams::DEFAULT
};

/// The scenario's samples: (index, the stream's sample, its raw sample with the timer
/// extended to an [`Instant`]).
fn raw_samples(cfg: FilterBench) -> impl Iterator<Item = (u32, ConingSample, RawSample)> {
    let p = cfg.stream;
    let mut clock = TimerExtender32::new();
    ConingStream::new(p)
        .zip(0..cfg.samples())
        .map(move |(s, k)| {
            let raw = RawSample {
                t: clock.extend(s.timer_us),
                gyro: s.gyro,
                accel: s.accel,
                gyro_range: p.gyro_range,
                accel_range: p.accel_range,
            };
            (k, s, raw)
        })
}

/// Runs the core filters over the scenario; `peer` is called for every sample with the
/// calibrated sample and the measured region set of this sample (or None), so the
/// binary can run the `ahrs` filters on the same samples.
pub fn run_filters(cfg: FilterBench, mut peer: impl FnMut(&ImuSample, bool)) -> FilterOutcome {
    let calibration = Calibration::IDENTITY;
    let mut filters = FilterKind::ALL.map(|k| AnyFilter::new(k, true));
    let mut no_rest = AnyFilter::new(FilterKind::Mahony, false);
    let mut fixed_rate = [
        fixed_rate_mahony(cfg, MahonyParams::DEFAULT),
        fixed_rate_mahony(cfg, PEER_MAHONY),
    ];
    let mut rejected = 0u32;
    for (k, _, raw) in raw_samples(cfg) {
        let phase = cfg.phase(k);
        let imu = if phase.is_some() {
            measure_on(SAMPLE_PATH, &raw, |raw| calibration.apply(&raw.scaled()))
        } else {
            calibration.apply(&raw.scaled())
        };
        for (i, f) in filters.iter_mut().enumerate() {
            let r = match phase {
                Some(regions) => measure_on(regions[i], (&mut *f, &imu), |(f, s)| f.update(s)),
                None => f.update(&imu),
            };
            rejected += u32::from(r.is_err());
        }
        let r = if phase == Some(&FILTER_MOTION) {
            measure_on(MAHONY_NO_REST, (&mut no_rest, &imu), |(f, s)| f.update(s))
        } else {
            no_rest.update(&imu)
        };
        rejected += u32::from(r.is_err());
        // The FIFO form: the first sample through the stream interface (the initial
        // alignment), every later one a step of the period.
        let accel = imu.accel.unwrap_or(Vec3::from_bits([0; 3]));
        for (f, region) in fixed_rate
            .iter_mut()
            .zip([MAHONY_FIXED_RATE, MAHONY_FIXED_RATE_P])
        {
            if phase.is_some() {
                measure_on(region, (&mut *f, &imu.gyro, &accel), |(f, g, a)| {
                    f.step(g, a)
                });
            } else if k == 0 {
                rejected += u32::from(f.update(&imu).is_err());
            } else {
                f.step(&imu.gyro, &accel);
            }
        }
        peer(&imu, phase.is_some());
    }
    FilterOutcome {
        q: core::array::from_fn(|i| filters[i].orientation()),
        q_mahony_no_rest: no_rest.orientation(),
        q_mahony_fixed_rate: fixed_rate[0].orientation(),
        q_mahony_fixed_rate_p: fixed_rate[1].orientation(),
        rejected,
    }
}

/// What [`run_vqf_9d`] leaves behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vqf9dOutcome {
    /// Final orientation of the 9D VQF.
    pub q: Quat,
    /// Rejected samples (should be 0).
    pub rejected: u32,
}

/// The 9D VQF ([`VQF_9D`]) over the filter scenario's stream with a magnetometer reading
/// at every sample ([`FIELD_UT`]); its motion phase measured. A pass of its own, so that
/// [`run_filters`]' code (and the other regions' counts) stay as they are.
pub fn run_vqf_9d(cfg: FilterBench) -> Vqf9dOutcome {
    let calibration = Calibration::IDENTITY;
    let mut f = AnyFilter::new(FilterKind::Vqf, true);
    let mut rejected = 0u32;
    for (k, s, raw) in raw_samples(cfg) {
        let imu = ImuSample {
            mag: Some(Vec3::<Gauss>::from_bits(s.mag_ut(FIELD_UT.0, FIELD_UT.1))),
            ..calibration.apply(&raw.scaled())
        };
        let r = if cfg.phase(k) == Some(&FILTER_MOTION) {
            measure_on(VQF_9D, (&mut f, &imu), |(f, s)| f.update(s))
        } else {
            f.update(&imu)
        };
        rejected += u32::from(r.is_err());
    }
    Vqf9dOutcome {
        q: f.orientation(),
        rejected,
    }
}

/// The frame scenario: a 1280 × 720 camera, a timeline of a fast rotation, frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameBench {
    /// Frames measured.
    pub frames: u32,
    /// Rotation rate, rad/s, about a fixed oblique axis.
    pub rate: f64,
    /// The moderate rate of the [`MODERATE`] regions, rad/s, about the same axis.
    pub moderate_rate: f64,
}

impl Default for FrameBench {
    /// 4 frames at 10 rad/s (the host warp bench's and docs/warp-accuracy.md's stress
    /// case), and at 1 rad/s for the [`MODERATE`] regions.
    fn default() -> Self {
        Self {
            frames: 4,
            rate: 10.0,
            moderate_rate: 1.0,
        }
    }
}

/// Timeline capacity of the frame bench: 2 kHz × 64 ms.
pub const TIMELINE_LEN: usize = 128;
/// Mesh columns at 1280 px with 16-px cells: ⌈1280/16⌉ + 1.
pub const MESH_COLS: usize = 81;
/// Mesh rows at 720 px with 16-px cells: ⌈720/16⌉ + 1.
pub const MESH_ROWS: usize = 46;

/// The camera of the frame bench: 1280 × 720, f = 1000 px, 20 ms readout.
pub fn bench_camera() -> Result<Camera, CameraError> {
    let mut c = CameraConfig::pinhole(1280, 720, 1000.0, 1000.0, 639.5, 359.5);
    c.readout_time = 0.02;
    Camera::new(&c)
}

/// The camera of the board regions ([`BOARD`]): the SpeedyBee F405 V4 firmware's model
/// (firmware/boards/speedybee-f405-v4/model.toml): 640 × 480, f = 500 px, 10 ms readout.
pub fn board_camera() -> Result<Camera, CameraError> {
    let mut c = CameraConfig::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5);
    c.readout_time = 0.01;
    Camera::new(&c)
}

/// Strips of the board's Stabilizer.
pub const BOARD_STRIPS: usize = 16;
/// The board's GWMT cell, px.
pub const BOARD_CELL: u16 = 64;

/// What the board frames produced (for the check line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardOutcome {
    /// Sum of the exact tables' CRC-32s.
    pub exact_crcs: u64,
    /// Sum of the strip-vertex tables' CRC-32s.
    pub strips_crcs: u64,
    /// Bytes streamed per table (both kinds: the same layout).
    pub table_bytes: usize,
    /// Frames that failed.
    pub errors: u32,
}

/// The [`BOARD`] regions `regions` on `timeline`: per frame the smoother (not measured;
/// the board's 10 % crop), the 16 strips, the exact stream and the strips' stream.
pub fn run_board_frames<const N: usize>(
    cfg: FrameBench,
    regions: [Region; 3],
    camera: &Camera,
    timeline: &Timeline<N>,
) -> BoardOutcome {
    let mut out = BoardOutcome::default();
    let [strips_region, exact_region, strips_stream_region] = regions;
    let made = smoothed_frames(cfg, camera, timeline, |k, warp| {
        let Ok(table) = measure(strips_region, || {
            StripTable::<BOARD_STRIPS>::build(black_box(&warp))
        }) else {
            out.errors += 1;
            return;
        };
        let mut bytes = 0usize;
        let mut count = |b: &[u8]| {
            bytes += black_box(b).len();
            Ok::<(), ()>(())
        };
        let exact = measure(exact_region, || {
            stream_gwmt(
                MeshSource::<_, BOARD_STRIPS>::Exact(black_box(warp)),
                k,
                BOARD_CELL,
                &mut count,
            )
        });
        let from_strips: MeshSource<'_, Timeline<N>, BOARD_STRIPS> = MeshSource::Strips {
            camera,
            t_frame: warp.t_frame,
            table: &table,
        };
        let strips = measure(strips_stream_region, || {
            stream_gwmt(black_box(from_strips), k, BOARD_CELL, &mut count)
        });
        match (exact, strips) {
            (Ok(e), Ok(s)) => {
                out.exact_crcs += e as u64;
                out.strips_crcs += s as u64;
            }
            _ => out.errors += 1,
        }
        out.table_bytes = bytes / 2;
    });
    out.errors += u32::from(!made);
    out
}

/// Fills `tl` with 100 orientations at 2 kHz from 0.09 s of a rotation at `rate` rad/s
/// about (1, −0.7, 0.4)/‖·‖ (as the host warp bench).
pub fn fill_timeline<const N: usize>(tl: &mut Timeline<N>, rate: f64) {
    let axis = [1.0f64, -0.7, 0.4];
    let n = libm_sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    for k in 0..100 {
        let t = 0.09 + k as f64 * 0.0005;
        let h = rate * t / 2.0 / n;
        let q = Quat::exp(Vec3::<Q30>::from_f64([
            axis[0] * h,
            axis[1] * h,
            axis[2] * h,
        ]));
        // The timeline has room (N ≥ 100) and the times increase: cannot fail.
        let _ = tl.push(Instant::from_secs_f64(t), q);
    }
}

/// √x by Newton's method (no libm in the firmware's own code; x ≥ 0, set-up only).
fn libm_sqrt(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let mut r = if x > 1.0 { x } else { 1.0 };
    for _ in 0..64 {
        r = 0.5 * (r + x / r);
    }
    r
}

/// What one frame produced (for the check lines).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameOutcome {
    /// Sum of the strip homographies' raw entries (a checksum).
    pub strips_sum: i64,
    /// Sum of the fast mesh's raw coordinates.
    pub fast_sum: i64,
    /// Sum of the sparse mesh's raw coordinates.
    pub sparse_sum: i64,
    /// Sum of the exact balanced mesh's raw coordinates.
    pub mesh_sum: i64,
    /// Sum of the virtual orientations' raw components.
    pub virtual_sum: i64,
    /// Frames that failed (orientation missing, table too large).
    pub errors: u32,
}

/// The smoother's parameters in the bench: [`BellParams`] with a 10 % crop per side.
pub fn bench_smoother_params() -> BellParams {
    BellParams::with_crop(CropParams::with_margin(Q30::from_num(0.1)))
}

/// Runs the frames: per frame the smoother, the knots, 32 strips on the knots, the
/// sparse 16-px mesh, and (for comparison) the exact strips, the fast mesh and the exact
/// and balanced meshes, each in its region; and the whole frame (smoother + knots +
/// strips + sparse mesh) in [`FRAME`], with a smoother of its own that sees the same frames.
/// `vertices` needs [`MESH_COLS`]·[`MESH_ROWS`] entries and `scratch` 2·[`MESH_COLS`].
pub fn run_frames<const N: usize>(
    cfg: FrameBench,
    camera: &Camera,
    timeline: &Timeline<N>,
    vertices: &mut [Vertex],
    scratch: &mut [[i32; 2]],
) -> FrameOutcome {
    let mut out = FrameOutcome::default();
    let params = bench_smoother_params();
    let (Ok(grid), Ok(mut bell), Ok(mut bell_whole)) = (
        MeshGrid::covering(camera, 16),
        Bell::new(camera, &params),
        Bell::new(camera, &params),
    ) else {
        out.errors += 1;
        return out;
    };
    let stride = grid.cols as usize;
    let sum = |v: &[Vertex]| mesh_checksum(grid, v);
    for k in 0..cfg.frames {
        let t_frame = frame_instant(k);
        // Parts one by one.
        let qv = measure(SMOOTHER, || {
            black_box(&mut bell).update(camera, black_box(t_frame), timeline)
        });
        let qv = match qv {
            Ok(o) => o.orientation,
            Err(_) => {
                out.errors += 1;
                Quat::IDENTITY
            }
        };
        for c in qv.to_bits() {
            out.virtual_sum += c as i64;
        }
        let warp = FrameWarp::new(camera, t_frame, qv, timeline);
        let Some(knots) = knots_and_strips([KNOTS, STRIPS], &warp, &mut out) else {
            continue;
        };
        let exact_strips = measure(STRIPS_EXACT, || StripTable::<32>::build(black_box(&warp)));
        out.errors += u32::from(exact_strips.is_err());
        let exact = measure(MESH_EXACT, || {
            mesh::build_mesh_fit(black_box(&warp), grid, MeshFit::Exact, vertices, scratch)
        });
        out.errors += u32::from(exact.is_err());
        let balanced = measure(MESH_BALANCED, || {
            mesh::build_mesh_fit(black_box(&warp), grid, MeshFit::Balanced, vertices, scratch)
        });
        out.errors += u32::from(balanced.is_err());
        out.mesh_sum += sum(vertices);
        // The whole frame as the pipeline would run it.
        let whole = measure(FRAME, || {
            let qv = black_box(&mut bell_whole)
                .update(camera, black_box(t_frame), timeline)
                .map_or(Quat::IDENTITY, |o| o.orientation);
            let warp = FrameWarp::new(camera, t_frame, qv, timeline);
            let Ok(knots) = Knots::<DEFAULT_KNOTS>::new(&warp) else {
                return (false, false);
            };
            let strips = StripTable::<32>::build_on_knots(&warp, &knots);
            let m = sparse::build_on_knots(&knots, grid, vertices, stride, scratch);
            (strips.is_ok(), m.is_ok())
        });
        out.errors += u32::from(!whole.0) + u32::from(!whole.1);
        let fast = measure(MESH_FAST, || {
            fast::build_on_knots(black_box(&knots), grid, vertices, stride, scratch)
        });
        out.errors += u32::from(fast.is_err());
        out.fast_sum += sum(vertices);
        sparse_mesh(MESH_SPARSE, &knots, grid, vertices, scratch, &mut out);
    }
    out
}

/// The first-row instant of bench frame `k`: 3 ms apart from 0.1 s, inside the frame
/// bench's timelines.
fn frame_instant(k: u32) -> Instant {
    Instant::from_micros(100_000 + 3_000 * k as i64)
}

/// Calls `f(k, warp)` for the `cfg.frames` frames on `timeline`, each warp with the
/// virtual orientation of the bench's smoother (not measured) for `camera`; `false` when
/// the smoother cannot be made.
fn smoothed_frames<const N: usize>(
    cfg: FrameBench,
    camera: &Camera,
    timeline: &Timeline<N>,
    mut f: impl FnMut(u32, FrameWarp<'_, Timeline<N>>),
) -> bool {
    let Ok(mut bell) = Bell::new(camera, &bench_smoother_params()) else {
        return false;
    };
    for k in 0..cfg.frames {
        let t_frame = frame_instant(k);
        let qv = bell
            .update(camera, t_frame, timeline)
            .map_or(Quat::IDENTITY, |o| o.orientation);
        f(k, FrameWarp::new(camera, t_frame, qv, timeline));
    }
    true
}

/// The [`MODERATE`] regions: per frame the smoother (not measured), then the knots,
/// 32 strips on them and the sparse 16-px mesh on a `timeline` of the moderate motion;
/// the sums of the strips and the mesh into a [`FrameOutcome`] (`strips_sum`,
/// `sparse_sum`, `errors`).
pub fn run_moderate_frames<const N: usize>(
    cfg: FrameBench,
    camera: &Camera,
    timeline: &Timeline<N>,
    vertices: &mut [Vertex],
    scratch: &mut [[i32; 2]],
) -> FrameOutcome {
    let mut out = FrameOutcome::default();
    let Ok(grid) = MeshGrid::covering(camera, 16) else {
        out.errors += 1;
        return out;
    };
    let [knots_region, strips_region, mesh_region] = MODERATE;
    let made = smoothed_frames(cfg, camera, timeline, |_, warp| {
        if let Some(knots) = knots_and_strips([knots_region, strips_region], &warp, &mut out) {
            sparse_mesh(mesh_region, &knots, grid, vertices, scratch, &mut out);
        }
    });
    out.errors += u32::from(!made);
    out
}

/// The knots of `warp` and 32 strips on them, measured in `regions` (knots, strips): the
/// strips' checksum and any error into `out`. `None` (an error) when the knots fail.
fn knots_and_strips<'a, O: OrientationSource + ?Sized>(
    [knots_region, strips_region]: [Region; 2],
    warp: &FrameWarp<'a, O>,
    out: &mut FrameOutcome,
) -> Option<Knots<'a, DEFAULT_KNOTS>> {
    let Ok(knots) = measure(knots_region, || {
        Knots::<DEFAULT_KNOTS>::new(black_box(warp))
    }) else {
        out.errors += 1;
        return None;
    };
    match measure(strips_region, || {
        StripTable::<32>::build_on_knots(black_box(warp), black_box(&knots))
    }) {
        Ok(s) => out.strips_sum = out.strips_sum.wrapping_add(strips_checksum(&s)),
        Err(_) => out.errors += 1,
    }
    Some(knots)
}

/// The sparse 16-px mesh on `knots`, measured in `region`: its checksum and any error
/// into `out`.
fn sparse_mesh(
    region: Region,
    knots: &Knots<'_, DEFAULT_KNOTS>,
    grid: MeshGrid,
    vertices: &mut [Vertex],
    scratch: &mut [[i32; 2]],
    out: &mut FrameOutcome,
) {
    let stride = grid.cols as usize;
    let sparse = measure(region, || {
        sparse::build_on_knots(black_box(knots), grid, vertices, stride, scratch)
    });
    out.errors += u32::from(sparse.is_err());
    out.sparse_sum += mesh_checksum(grid, vertices);
}

/// The sum of the strip homographies' raw entries.
fn strips_checksum(s: &StripTable<32>) -> i64 {
    s.strips()
        .iter()
        .flat_map(|st| st.homography.m)
        .flatten()
        .fold(0i64, i64::wrapping_add)
}

/// The sum of the first `grid.len()` vertices' raw coordinates.
fn mesh_checksum(grid: MeshGrid, v: &[Vertex]) -> i64 {
    v.iter()
        .take(grid.len())
        .fold(0i64, |s, v| s + v.x as i64 + v.y as i64)
}

/// Builds the frame bench's timeline.
pub fn bench_timeline(rate: f64) -> Timeline<TIMELINE_LEN> {
    let mut tl = Timeline::new(TimeMap::default());
    fill_timeline(&mut tl, rate);
    tl
}

/// Calibrates the marker overhead: `n` empty regions.
pub fn run_empty(n: u32) {
    for _ in 0..n {
        measure(EMPTY, || ());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_unique_and_fit_the_marker_array() {
        for (i, a) in REGIONS.iter().enumerate() {
            assert!((a.id as usize) < MARKS.len() / 2);
            for b in &REGIONS[i + 1..] {
                assert_ne!(a.id, b.id);
                assert_ne!(a.name, b.name);
            }
        }
    }

    #[test]
    fn phases_cover_the_measured_samples() {
        let cfg = FilterBench::default();
        let rest = (0..cfg.samples())
            .filter(|&k| cfg.phase(k) == Some(&FILTER_REST))
            .count();
        let motion = (0..cfg.samples())
            .filter(|&k| cfg.phase(k) == Some(&FILTER_MOTION))
            .count();
        assert_eq!(rest, cfg.measured as usize);
        assert_eq!(motion, cfg.measured as usize);
    }

    #[test]
    fn filter_scenario_runs_without_rejections() {
        let mut peer_calls = 0;
        let out = run_filters(FilterBench::default(), |_, measured| {
            peer_calls += u32::from(measured)
        });
        assert_eq!(out.rejected, 0);
        assert_eq!(peer_calls, 2 * FilterBench::default().measured);
    }

    #[test]
    fn the_9d_vqf_finds_north() {
        // The 6D filters cannot know the heading; the 9D VQF, with the synthetic field,
        // must end with the true north direction in camera axes (and the true up).
        let cfg = FilterBench::default();
        let out = run_vqf_9d(cfg);
        assert_eq!(out.rejected, 0);
        let last = ConingStream::new(cfg.stream)
            .nth(cfg.samples() as usize - 1)
            .unwrap();
        let q = out.q;
        let angle = |a: [f64; 3], b: [f64; 3]| {
            let dot: f64 = (0..3).map(|i| a[i] * b[i]).sum();
            dot.clamp(-1.0, 1.0).acos().to_degrees()
        };
        let north = q.conj().rotate(Vec3::<Q30>::from_f64([0.0, 1.0, 0.0]));
        let e_north = angle(north.to_f64(), last.north.to_f64());
        let e_up = angle(q.up_in_body().to_f64(), last.up.to_f64());
        assert!(e_north < 1.0, "north off by {e_north}°");
        assert!(e_up < 0.5, "up off by {e_up}°");
    }

    #[test]
    fn frame_scenario_builds_every_table() {
        let cam = bench_camera().unwrap();
        let tl = bench_timeline(10.0);
        let mut v = vec![Vertex::default(); MESH_COLS * MESH_ROWS];
        let mut s = vec![[0i32; 2]; 2 * MESH_COLS];
        let grid = MeshGrid::covering(&cam, 16).unwrap();
        assert_eq!(
            (grid.cols as usize, grid.rows as usize),
            (MESH_COLS, MESH_ROWS)
        );
        let out = run_frames(FrameBench::default(), &cam, &tl, &mut v, &mut s);
        assert_eq!(out.errors, 0);
        assert_ne!(out.mesh_sum, 0);
        assert_ne!(out.fast_sum, 0);
        assert_ne!(out.sparse_sum, 0);
        let cfg = FrameBench::default();
        let slow = bench_timeline(cfg.moderate_rate);
        let moderate = run_moderate_frames(cfg, &cam, &slow, &mut v, &mut s);
        assert_eq!(moderate.errors, 0);
        assert_ne!(moderate.sparse_sum, out.sparse_sum);
        assert_ne!(moderate.strips_sum, 0);
    }
}
