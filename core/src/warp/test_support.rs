//! Fixtures shared by the vendor-format tests (dw100, ldc).

use crate::camera::{Camera, CameraConfig};
use crate::warp::{Vertex, VertexStatus};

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
