//! Sub-commands of the `gyrowarp` tool: each file holds one command's `clap::Args`
//! struct and its `run(args) -> anyhow::Result<()>`; `main.rs` parses and dispatches.

pub mod bench_fusion;
pub mod common;
pub mod compare;
pub mod demo;
pub mod firmware_model;
pub mod lab;
pub mod replay;
pub mod simulate;
pub mod stabilize;
pub mod warp;

use clap::{Parser, Subcommand};

/// gyrowarp — gyro-based video stabilization for tiny drone cameras: replay, compare
/// the fixed-point core with its f64 reference, simulate, warp, and the model lab.
#[derive(Debug, Parser)]
#[command(name = "gyrowarp", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The sub-commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Replay a recording through the fixed-point core: the orientation at each frame.
    Replay(replay::ReplayArgs),
    /// Run the core and the independent f64 reference over the same log and report how
    /// far apart their orientations are.
    Compare(compare::CompareArgs),
    /// Benchmark every orientation filter (fixed and f64) and the peer crates on the
    /// BROAD trials against their optical reference.
    BenchFusion(bench_fusion::BenchFusionArgs),
    /// The whole pipeline on a built-in synthetic recording (writes ./gyrowarp-demo).
    Demo(demo::DemoArgs),
    /// Write a synthetic recording with known truth (a dataset directory + truth.toml).
    Simulate(Box<simulate::SimulateArgs>),
    /// Write the core's rolling-shutter warp tables (mesh per frame) as csv, GWMT, DW100,
    /// TI LDC or STMap files.
    Warp(warp::WarpArgs),
    /// Run a virtual camera over a recording and measure it: residual jitter, stability,
    /// crop violations, latency, lag and wobble (JSON with --json, PNG plots with --plots).
    Stabilize(stabilize::StabilizeArgs),
    /// The model lab: residuals, diagnose, fit, auto.
    Lab(lab::LabArgs),
    /// Write a model file (camera.toml, or `lab fit`'s output) as the Rust constants the
    /// board firmware is built with: camera, fixed-point calibration, clock map.
    FirmwareModel(firmware_model::FirmwareModelArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Replay(a) => replay::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::BenchFusion(a) => bench_fusion::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Warp(a) => warp::run(&a),
        Command::Stabilize(a) => stabilize::run(&a),
        Command::Lab(a) => lab::run(&a),
        Command::FirmwareModel(a) => firmware_model::run(&a),
    }
}
