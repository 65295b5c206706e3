//! The board the firmware is built for: one file per board.
//!
//! build.rs selects the board (a `board-*` feature, or the target's default) and sets
//! `cfg(board = "...")`; the matching file below is re-exported as `current`. Each
//! board file states what the binaries need to know about the board — its name and core
//! now; for a real flight controller also its pin map, clocks and peripherals, all in that
//! one file. The memory map is `boards/<board>/memory.x` (read by cortex-m-rt's link.x).
//!
//! On the host (unit tests) no board is selected and `current` does not exist (so the
//! name is not a link: the host's documentation has no such module).

#[cfg(board = "microbit")]
pub mod microbit;
#[cfg(board = "mps2_an386")]
pub mod mps2_an386;
#[cfg(board = "speedybee_f405_v4")]
pub mod speedybee_f405_v4;

#[cfg(board = "microbit")]
pub use microbit as current;
#[cfg(board = "mps2_an386")]
pub use mps2_an386 as current;
#[cfg(board = "speedybee_f405_v4")]
pub use speedybee_f405_v4 as current;
