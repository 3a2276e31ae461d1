//! The command line: one module per subcommand, each a thin layer over the
//! library that parses its arguments, calls the library and words its typed
//! results (docs/architecture.md).

mod bench;
mod collision;
mod compare;
mod fit_roster;
mod models;
pub use bench::{steps_per_second, BestAndMedian};
mod simulate;
mod sweep;
mod theta_by_hour;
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
    about = "Containers sharing one or more baling presses: simulate, train, sweep, report",
    long_about = "bunkerlab explores facility designs for the last stage of a waste-sorting \
plant, where containers fill at random rates and share one or more presses. It simulates \
layouts under rule-based, learned and planning agents and reports throughput, safety and \
collisions."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: evaluate a scenario's grid and write the report.
    Sweep(sweep::SweepArgs),
    /// Rebuild a sweep's report from its result store, without simulating.
    Report(sweep::ReportArgs),
    /// Combine the result stores of sweep shards.
    Merge(sweep::MergeArgs),
    /// Compare two or more studies (result stores, any scenarios) side by side.
    Compare(compare::Args),
    /// Run a policy on one layout and print its metrics.
    Simulate(simulate::Args),
    /// Tune one override θ per block of hours against the best constant θ and judge both.
    ThetaByHour(theta_by_hour::Args),
    /// Check a scenario file and print what it defines.
    Validate(validate::Args),
    /// Measure simulator throughput (environment steps per second).
    Bench(bench::Args),
    /// Tabulate trained seeds (best, median, worst) against the rule-based agents, with their convergence.
    Models(models::Args),
    /// The pairwise collision model: generate data, fit, evaluate.
    #[command(subcommand)]
    Collision(collision::Command),
    /// Train PPO policies (naive-ppo or ppo-cl) for one layout, one per seed.
    Train(train::Args),
    /// Fit a roster to a plant's fill-level and press logs (docs/fit.md).
    FitRoster(fit_roster::FitArgs),
    /// Write the fill and press logs of a simulated plant (to try fit-roster).
    PlantLogs(fit_roster::LogsArgs),
}

/// Parses `args` (without the program name) as a command line, running
/// nothing: `tests/it/docs_commands.rs` checks every documented command with it.
pub fn parse_only(args: &[String]) -> Result<(), String> {
    let argv = std::iter::once("bunkerlab".to_string()).chain(args.iter().cloned());
    Cli::try_parse_from(argv)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Runs the command line and maps errors to exit code 2 with a message.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sweep(args) => sweep::sweep(args),
        Command::Report(args) => sweep::report(args),
        Command::Merge(args) => sweep::merge(args),
        Command::Compare(args) => compare::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::ThetaByHour(args) => theta_by_hour::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Train(args) => train::run(args),
        Command::Collision(command) => collision::run(command),
        Command::Models(args) => models::run(args),
        Command::FitRoster(args) => fit_roster::fit(args),
        Command::PlantLogs(args) => fit_roster::logs(args),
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
