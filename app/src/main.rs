//! `tagrasp`: task-aware robotic grasping. With no arguments it opens the operator GUI; the
//! subcommands run the same pipeline headless.

mod cli;

use clap::Parser as _;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    cli::init_tracing(args.verbose);
    match cli::dispatch(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            // One line: the error and its causes, joined.
            eprintln!("error: {}", cli::one_line(&err));
            std::process::ExitCode::from(cli::exit_code(&err))
        }
    }
}
