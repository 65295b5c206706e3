//! The replay: a recorded log through the real pipeline, printed as integers.
//!
//! The log is `replay/hover/` (`gyrowarp simulate --scenario hover --duration 1
//! --seed 7 --imu-rate 1000 --fps 30 --width 640 --height 480 --fx 500 --fy 500
//! --readout-time 0.01 --tracks 0`), converted by build.rs into raw counts (±250 °/s,
//! ±4 g) stamped by a 32-bit µs timer that wraps 1 s into the log. Per IMU sample, as the
//! firmware's interrupts and main loop do it:
//!
//! ```text
//! IMU[k] ─enqueue→ spsc queue ─┐                      ┌→ orientation (Q30 bits)
//! VSYNC_US[f] ─enqueue→ queue ─┴→ Stabilizer::drain ──┤
//!                     Stabilizer::service(timer_us) ──┴→ exact mesh ─stream_gwmt→ CRC-32
//! ```
//!
//! and first the model id ([`model_id()`] of the constants in [`model`]), then for every
//! finished frame one line: the frame, its VSYNC instant, where its table came from, the
//! orientation, the CRC-32 of the frame's GWMT mesh table (64-px cells, exact vertices
//! for a fresh frame, streamed, never held whole) and of its strip rotations; every
//! [`FULL_EVERY`]-th frame also every strip and mesh row [`MESH_ROW`] in full. Only
//! integers from the fixed-point state are printed, so the text is identical on every
//! target and on the host: .ci/run compares QEMU's output with [`replay_text`] run here.

use core::fmt;

use gyrowarp_core::camera::Camera;
use gyrowarp_core::fusion::{FilterKind, FusionParams, Mahony, MahonyParams, RestParams};
use gyrowarp_core::imu::{AccelRange, GyroRange};
use gyrowarp_core::pipeline::{
    model_id, stream_gwmt, FrameOutput, ImuInput, RawReading, Stabilizer, StabilizerConfig,
    WarpSource,
};
use gyrowarp_core::warp::crc32::Crc32;
use heapless::spsc::Queue;

mod log {
    use super::RawReading;
    include!(concat!(env!("OUT_DIR"), "/replay_log.rs"));
}

/// The log's camera, calibration, clock map and frame period: `replay/hover/model.rs`,
/// which `gyrowarp firmware-model camera.toml --fps 30` writes from the log's
/// camera.toml (the board's way of taking a model, `board::speedybee_f405_v4::model`;
/// a host-sim test keeps the two files in step).
pub mod model {
    include!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/replay/hover/model.rs"
    ));
}

/// Orientations the timeline holds: 40 ms at 1 kHz (the issue's 40 ms of timeline), more
/// than a frame's lookup span (10 ms readout plus margins) plus the wait for its last
/// row. Sized for the micro:bit's 16 KiB of RAM, which also holds the stack of the
/// smoother's crop tests (see [`Replay`]); Bell's velocity slope, which looks 133 ms
/// back, falls back to the one-frame velocity here.
pub const TIMELINE: usize = 40;
/// Strips per frame.
pub const STRIPS: usize = 8;
/// Mesh cell of the streamed GWMT table, px: 11 × 9 vertices at 640 × 480.
pub const MESH_CELL: u16 = 64;
/// Every this many frames, the strips and one mesh row are printed in full.
pub const FULL_EVERY: u32 = 10;
/// The mesh row printed in full (the middle one of 9), source pixels as Px raw.
pub const MESH_ROW: usize = 4;
/// Widest mesh row the replay prints (640 px / 64 + 1 = 11 vertices).
const MAX_COLS: usize = 16;
/// Capacity of the IMU queue between "interrupt" and main loop (inputs).
const IMU_QUEUE: usize = 16;

/// The pipeline as the replay runs it: Mahony as its own type, as the board builds it
/// (the run-time choice `AnyFilter` carries VQF's 1 KiB state, and the micro:bit's stack
/// holds the Stabilizer — 4.4 KiB — while it is built and moved).
pub type Replay = Stabilizer<TIMELINE, STRIPS, Mahony>;

/// Mahony with the rest-bias estimator: what [`config`]'s `filter` and `rest_bias`
/// select at run time, as its own type.
fn mahony() -> Mahony {
    let params = FusionParams {
        rest: Some(RestParams::default()),
        ..FusionParams::default()
    };
    Mahony::new(params, MahonyParams::default().into())
}

/// The replay's pipeline settings: the log's ranges, Mahony with rest bias, the model's
/// calibration, clock map and frame period (30 fps).
pub fn config() -> StabilizerConfig {
    StabilizerConfig {
        gyro_range: GyroRange::Dps250,
        accel_range: AccelRange::G4,
        filter: FilterKind::Mahony,
        calibration: model::CALIBRATION,
        time_map: model::TIME_MAP,
        frame_period_us: model::FRAME_PERIOD_US,
        ..StabilizerConfig::default()
    }
}

/// The log's camera; None if its numbers are refused (they are not: a test checks).
pub fn camera() -> Option<Camera> {
    Camera::new(&model::CAMERA).ok()
}

