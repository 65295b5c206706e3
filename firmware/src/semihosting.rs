//! The end of a semihosting run under QEMU: the verdict as the exit code.

/// Ends the run through semihosting `SYS_EXIT`: 0 when `ok`, 1 otherwise.
pub fn exit(ok: bool) -> ! {
    cortex_m_semihosting::debug::exit(if ok {
        cortex_m_semihosting::debug::EXIT_SUCCESS
    } else {
        cortex_m_semihosting::debug::EXIT_FAILURE
    });
    // SYS_EXIT does not return under QEMU; on a debugger that ignores it, stop here.
    loop {
        cortex_m::asm::wfi();
    }
}

/// The body of a semihosting binary: prints `# gyrowarp <bin> on <board> (<core>)`, then
/// whatever `run` writes, and exits with its verdict (a failed write or no semihosting
/// host is a failure).
pub fn run_and_exit(
    bin: &str,
    run: impl FnOnce(&mut cortex_m_semihosting::hio::HostStream) -> Result<bool, core::fmt::Error>,
) -> ! {
    use crate::board::current as board;
    use core::fmt::Write;
    let ok = match cortex_m_semihosting::hio::hstdout() {
        Ok(mut out) => {
            let header = writeln!(out, "# gyrowarp {bin} on {} ({})", board::NAME, board::CORE);
            header.is_ok() && run(&mut out) == Ok(true)
        }
        Err(()) => false, // no semihosting host: nothing to report to
    };
    exit(ok)
}
