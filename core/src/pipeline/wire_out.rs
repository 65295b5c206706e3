//! A frame's warp table streamed out in the core's wire format (GWMT,
//! `docs/formats/gwmt.md`, [`crate::warp::wire`]) without a whole-mesh buffer.
//!
//! The mesh vertices are computed row by row as they are written to a byte sink (an SPI
//! or UART transmit, or a `Vec` on the host), from a [`MeshSource`]:
//!
//! ```text
//! header (40 B) │ row 0: cols × (x i32, y i32) │ … │ row rows−1 │ valid bitmap │ CRC-32
//! ```
//!
//! Vertex (i, j) sits at output pixel (i·cell, j·cell) ([`MeshGrid::position`]), its
//! source in [`Px`](crate::camera::Px) raw (coord_frac = 16):
//!
//! - [`MeshSource::Exact`], what a fresh frame of the [`Stabilizer`](super::Stabilizer)
//!   sends: each vertex the exact source of its own output pixel, the row-time solve of
//!   the rolling shutter per vertex ([`MeshFit::Exact`](crate::warp::MeshFit::Exact)'s
//!   vertices, bit for bit, lens included), valid when it converged, is in the lens
//!   range and lies on the sensor;
//! - [`MeshSource::Strips`], what a fallback frame sends (the last good table, the
//!   identity): H_s · (x, y, 1) with H_s the homography of the strip holding output row
//!   y ([`StripTable::map`]), valid when it lies on the sensor. A strip gives all its
//!   pixels the instant of the row it was solved at, while the pixels of an output row
//!   come from source rows read at other instants wherever the view turns, tilts or rolls
//!   against the sensor (docs/warp-accuracy.md § Strips): on the board's 640 × 480 camera
//!   with 16 strips that is up to 0.24 px at 0.3 rad/s, 0.81 px at 1 rad/s, 2.5 px at
//!   3 rad/s and 9.8 px at 10 rad/s from the exact vertices
//!   (`exact_vertices_are_what_strips_only_approach`).
//!   The strips also carry no lens model.
//!
//! The valid bitmap follows *all* vertices in GWMT. Grids of up to [`KEPT_BITS`] vertices
//! keep their valid bits on the stack while the vertices go out; a larger grid is walked
//! a second time for them (the vertices are deterministic), so the memory stays bounded
//! whatever the grid. The CRC-32 runs over every byte as it leaves ([`Crc32::update`]).

use crate::camera::{Camera, ReadoutDirection, PX_FRAC};
use crate::time::Instant;
use crate::warp::crc32::Crc32;
use crate::warp::wire::{MAGIC, VERSION};
use crate::warp::{
    exact_vertices, FrameWarp, MeshGrid, OrientationSource, StripTable, VertexStatus, WarpError,
};

/// Why a table could not be streamed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StreamError<E> {
    /// The grid is not a GWMT grid (below 2 × 2, cell 0, beyond u16).
    Grid(WarpError),
    /// The sink failed (the bytes before it were sent).
    Sink(E),
    /// An exact vertex could not be solved: its orientation lookup failed (the bytes
    /// before it were sent). A [`Stabilizer`](super::Stabilizer)'s fresh frame cannot
    /// meet it while its timeline is not pushed to: a frame is fresh only if the timeline
    /// held both ends of its lookup span
    /// ([`Camera::lookup_span`](crate::camera::Camera::lookup_span)) when it was built.
    Warp(WarpError),
}

impl<E> From<WarpError> for StreamError<E> {
    fn from(e: WarpError) -> Self {
        Self::Warp(e)
    }
}

/// Where a streamed table's vertices come from (module docs), with the physical
/// orientations from `O` (a [`Timeline`](crate::timeline::Timeline) on the board) and `S`
/// strips.
#[derive(Debug)]
pub enum MeshSource<'a, O: ?Sized, const S: usize> {
    /// Each vertex the exact source of its output pixel, solved per vertex.
    Exact(FrameWarp<'a, O>),
    /// Each vertex through the homography of its output row's strip.
    Strips {
        /// The camera the strips were built for.
        camera: &'a Camera,
        /// The frame's first-row instant.
        t_frame: Instant,
        /// The strips.
        table: &'a StripTable<S>,
    },
}

