//! Link set-up for the firmware binaries.
//!
//! On a bare-metal target (`target_os = "none"`) this
//! - picks the board: the one `board-*` feature, or else the target's default board
//!   (thumbv7em-none-eabihf → mps2-an386, thumbv6m-none-eabi → microbit);
//! - copies `boards/<board>/memory.x` into OUT_DIR and puts OUT_DIR on the linker search
//!   path, where cortex-m-rt's `link.x` looks for `memory.x`;
//! - sets `cfg(board = "<board>")` for `src/board/`;
//! - passes `-Tlink.x` to every binary and `-Tdefmt.x` only to those with a defmt
//!   logger ([`DEFMT_BINS`]): defmt.x places the `.defmt` section of log strings and
//!   demands the logger's `_defmt_acquire`, so a binary without a logger cannot take it.
//!   Such a binary still links the defmt crate (the core's `defmt` feature derives
//!   `Format`); only defmt's 2-byte version marker `.defmt.end` survives there, as an
//!   orphan section after the code.
//!
//! On the host it does nothing else but declare the cfg: there only the library is
//! built, for its unit tests.
//!
//! On every target, host included, it converts the recorded log in `replay/hover/` (a
//! `gyrowarp simulate` dataset: imu.csv, frames.csv) into `OUT_DIR/replay_log.rs`, the
//! compact table that `src/replay.rs` embeds: raw i16 counts and 32-bit µs timer
//! readings, so the target and the host replay the very same integers ([`replay_log`]).
//! The log's camera.toml reaches the replay as `replay/hover/model.rs`, which
//! `gyrowarp firmware-model` writes (as for the board).

use std::env;
use std::fs;
use std::path::PathBuf;

/// A board: its name (the directory under `boards/` and the feature `board-<name>`),
/// the `cfg(board)` value, and the targets its core can run.
struct Board {
    name: &'static str,
    cfg: &'static str,
    targets: &'static [&'static str],
}

const BOARDS: &[Board] = &[
    Board {
        name: "mps2-an386",
        cfg: "mps2_an386",
        // A Cortex-M4F also runs Cortex-M0 code.
        targets: &["thumbv7em-none-eabihf", "thumbv6m-none-eabi"],
    },
    Board {
        name: "microbit",
        cfg: "microbit",
        targets: &["thumbv6m-none-eabi"],
    },
    Board {
        // A real flight controller (STM32F405, Cortex-M4F); only built, QEMU has no
        // machine for it. Its binary is `speedybee-f405`.
        name: "speedybee-f405-v4",
        cfg: "speedybee_f405_v4",
        targets: &["thumbv7em-none-eabihf"],
    },
];

/// The board used for a target when no `board-*` feature is given.
const DEFAULT_BOARD: &[(&str, &str)] = &[
    ("thumbv7em-none-eabihf", "mps2-an386"),
    ("thumbv6m-none-eabi", "microbit"),
];

/// Binaries that link defmt (a global logger and defmt's panic handler).
const DEFMT_BINS: &[&str] = &["fusion-demo", "speedybee-f405"];

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    let cfgs: Vec<String> = BOARDS.iter().map(|b| format!("\"{}\"", b.cfg)).collect();
    println!(
        "cargo::rustc-check-cfg=cfg(board, values({}))",
        cfgs.join(", ")
    );

    let manifest = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    replay_log(
        &manifest.join("replay").join("hover"),
        &out.join("replay_log.rs"),
    );

    let target = env::var("TARGET").expect("cargo sets TARGET");
    if env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }

    let board = select_board(&target).unwrap_or_else(|e| {
        // `cargo::error` would be nicer but needs a newer MSRV; a panic shows the message.
        panic!("gyrowarp-firmware: {e}");
    });

    let memory_x = manifest.join("boards").join(board.name).join("memory.x");
    fs::copy(&memory_x, out.join("memory.x"))
        .unwrap_or_else(|e| panic!("gyrowarp-firmware: copying {}: {e}", memory_x.display()));
    println!("cargo::rerun-if-changed={}", memory_x.display());
    println!("cargo::rustc-link-search={}", out.display());
    println!("cargo::rustc-cfg=board=\"{}\"", board.cfg);

    println!("cargo::rustc-link-arg-bins=--nmagic");
    println!("cargo::rustc-link-arg-bins=-Tlink.x");
    for bin in DEFMT_BINS {
        println!("cargo::rustc-link-arg-bin={bin}=-Tdefmt.x");
    }
}

