//! The `sph2d` command: parses, checks, reports. The library does the work.

mod args;
mod bench;
mod plot;
mod run;

pub use args::{
    BackendArgs, BenchArgs, Cli, Command, ConfigArgs, PlotFrontArgs, RenderArgs, ResumeArgs,
    RunArgs,
};

use clap::Parser;
use std::process::ExitCode;

/// How a command failed, which decides the exit status.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit status 2.
    #[error("{0}")]
    Usage(String),
    /// The run itself failed: exit status 1.
    #[error("{0}")]
    Failed(String),
    /// Ctrl-C: exit status 130, after writing what the run produced.
    #[error("interrupted")]
    Interrupted,
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    let result = match cli.command.unwrap_or_default() {
        Command::Run(args) => run::run(&args),
        Command::Resume(args) => run::resume(&args),
        Command::Render(args) => run::render(&args),
        Command::Scenarios => {
            run::scenarios();
            Ok(())
        }
        Command::Config(args) => {
            print!("{}", crate::config::template(args.scenario));
            Ok(())
        }
        Command::PlotFront(args) => plot::plot_front(&args),
        Command::Bench(args) => bench::bench(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Interrupted) => {
            eprintln!("sph2d: interrupted; the output written so far is kept");
            ExitCode::from(130)
        }
        Err(e @ CliError::Usage(_)) => {
            eprintln!("sph2d: error: {e}");
            ExitCode::from(2)
        }
        Err(e @ CliError::Failed(_)) => {
            eprintln!("sph2d: error: {e}");
            ExitCode::from(1)
        }
    }
}
