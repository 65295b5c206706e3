//! `gyrowarp warp DIR --format csv|bin|dw100|ldc|stmap --out OUTDIR [--smoother
//! lock|bell|lowpass|gaussian] [--crop M]`: the core's warp tables for every frame of a
//! recording.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use gyrowarp_core::camera::ReadoutDirection;
use gyrowarp_core::warp::{dw100, ldc, MeshFit};

use super::common::{load_dataset, progress, write_output, Fusion};
use crate::export::{self, formats, stmap, WarpSettings};

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// warp.csv: frame,gx,gy,x_out,y_out,x_src,y_src for every vertex of every frame.
    Csv,
    /// warp.gwmt: gyrowarp's mesh tables (docs/formats/gwmt.md), one per frame, concatenated.
    Bin,
    /// dw100_NNNNNN.bin: NXP i.MX8MP DW100 vertex maps (16-px blocks, UQ12.4).
    Dw100,
    /// ldc_NNNNNN.bin: TI VPAC LDC mesh tables (S16Q3 offsets, 2^m subsampling).
    Ldc,
    /// stmap_NNNNNN.png: 16-bit STMaps (u, v normalised, v up).
    Stmap,
}

pub use super::stabilize::{SmootherArg, SmootherOpts};

/// The vertex fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FitArg {
    /// Each vertex holds its own pixel's exact source.
    Exact,
    /// Vertices balanced against the cell-centre error (half the interpolation error).
    Balanced,
    /// The on-target fast path: balanced vertices from per-frame orientation knots,
    /// forward-differenced (pinhole cameras; with a lens it builds `balanced`). The same
    /// core code as the firmware, so the tables are bit-identical to the target's.
    Fast,
    /// The on-target sparse path: every 4th vertex and cell centre of a row solved as
    /// `fast` does (exactly with a lens), cubics between where they are checked to be
    /// within 2^-12 px, balanced. The firmware frame's default.
    Sparse,
}

/// The readout direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReadoutArg {
    /// Row 0 first.
    TopToBottom,
    /// The last row first.
    BottomToTop,
}

impl From<ReadoutArg> for ReadoutDirection {
    fn from(a: ReadoutArg) -> Self {
        match a {
            ReadoutArg::TopToBottom => Self::TopToBottom,
            ReadoutArg::BottomToTop => Self::BottomToTop,
        }
    }
}

/// Arguments of `warp`.
#[derive(Debug, Args)]
pub struct WarpArgs {
    /// The dataset directory.
    pub dir: PathBuf,
    /// A model file (output of `lab fit`) to use instead of camera.toml.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Orientation filter.
    #[arg(long, value_enum, default_value_t = Fusion::Vqf)]
    pub fusion: Fusion,
    /// Virtual camera and crop.
    #[command(flatten)]
    pub smoothing: SmootherOpts,
    /// Output format.
    #[arg(long, value_enum)]
    pub format: Format,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Vertex pitch in px for csv, bin and stmap (dw100 is always 16, ldc is 2^m).
    #[arg(long, default_value_t = 16)]
    pub cell: u16,
    /// TI LDC subsampling exponent m (cells of 2^m px; 0..=7).
    #[arg(long, default_value_t = 3)]
    pub ldc_m: u8,
    /// Vertex fit.
    #[arg(long, value_enum, default_value_t = FitArg::Balanced)]
    pub fit: FitArg,
    /// Sensor readout direction.
    #[arg(long, value_enum, default_value_t = ReadoutArg::TopToBottom)]
    pub readout: ReadoutArg,
    /// Turn off rest detection and the online gyro-bias estimate.
    #[arg(long)]
    pub no_rest_bias: bool,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

fn write_bytes(path: &Path, bytes: &[u8], force: bool) -> anyhow::Result<()> {
    if path.exists() && !force {
        bail!(
            "{} exists already; pass --force to replace it",
            path.display()
        );
    }
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Runs `warp`.
pub fn run(a: &WarpArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.dir, a.model.as_deref())?;
    let direction = ReadoutDirection::from(a.readout);
    let cam = export::core_camera(&ds.camera, direction, &ds.frames)?;
    let cell = match a.format {
        Format::Dw100 => {
            if cam.width() > dw100::MAX_WIDTH || cam.height() > dw100::MAX_HEIGHT {
                bail!(
                    "the DW100 takes frames up to {}x{}; this camera is {}x{}",
                    dw100::MAX_WIDTH,
                    dw100::MAX_HEIGHT,
                    cam.width(),
                    cam.height()
                );
            }
            dw100::BLOCK
        }
        Format::Ldc => {
            ldc::layout(&cam, a.ldc_m)
                .map_err(|e| anyhow::anyhow!("--ldc-m {}: {e} (0..={})", a.ldc_m, ldc::MAX_M))?
                .grid
                .cell
        }
        _ => {
            if a.cell == 0 {
                bail!("--cell must be at least 1 px");
            }
            a.cell
        }
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let s = WarpSettings {
        fusion: a.fusion,
        rest_bias: !a.no_rest_bias,
        smoother: a.smoothing.smoother()?,
        crop: a.smoothing.crop,
        cell,
        fit: match a.fit {
            FitArg::Exact => MeshFit::Exact,
            FitArg::Balanced => MeshFit::Balanced,
            FitArg::Fast => MeshFit::Fast,
            FitArg::Sparse => MeshFit::Sparse,
        },
        direction,
    };
    let pb = progress(ds.frames.len() as u64, "warp");
    let mut text = String::new();
    let mut bin = Vec::new();
    if a.format == Format::Csv {
        text.push_str(formats::CSV_HEADER);
        text.push('\n');
    }
    let (mut frames, mut invalid) = (0u64, 0u64);
    export::run_core_warp(&ds, &s, &|_| true, &mut |f| {
        frames += 1;
        invalid += f.stats.invalid as u64;
        pb.set_position(frames);
        let name =
            |prefix: &str, ext: &str| a.out.join(format!("{prefix}_{:06}.{ext}", f.frame.frame));
        match a.format {
            Format::Csv => formats::csv_rows(&mut text, &f),
            Format::Bin => bin.extend_from_slice(&formats::gwmt(&cam, &f)?),
            Format::Dw100 => write_bytes(
                &name("dw100", "bin"),
                &formats::dw100_map(&cam, &f)?,
                a.force,
            )?,
            Format::Ldc => write_bytes(
                &name("ldc", "bin"),
                &formats::ldc_table(&cam, a.ldc_m, &f)?,
                a.force,
            )?,
            Format::Stmap => {
                let px = stmap::stmap_pixels(cam.width(), cam.height(), f.grid, &f.vertices);
                let path = name("stmap", "png");
                if path.exists() && !a.force {
                    bail!(
                        "{} exists already; pass --force to replace it",
                        path.display()
                    );
                }
                let file = std::fs::File::create(&path)
                    .with_context(|| format!("cannot create {}", path.display()))?;
                stmap::encode_png(
                    cam.width(),
                    cam.height(),
                    &px,
                    std::io::BufWriter::new(file),
                )
                .with_context(|| format!("cannot write {}", path.display()))?;
            }
        }
        Ok(())
    })?;
    pb.finish_and_clear();
    match a.format {
        Format::Csv => write_output(&a.out.join("warp.csv"), &text, a.force)?,
        Format::Bin => write_bytes(&a.out.join("warp.gwmt"), &bin, a.force)?,
        _ => {}
    }
    eprintln!(
        "{frames} frames written to {} ({invalid} vertices with their source off the sensor or out of range)",
        a.out.display()
    );
    Ok(())
}
