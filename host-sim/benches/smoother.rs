//! Cost of the core's virtual camera per frame at 1280 × 720 (hover-like motion on a
//! 1 kHz timeline): the filter's two crop tests (80 boundary samples each, solved through
//! the rolling-shutter row-time solve, each from the last test's source rows) and the
//! velocity fit (8 timeline lookups), a turn whose frames sometimes need the guarantee's
//! search (a few more tests), and a lookahead of 3 frames (the binomial mean over 7
//! frames and one more crop test).

use criterion::{criterion_group, criterion_main, Criterion};
use gyrowarp_core::camera::{Camera, CameraConfig};
use gyrowarp_core::math::{Quat, Vec3, Q30};
use gyrowarp_core::smoother::{Bell, BellParams, Lookahead};
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::Timeline;

fn camera() -> Camera {
    let mut c = CameraConfig::pinhole(1280, 720, 900.0, 900.0, 639.5, 359.5);
    c.readout_time = 0.02;
    c.frame_period = Some(1.0 / 30.0);
    Camera::new(&c).unwrap()
}

fn timeline(yaw_rate: f64) -> Box<Timeline<4096>> {
    let mut tl: Box<Timeline<4096>> = Box::default();
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let shake = 0.003 * (2.0 * std::f64::consts::PI * 17.0 * t).sin();
        let q = Quat::exp(Vec3::<Q30>::from_f64([
            shake,
            0.5 * yaw_rate * t,
            0.5 * shake,
        ]));
        tl.push(Instant::from_secs_f64(t), q).unwrap();
    }
    tl
}

fn bench(c: &mut Criterion) {
    // plotters is built with ab_glyph (no system fonts): criterion's report needs the
    // shipped font registered.
    gyrowarp_sim::metrics::plots::register_font();
    let cam = camera();
    for (name, rate) in [
        ("bell frame, hover", 0.05),
        ("bell frame, 3 rad/s turn", 3.0),
    ] {
        let tl = timeline(rate);
        c.bench_function(name, |b| {
            let mut f = Bell::new(&cam, &BellParams::default()).unwrap();
            let mut k = 0i64;
            b.iter(|| {
                let t = Instant::from_nanos(100_000_000 + (k % 100) * 33_333_333);
                if k % 100 == 0 {
                    f.reset();
                }
                k += 1;
                std::hint::black_box(f.update(&cam, t, tl.as_ref()).ok())
            })
        });
    }
    let tl = timeline(0.05);
    c.bench_function("bell frame, hover, lookahead 3", |b| {
        let p = BellParams::default();
        let mut f: Lookahead<8> = Lookahead::new(&cam, &p, 3).unwrap();
        let mut k = 0i64;
        b.iter(|| {
            if k % 100 == 0 {
                f = Lookahead::new(&cam, &p, 3).unwrap();
            }
            let t = Instant::from_nanos(100_000_000 + (k % 100) * 33_333_333);
            k += 1;
            std::hint::black_box(f.push(&cam, t, tl.as_ref()).ok())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
