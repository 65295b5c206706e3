//! Host speed of one VQF update: gyrowarp's fixed-point core against `vqf-rs` (f64),
//! 6D (gyro + accelerometer) and 9D (with magnetometer), on a synthetic 286 Hz motion.
//!
//! `cargo bench -p gyrowarp-sim --bench vqf`

use criterion::{criterion_group, criterion_main, Criterion};
use gyrowarp_core::fusion::{FusionParams, OrientationFilter, Vqf, VqfParams};
use std::hint::black_box;

#[path = "support/vqf_stream.rs"]
mod vqf_stream;
use vqf_stream::{core_samples, samples, DT, N};

fn bench(c: &mut Criterion) {
    // criterion draws its plots through plotters, whose text needs the shipped font.
    gyrowarp_sim::metrics::plots::register_font();
    let data = samples();
    for mag in [false, true] {
        let dim = if mag { "9D" } else { "6D" };
        let core = core_samples(&data, mag);
        c.bench_function(&format!("gyrowarp fixed vqf update {dim}"), |b| {
            let mut f = Vqf::new(FusionParams::default(), VqfParams::default());
            let mut k = 0usize;
            let mut offset = 0i64;
            b.iter(|| {
                let mut s = core[k];
                s.t = gyrowarp_core::time::Instant::from_nanos(s.t.nanos() + offset);
                let _ = black_box(f.update(black_box(&s)));
                k += 1;
                if k == N {
                    k = 0;
                    offset += (N as f64 * DT * 1e9) as i64;
                }
            });
        });
        c.bench_function(&format!("vqf-rs update {dim}"), |b| {
            let mut f = vqf_rs::VQF::new(DT, None, None, None);
            let mut k = 0usize;
            b.iter(|| {
                let (g, a, m) = data[k];
                f.update(black_box(g), black_box(a), if mag { Some(m) } else { None });
                k = (k + 1) % N;
            });
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
