//! The QEMU bit-exactness check shared by the semihosting binaries' tests: .ci/run runs
//! a binary on every QEMU board, saves each output to a file and names the files in an
//! environment variable (separated by `:`); their text, less the `#` board lines, must be
//! byte for byte what the host computes.

/// Panics unless every file named in `var` equals `host` (after dropping `#` lines).
pub fn compare_with_host(var: &str, host: &str) {
    let paths =
        std::env::var(var).unwrap_or_else(|_| panic!("{var}: QEMU output files, separated by ':'"));
    for path in paths.split(':') {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let target: String = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| format!("{l}\n"))
            .collect();
        if target != host {
            let first = target.lines().zip(host.lines()).position(|(a, b)| a != b);
            panic!("{path} differs from the host run (first differing line: {first:?})");
        }
    }
}
