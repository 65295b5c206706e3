//! Sets `cfg(armv6m)` for Armv6-M targets (thumbv6m-*: Cortex-M0/M0+), which have no
//! 32 × 32 → 64-bit multiply instruction; `math::wide` then splits its products into
//! 16-bit halves instead of calling the general 64-bit multiply routine.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(armv6m)");
    println!("cargo::rerun-if-env-changed=TARGET");
    let target = std::env::var("TARGET").unwrap_or_default();
    if target.starts_with("thumbv6m") {
        println!("cargo::rustc-cfg=armv6m");
    }
}
