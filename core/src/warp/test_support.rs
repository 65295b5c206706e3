//! Fixtures shared by the warp tests: the vendor formats (dw100, ldc) and the knot
//! paths (fast, sparse).

use crate::camera::{Camera, CameraConfig};
use crate::math::{Quat, Vec3, Q30};
use crate::time::Instant;
use crate::timeline::{TimeMap, Timeline};
use crate::warp::{mesh, FrameWarp, MeshFit, MeshGrid, MeshStats, Vertex, VertexStatus};

/// A centred pinhole camera of `w` × `h` px with f = max(w, h, 500) px.
pub fn cam(w: u32, h: u32) -> Camera {
    let f = w.max(h).max(500) as f64;
    Camera::new(&CameraConfig::pinhole(
        w,
        h,
        f,
        f,
        (w as f64 - 1.0) / 2.0,
        (h as f64 - 1.0) / 2.0,
    ))
    .unwrap()
}

/// A valid vertex at (x, y) px, in the mesh's Q16 coordinates.
pub fn v(x: f64, y: f64) -> Vertex {
    Vertex {
        x: (x * 65536.0) as i32,
        y: (y * 65536.0) as i32,
        status: VertexStatus::Valid,
    }
}

/// A 2 kHz timeline of a 10 rad/s rotation about (1, −0.7, 0.4), 0.09 s – 0.14 s.
pub fn spinning() -> Timeline<128> {
    let mut tl = Timeline::new(TimeMap::default());
    let n = (1.0f64 + 0.49 + 0.16).sqrt();
    for k in 0..100 {
        let t = 0.09 + k as f64 * 0.0005;
        let h = 10.0 * t / 2.0 / n;
        let q = Quat::exp(Vec3::<Q30>::from_f64([h, -0.7 * h, 0.4 * h]));
        tl.push(Instant::from_secs_f64(t), q).unwrap();
    }
    tl
}

/// The 16-px mesh of the frame at 0.1 s on `tl`, the virtual camera where the real one
/// looked at 0.11 s.
pub fn build_fit(cam: &Camera, tl: &Timeline<128>, fit: MeshFit) -> (Vec<Vertex>, MeshStats) {
    let t = Instant::from_secs_f64(0.1);
    let qv = tl.orientation_at(Instant::from_secs_f64(0.11)).unwrap();
    let warp = FrameWarp::new(cam, t, qv, tl);
    let grid = MeshGrid::covering(cam, 16).unwrap();
    let mut v = vec![Vertex::default(); grid.len()];
    let mut s = vec![[0i32; 2]; 2 * grid.cols as usize];
    let stats = mesh::build_mesh_fit(&warp, grid, fit, &mut v, &mut s).unwrap();
    (v, stats)
}
