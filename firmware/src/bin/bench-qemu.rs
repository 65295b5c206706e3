//! The on-target benchmark for QEMU: runs the filter and frame scenarios of
//! [`gyrowarp_firmware::bench`] with marker stores around each measured piece, prints
//! the region table, the footprint of the core's state and check values over
//! semihosting, and exits. `firmware/bench.sh` runs it under QEMU with
//! `qemu-plugin/insn_count.c` loaded, which does the counting.
//!
//! The peer, the `ahrs` crate's f32 `Madgwick` and `Mahony` (0.8, no_std, default
//! features off), runs on the same calibrated samples as the core's filters.
#![no_std]
#![no_main]

use core::fmt::Write;
use core::mem::size_of;
use core::panic::PanicInfo;

use ahrs::Ahrs;
use cortex_m_semihosting::{debug, hio, hprintln};
use gyrowarp_core::fusion::{GyroIntegrator, Madgwick, Mahony};
use gyrowarp_core::imu::ImuSample;
use gyrowarp_core::pipeline::Stabilizer;
use gyrowarp_core::timeline::Timeline;
use gyrowarp_core::warp::{MeshTable, StripTable, Vertex};
use gyrowarp_firmware::bench::{self, measure_on, FilterBench, FrameBench};
use gyrowarp_firmware::board::current as board;
use nalgebra::Vector3;

/// Empty regions measured to calibrate the marker overhead.
const EMPTY_RUNS: u32 = 100;

/// An f32 written with seven decimals (rounded; beyond ±9.2·10¹¹ saturated) by integer
/// formatting: core's float formatting (the Grisu and Dragon code and tables, about
/// 20 KB) would not leave the micro:bit's 256 KiB of flash room for every measured region.
struct Dec7(f32);

impl core::fmt::Display for Dec7 {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // Rounded to 10⁻⁷; `as` saturates (and maps NaN to 0), so no input panics.
        let x = self.0 as f64 * 1e7;
        let n = (if x < 0.0 { x - 0.5 } else { x + 0.5 }) as i64;
        let sign = if n < 0 { "-" } else { "" };
        let m = n.unsigned_abs();
        write!(f, "{sign}{}.{:07}", m / 10_000_000, m % 10_000_000)
    }
}

