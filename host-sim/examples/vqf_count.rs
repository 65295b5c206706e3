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
use gyrowarp_core::imu::ImuSample;
use gyrowarp_core::time::Instant;
use std::hint::black_box;

const DT: f64 = 0.0035;
const N: usize = 4096;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("core6", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8192);
    let mag = which.ends_with('9');
    let data: Vec<_> = (0..N)
        .map(|k| {
            let t = k as f64 * DT;
            let g = [
                0.3 * (1.1 * t).sin(),
                -0.2 * (0.7 * t).cos(),
                0.5 * (0.3 * t).sin(),
            ];
            let a = [0.4 * (2.0 * t).sin(), 0.3, 9.8];
            let m = [20.0 * t.cos(), 20.0 * t.sin(), -40.0];
            (g, a, m)
        })
        .collect();
    if which.starts_with("core") {
        let samples: Vec<ImuSample> = data
            .iter()
            .enumerate()
            .map(|(k, (g, a, m))| {
                ImuSample::from_f64(k as f64 * DT, *g, Some(*a), mag.then_some(*m))
            })
            .collect();
        let mut f = Vqf::new(FusionParams::default(), VqfParams::default());
        let period = (N as f64 * DT * 1e9) as i64;
        for k in 0..n {
            let mut s = samples[k % N];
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
