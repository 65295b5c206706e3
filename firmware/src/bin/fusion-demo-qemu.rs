//! The fusion demo over semihosting, for QEMU and CI: runs the three filters over
//! `DemoConfig::run_samples` of the synthetic stream, prints each filter's orientation
//! every 0.25 s of stream time, checks the tilt errors against their limits and exits
//! with the verdict (0 pass, 1 fail) through semihosting `SYS_EXIT`.
//!
//! Output: the first line (`# ...`) names the board; everything after it is
//! [`run_text`], pure fixed-point integers, identical on every target and on the host
//! (.ci/run compares them).
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use cortex_m_semihosting::hprintln;
use gyrowarp_firmware::demo::{run_text, DemoConfig};
use gyrowarp_firmware::semihosting::{exit, run_and_exit};

#[cortex_m_rt::entry]
fn main() -> ! {
    run_and_exit("fusion-demo-qemu", |out| {
        run_text(DemoConfig::default(), out)
    })
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    exit(false)
}
