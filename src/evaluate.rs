//! Running a policy for whole episodes and collecting their metrics.

use std::sync::Arc;

use rayon::prelude::*;

use crate::agent::Policy;
use crate::facility::Layout;
use crate::metrics::EpisodeMetrics;
use crate::rng::derive_seed;
use crate::sim::{Env, EnvConfig, Step};

/// The facility's seed of episode `index` of the stream rooted at `root`.
pub fn episode_seed(root: u64, index: u64) -> u64 {
    derive_seed(root, "episode", index)
}

/// What to evaluate on: a layout, episode rules, and the seeds' root.
#[derive(Clone)]
pub struct Evaluation {
    pub layout: Arc<Layout>,
    pub config: Arc<EnvConfig>,
    pub root_seed: u64,
    pub safety_margin: f64,
}

impl Evaluation {
    /// The facility's seed of episode `index`. Every agent sees the same
    /// facility randomness in the same episode (common random numbers), so
    /// agent differences are not drowned by fill noise.
    pub fn episode_seed(&self, index: u64) -> u64 {
        episode_seed(self.root_seed, index)
    }

    /// The policy's own seed (for sampling) of episode `index`.
    pub fn policy_seed(&self, index: u64) -> u64 {
        derive_seed(self.root_seed, "policy", index)
    }

    /// Runs episode `index`, calling `observe(env_after_step, action, step)`
    /// on every step.
    pub fn run_episode(
        &self,
        env: &mut Env,
        policy: &mut dyn Policy,
        index: u64,
        mut observe: impl FnMut(&Env, usize, &Step),
    ) -> EpisodeMetrics {
        env.reset(self.episode_seed(index));
        policy.begin_episode(self.policy_seed(index));
        let mut metrics =
            EpisodeMetrics::new(self.layout.len(), self.layout.presses, self.config.dt);
        loop {
            let action = policy.act(env);
            metrics.overrides += usize::from(policy.last_overridden());
            let step = env.step(action);
            metrics.record(
                &self.layout,
                &self.config,
                self.safety_margin,
                action,
                &step,
            );
            observe(env, action, &step);
            if step.done() {
                return metrics;
            }
        }
    }

    /// Runs episodes `indices` (a range, or any list of indices) in
    /// parallel; results come back in the order of `indices` and do not
    /// depend on the number of threads.
    pub fn run(
        &self,
        policy: &dyn Policy,
        indices: impl IntoParallelIterator<Item = u64>,
    ) -> Vec<EpisodeMetrics> {
        indices
            .into_par_iter()
            .map_init(
                || {
                    (
                        policy.clone_box(),
                        Env::new(self.layout.clone(), self.config.clone()),
                    )
                },
                |(policy, env), index| self.run_episode(env, policy.as_mut(), index, |_, _, _| {}),
            )
            .collect()
    }
}
