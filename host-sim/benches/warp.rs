//! Time to build one frame's warp on the host: the 16-px mesh (exact, balanced, fast and
//! sparse)
//! and 32 strips of a 1920 × 1080 frame, 20 ms readout, 10 rad/s, from a 2 kHz timeline.
//! `cargo bench -p gyrowarp-sim --bench warp`.

use criterion::{criterion_group, criterion_main, Criterion};
use gyrowarp_core::camera::{Camera, CameraConfig};
use gyrowarp_core::math::{Quat, Vec3, Q30};
use gyrowarp_core::time::Instant;
use gyrowarp_core::timeline::{TimeMap, Timeline};
use gyrowarp_core::warp::{
    fast, mesh, sparse, FrameWarp, Knots, MeshFit, MeshGrid, StripTable, Vertex, DEFAULT_KNOTS,
};

fn setup() -> (Camera, Box<Timeline<128>>, Quat) {
    let mut cfg = CameraConfig::pinhole(1920, 1080, 1000.0, 1000.0, 959.5, 539.5);
    cfg.readout_time = 0.02;
    let cam = Camera::new(&cfg).unwrap();
    let mut tl: Box<Timeline<128>> = Box::new(Timeline::new(TimeMap::default()));
    let axis = [1.0f64, -0.7, 0.4];
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    for k in 0..100 {
        let t = 0.09 + k as f64 * 0.0005;
        let h = 10.0 * t / 2.0 / n;
        let q = Quat::exp(Vec3::<Q30>::from_f64([
            axis[0] * h,
            axis[1] * h,
            axis[2] * h,
        ]));
        tl.push(Instant::from_secs_f64(t), q).unwrap();
    }
    let qv = tl.orientation_at(Instant::from_secs_f64(0.11)).unwrap();
    (cam, tl, qv)
}

fn bench(c: &mut Criterion) {
    // criterion draws its plots through plotters, whose text needs the shipped font.
    gyrowarp_sim::metrics::plots::register_font();
    let (cam, tl, qv) = setup();
    let warp = FrameWarp::new(&cam, Instant::from_secs_f64(0.1), qv, tl.as_ref());
    let grid = MeshGrid::covering(&cam, 16).unwrap();
    let mut v = vec![Vertex::default(); grid.len()];
    let mut scratch = vec![[0i32; 2]; 2 * grid.cols as usize];
    let mut g = c.benchmark_group("warp 1920x1080");
    g.sample_size(20);
    g.bench_function("mesh 16 px exact (121x69)", |b| {
        b.iter(|| mesh::build_mesh_fit(&warp, grid, MeshFit::Exact, &mut v, &mut scratch).unwrap())
    });
    g.bench_function("mesh 16 px balanced (121x69)", |b| {
        b.iter(|| {
            mesh::build_mesh_fit(&warp, grid, MeshFit::Balanced, &mut v, &mut scratch).unwrap()
        })
    });
    let grid32 = MeshGrid::covering(&cam, 32).unwrap();
    g.bench_function("mesh 32 px balanced (61x35)", |b| {
        b.iter(|| {
            mesh::build_mesh_fit(&warp, grid32, MeshFit::Balanced, &mut v, &mut scratch).unwrap()
        })
    });
    g.bench_function("mesh 16 px fast (121x69)", |b| {
        b.iter(|| mesh::build_mesh_fit(&warp, grid, MeshFit::Fast, &mut v, &mut scratch).unwrap())
    });
    g.bench_function("mesh 16 px sparse (121x69)", |b| {
        b.iter(|| mesh::build_mesh_fit(&warp, grid, MeshFit::Sparse, &mut v, &mut scratch).unwrap())
    });
    g.bench_function("32 strips", |b| {
        b.iter(|| StripTable::<32>::build(&warp).unwrap())
    });
    g.bench_function("knots + 32 strips on the knots + mesh 16 px fast", |b| {
        b.iter(|| {
            let knots = Knots::<DEFAULT_KNOTS>::new(&warp).unwrap();
            let s = StripTable::<32>::build_on_knots(&warp, &knots).unwrap();
            fast::build_on_knots(&knots, grid, &mut v, grid.cols as usize, &mut scratch).unwrap();
            s
        })
    });
    g.bench_function("knots + 32 strips on the knots + mesh 16 px sparse", |b| {
        b.iter(|| {
            let knots = Knots::<DEFAULT_KNOTS>::new(&warp).unwrap();
            let s = StripTable::<32>::build_on_knots(&warp, &knots).unwrap();
            sparse::build_on_knots(&knots, grid, &mut v, grid.cols as usize, &mut scratch).unwrap();
            s
        })
    });
    g.bench_function("mesh 16 px balanced + 32 strips", |b| {
        b.iter(|| {
            mesh::build_mesh_fit(&warp, grid, MeshFit::Balanced, &mut v, &mut scratch).unwrap();
            StripTable::<32>::build(&warp).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
