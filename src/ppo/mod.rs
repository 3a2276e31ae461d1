//! Proximal policy optimisation with a reward curriculum (docs/model.md, "Rewards" and "Agents"):
//! the [`trainer`], the [`curriculum`] schedules, the trained [`artifacts`]
//! on disk and the [`seeds`] a scenario finds there, their [`convergence`]
//! and their [`comparison`] with the rule-based agents.

pub mod artifacts;
pub mod comparison;
pub mod convergence;
pub mod curriculum;
mod curve;
pub mod job;
pub mod seeds;
pub mod trainer;

pub use curriculum::{Phase, Schedule};
pub use trainer::{Trained, Trainer, UpdateLog};
