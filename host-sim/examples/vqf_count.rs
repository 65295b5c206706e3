//! A fixed number of VQF updates on `benches/vqf.rs`'s synthetic stream, for instruction
//! counts under callgrind (repeatable on a loaded machine, unlike wall-clock time):
//!
//! ```text
//! cargo build --release -p gyrowarp-sim --example vqf_count
//! valgrind --tool=callgrind target/release/examples/vqf_count core6 8192
//! ```
//!
//! Filters: `core6`, `core9` (gyrowarp's fixed-point VQF) and `rs6`, `rs9` (`vqf-rs`).
//! The instructions per update are the difference of two runs' totals over the
//! difference of their update counts (which cancels the start-up).

use gyrowarp_core::fusion::{FusionParams, OrientationFilter, Vqf, VqfParams};
use gyrowarp_core::time::Instant;
use std::hint::black_box;

#[path = "../benches/support/vqf_stream.rs"]
mod vqf_stream;
use vqf_stream::{core_samples, samples, DT, N};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("core6", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8192);
    let mag = which.ends_with('9');
    let data = samples();
    if which.starts_with("core") {
        let core = core_samples(&data, mag);
        let mut f = Vqf::new(FusionParams::default(), VqfParams::default());
        let period = (N as f64 * DT * 1e9) as i64;
        for k in 0..n {
            let mut s = core[k % N];
            s.t = Instant::from_nanos(s.t.nanos() + (k / N) as i64 * period);
            let _ = black_box(f.update(black_box(&s)));
        }
        println!("{:?}", f.orientation().to_bits());
    } else {
        let mut f = vqf_rs::VQF::new(DT, None, None, None);
        for k in 0..n {
            let (g, a, m) = data[k % N];
            f.update(black_box(g), black_box(a), if mag { Some(m) } else { None });
        }
        let q = f.quat_6d();
        println!("{:?}", [q.0, q.1, q.2, q.3]);
    }
}
