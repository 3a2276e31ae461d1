//! bunkerlab: design exploration for containers that share one baling press.
//!
//! The crate is organised by concern: [`scenario`] files, the [`sim`]ulator,
//! [`reward`]s and [`metrics`], [`agent`]s, [`evaluate`] (running episodes),
//! and the [`cli`].

pub mod agent;
pub mod cli;
pub mod collision;
pub mod evaluate;
pub mod io;
pub mod metrics;
pub mod nn;
pub mod ppo;
pub mod progress;
pub mod report;
pub mod reward;
pub mod rng;
pub mod scenario;
pub mod sim;
pub mod sweep;