/// What the run did, checked at its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Summary {
    /// Frames finished.
    pub frames: u32,
    /// Of them, with a fresh table.
    pub fresh: u32,
}

/// Column names of the per-frame line.
pub const FRAME_HEADER: &str = "frame t_us source qw qx qy qz gwmt_crc strips_crc";

/// Replays the whole log into `out` (header, one line per frame, strips in full every
/// [`FULL_EVERY`] frames, the fault counters, the verdict). Returns whether the run
/// passed its own check: every frame finished, all but at most one fresh, one timer
/// wrap, no other fault.
pub fn replay_text<W: fmt::Write>(out: &mut W) -> Result<bool, fmt::Error> {
    let (Some(cam), cfg) = (camera(), config()) else {
        writeln!(out, "replay: camera refused")?;
        return Ok(false);
    };
    // The model's CRC-32 over the constants as compiled (the id in model.rs's header).
    let id = model_id(
        &model::CAMERA,
        &cfg.calibration,
        &cfg.time_map,
        cfg.frame_period_us,
    );
    writeln!(out, "model {id:#010x}")?;
    let mut s = match Replay::with_filter(cfg, cam, mahony()) {
        Ok(s) => s,
        Err(e) => {
            writeln!(out, "replay: stabilizer refused: {e}")?;
            return Ok(false);
        }
    };
    writeln!(out, "{FRAME_HEADER}")?;
    let mut imu: Queue<ImuInput, IMU_QUEUE> = Queue::new();
    let mut vsync: Queue<u32, 4> = Queue::new();
    let (mut imu_tx, mut imu_rx) = imu.split();
    let (mut vs_tx, mut vs_rx) = vsync.split();
    let mut summary = Summary::default();
    let mut frames = log::VSYNC_US.iter().peekable();
    for r in &log::IMU {
        // The VSYNC interrupt fires before the sample taken after it.
        while let Some(&&v) = frames.peek() {
            if (r.timer_us.wrapping_sub(v) as i32) < 0 {
                break;
            }
            if vs_tx.enqueue(v).is_err() {
                writeln!(out, "replay: VSYNC queue full")?;
                return Ok(false);
            }
            frames.next();
        }
        if imu_tx.enqueue(ImuInput::Sample(*r)).is_err() {
            writeln!(out, "replay: IMU queue full")?;
            return Ok(false);
        }
        s.drain(&mut imu_rx, &mut vs_rx);
        let q = s.orientation().to_bits();
        if let Some(f) = s.service(r.timer_us) {
            summary.frames += 1;
            summary.fresh += u32::from(f.source == WarpSource::Fresh);
            write_frame(out, &cam, &f, q)?;
        }
    }
    let faults = *s.faults();
    writeln!(out, "faults: {faults:?}")?;
    let clean = gyrowarp_core::pipeline::Faults {
        timer_wraps: 1,
        ..Default::default()
    };
    let ok = summary.frames == log::VSYNC_US.len() as u32
        && summary.fresh + 1 >= summary.frames
        && faults == clean;
    writeln!(
        out,
        "frames {} fresh {} of {}",
        summary.frames,
        summary.fresh,
        log::VSYNC_US.len()
    )?;
    writeln!(out, "replay-qemu: {}", if ok { "PASS" } else { "FAIL" })?;
    Ok(ok)
}

