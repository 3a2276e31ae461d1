//! bunkerlab: design exploration for containers that share one or more
//! baling presses (docs/model.md, "The facility" and "Several presses").
//!
//! The crate is a stack of layers, each importing only from those below it
//! (docs/architecture.md): among them [`scenario`] files, the [`sim`]ulator,
//! [`reward`]s and [`metrics`], [`agent`]s, [`evaluate`] (running episodes),
//! the [`collision`] model, [`ppo`] training, [`sweep`]s and their
//! [`report`]s, and on top the [`cli`].

pub mod agent;
pub mod agent_kind;
pub mod cli;
pub mod collision;
pub mod decision;
pub mod evaluate;
pub mod facility;
pub mod fit;
pub mod io;
pub mod limits;
pub mod metrics;
pub mod nn;
pub mod ppo;
pub mod progress;
pub mod render;
pub mod report;
pub mod reward;
pub mod rng;
pub mod scenario;
pub mod sim;
pub mod stats;
pub mod sweep;
