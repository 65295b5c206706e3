//! The TI VPAC LDC (lens distortion correction) mesh table (TDA4x / AM6x technical
//! reference manuals, e.g. SPRUJB3 "LDC mesh table" and SPRUJ28E's LDC chapter).
//!
//! - Backward offsets: for output pixel (x_o, y_o) the engine reads the input at
//!   (x_o + Δx, y_o + Δy). Each offset is S16Q3 (signed 16-bit, 3 fraction bits: 1/8 px,
//!   ±4096 px), and one 32-bit entry holds Δx and Δy interleaved — Δx in the first
//!   (lower-address) 16 bits, Δy in the next, both little-endian.
//! - The table is subsampled by 2^m in both directions (m = 0 … 7, register
//!   `LDC_MESHTABLE_CFG.M`; m = 3 gives 8 × 8 blocks) and the engine interpolates
//!   bilinearly: (⌈W/2^m⌉ + 1) × (⌈H/2^m⌉ + 1) entries in raster order.
//! - Rows are padded to a multiple of 16 bytes (`LDC_MESH_OFST`, the line offset, is the
//!   row pitch), and the table's base address must be 16-byte aligned (the caller's
//!   buffer placement).
//!
//! Clamp policy: as for the DW100, the source coordinate is clamped to the frame
//! [0, W − 1] × [0, H − 1] before the offset is taken (the engine would clip to the frame
//! too); offsets are rounded to the nearest 1/8 px and saturated to the i16 range.

use crate::camera::{Camera, PX_FRAC};

use super::dw100::FormatError;
use super::mesh::{MeshGrid, Vertex};

/// Bytes per entry.
pub const ENTRY_LEN: usize = 4;
/// The largest subsampling exponent.
pub const MAX_M: u8 = 7;

/// The table's geometry for a camera and subsampling exponent m.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Layout {
    /// The vertex grid (cell 2^m).
    pub grid: MeshGrid,
    /// Bytes per table row: cols · 4 rounded up to 16.
    pub pitch: usize,
    /// Bytes of the whole table: pitch · rows.
    pub len: usize,
}

/// The layout for `camera` at subsampling 2^m.
pub fn layout(camera: &Camera, m: u8) -> Result<Layout, FormatError> {
    if m > MAX_M {
        return Err(FormatError::BadParameter);
    }
    let cell = 1u32 << m;
    let cols = camera.width().div_ceil(cell) + 1;
    let rows = camera.height().div_ceil(cell) + 1;
    let pitch = (cols as usize * ENTRY_LEN).div_ceil(16) * 16;
    Ok(Layout {
        grid: MeshGrid {
            cols: cols as u16,
            rows: rows as u16,
            cell: cell as u16,
        },
        pitch,
        len: pitch * rows as usize,
    })
}

/// One vertex as (Δx, Δy) in S16Q3, relative to its output pixel (`x_out`, `y_out` px).
pub fn offsets(camera: &Camera, v: &Vertex, x_out: u32, y_out: u32) -> [i16; 2] {
    let d = |c: i32, n: u32, o: u32| {
        let max = ((n as i64 - 1) << PX_FRAC).max(0);
        let c = (c as i64).clamp(0, max) - ((o as i64) << PX_FRAC);
        // Q16 → Q3: round to nearest 1/8 px (ties toward +∞), saturate.
        ((c + (1 << 12)) >> 13).clamp(i16::MIN as i64, i16::MAX as i64) as i16
    };
    [
        d(v.x, camera.width(), x_out),
        d(v.y, camera.height(), y_out),
    ]
}