/// One frame's line (and its strips every [`FULL_EVERY`] frames).
fn write_frame<W: fmt::Write>(
    out: &mut W,
    cam: &Camera,
    f: &FrameOutput<'_, TIMELINE, STRIPS>,
    q: [i32; 4],
) -> fmt::Result {
    // Keep the bytes of mesh row MESH_ROW as they stream past (the rest only feeds the
    // CRC): header 40 B, then rows of cols × 8 B.
    let cols = cam.width().div_ceil(MESH_CELL as u32) as usize + 1;
    let row_start = gyrowarp_core::warp::wire::HEADER_LEN + MESH_ROW * cols * 8;
    let mut row = [0u8; MAX_COLS * 8];
    let mut at = 0usize;
    let gwmt = stream_gwmt(f.mesh(), f.frame, MESH_CELL, |b: &[u8]| {
        for (k, &byte) in b.iter().enumerate() {
            let i = (at + k).wrapping_sub(row_start);
            if i < cols * 8 {
                if let Some(r) = row.get_mut(i) {
                    *r = byte;
                }
            }
        }
        at += b.len();
        Ok::<(), ()>(())
    });
    let mut strips = Crc32::new();
    for st in f.table.strips() {
        for b in st.rotation.to_bits() {
            strips.update(&b.to_le_bytes());
        }
    }
    let source = match f.source {
        WarpSource::Fresh => "fresh",
        WarpSource::LastGood => "last-good",
        WarpSource::Identity => "identity",
    };
    write!(
        out,
        "{} {} {} {} {} {} {} ",
        f.frame,
        f.t_frame.nanos() / 1000,
        source,
        q[0],
        q[1],
        q[2],
        q[3]
    )?;
    match gwmt {
        Ok(crc) => write!(out, "{crc:08x}")?,
        Err(_) => out.write_str("error")?,
    }
    writeln!(out, " {:08x}", strips.finish())?;
    if f.frame.is_multiple_of(FULL_EVERY) {
        write!(out, "  mesh row {MESH_ROW}:")?;
        for v in row.chunks_exact(8).take(cols.min(MAX_COLS)) {
            if let Ok(b) = <[u8; 8]>::try_from(v) {
                let x = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                let y = i32::from_le_bytes([b[4], b[5], b[6], b[7]]);
                write!(out, " {x},{y}")?;
            }
        }
        writeln!(out)?;
        for (i, st) in f.table.strips().iter().enumerate() {
            let [w, x, y, z] = st.rotation.to_bits();
            writeln!(
                out,
                "  strip {} rows {}+{} t_us {} rot {} {} {} {}",
                i,
                st.first_row,
                st.rows,
                st.row_time.nanos() / 1000,
                w,
                x,
                y,
                z
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame line (the columns of [`FRAME_HEADER`]) of a fresh table.
    fn is_fresh_frame(line: &str) -> bool {
        let fields: Vec<&str> = line.split(' ').collect();
        fields.len() == FRAME_HEADER.split(' ').count() && fields[2] == "fresh"
    }

    #[test]
    fn the_model_id_of_the_compiled_constants_is_the_one_in_the_header() {
        // model.rs states the id `gyrowarp firmware-model` computed from the model's f64
        // values; the constants as compiled (f64 literals, raw bits) give the same.
        let src = include_str!("../replay/hover/model.rs");
        let stated = src
            .lines()
            .find_map(|l| l.strip_prefix("// Model id "))
            .and_then(|l| l.split(' ').next())
            .expect("model.rs names its id");
        let mut text = String::new();
        replay_text(&mut text).unwrap();
        assert_eq!(
            text.lines().next(),
            Some(format!("model {stated}").as_str())
        );
    }

    #[test]
    fn the_log_is_what_build_rs_says() {
        // 2 s of IMU at 1 kHz (0.5 s before the first frame and after the last), 30
        // frames at 30 fps from 0.5 s; the timer starts 1 s before its wrap.
        assert_eq!(log::IMU.len(), 2001);
        assert_eq!(log::VSYNC_US.len(), 30);
        assert_eq!(log::IMU[0].timer_us, u32::MAX - 999_999);
        assert_eq!(log::IMU[1000].timer_us, 0);
        assert_eq!(log::VSYNC_US[0], u32::MAX - 499_999);
        assert!(camera().is_some());
        // At rest-ish hover the accelerometer reads about 1 g = 8192 counts at ±4 g.
        let a = log::IMU[0].accel.map(|c| c as f64);
        let g = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() / 8192.0;
        assert!((0.8..1.25).contains(&g), "{g}");
    }

    #[test]
    fn replay_passes_and_fits_the_microbit() {
        let mut text = String::new();
        assert_eq!(replay_text(&mut text), Ok(true), "{text}");
        let frames = text.lines().filter(|l| is_fresh_frame(l)).count();
        assert_eq!(frames, 30, "{text}");
        // Frames 0, 10 and 20 in full: 3 × 8 strip lines.
        assert_eq!(
            text.lines().filter(|l| l.starts_with("  strip")).count(),
            24
        );
        // The pipeline, the two queues and the stack frame must fit 16 KiB with room
        // for the rest of the program.
        let bytes = core::mem::size_of::<Replay>();
        assert!(bytes < 8 * 1024, "{bytes}");
    }

    #[test]
    fn the_orientation_follows_the_log() {
        // The hover's attitude stays within a few degrees of its start, and the camera
        // looks horizontally (y down = −up in ENU): the last orientation is near
        // the first, and not the identity.
        let mut text = String::new();
        replay_text(&mut text).unwrap();
        let qs: Vec<[f64; 4]> = text
            .lines()
            .filter(|l| is_fresh_frame(l))
            .map(|l| {
                let v: Vec<f64> = l
                    .split(' ')
                    .skip(3)
                    .take(4)
                    .map(|x| x.parse::<f64>().unwrap() / (1u64 << 30) as f64)
                    .collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        for q in &qs {
            let n: f64 = q.iter().map(|x| x * x).sum();
            assert!((n - 1.0).abs() < 1e-3, "{q:?}");
        }
        let (a, b) = (qs[0], qs[qs.len() - 1]);
        let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        assert!(dot.abs() > 0.99, "{a:?} {b:?}");
        assert!(a[0].abs() < 0.999, "{a:?}");
    }

    /// .ci/run runs `replay-qemu` on every QEMU board and then this test with
    /// `GYROWARP_REPLAY_OUTPUT` naming the output files (separated by `:`).
    #[test]
    #[ignore = "needs GYROWARP_REPLAY_OUTPUT (run by .ci/run after the QEMU runs)"]
    fn qemu_replay_is_bit_identical_to_the_host() {
        let mut host = String::new();
        assert_eq!(replay_text(&mut host), Ok(true));
        crate::qemu_check::compare_with_host("GYROWARP_REPLAY_OUTPUT", &host);
    }
}
