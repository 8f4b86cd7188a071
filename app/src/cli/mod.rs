//! The command line: one module per subcommand, each a thin layer over `tagrasp_pipeline`.

mod common;
mod eval;
mod gui;
mod qd;
mod render;
mod run;
mod segment;

use clap::{Parser, Subcommand};

/// Task-aware robotic grasping with Quality-Diversity grasps and foundation models.
#[derive(Parser, Debug)]
#[command(name = "tagrasp", version, about)]
pub struct Cli {
    /// More log output (repeat for more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// The subcommand; the GUI when none is given.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render the principal-axis views of an object.
    Render(render::Args),
    /// Segment an object into labelled subparts and export the annotated segmentation.
    Segment(segment::Args),
    /// Generate a Quality-Diversity grasp archive for the Panda hand.
    Qd(qd::Args),
    /// The full run: render, segment, reason, QD (or a given archive), score, plan, export.
    Run(run::Args),
    /// Evaluate against ground truth (part IoU, weighted IoU/precision/recall).
    Eval(eval::Args),
    /// Open the operator GUI.
    Gui(gui::Args),
}

/// Runs the parsed command line.
pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => gui::run(gui::Args::default()),
        Some(Command::Render(a)) => render::run(a),
        Some(Command::Segment(a)) => segment::run(a),
        Some(Command::Qd(a)) => qd::run(a),
        Some(Command::Run(a)) => run::run(a),
        Some(Command::Eval(a)) => eval::run(a),
        Some(Command::Gui(a)) => gui::run(a),
    }
}

/// Logs to stderr; `RUST_LOG` overrides the level.
pub fn init_tracing(verbose: u8) {
    let default = match verbose {
        0 => "warn,tagrasp=info,tagrasp_pipeline=info,tagrasp_render=info",
        1 => "info",
        _ => "debug",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
}

/// An error and its chain of causes on one line.
pub fn one_line(err: &anyhow::Error) -> String {
    err.chain()
        .map(|e| e.to_string())
        .collect::<Vec<_>>()
        .join(": ")
}