fn f32v(v: [f64; 3]) -> Vector3<f32> {
    Vector3::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

fn run(out: &mut impl Write) -> core::fmt::Result {
    writeln!(
        out,
        "# gyrowarp bench-qemu on {} ({}), code for {}",
        board::NAME,
        board::CORE,
        if cfg!(target_abi = "eabihf") {
            "thumbv7em-none-eabihf"
        } else {
            "thumbv6m-none-eabi"
        }
    )?;
    for r in bench::REGIONS {
        writeln!(out, "{r}")?;
    }
    // The core's state (what a Stabilizer holds): filters, a 40 ms timeline at 1 kHz
    // and 8 kHz (the bound), the strip and mesh tables.
    writeln!(out, "size gyro_filter {}", size_of::<GyroIntegrator>())?;
    writeln!(out, "size mahony_filter {}", size_of::<Mahony>())?;
    writeln!(
        out,
        "size mahony_fixed_rate_filter {}",
        size_of::<gyrowarp_core::fusion::FixedRateMahony>()
    )?;
    writeln!(out, "size madgwick_filter {}", size_of::<Madgwick>())?;
    writeln!(out, "size timeline_40ms_1khz {}", size_of::<Timeline<40>>())?;
    writeln!(
        out,
        "size timeline_40ms_8khz {}",
        size_of::<Timeline<320>>()
    )?;
    writeln!(out, "size strip_table_32 {}", size_of::<StripTable<32>>())?;
    // The whole pipeline of the board: 40 ms at 8 kHz, 32 strips, Mahony, Bell's filter.
    writeln!(
        out,
        "size stabilizer_8khz_32_mahony {}",
        size_of::<Stabilizer<320, 32, Mahony>>()
    )?;
    writeln!(
        out,
        "size mesh_table_16px_1280x720 {}",
        size_of::<MeshTable<{ bench::MESH_COLS }, { bench::MESH_ROWS }>>()
    )?;
    writeln!(
        out,
        "size ahrs_madgwick_f32 {}",
        size_of::<ahrs::Madgwick<f32>>()
    )?;
    writeln!(
        out,
        "size ahrs_mahony_f32 {}",
        size_of::<ahrs::Mahony<f32>>()
    )?;

    bench::run_empty(EMPTY_RUNS);

    // Filters: the core's three and the ahrs peer on the same samples.
    let cfg = FilterBench::default();
    let dt = cfg.stream.period_us as f32 * 1e-6;
    let mut madgwick = ahrs::Madgwick::new(dt, 0.1f32);
    let mut mahony = ahrs::Mahony::new(dt, 0.5f32, 0.0f32);
    let mut ahrs_failures = 0u32;
    let outcome = bench::run_filters(cfg, |s: &ImuSample, measured| {
        let g = f32v(s.gyro.to_f64());
        let a = s
            .accel
            .map(|a| f32v(a.to_f64()))
            .unwrap_or_else(|| Vector3::new(0.0, 0.0, 1.0));
        if measured {
            let ok = measure_on(
                bench::AHRS_MADGWICK,
                (&mut madgwick, &g, &a),
                |(f, g, a)| f.update_imu(g, a).is_ok(),
            );
            ahrs_failures += u32::from(!ok);
            let ok = measure_on(bench::AHRS_MAHONY, (&mut mahony, &g, &a), |(f, g, a)| {
                f.update_imu(g, a).is_ok()
            });
            ahrs_failures += u32::from(!ok);
        } else {
            ahrs_failures += u32::from(madgwick.update_imu(&g, &a).is_err());
            ahrs_failures += u32::from(mahony.update_imu(&g, &a).is_err());
        }
    });
    for (k, q) in gyrowarp_core::fusion::FilterKind::ALL.iter().zip(outcome.q) {
        let [w, x, y, z] = q.to_bits();
        writeln!(out, "check {} {w} {x} {y} {z}", k.name())?;
    }
    let [w, x, y, z] = outcome.q_mahony_no_rest.to_bits();
    writeln!(out, "check mahony_norest {w} {x} {y} {z}")?;
    let [w, x, y, z] = outcome.q_mahony_fixed_rate.to_bits();
    writeln!(out, "check mahony_fixed_rate {w} {x} {y} {z}")?;
    let [w, x, y, z] = outcome.q_mahony_fixed_rate_p.to_bits();
    writeln!(out, "check mahony_fixed_rate_p {w} {x} {y} {z}")?;
    writeln!(out, "check rejected {}", outcome.rejected)?;
    // The 9D VQF: a pass of its own over the same stream, with the magnetometer.
    let v9 = bench::run_vqf_9d(cfg);
    let [w, x, y, z] = v9.q.to_bits();
    writeln!(
        out,
        "check vqf_9d {w} {x} {y} {z} (rejected {})",
        v9.rejected
    )?;
    let qm = madgwick.quat;
    let qh = mahony.quat;
    writeln!(
        out,
        "check ahrs_madgwick_f32 {} {} {} {} (failures {ahrs_failures})",
        Dec7(qm.w),
        Dec7(qm.i),
        Dec7(qm.j),
        Dec7(qm.k)
    )?;
    writeln!(
        out,
        "check ahrs_mahony_f32 {} {} {} {}",
        Dec7(qh.w),
        Dec7(qh.i),
        Dec7(qh.j),
        Dec7(qh.k)
    )?;

    // Frames.
    match bench::bench_camera() {
        Ok(cam) => {
            let fcfg = FrameBench::default();
            let tl = bench::bench_timeline(fcfg.rate);
            let mut vertices = [Vertex::default(); bench::MESH_COLS * bench::MESH_ROWS];
            let mut scratch = [[0i32; 2]; 2 * bench::MESH_COLS];
            let f = bench::run_frames(fcfg, &cam, &tl, &mut vertices, &mut scratch);
            writeln!(
                out,
                "check frames {} virtual_sum {} strips_sum {} fast_sum {} sparse_sum {} mesh_sum {} errors {}",
                fcfg.frames, f.virtual_sum, f.strips_sum, f.fast_sum, f.sparse_sum, f.mesh_sum, f.errors
            )?;
            let slow = bench::bench_timeline(fcfg.moderate_rate);
            let m = bench::run_moderate_frames(fcfg, &cam, &slow, &mut vertices, &mut scratch);
            writeln!(
                out,
                "check frames_1rad {} strips_sum {} sparse_sum {} errors {}",
                fcfg.frames, m.strips_sum, m.sparse_sum, m.errors
            )?;
            match bench::board_camera() {
                Ok(board) => {
                    for (regions, timeline, name) in [
                        (bench::BOARD[0], &tl, "board"),
                        (bench::BOARD[1], &slow, "board_1rad"),
                    ] {
                        let b = bench::run_board_frames(fcfg, regions, &board, timeline);
                        writeln!(
                            out,
                            "check {name} {} exact_crcs {} strips_crcs {} bytes {} errors {}",
                            fcfg.frames, b.exact_crcs, b.strips_crcs, b.table_bytes, b.errors
                        )?;
                    }
                }
                Err(_) => writeln!(out, "check board camera error")?,
            }
        }
        Err(_) => writeln!(out, "check frames camera error")?,
    }
    writeln!(out, "bench-qemu: done")
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let ok = match hio::hstdout() {
        Ok(mut out) => run(&mut out).is_ok(),
        Err(()) => false,
    };
    exit(ok)
}

/// Ends the run through semihosting `SYS_EXIT`.
fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    exit(false)
}