fn select_board(target: &str) -> Result<&'static Board, String> {
    let chosen: Vec<&Board> = BOARDS
        .iter()
        .filter(|b| {
            let feature = format!(
                "CARGO_FEATURE_BOARD_{}",
                b.name.to_uppercase().replace('-', "_")
            );
            env::var_os(feature).is_some()
        })
        .collect();
    let board = match chosen.as_slice() {
        [] => {
            let name = DEFAULT_BOARD
                .iter()
                .find(|(t, _)| *t == target)
                .map(|(_, b)| *b)
                .ok_or_else(|| {
                    format!("no default board for target {target}; enable one `board-*` feature")
                })?;
            BOARDS
                .iter()
                .find(|b| b.name == name)
                .expect("DEFAULT_BOARD names a board in BOARDS")
        }
        [one] => one,
        many => {
            let names: Vec<&str> = many.iter().map(|b| b.name).collect();
            return Err(format!(
                "enable at most one board feature, got {}",
                names.join(", ")
            ));
        }
    };
    if !board.targets.contains(&target) {
        return Err(format!(
            "board {} does not run target {target} (it runs {})",
            board.name,
            board.targets.join(", ")
        ));
    }
    Ok(board)
}

/// Gyro full scale of the replay table: ±250 °/s, 32768/250 = 131.072 counts per °/s
/// (the hover log peaks near 30 °/s; the finest range that holds it).
const REPLAY_GYRO_DPS: f64 = 250.0;
/// Accelerometer full scale: ±4 g, 8192 counts per g (the log peaks near 1.2 g).
const REPLAY_ACCEL_G: f64 = 4.0;
/// Standard gravity, m/s² per g (the core's `AccelRange` scale).
const G: f64 = 9.80665;
/// The µs timer reads this at t = 0 of the log: it wraps 1 s into the log (2³² µs after
/// this reading), so the replay crosses a timer wrap.
const REPLAY_TIMER_START: u64 = (1u64 << 32) - 1_000_000;

/// Writes `out`: `IMU` (one `RawReading` per imu.csv line: timer = start + round(t·10⁶)
/// mod 2³², counts = round(value / LSB) saturated to i16) and `VSYNC_US` (each
/// frames.csv instant on the same timer).
fn replay_log(dir: &std::path::Path, out: &std::path::Path) {
    use std::fmt::Write as _;
    let read = |name: &str| {
        let p = dir.join(name);
        println!("cargo::rerun-if-changed={}", p.display());
        fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    };
    let timer = |t: f64| {
        ((REPLAY_TIMER_START as i64 + (t * 1e6).round() as i64) as u64 & 0xFFFF_FFFF) as u32
    };
    let counts = |v: f64, lsb: f64| (v / lsb).round().clamp(-32768.0, 32767.0) as i16;
    let gyro_lsb = (REPLAY_GYRO_DPS / 32768.0).to_radians();
    let accel_lsb = REPLAY_ACCEL_G * G / 32768.0;

    let mut src = String::from("// Generated by build.rs from replay/hover/: do not edit.\n");
    let imu = read("imu.csv");
    let mut rows = Vec::new();
    for line in imu.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| {
                x.trim()
                    .parse()
                    .unwrap_or_else(|e| panic!("imu.csv `{line}`: {e}"))
            })
            .collect();
        assert!(v.len() == 7, "imu.csv needs t,gx,gy,gz,ax,ay,az: `{line}`");
        rows.push(format!(
            "RawReading {{ timer_us: {}, gyro: [{}, {}, {}], accel: [{}, {}, {}] }},",
            timer(v[0]),
            counts(v[1], gyro_lsb),
            counts(v[2], gyro_lsb),
            counts(v[3], gyro_lsb),
            counts(v[4], accel_lsb),
            counts(v[5], accel_lsb),
            counts(v[6], accel_lsb),
        ));
    }
    writeln!(
        src,
        "/// The IMU log: µs timer and raw counts (±250 °/s, ±4 g); a static, so it stays in flash."
    )
    .unwrap();
    writeln!(src, "pub static IMU: [RawReading; {}] = [", rows.len()).unwrap();
    for r in &rows {
        writeln!(src, "    {r}").unwrap();
    }
    src.push_str("];\n");
    let frames: Vec<u32> = read("frames.csv")
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(1))
        .map(|t| {
            timer(
                t.trim()
                    .parse()
                    .unwrap_or_else(|e| panic!("frames.csv `{t}`: {e}")),
            )
        })
        .collect();
    writeln!(src, "/// Frame starts (row 0) on the µs timer.").unwrap();
    writeln!(
        src,
        "pub static VSYNC_US: [u32; {}] = {:?};",
        frames.len(),
        frames
    )
    .unwrap();
    fs::write(out, src).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
}