/// Writes the LDC mesh table of a mesh built on `layout(camera, m).grid` into `out` (at
/// least `len` bytes; padding bytes are zeroed); returns the bytes written.
pub fn encode(
    camera: &Camera,
    m: u8,
    mesh: MeshGrid,
    vertices: &[Vertex],
    out: &mut [u8],
) -> Result<usize, FormatError> {
    let l = layout(camera, m)?;
    if mesh != l.grid {
        return Err(FormatError::WrongGrid);
    }
    if vertices.len() < mesh.len() || out.len() < l.len {
        return Err(FormatError::BufferSize);
    }
    let cols = mesh.cols as usize;
    for (j, row) in out
        .chunks_exact_mut(l.pitch)
        .take(mesh.rows as usize)
        .enumerate()
    {
        row.fill(0);
        for (i, dst) in row.chunks_exact_mut(ENTRY_LEN).take(cols).enumerate() {
            let (xo, yo) = mesh.position(i as u16, j as u16);
            let [dx, dy] = offsets(camera, &vertices[j * cols + i], xo, yo);
            dst[..2].copy_from_slice(&dx.to_le_bytes());
            dst[2..].copy_from_slice(&dy.to_le_bytes());
        }
    }
    Ok(l.len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::test_support::{cam, v};

    #[test]
    fn layout_pads_rows_to_16_bytes() {
        // 1920 × 1080 at m = 3: 241 × 136 entries; 964 bytes per row → pitch 976.
        let l = layout(&cam(1920, 1080), 3).unwrap();
        assert_eq!((l.grid.cols, l.grid.rows, l.grid.cell), (241, 136, 8));
        assert_eq!(l.pitch, 976);
        assert_eq!(l.len, 976 * 136);
        // m = 4 on 640 × 480: 41 entries = 164 bytes → 176.
        let l = layout(&cam(640, 480), 4).unwrap();
        assert_eq!((l.grid.cols, l.pitch), (41, 176));
        assert_eq!(layout(&cam(640, 480), 8), Err(FormatError::BadParameter));
    }

    #[test]
    fn offsets_are_s16q3_relative_to_the_output_pixel() {
        let c = cam(640, 480);
        // Output (8, 16) ← source (10.125, 13.5): Δ = (2.125, −2.5) px = (17, −20) in Q3.
        assert_eq!(offsets(&c, &v(10.125, 13.5), 8, 16), [17, -20]);
        // Rounding to 1/8: 0.06 px → 0.48 → 0; 0.07 → 0.56 → 1.
        assert_eq!(offsets(&c, &v(0.06, 0.07), 0, 0), [0, 1]);
        // Clamped to the frame first: (−5, 600) → (0, 479) relative to (0, 0).
        assert_eq!(offsets(&c, &v(-5.0, 600.0), 0, 0), [0, 479 * 8]);
    }

    #[test]
    fn encode_writes_dx_then_dy_little_endian_with_padding() {
        let c = cam(16, 8); // m = 3: 3 × 2 entries, 12 bytes a row → pitch 16
        let l = layout(&c, 3).unwrap();
        assert_eq!((l.grid.cols, l.grid.rows, l.pitch, l.len), (3, 2, 16, 32));
        let mut verts = [Vertex::default(); 6];
        for (k, vx) in verts.iter_mut().enumerate() {
            let (xo, yo) = l.grid.position((k % 3) as u16, (k / 3) as u16);
            *vx = v(xo.min(15) as f64, yo.min(7) as f64);
        }
        verts[1] = v(9.0, 0.25); // output (8, 0): Δ = (1, 0.25) px = (8, 2) = 08 00 02 00
        let mut out = [0xEEu8; 32];
        assert_eq!(encode(&c, 3, l.grid, &verts, &mut out), Ok(32));
        assert_eq!(out[4..8], [0x08, 0x00, 0x02, 0x00]);
        // Vertex (2, 0) sits at output x = 16 but its source is clamped to x = 15: Δx = −1 px.
        assert_eq!(out[8..12], [0xF8, 0xFF, 0x00, 0x00]);
        assert_eq!(out[12..16], [0; 4]); // padding

        // Row 1: output y = 8, source clamped to 7: Δy = −8 (0xFFF8).
        assert_eq!(out[16..20], [0x00, 0x00, 0xF8, 0xFF]);
    }
}
