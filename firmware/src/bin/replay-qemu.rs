//! The recorded-log replay over semihosting, for QEMU and CI: the embedded hover log
//! (`replay/hover/`, converted by build.rs) through the Stabilizer — queues, fusion,
//! timeline, strips, the streamed GWMT table — printing one line per frame (orientation,
//! CRC-32 of the frame's GWMT table and of its strips, the strips and a mesh row in
//! full every 10th frame), then checks its own run and exits with the verdict (0 pass,
//! 1 fail).
//!
//! Output: the first line (`# ...`) names the board; everything after it is
//! [`replay_text`], pure fixed-point integers, identical on every target and on the host
//! (.ci/run compares them).
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use cortex_m_semihosting::hprintln;
use gyrowarp_firmware::replay::replay_text;
use gyrowarp_firmware::semihosting::{exit, run_and_exit};

#[cortex_m_rt::entry]
fn main() -> ! {
    run_and_exit("replay-qemu", replay_text)
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    exit(false)
}
