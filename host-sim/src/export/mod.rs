//! Warp tables out of the fixed-point core, in the formats users and hardware consume:
//! `csv` (every vertex of every frame), `bin` (gyrowarp's GWMT container), `dw100` (NXP
//! i.MX8MP), `ldc` (TI VPAC) and `stmap` (16-bit PNG for Nuke, Resolve, Fusion).
//!
//! [`run_core_warp`] streams a dataset through the core exactly as the firmware would:
//! IMU samples go through the filter into a fixed-capacity timeline, and each frame's
//! mesh is built as soon as the IMU has passed the last instant the frame needs.

pub mod agreement;
pub mod firmware_model;
pub mod formats;
pub mod stmap;
pub mod virtual_camera;

use gyrowarp_core::camera::{Camera, CameraConfig, ReadoutDirection};
use gyrowarp_core::math::Quat;
use gyrowarp_core::time::Instant;
use gyrowarp_core::warp::{mesh, FrameWarp, MeshFit, MeshGrid, MeshStats, Vertex};

use crate::cli::common::Fusion;
use crate::dataset::{CameraModel, Dataset, FrameRecord};

/// Timeline capacity of the streaming warp: 4096 entries hold 0.5 s at 8 kHz, far more
/// than a frame's readout.
pub const WARP_TIMELINE: usize = 4096;

/// The median interval between frames, s (None with fewer than two frames).
pub fn frame_period(frames: &[FrameRecord]) -> Option<f64> {
    let mut d: Vec<f64> = frames.windows(2).map(|w| w[1].t - w[0].t).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// The core's camera for a camera model, its readout direction and the dataset's frames.
pub fn core_camera(
    m: &CameraModel,
    direction: ReadoutDirection,
    frames: &[FrameRecord],
) -> anyhow::Result<Camera> {
    checked_camera(m, &core_camera_config(m, direction, frame_period(frames)))
}

/// The core's camera configuration for a camera model: its intrinsics, readout and
/// lens, the readout direction and the frame period when known (unchecked:
/// [`checked_camera`]).
pub fn core_camera_config(
    m: &CameraModel,
    direction: ReadoutDirection,
    frame_period: Option<f64>,
) -> CameraConfig {
    CameraConfig {
        width: m.width,
        height: m.height,
        fx: m.fx,
        fy: m.fy,
        cx: m.cx,
        cy: m.cy,
        readout_time: m.readout_time,
        direction,
        distortion: m.distortion.unwrap_or([0.0; 2]),
        frame_period,
    }
}

/// The core's camera of `cfg` (built from `m`), or an error that names the model's values.
pub fn checked_camera(m: &CameraModel, cfg: &CameraConfig) -> anyhow::Result<Camera> {
    Camera::new(cfg).map_err(|e| {
        anyhow::anyhow!(
            "camera.toml: {e} (width {}, height {}, fx {}, fy {}, readout_time {} s, frame period {:?} s, distortion {:?})",
            m.width,
            m.height,
            m.fx,
            m.fy,
            m.readout_time,
            cfg.frame_period,
            cfg.distortion
        )
    })
}

pub use virtual_camera::{
    baseline_orientations, stream_core, Smoother, StreamedFrame, MAX_LOOKAHEAD,
};

/// One frame's table from the core.
#[derive(Debug, Clone)]
pub struct CoreFrame {
    /// The frame.
    pub frame: FrameRecord,
    /// The virtual orientation used.
    pub virtual_orientation: Quat,
    /// The mesh grid.
    pub grid: MeshGrid,
    /// The vertices, row-major.
    pub vertices: Vec<Vertex>,
    /// What the build did.
    pub stats: MeshStats,
}

/// Settings of a core warp run.
#[derive(Debug, Clone, Copy)]
pub struct WarpSettings {
    /// Filter.
    pub fusion: Fusion,
    /// Rest detection and online bias.
    pub rest_bias: bool,
    /// Virtual camera.
    pub smoother: Smoother,
    /// Crop margin per side (the smoothers other than `lock` keep it inside the frame).
    pub crop: f64,
    /// Vertex pitch, px.
    pub cell: u16,
    /// Vertex fit.
    pub fit: MeshFit,
    /// Readout direction.
    pub direction: ReadoutDirection,
}

impl WarpSettings {
    /// The settings `stabilize` starts from: `fusion` with rest detection, `smoother` with
    /// a 10 % crop per side, a balanced 16-px mesh, top-to-bottom readout.
    pub fn stabilize(fusion: Fusion, smoother: Smoother) -> WarpSettings {
        WarpSettings {
            fusion,
            rest_bias: true,
            smoother,
            crop: 0.1,
            cell: 16,
            fit: MeshFit::Balanced,
            direction: ReadoutDirection::TopToBottom,
        }
    }
}

/// Streams the dataset through the core and calls `each` with every frame's mesh for
/// which `want(index in frames.csv)` is true. Frames outside the IMU log are an error
/// naming the frame.
pub fn run_core_warp(
    ds: &Dataset,
    s: &WarpSettings,
    want: &dyn Fn(usize) -> bool,
    each: &mut dyn FnMut(CoreFrame) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let cam = core_camera(&ds.camera, s.direction, &ds.frames)?;
    let grid = MeshGrid::covering(&cam, s.cell).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut scratch = vec![[0i32; 2]; 2 * grid.cols as usize];
    stream_core(ds, s, &mut |f, tl| {
        if !want(f.index) {
            return Ok(());
        }
        let t_frame = Instant::from_secs_f64(f.frame.t);
        let warp = FrameWarp::new(&cam, t_frame, f.virtual_orientation, tl);
        let mut vertices = vec![Vertex::default(); grid.len()];
        let stats = mesh::build_mesh_fit(&warp, grid, s.fit, &mut vertices, &mut scratch)
            .map_err(|e| anyhow::anyhow!("frame {} at t = {} s: {e}", f.frame.frame, f.frame.t))?;
        each(CoreFrame {
            frame: f.frame,
            virtual_orientation: f.virtual_orientation,
            grid,
            vertices,
            stats,
        })
    })
}
