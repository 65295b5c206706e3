//! gyrowarp on Cortex-M.
//!
//! The firmware is these layers, and only the last one knows about hardware:
//!
//! - [`synthetic`] — a deterministic IMU stream in integers: the raw i16 counts that an
//!   IMU would deliver during a rest phase followed by a coning motion, with gravity,
//!   a constant gyro bias and uniform noise, stamped by a free-running 32-bit µs timer
//!   that wraps during the run. Its true orientation is known in closed form.
//! - [`demo`] — the sample path of the real firmware on that stream: timer reading →
//!   [`TimerExtender32`](gyrowarp_core::time::TimerExtender32) → [`RawSample`]
//!   → `scaled()` → [`Calibration::apply`](gyrowarp_core::imu::Calibration::apply) → the
//!   three orientation filters through [`AnyFilter`](gyrowarp_core::fusion::AnyFilter);
//!   it measures each filter's tilt error against the truth and reports every N samples.
//! - [`replay`] — a recorded log (`replay/hover/`, embedded by build.rs) through the
//!   whole pipeline: queues → Stabilizer → strips → streamed GWMT table, printed as
//!   integers (its QEMU output is compared with the host's).
//! - [`frame_loop`] — the flight controller's main loop over a
//!   [`Hardware`](frame_loop::Hardware) trait: VSYNC into its queue, the IMU queue's
//!   consumer, the Stabilizer, each frame's table streamed out; and [`imu_irq`], the IMU
//!   interrupt's state and body (FIFO → stamped samples → the queue's producer).
//! - [`board`] and `src/bin/` — one file per board (memory map in `boards/<board>/memory.x`,
//!   for a real board its pin map) and the binaries: `speedybee-f405` (the flight
//!   controller), `fusion-demo` logs with defmt over RTT and loops forever,
//!   `fusion-demo-qemu` and `replay-qemu` print over semihosting, check their own result
//!   and exit, so QEMU and CI can run them.
//!
//! The library has no hardware dependency and is unit-tested on the host:
//! `cargo test -p gyrowarp-firmware --lib` from the repository root.
//!
//! [`RawSample`]: gyrowarp_core::imu::RawSample
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod bench;
pub mod board;
pub mod demo;
#[cfg(test)]
mod fake_imu;
pub mod frame_loop;
pub mod imu_irq;
#[cfg(test)]
mod qemu_check;
pub mod replay;
#[cfg(target_os = "none")]
pub mod semihosting;
pub mod synthetic;
