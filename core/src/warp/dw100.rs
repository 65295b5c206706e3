//! The NXP i.MX8MP DW100 dewarper's vertex map (Linux `Documentation/userspace-api/media/
//! drivers/dw100.rst`, control `V4L2_CID_DW100_DEWARPING_16x16_VERTEX_MAP`).
//!
//! - One u32 per vertex of a 16 × 16-pixel block grid, (⌈W/16⌉ + 1) × (⌈H/16⌉ + 1)
//!   vertices in raster order; vertex (i, j) is output pixel (16 i, 16 j).
//! - Each u32 holds the absolute source coordinate of the vertex in UQ12.4: X in bits
//!   15:0, Y in bits 31:16. Written little-endian (the i.MX8MP's byte order).
//! - UQ12.4 is unsigned, 0 … 4095.9375 px: frames up to 4096 px wide (the driver's
//!   maximum is 4096 × 3072).
//!
//! Clamp policy: the source coordinate is rounded to the nearest 1/16 px and clamped to
//! the frame, [0, W − 1] × [0, H − 1]. A vertex whose source lies outside the frame
//! therefore shows the nearest edge pixel (the format has no valid bit); the GWMT table
//! of the same frame says which vertices were clamped.

use crate::camera::{Camera, PX_FRAC};

use super::mesh::{MeshGrid, Vertex};

/// The DW100 block size, px.
pub const BLOCK: u16 = 16;
/// Bytes per vertex.
pub const ENTRY_LEN: usize = 4;
/// The largest frame side the DW100 takes, px.
pub const MAX_WIDTH: u32 = 4096;
/// The largest frame height the DW100 takes, px.
pub const MAX_HEIGHT: u32 = 3072;

/// Why a table cannot be written in a vendor format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FormatError {
    /// The mesh's grid is not the one the format requires for this frame.
    WrongGrid,
    /// The frame exceeds what the format can address.
    FrameTooLarge,
    /// The output buffer is shorter than the table, or fewer vertices than the grid has
    /// were given.
    BufferSize,
    /// The format's parameter is out of range (LDC: m > 7).
    BadParameter,
}

impl core::fmt::Display for FormatError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::WrongGrid => "the mesh grid is not the one the format requires for this frame",
            Self::FrameTooLarge => "the frame is larger than the format can address",
            Self::BufferSize => "the buffer or the vertex list is too short",
            Self::BadParameter => "a format parameter is out of range",
        })
    }
}

impl core::error::Error for FormatError {}

/// The grid the DW100 needs for `camera`.
pub fn grid(camera: &Camera) -> MeshGrid {
    let cols = camera.width().div_ceil(BLOCK as u32) + 1;
    let rows = camera.height().div_ceil(BLOCK as u32) + 1;
    // width, height ≤ 8192: cols, rows ≤ 513.
    MeshGrid {
        cols: cols as u16,
        rows: rows as u16,
        cell: BLOCK,
    }
}

/// The map's length in bytes for `camera`.
pub fn map_len(camera: &Camera) -> usize {
    grid(camera).len() * ENTRY_LEN
}

/// One vertex as the DW100 u32: (Y << 16) | X, both UQ12.4, clamped to the frame.
pub fn entry(camera: &Camera, v: &Vertex) -> u32 {
    let q = |c: i32, n: u32| {
        let max = ((n as i64 - 1) << PX_FRAC).max(0);
        let c = (c as i64).clamp(0, max);
        // Px (Q16) → UQ12.4: round to nearest 1/16 px; ≤ 4095·16 + 15 < 2^16.
        ((c + (1 << 11)) >> 12).min(u16::MAX as i64) as u32
    };
    (q(v.y, camera.height()) << 16) | q(v.x, camera.width())
}

/// Writes the DW100 map of a mesh built on [`grid`] into `out` (at least [`map_len`]
/// bytes); returns the bytes written.
pub fn encode(
    camera: &Camera,
    mesh: MeshGrid,
    vertices: &[Vertex],
    out: &mut [u8],
) -> Result<usize, FormatError> {
    if camera.width() > MAX_WIDTH || camera.height() > MAX_HEIGHT {
        return Err(FormatError::FrameTooLarge);
    }
    if mesh != grid(camera) {
        return Err(FormatError::WrongGrid);
    }
    let n = mesh.len();
    let len = n * ENTRY_LEN;
    if vertices.len() < n || out.len() < len {
        return Err(FormatError::BufferSize);
    }
    for (v, dst) in vertices.iter().zip(out.chunks_exact_mut(ENTRY_LEN)) {
        dst.copy_from_slice(&entry(camera, v).to_le_bytes());
    }
    Ok(len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::test_support::{cam, v};

    #[test]
    fn entry_layout_matches_the_kernel_doc() {
        let c = cam(640, 480);
        // X = 100.5 px = 0x0648 (UQ12.4: 100·16 + 8), Y = 37.25 px = 0x0254 (37·16 + 4):
        // (Y << 16) | X = 0x0254_0648, little-endian bytes 48 06 54 02.
        assert_eq!(entry(&c, &v(100.5, 37.25)), 0x0254_0648);
        // Rounding to the nearest 1/16 px: 1.03 px → 16.48/16 → 0x0010; 1.04 → 0x0011.
        assert_eq!(entry(&c, &v(1.03, 0.0)) & 0xFFFF, 0x0010);
        assert_eq!(entry(&c, &v(1.04, 0.0)) & 0xFFFF, 0x0011);
        // Clamp to the frame: (−3, 500) → (0, 479·16 = 0x1DF0).
        assert_eq!(entry(&c, &v(-3.0, 500.0)), 0x1DF0_0000);
        // The largest UQ12.4 coordinate of a 4096-wide frame: 4095 px = 0xFFF0.
        let big = cam(4096, 3072);
        assert_eq!(entry(&big, &v(5000.0, 3071.0)), (3071 * 16) << 16 | 0xFFF0);
    }

    #[test]
    fn encode_writes_raster_order_little_endian() {
        let c = cam(20, 17); // ⌈20/16⌉+1 = 3 columns, ⌈17/16⌉+1 = 3 rows
        let g = grid(&c);
        assert_eq!((g.cols, g.rows, g.cell), (3, 3, 16));
        assert_eq!(map_len(&c), 36);
        let mut verts = [Vertex::default(); 9];
        verts[1] = v(16.0, 0.5); // X = 0x0100, Y = 0x0008
        let mut out = [0u8; 36];
        assert_eq!(encode(&c, g, &verts, &mut out), Ok(36));
        assert_eq!(out[..8], [0, 0, 0, 0, 0x00, 0x01, 0x08, 0x00]);
        assert_eq!(
            encode(&c, g, &verts, &mut out[..35]),
            Err(FormatError::BufferSize)
        );
        let wrong = MeshGrid { cell: 8, ..g };
        assert_eq!(
            encode(&c, wrong, &verts, &mut out),
            Err(FormatError::WrongGrid)
        );
        let huge = cam(4097, 16);
        assert_eq!(
            encode(&huge, grid(&huge), &verts, &mut out),
            Err(FormatError::FrameTooLarge)
        );
    }
}
