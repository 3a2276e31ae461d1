//! The integration tests, one module per concern, compiled into one test
//! binary: linking one binary instead of twenty keeps `cargo test --release`
//! within minutes on two cores (see README, "Tests").

mod common;

mod browser;
mod cli;
mod collision;
mod compare;
mod costs;
mod docs_commands;
mod facility;
mod fill_statistics;
mod fit;
mod fit_checks;
mod growth;
mod hardening;
mod headroom;
mod intervals;
mod layers;
mod metrics;
mod outages;
mod planner;
mod ppo;
mod presses;
mod report;
mod scenario_errors;
mod simulator;
mod sizing;
mod slurm;
mod sweep;
mod theta_by_hour;