impl<O: ?Sized, const S: usize> Clone for MeshSource<'_, O, S> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<O: ?Sized, const S: usize> Copy for MeshSource<'_, O, S> {}

impl<'a, O: ?Sized, const S: usize> MeshSource<'a, O, S> {
    /// The camera whose image the mesh covers.
    pub fn camera(&self) -> &'a Camera {
        match self {
            Self::Exact(w) => w.camera,
            Self::Strips { camera, .. } => camera,
        }
    }

    /// The frame's first-row instant.
    pub fn t_frame(&self) -> Instant {
        match self {
            Self::Exact(w) => w.t_frame,
            Self::Strips { t_frame, .. } => *t_frame,
        }
    }
}

/// Grids of up to this many vertices keep their valid bits while streaming (one bit
/// each, `KEPT_BITS / 8` bytes on the stack: a 1280 × 720 mesh of 16-px cells, 3,726
/// vertices, fits); larger grids are walked twice.
pub const KEPT_BITS: usize = 4096;

/// Vertices written per sink call: one chunk of `CHUNK` × 8 bytes on the stack.
const CHUNK: usize = 8;

/// Streams the GWMT table of frame `frame` to `sink`: a mesh of `cell`-px cells covering
/// the camera's image, its vertices from `mesh`. Returns the CRC-32 that ends the table.
///
/// The bytes are exactly what [`wire::Repr::emit`](crate::warp::wire::Repr::emit) would
/// write into a whole buffer for the same vertices (a test parses them back).
pub fn stream_gwmt<O: OrientationSource + ?Sized, const S: usize, E>(
    mesh: MeshSource<'_, O, S>,
    frame: u32,
    cell: u16,
    mut sink: impl FnMut(&[u8]) -> Result<(), E>,
) -> Result<u32, StreamError<E>> {
    let camera = mesh.camera();
    let grid = MeshGrid::covering(camera, cell).map_err(StreamError::Grid)?;
    if grid.cols < 2 || grid.rows < 2 {
        return Err(StreamError::Grid(WarpError::BadGrid));
    }
    let mut crc = Crc32::new();
    let mut put = |bytes: &[u8]| {
        crc.update(bytes);
        sink(bytes).map_err(StreamError::Sink)
    };

    let (t_first, t_last) = camera.readout_span(mesh.t_frame());
    let flags: u16 = match camera.direction() {
        ReadoutDirection::TopToBottom => 0,
        ReadoutDirection::BottomToTop => crate::warp::wire::FLAG_BOTTOM_TO_TOP,
    };
    // Header, offsets as in docs/formats/gwmt.md: magic 0..4, version 4, coord_frac 5,
    // flags 6..8, frame 8..12, t_first 12..20, t_last 20..28, width 28..30, height
    // 30..32, cols 32..34, rows 34..36, cell 36..38, reserved 38..40.
    let mut h = [0u8; crate::warp::wire::HEADER_LEN];
    let fields: [(usize, &[u8]); 12] = [
        (0, &MAGIC),
        (4, &[VERSION]),
        (5, &[PX_FRAC as u8]),
        (6, &flags.to_le_bytes()),
        (8, &frame.to_le_bytes()),
        (12, &t_first.nanos().to_le_bytes()),
        (20, &t_last.nanos().to_le_bytes()),
        (
            28,
            &(camera.width().min(u16::MAX as u32) as u16).to_le_bytes(),
        ),
        (
            30,
            &(camera.height().min(u16::MAX as u32) as u16).to_le_bytes(),
        ),
        (32, &grid.cols.to_le_bytes()),
        (34, &grid.rows.to_le_bytes()),
        (36, &grid.cell.to_le_bytes()),
    ];
    for (at, v) in fields {
        if let Some(dst) = h.get_mut(at..at + v.len()) {
            dst.copy_from_slice(v);
        }
    }
    put(&h)?;

    // Pass 1: the vertices, row-major, CHUNK at a time; their valid bits kept when the
    // grid fits KEPT_BITS (bit (k mod 8) of byte ⌊k/8⌋ for vertex k).
    let count = grid.len();
    let keep = count <= KEPT_BITS;
    let mut bits = [0u8; KEPT_BITS / 8];
    let mut buf = [0u8; CHUNK * 8];
    let (mut n, mut k) = (0, 0);
    for_each_vertex(mesh, grid, |src, valid| {
        if keep {
            if let Some(b) = bits.get_mut(k / 8) {
                *b |= u8::from(valid) << (k % 8);
            }
        }
        k += 1;
        let at = n * 8;
        if let Some(dst) = buf.get_mut(at..at + 8) {
            let bytes = src[0].to_le_bytes().into_iter().chain(src[1].to_le_bytes());
            for (d, b) in dst.iter_mut().zip(bytes) {
                *d = b;
            }
        }
        n += 1;
        if n == CHUNK {
            n = 0;
            return put(&buf);
        }
        Ok(())
    })?;
    if let Some(rest) = buf.get(..n * 8) {
        put(rest)?;
    }

    // Pass 2: the valid bits, kept or walked again; the bits past the last vertex stay 0.
    if keep {
        for chunk in bits
            .get(..count.div_ceil(8))
            .unwrap_or(&[])
            .chunks(CHUNK * 8)
        {
            put(chunk)?;
        }
    } else {
        let mut byte = 0u8;
        let mut bit = 0;
        for_each_vertex(mesh, grid, |_, valid| {
            byte |= u8::from(valid) << bit;
            bit += 1;
            if bit == 8 {
                let b = byte;
                byte = 0;
                bit = 0;
                return put(&[b]);
            }
            Ok(())
        })?;
        if bit > 0 {
            put(&[byte])?;
        }
    }

    let c = crc.finish();
    sink(&c.to_le_bytes()).map_err(StreamError::Sink)?;
    Ok(c)
}

