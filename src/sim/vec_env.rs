//! Many environments stepped together, for the learners' rollouts.

use std::sync::Arc;

use super::{Env, EnvConfig};
use crate::facility::Layout;
use crate::reward::RewardPhase;
use crate::rng::derive_seed;

/// An episode that ended during [`VecEnv::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinishedEpisode {
    pub env: usize,
    pub total_reward: f64,
    pub length: usize,
    pub overflowed: bool,
}

impl FinishedEpisode {
    /// Ended by the time limit rather than an overflow: its value after the
    /// last step is not zero, and a learner should bootstrap it.
    pub fn truncated(&self) -> bool {
        !self.overflowed
    }
}

/// `count` environments of one layout. An environment whose episode ends is
/// reset at once with the next seed of its own stream, so a rollout never
/// waits; episode `k` of environment `e` always has the same seed.
pub struct VecEnv {
    envs: Vec<Env>,
    episodes_started: Vec<u64>,
    returns: Vec<f64>,
    root_seed: u64,
    purpose: String,
    finished: Vec<FinishedEpisode>,
    /// Last observation of each environment whose episode just ended,
    /// taken before the automatic reset.
    final_observations: Vec<f32>,
}

impl VecEnv {
    pub fn new(
        layout: Arc<Layout>,
        config: Arc<EnvConfig>,
        count: usize,
        root_seed: u64,
        purpose: &str,
    ) -> Self {
        let observation_size = layout.observation_size();
        let mut vec_env = Self {
            envs: (0..count)
                .map(|_| Env::new(layout.clone(), config.clone()))
                .collect(),
            episodes_started: vec![0; count],
            returns: vec![0.0; count],
            root_seed,
            purpose: purpose.to_string(),
            finished: Vec::with_capacity(count),
            final_observations: vec![0.0; count * observation_size],
        };
        for e in 0..count {
            vec_env.start_episode(e);
        }
        vec_env
    }

    fn start_episode(&mut self, e: usize) {
        let index = (e as u64) << 32 | self.episodes_started[e];
        self.envs[e].reset(derive_seed(self.root_seed, &self.purpose, index));
        self.episodes_started[e] += 1;
        self.returns[e] = 0.0;
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn set_phase(&mut self, phase: RewardPhase) {
        for env in &mut self.envs {
            env.set_phase(phase);
        }
    }

    /// Writes every environment's observation, row after row.
    pub fn observe(&self, out: &mut [f32]) {
        let width = out.len() / self.envs.len().max(1);
        for (env, row) in self.envs.iter().zip(out.chunks_exact_mut(width)) {
            env.observe(row);
        }
    }

    /// Steps every environment. `rewards` gets each step's reward and
    /// `dones` whether that step ended its episode. Ended episodes, with
    /// whether they overflowed (a truncated episode's value is bootstrapped,
    /// an overflow's is not), are listed by [`VecEnv::finished`] until the
    /// next step.
    pub fn step(&mut self, actions: &[usize], rewards: &mut [f32], dones: &mut [bool]) {
        self.finished.clear();
        for e in 0..self.envs.len() {
            let step = self.envs[e].step(actions[e]);
            rewards[e] = step.reward as f32;
            dones[e] = step.done();
            self.returns[e] += step.reward;
            if step.done() {
                let width = self.envs[e].layout().observation_size();
                self.envs[e].observe(&mut self.final_observations[e * width..(e + 1) * width]);
                self.finished.push(FinishedEpisode {
                    env: e,
                    total_reward: self.returns[e],
                    length: self.envs[e].t(),
                    overflowed: step.terminated,
                });
                self.start_episode(e);
            }
        }
    }

    pub fn finished(&self) -> &[FinishedEpisode] {
        &self.finished
    }

    /// The observation environment `e` ended its last episode on.
    pub fn final_observation(&self, e: usize) -> &[f32] {
        let width = self.final_observations.len() / self.envs.len();
        &self.final_observations[e * width..(e + 1) * width]
    }
}
