//! What the integration tests of the `gyrowarp` binary share (`mod common;` in each).

use std::process::Command;

/// Runs the `gyrowarp` binary with `args`: its exit code (−1 when killed by a signal),
/// stdout and stderr.
pub fn gyrowarp(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gyrowarp"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
