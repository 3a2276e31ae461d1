//! Proximal policy optimisation with a reward curriculum (docs/model.md, "Rewards" and "Agents"):
//! the [`trainer`], the [`curriculum`] schedules, and the trained
//! [`artifacts`] on disk.

pub mod artifacts;
pub mod curriculum;
mod curve;
pub mod job;
pub mod trainer;

pub use curriculum::{Phase, Schedule};
pub use trainer::{Trained, Trainer, UpdateLog};
