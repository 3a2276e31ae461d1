//! The command line: one module per subcommand, each a thin layer over the
//! library.

mod bench;
mod collision;
pub use bench::steps_per_second;
mod simulate;
mod train;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::scenario::Scenario;

#[derive(Parser)]
#[command(
    name = "bunkerlab",
    version,
    about = "Containers sharing one baling press: simulate, train, sweep, report",
    long_about = "bunkerlab explores facility designs for the last stage of a waste-sorting \
plant, where containers fill at random rates and share one press. It simulates layouts \
under rule-based and learned agents and reports throughput, safety and collisions."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a policy on one layout and print its metrics.
    Simulate(simulate::Args),
    /// Check a scenario file and print what it defines.
    Validate(validate::Args),
    /// Measure simulator throughput (environment steps per second).
    Bench(bench::Args),
    /// The pairwise collision model: generate data, fit, evaluate.
    #[command(subcommand)]
    Collision(collision::Command),
    /// Train PPO policies (naive-ppo or ppo-cl) for one layout, one per seed.
    Train(train::Args),
}

/// Runs the command line and maps errors to exit code 2 with a message.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Train(args) => train::run(args),
        Command::Collision(command) => collision::run(command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}

/// The scenario at `path`, or the embedded default study.
pub(crate) fn load_scenario(path: Option<&PathBuf>) -> anyhow::Result<Scenario> {
    match path {
        Some(path) => Ok(Scenario::load(path)?),
        None => Ok(Scenario::embedded()),
    }
}
