//! The command line: one module per subcommand, each a thin layer over `tagrasp_pipeline`.

mod batch;
mod common;
mod eval;
mod export;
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
    /// Export an existing run folder to another format (MCAP with Foxglove schemas).
    Export(export::Args),
    /// Open the operator GUI.
    Gui(gui::Args),
    /// Datasets: plan, run (sharded, resumable), merge, Slurm job arrays, status.
    Batch(batch::Args),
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
        Some(Command::Export(a)) => export::run(a),
        Some(Command::Gui(a)) => gui::run(a),
        Some(Command::Batch(a)) => batch::run(a),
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
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .init();
}

/// An error and its chain of causes on one line.
pub fn one_line(err: &anyhow::Error) -> String {
    let line = tagrasp_pipeline::error_chain(err.as_ref());
    if line.chars().count() <= MAX_ERROR_CHARS {
        return line;
    }
    let head: String = line.chars().take(MAX_ERROR_CHARS).collect();
    format!("{head}... ({} characters in all)", line.chars().count())
}

/// The longest error line printed; the rest is cut (a 100 KB task would otherwise be echoed).
const MAX_ERROR_CHARS: usize = 1_000;

/// The process's exit code for an error: 130 for Ctrl-C, as shells expect, else 1.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    if err.downcast_ref::<common::Interrupted>().is_some() {
        130
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("chat backend: {0}")]
    struct Wrapping(#[source] std::io::Error);

    #[test]
    fn an_error_quoted_by_its_context_is_said_once() {
        let inner = std::io::Error::other("connection refused");
        let err = anyhow::Error::new(Wrapping(inner)).context("the openai reasoner");
        assert_eq!(
            one_line(&err),
            "the openai reasoner: chat backend: connection refused"
        );
    }

    #[test]
    fn a_long_error_line_is_cut() {
        let err = anyhow::anyhow!("task {:?} is bad", "x".repeat(100_000));
        let line = one_line(&err);
        assert!(
            line.chars().count() < MAX_ERROR_CHARS + 40,
            "{}",
            line.len()
        );
        assert!(line.ends_with("characters in all)"), "{line}");
    }

    #[test]
    fn ctrl_c_exits_with_130() {
        let interrupted = anyhow::Error::new(common::Interrupted {
            detail: String::new(),
        })
        .context("QD search");
        assert_eq!(exit_code(&interrupted), 130);
        assert_eq!(exit_code(&anyhow::anyhow!("other")), 1);
    }
}