/// Calls `f(source, valid)` for every vertex of `grid`, row-major, stopping at its first
/// error. A strip point mapped behind the camera (no source) is written as (0, 0),
/// invalid.
fn for_each_vertex<O: OrientationSource + ?Sized, const S: usize, E>(
    mesh: MeshSource<'_, O, S>,
    grid: MeshGrid,
    mut f: impl FnMut([i32; 2], bool) -> Result<(), StreamError<E>>,
) -> Result<(), StreamError<E>> {
    match mesh {
        MeshSource::Exact(warp) => exact_vertices(&warp, grid, |_, _, v, _| {
            f([v.x, v.y], v.status == VertexStatus::Valid)
        }),
        MeshSource::Strips { camera, table, .. } => {
            for j in 0..grid.rows {
                for i in 0..grid.cols {
                    let (x, y) = grid.position(i, j);
                    // Positions are ≤ 65535 · 65535 px only for absurd grids; Px holds
                    // ±32768 px, so saturate instead of wrapping (such a vertex is far
                    // off the sensor).
                    let px = |v: u32| (v.min(i16::MAX as u32) as i32) << PX_FRAC;
                    let (src, valid) = match table.map(px(x), px(y)) {
                        Some(s) => (s, camera.contains(s)),
                        None => ([0, 0], false),
                    };
                    f(src, valid)?;
                }
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::Quat;
    use crate::math::{Vec3, Q30};
    use crate::time::Instant;
    use crate::timeline::TimelineError;
    use crate::warp::wire::{table_len, Packet, Repr};
    use crate::warp::FnSource;
    use std::boxed::Box;
    use std::vec::Vec;

    /// A strips-only source (its orientation type is never used).
    type Strips<'a, const S: usize> = MeshSource<'a, crate::timeline::Timeline<2>, S>;

    fn camera() -> Camera {
        let mut c = CameraConfig::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5);
        c.readout_time = 0.02;
        Camera::new(&c).unwrap()
    }

    /// A camera turning at 2 rad/s about its y axis: strips differ from each other.
    fn table(cam: &Camera, t0: Instant) -> StripTable<8> {
        let turning = FnSource(|t: Instant| {
            let a = 2.0 * (t - t0).as_secs_f64() / 2.0;
            Ok::<Quat, TimelineError>(Quat::from_f64([a.cos(), 0.0, a.sin(), 0.0]).unwrap())
        });
        StripTable::build(&FrameWarp::new(cam, t0, Quat::IDENTITY, &turning)).unwrap()
    }

    #[test]
    fn streamed_table_parses_back_and_holds_the_strip_mapping() {
        let cam = camera();
        let t0 = Instant::from_micros(1_234_567);
        let tab = table(&cam, t0);
        let mut bytes: heapless::Vec<u8, 4096> = heapless::Vec::new();
        let mut calls = 0;
        let mesh = Strips::<8>::Strips {
            camera: &cam,
            t_frame: t0,
            table: &tab,
        };
        let crc = stream_gwmt(mesh, 42, 64, |b: &[u8]| {
            calls += 1;
            bytes.extend_from_slice(b)
        })
        .unwrap();
        // 640/64 + 1 = 11 columns, 480/64 → 8 + 1 = 9 rows.
        assert_eq!(Some(bytes.len()), table_len(11, 9));
        assert!(calls > 3, "{calls}: streamed in pieces, not one buffer");
        let p = Packet::new_checked(&bytes[..]).unwrap();
        let r = Repr::parse(&p).unwrap();
        assert_eq!((r.frame, r.width, r.height), (42, 640, 480));
        assert_eq!((r.grid.cols, r.grid.rows, r.grid.cell), (11, 9, 64));
        assert_eq!(r.coord_frac, 16);
        assert_eq!(r.t_first, t0);
        assert_eq!(p.checksum(), crc);
        let mut invalid = 0;
        for j in 0..9u16 {
            for i in 0..11u16 {
                let (x, y) = ((i as i32 * 64) << 16, (j as i32 * 64) << 16);
                let want = tab.map(x, y).unwrap();
                let (got, valid) = p.vertex(j as usize * 11 + i as usize).unwrap();
                assert_eq!(got, want, "vertex ({i}, {j})");
                assert_eq!(valid, cam.contains(want));
                invalid += u32::from(!valid);
            }
        }
        // The last column (x = 640) is past the sensor's right edge (639.5) and the turn
        // moves the image sideways: some vertices are off the sensor, most are on it.
        assert!((9..50).contains(&invalid), "{invalid}");
    }

    #[test]
    fn a_failing_sink_stops_the_stream_and_a_bad_grid_is_refused() {
        let cam = camera();
        let tab = table(&cam, Instant::ZERO);
        let mesh = Strips::<8>::Strips {
            camera: &cam,
            t_frame: Instant::ZERO,
            table: &tab,
        };
        let mut sent = 0usize;
        let r = stream_gwmt(mesh, 0, 64, |b: &[u8]| {
            sent += b.len();
            if sent > 100 {
                Err("tx timeout")
            } else {
                Ok(())
            }
        });
        assert_eq!(r, Err(StreamError::Sink("tx timeout")));
        assert!(sent < 200, "{sent}");
        let r = stream_gwmt(mesh, 0, 0, |_: &[u8]| Ok::<(), ()>(()));
        assert_eq!(r, Err(StreamError::Grid(WarpError::BadGrid)));
    }

    /// `rate` rad/s about an oblique axis (0.6, −0.7, 0.4), through the identity at
    /// 1.005 s: the middle of a frame read from 1 s for 10 ms.
    fn oblique(rate: f64) -> impl Fn(Instant) -> Result<Quat, TimelineError> {
        move |t: Instant| {
            let h = 0.5 * rate * (t.as_secs_f64() - 1.005);
            Ok(Quat::exp(Vec3::<Q30>::from_f64([
                0.6 * h,
                -0.7 * h,
                0.4 * h,
            ])))
        }
    }

    /// Streams `mesh` and parses it back: (vertices with their valid bits, CRC-32).
    fn streamed<O: OrientationSource + ?Sized, const S: usize>(
        mesh: MeshSource<'_, O, S>,
        cell: u16,
    ) -> (Vec<([i32; 2], bool)>, u32) {
        let mut bytes = Vec::new();
        let crc = stream_gwmt(mesh, 7, cell, |b: &[u8]| {
            bytes.extend_from_slice(b);
            Ok::<(), ()>(())
        })
        .unwrap();
        let p = Packet::new_checked(&bytes[..]).unwrap();
        let r = Repr::parse(&p).unwrap();
        assert_eq!(p.checksum(), crc);
        assert_eq!(r.t_first, mesh.t_frame());
        let v = (0..r.grid.len()).map(|k| p.vertex(k).unwrap()).collect();
        (v, crc)
    }

    #[test]
    fn the_exact_stream_is_the_exact_mesh_with_its_valid_bits() {
        // 640 × 480 with a lens at 64-px cells (99 vertices: the bits are kept) and
        // 320 × 240 at 4-px cells (81 × 61 = 4,941 > KEPT_BITS: walked twice).
        let t0 = Instant::from_secs_f64(1.0);
        let src = FnSource(oblique(3.0));
        let qv = Quat::exp(Vec3::<Q30>::from_f64([0.03, -0.03, 0.015]));
        for (w, h, cell, lens) in [(640, 480, 64u16, true), (320, 240, 4, false)] {
            let mut c = CameraConfig::pinhole(
                w,
                h,
                500.0,
                500.0,
                (w as f64 - 1.0) / 2.0,
                (h as f64 - 1.0) / 2.0,
            );
            c.readout_time = 0.01;
            if lens {
                c.distortion = [-0.1, 0.02];
            }
            let cam = Camera::new(&c).unwrap();
            let warp = FrameWarp::new(&cam, t0, qv, &src);
            let mut want: Box<crate::warp::MeshTable<81, 61>> = Box::default();
            let grid = MeshGrid::covering(&cam, cell).unwrap();
            want.build(&warp, grid, crate::warp::MeshFit::Exact)
                .unwrap();
            let mesh = MeshSource::<_, 1>::Exact(FrameWarp::new(&cam, t0, qv, &src));
            let (got, _) = streamed(mesh, cell);
            assert_eq!(got.len(), grid.len());
            assert_eq!(
                grid.len() <= KEPT_BITS,
                lens,
                "{w} × {h}: which path is tested"
            );
            let mut invalid = 0;
            for (k, (s, valid)) in got.iter().enumerate() {
                let (i, j) = (
                    (k % grid.cols as usize) as u16,
                    (k / grid.cols as usize) as u16,
                );
                let v = want.vertex(i, j).unwrap();
                assert_eq!(*s, [v.x, v.y], "{w} × {h}: vertex ({i}, {j})");
                assert_eq!(*valid, v.status == VertexStatus::Valid, "({i}, {j})");
                invalid += usize::from(!valid);
            }
            // The right column and the bottom row lie past the sensor's edge, and the
            // view is turned: some vertices are off the sensor, most are on it.
            assert!(invalid > 0 && invalid < grid.len() / 4, "{invalid}");
        }
    }

    #[test]
    fn exact_vertices_are_what_strips_only_approach() {
        // The board's camera (640 × 480, f = 500 px, 10 ms readout), 16 strips, 64-px
        // cells: how far the strips' vertices lie from the exact ones, against the rate
        // of an oblique turn (the numbers of the module docs).
        let mut c = CameraConfig::pinhole(640, 480, 500.0, 500.0, 319.5, 239.5);
        c.readout_time = 0.01;
        let cam = Camera::new(&c).unwrap();
        let t0 = Instant::from_secs_f64(1.0);
        for (rate, lo, hi) in [
            (0.3, 0.2, 0.3),
            (1.0, 0.7, 0.9),
            (3.0, 2.3, 2.8),
            (10.0, 9.0, 11.0),
        ] {
            let src = FnSource(oblique(rate));
            let warp = FrameWarp::new(&cam, t0, Quat::IDENTITY, &src);
            let tab = StripTable::<16>::build(&warp).unwrap();
            let (strips, _) = streamed(
                Strips::<16>::Strips {
                    camera: &cam,
                    t_frame: t0,
                    table: &tab,
                },
                64,
            );
            let exact = MeshSource::<_, 16>::Exact(FrameWarp::new(&cam, t0, Quat::IDENTITY, &src));
            let (exact, _) = streamed(exact, 64);
            let worst = strips
                .iter()
                .zip(&exact)
                .map(|((a, _), (b, _))| {
                    ((a[0] - b[0]) as f64).hypot((a[1] - b[1]) as f64) / (1 << PX_FRAC) as f64
                })
                .fold(0.0, f64::max);
            assert!(
                (lo..hi).contains(&worst),
                "{rate} rad/s: strips off by {worst} px"
            );
        }
    }
}
