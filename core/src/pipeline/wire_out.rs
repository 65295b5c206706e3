//! A frame's warp table streamed out in the core's wire format (GWMT,
//! `docs/formats/gwmt.md`, [`crate::warp::wire`]) without a whole-mesh buffer.
//!
//! The mesh vertices are computed row by row from the frame's [`StripTable`] — the table
//! the [`Stabilizer`](super::Stabilizer) hands out, fresh or fallback — and written to a
//! byte sink (an SPI or UART transmit, or a `Vec` on the host) as they are made:
//!
//! ```text
//! header (40 B) │ row 0: cols × (x i32, y i32) │ … │ row rows−1 │ valid bitmap │ CRC-32
//! ```
//!
//! Vertex (i, j) sits at output pixel (i·cell, j·cell) ([`MeshGrid::position`]); its
//! source is H_s · (x, y, 1) with H_s the homography of the strip holding output row
//! y ([`StripTable::map`]), in [`Px`](crate::camera::Px) raw (coord_frac = 16). The
//! strips carry no lens model, so neither does this mesh (an undistorted camera, or an
//! ISP that corrects the lens itself). A vertex is valid when its source lies on the
//! sensor ([`Camera::contains`]).
//!
//! The valid bitmap follows *all* vertices in GWMT, so it is produced by a second pass
//! over the grid (the mapping is deterministic and cheap: one homography per vertex)
//! rather than kept: the memory is one row's worth of bytes on the stack, whatever the
//! grid. The CRC-32 runs over every byte as it leaves ([`Crc32::update`]).

use crate::camera::{Camera, ReadoutDirection, PX_FRAC};
use crate::warp::crc32::Crc32;
use crate::warp::wire::{MAGIC, VERSION};
use crate::warp::{MeshGrid, StripTable, WarpError};

/// Why a table could not be streamed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StreamError<E> {
    /// The grid is not a GWMT grid (below 2 × 2, cell 0, beyond u16).
    Grid(WarpError),
    /// The sink failed (the bytes before it were sent).
    Sink(E),
}

/// Vertices written per sink call: one chunk of `CHUNK` × 8 bytes on the stack.
const CHUNK: usize = 8;

/// Streams the GWMT table of frame `frame` (first row read at `t_frame`, ns on the camera
/// clock) to `sink`, a mesh of `cell`-px cells covering `camera`'s image, computed from
/// `table`. Returns the CRC-32 that ends the table.
///
/// The bytes are exactly what [`wire::Repr::emit`](crate::warp::wire::Repr::emit) would
/// write into a whole buffer for the same vertices (a test parses them back).
pub fn stream_gwmt<const S: usize, E>(
    camera: &Camera,
    table: &StripTable<S>,
    frame: u32,
    t_frame: crate::time::Instant,
    cell: u16,
    mut sink: impl FnMut(&[u8]) -> Result<(), E>,
) -> Result<u32, StreamError<E>> {
    let grid = MeshGrid::covering(camera, cell).map_err(StreamError::Grid)?;
    if grid.cols < 2 || grid.rows < 2 {
        return Err(StreamError::Grid(WarpError::BadGrid));
    }
    let mut crc = Crc32::new();
    let mut put = |bytes: &[u8]| {
        crc.update(bytes);
        sink(bytes).map_err(StreamError::Sink)
    };

    let (t_first, t_last) = camera.readout_span(t_frame);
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

    // Pass 1: the vertices, row-major, CHUNK at a time.
    let mut buf = [0u8; CHUNK * 8];
    let mut n = 0;
    for_each_vertex(camera, table, grid, |src, _| {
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

    // Pass 2: the valid bits, bit (i mod 8) of byte ⌊i/8⌋; the bits past the last vertex
    // stay 0.
    let mut byte = 0u8;
    let mut bit = 0;
    for_each_vertex(camera, table, grid, |_, valid| {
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

    let c = crc.finish();
    sink(&c.to_le_bytes()).map_err(StreamError::Sink)?;
    Ok(c)
}

/// Calls `f(source, valid)` for every vertex of `grid`, row-major, stopping at its first
/// error. A point mapped behind the camera (no source) is written as (0, 0), invalid.
fn for_each_vertex<const S: usize, E>(
    camera: &Camera,
    table: &StripTable<S>,
    grid: MeshGrid,
    mut f: impl FnMut([i32; 2], bool) -> Result<(), E>,
) -> Result<(), E> {
    for j in 0..grid.rows {
        for i in 0..grid.cols {
            let (x, y) = grid.position(i, j);
            // Positions are ≤ 65535 · 65535 px only for absurd grids; Px holds ±32768 px,
            // so saturate instead of wrapping (such a vertex is far off the sensor).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;
    use crate::math::Quat;
    use crate::time::Instant;
    use crate::timeline::TimelineError;
    use crate::warp::wire::{table_len, Packet, Repr};
    use crate::warp::{FnSource, FrameWarp};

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
        let crc = stream_gwmt(&cam, &tab, 42, t0, 64, |b: &[u8]| {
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
        let mut sent = 0usize;
        let r = stream_gwmt(&cam, &tab, 0, Instant::ZERO, 64, |b: &[u8]| {
            sent += b.len();
            if sent > 100 {
                Err("tx timeout")
            } else {
                Ok(())
            }
        });
        assert_eq!(r, Err(StreamError::Sink("tx timeout")));
        assert!(sent < 200, "{sent}");
        let r = stream_gwmt(&cam, &tab, 0, Instant::ZERO, 0, |_: &[u8]| Ok::<(), ()>(()));
        assert_eq!(r, Err(StreamError::Grid(WarpError::BadGrid)));
    }
}
