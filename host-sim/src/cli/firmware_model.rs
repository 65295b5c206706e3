//! `gyrowarp firmware-model MODEL [--out FILE] [--fps F] [--readout …] [--force]`: a model file
//! (camera.toml, or what `lab fit --out` writes) as the Rust constants the board
//! firmware is built with (`firmware/boards/<board>/model.rs`).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::common::{emit, load_model};
use super::warp::ReadoutArg;
use crate::export::firmware_model::{firmware_model_source, Sensor};

/// Arguments of `firmware-model`.
#[derive(Debug, Args)]
pub struct FirmwareModelArgs {
    /// The model file (camera.toml's schema).
    pub model: PathBuf,
    /// The Rust file to write (stdout without it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Frames per second (the VSYNC rate): the camera's frame period and the board's
    /// missing-VSYNC check.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Sensor readout direction.
    #[arg(long, value_enum, default_value_t = ReadoutArg::TopToBottom)]
    pub readout: ReadoutArg,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// Runs `firmware-model`.
pub fn run(a: &FirmwareModelArgs) -> anyhow::Result<()> {
    let model = load_model(&a.model)?;
    let name = a
        .model
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| a.model.display().to_string());
    let fw = firmware_model_source(
        &model,
        &name,
        &Sensor {
            direction: a.readout.into(),
            fps: a.fps,
        },
    )
    .with_context(|| format!("{}: the firmware cannot run this model", a.model.display()))?;
    emit(a.out.as_ref(), &fw.source, a.force)?;
    match &a.out {
        Some(out) => eprintln!(
            "wrote {} from {} (model id {:#010x}, which the board logs at start-up)",
            out.display(),
            a.model.display(),
            fw.id
        ),
        None => eprintln!("model id {:#010x}", fw.id),
    }
    Ok(())
}
