//! Decision makers: one [`Policy`] trait for rule-based, learned, planning
//! and overridden agents alike, and the [`build`]er that makes any of them.

mod baseline;
mod collision_override;
mod factory;
mod planner;
mod ppo_policy;
mod terminal_value;

pub use baseline::Baseline;
pub use collision_override::{pair_features, CollisionOverride, OverrideSettings, ThetaSchedule};
pub use factory::{build, Override, PolicySpec};
pub use planner::{McPlanner, PlannerConfig, PlanningObjective};
pub use ppo_policy::PpoPolicy;
pub use terminal_value::{terminal_value, Critic, TerminalScratch, TerminalSettings};

use crate::sim::Env;

/// Chooses an action (0 = wait, `i` = empty container `i - 1`) from the
/// facility's current state.
///
/// A policy may keep scratch buffers and a random generator, hence `&mut
/// self`; evaluation gives every worker its own copy through
/// [`Policy::clone_box`].
pub trait Policy: Send + Sync {
    /// The name reports use.
    fn name(&self) -> String;

    /// Called before each episode with that episode's policy seed, so that a
    /// sampling policy's draws depend only on the episode.
    fn begin_episode(&mut self, _seed: u64) {}

    fn act(&mut self, env: &Env) -> usize;

    /// Whether the last [`Policy::act`] was changed by an override.
    fn last_overridden(&self) -> bool {
        false
    }

    fn clone_box(&self) -> Box<dyn Policy>;
}

impl Clone for Box<dyn Policy> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}
