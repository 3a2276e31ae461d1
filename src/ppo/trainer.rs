//! PPO, CleanRL-style: collect a rollout from many environments with one
//! batched forward pass per step, compute GAE advantages, then run epochs of
//! shuffled minibatch updates of the clipped surrogate, the (optionally
//! clipped) value loss and the entropy bonus, with joint gradient-norm
//! clipping, Adam and an optional target-KL early stop.

use std::sync::Arc;

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::curriculum::{Phase, Schedule};
use crate::agent::PpoPolicy;
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::metrics::Metric;
use crate::nn::{
    clip_grad_norm_joint, log_prob, policy_loss, sample, value_loss, Adam, Mlp, MlpCache,
    PolicyLossInput, ValueClip, ValueLossInput,
};
use crate::rng::{derive_seed, seeded, SimRng};
use crate::scenario::PpoSettings;
use crate::sim::{EnvConfig, VecEnv};
use crate::stats::{mean, population_variance, sample_variance, summarize};

/// One row of the training log: one rollout plus its update.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UpdateLog {
    pub env_steps: u64,
    pub phase: usize,
    pub reward_phase: u8,
    pub policy_frozen: bool,
    /// Mean return of the episodes that ended in this rollout (NaN if none).
    pub episode_return: f64,
    pub episode_length: f64,
    pub overflow_rate: f64,
    pub approx_kl: f64,
    pub clip_frac: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub explained_variance: f64,
    /// Epochs run before the target-KL stop (all of them if it did not fire).
    pub epochs: usize,
    pub learning_rate: f64,
}

/// The deterministic (argmax) policy scored on fixed episodes under the
/// task (phase-3) reward, whatever phase is training: unlike the training
/// return, which is that of a sampling policy under the phase's own
/// reward, these points are comparable across the whole run, so they show
/// whether learning has levelled off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub env_steps: u64,
    pub phase: usize,
    /// Mean phase-3 return per episode.
    pub task_return: f64,
    pub overflow_rate: f64,
    pub hits_hi: f64,
    pub hits_lo: f64,
}

/// Checkpoints after the first, at least, over any schedule (when
/// `ppo.checkpoint_every` is not 0): `checkpoint_every` shrinks to fit.
pub const MIN_CHECKPOINTS: u64 = 8;

/// The trained networks, their log and their checkpoints.
pub struct Trained {
    pub policy: Mlp,
    pub value: Mlp,
    pub log: Vec<UpdateLog>,
    pub checkpoints: Vec<Checkpoint>,
}

/// Buffers of one rollout, `[num_steps, num_envs, ...]` row-major.
struct Rollout {
    observations: Vec<f32>,
    actions: Vec<u32>,
    log_probs: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    values: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
}

impl Rollout {
    fn new(batch: usize, observation_size: usize) -> Self {
        Self {
            observations: vec![0.0; batch * observation_size],
            actions: vec![0; batch],
            log_probs: vec![0.0; batch],
            rewards: vec![0.0; batch],
            dones: vec![false; batch],
            values: vec![0.0; batch],
            advantages: vec![0.0; batch],
            returns: vec![0.0; batch],
        }
    }
}

/// Minibatch buffers, gathered from a shuffled rollout.
struct Minibatch {
    observations: Vec<f32>,
    actions: Vec<u32>,
    log_probs: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
    values: Vec<f32>,
    d_logits: Vec<f32>,
    d_values: Vec<f32>,
}

/// A PPO learner for one layout and one training seed.
pub struct Trainer {
    settings: PpoSettings,
    envs: VecEnv,
    policy: Mlp,
    value: Mlp,
    policy_adam: Adam,
    value_adam: Adam,
    rng: SimRng,
    observation_size: usize,
    n_actions: usize,
    checkpoint_evaluation: Option<Evaluation>,
}

impl Trainer {
    /// Networks are initialised, environments seeded and minibatches
    /// shuffled from `seed` alone, so the same seed gives the same weights.
    pub fn new(
        layout: Arc<Layout>,
        config: Arc<EnvConfig>,
        settings: &PpoSettings,
        seed: u64,
    ) -> Self {
        let observation_size = layout.observation_size();
        let n_actions = layout.len() + 1;
        let mut init_rng = seeded(derive_seed(seed, "ppo-init", 0));
        let sizes = |out: usize| {
            let mut sizes = vec![observation_size];
            sizes.extend(&settings.hidden);
            sizes.push(out);
            sizes
        };
        // CleanRL's output gains: near-uniform initial policy, unit-scale value.
        let policy = Mlp::new(&sizes(n_actions), 0.01, &mut init_rng);
        let value = Mlp::new(&sizes(1), 1.0, &mut init_rng);
        let eps = settings.adam_eps as f32;
        Self {
            envs: VecEnv::new(
                layout,
                config,
                settings.num_envs,
                derive_seed(seed, "ppo-env", 0),
                "train",
            ),
            policy_adam: Adam::new(policy.n_params(), 0.9, 0.999, eps),
            value_adam: Adam::new(value.n_params(), 0.9, 0.999, eps),
            policy,
            value,
            rng: seeded(derive_seed(seed, "ppo-sample", 0)),
            settings: settings.clone(),
            observation_size,
            n_actions,
            checkpoint_evaluation: None,
        }
    }

    /// Scores the policy on `evaluation`'s first `ppo.checkpoint_episodes`
    /// episodes before training and every `ppo.checkpoint_every` env steps.
    pub fn with_checkpoints(mut self, evaluation: Evaluation) -> Self {
        self.checkpoint_evaluation = Some(evaluation);
        self
    }

    fn checkpoint(&self, env_steps: u64, phase: usize) -> Option<Checkpoint> {
        if self.settings.checkpoint_every == 0 {
            return None;
        }
        let evaluation = self.checkpoint_evaluation.as_ref()?;
        let policy = PpoPolicy::new("checkpoint".into(), Arc::new(self.policy.clone()), false);
        let episodes = evaluation.run(&policy, 0..self.settings.checkpoint_episodes);
        let reward = &evaluation.config.reward;
        let mean = |metric: Metric| summarize(episodes.iter().map(|e| e.value(metric))).mean;
        Some(Checkpoint {
            env_steps,
            phase,
            task_return: summarize(episodes.iter().map(|e| e.task_return(reward))).mean,
            overflow_rate: mean(Metric::Overflow),
            hits_hi: mean(Metric::HitsHi),
            hits_lo: mean(Metric::HitsLo),
        })
    }

    fn checkpoint_due(&self, env_steps: u64, batch: u64) -> bool {
        let every = self.settings.checkpoint_every.max(1);
        env_steps / every > (env_steps - batch) / every
    }

    pub fn policy(&self) -> &Mlp {
        &self.policy
    }

    pub fn value(&self) -> &Mlp {
        &self.value
    }

    /// Runs every phase of `schedule`; `progress(env_steps_so_far)` is
    /// called after each update.
    pub fn train(mut self, schedule: &Schedule, mut progress: impl FnMut(u64)) -> Trained {
        // A short schedule (`--budget`, `sweep --train-budget`) still gets a
        // curve whose last quarter tells whether the returns converged; the
        // checkpoints only read the policy, so the weights do not change.
        let most_apart = schedule.total_budget() / MIN_CHECKPOINTS;
        self.settings.checkpoint_every = self.settings.checkpoint_every.min(most_apart.max(1));
        let batch = self.settings.num_envs * self.settings.num_steps;
        let mut rollout = Rollout::new(batch, self.observation_size);
        let mut log = Vec::new();
        let mut checkpoints: Vec<Checkpoint> = self.checkpoint(0, 1).into_iter().collect();
        let mut env_steps = 0u64;
        for (index, phase) in schedule.phases.iter().enumerate() {
            self.envs.set_phase(phase.reward);
            let mut phase_steps = 0u64;
            while phase_steps < phase.budget {
                let frozen = phase_steps < phase.frozen_steps();
                let learning_rate = if self.settings.anneal_lr {
                    phase.learning_rate * (1.0 - phase_steps as f64 / phase.budget as f64)
                } else {
                    phase.learning_rate
                };
                let episodes = self.collect(&mut rollout);
                let update = self.update(&rollout, phase, frozen, learning_rate as f32);
                phase_steps += batch as u64;
                env_steps += batch as u64;
                log.push(UpdateLog {
                    env_steps,
                    phase: index + 1,
                    reward_phase: phase.reward.number(),
                    policy_frozen: frozen,
                    episode_return: episodes.mean_return(),
                    episode_length: episodes.mean_length(),
                    overflow_rate: episodes.overflow_rate(),
                    approx_kl: update.approx_kl,
                    clip_frac: update.clip_frac,
                    value_loss: update.value_loss,
                    entropy: update.entropy,
                    explained_variance: explained_variance(&rollout.values, &rollout.returns),
                    epochs: update.epochs,
                    learning_rate,
                });
                let last = index + 1 == schedule.phases.len() && phase_steps >= phase.budget;
                if last || self.checkpoint_due(env_steps, batch as u64) {
                    checkpoints.extend(self.checkpoint(env_steps, index + 1));
                }
                progress(env_steps);
            }
        }
        Trained {
            policy: self.policy,
            value: self.value,
            log,
            checkpoints,
        }
    }

    /// Fills `rollout` with `num_steps` steps of every environment and
    /// computes GAE advantages and returns.
    fn collect(&mut self, rollout: &mut Rollout) -> EpisodeStats {
        let (num_envs, obs_size) = (self.settings.num_envs, self.observation_size);
        let gamma = self.settings.gamma as f32;
        let mut policy_cache = MlpCache::new();
        let mut value_cache = MlpCache::new();
        let mut actions = vec![0usize; num_envs];
        let mut scratch = Vec::new();
        let mut stats = EpisodeStats::default();
        for t in 0..self.settings.num_steps {
            let rows = t * num_envs..(t + 1) * num_envs;
            let observations =
                &mut rollout.observations[rows.start * obs_size..rows.end * obs_size];
            self.envs.observe(observations);
            let logits = self
                .policy
                .forward(observations, num_envs, &mut policy_cache);
            for (e, row) in logits.chunks_exact(self.n_actions).enumerate() {
                let action = sample(row, self.rng.gen::<f32>());
                actions[e] = action as usize;
                rollout.actions[rows.start + e] = action;
                rollout.log_probs[rows.start + e] = log_prob(row, action);
            }
            let values = self.value.forward(observations, num_envs, &mut value_cache);
            rollout.values[rows.clone()].copy_from_slice(values);
            self.envs.step(
                &actions,
                &mut rollout.rewards[rows.clone()],
                &mut rollout.dones[rows.clone()],
            );
            for finished in self.envs.finished() {
                stats.add(finished.total_reward, finished.length, finished.overflowed);
                if finished.truncated() {
                    // The time limit is not part of the task: bootstrap the
                    // value the episode would have gone on to earn.
                    let tail = self
                        .value
                        .forward_one(self.envs.final_observation(finished.env), &mut scratch)[0];
                    rollout.rewards[rows.start + finished.env] += gamma * tail;
                }
            }
        }
        let mut next_observations = vec![0.0; num_envs * obs_size];
        self.envs.observe(&mut next_observations);
        let next_values = self
            .value
            .forward(&next_observations, num_envs, &mut value_cache)
            .to_vec();
        self.compute_advantages(rollout, &next_values);
        stats
    }

    /// GAE(λ): a done step cuts the recursion (its reward already holds any
    /// truncation bootstrap).
    fn compute_advantages(&self, rollout: &mut Rollout, next_values: &[f32]) {
        let num_envs = self.settings.num_envs;
        let (gamma, lambda) = (self.settings.gamma as f32, self.settings.gae_lambda as f32);
        for (e, &last_next_value) in next_values.iter().enumerate() {
            let mut running = 0.0f32;
            for t in (0..self.settings.num_steps).rev() {
                let i = t * num_envs + e;
                let next_value = if t + 1 == self.settings.num_steps {
                    last_next_value
                } else {
                    rollout.values[i + num_envs]
                };
                let continues = if rollout.dones[i] { 0.0 } else { 1.0 };
                let delta = rollout.rewards[i] + gamma * next_value * continues - rollout.values[i];
                running = delta + gamma * lambda * continues * running;
                rollout.advantages[i] = running;
                rollout.returns[i] = running + rollout.values[i];
            }
        }
    }

    /// Epochs of shuffled minibatch updates. While `frozen`, only the value
    /// network learns: the policy's weights stay bit-identical.
    fn update(
        &mut self,
        rollout: &Rollout,
        phase: &Phase,
        frozen: bool,
        learning_rate: f32,
    ) -> UpdateStats {
        let s = &self.settings;
        let batch = s.num_envs * s.num_steps;
        let size = batch / s.num_minibatches;
        let obs_size = self.observation_size;
        let mut mb = Minibatch {
            observations: vec![0.0; size * obs_size],
            actions: vec![0; size],
            log_probs: vec![0.0; size],
            advantages: vec![0.0; size],
            returns: vec![0.0; size],
            values: vec![0.0; size],
            d_logits: vec![0.0; size * self.n_actions],
            d_values: vec![0.0; size],
        };
        let mut policy_cache = MlpCache::new();
        let mut value_cache = MlpCache::new();
        let mut policy_grad = vec![0.0; self.policy.n_params()];
        let mut value_grad = vec![0.0; self.value.n_params()];
        let mut order: Vec<usize> = (0..batch).collect();
        let mut stats = UpdateStats::default();
        for epoch in 0..s.update_epochs {
            order.shuffle(&mut self.rng);
            let mut epoch_stats = UpdateStats::default();
            for chunk in order.chunks_exact(size) {
                for (k, &i) in chunk.iter().enumerate() {
                    mb.observations[k * obs_size..(k + 1) * obs_size]
                        .copy_from_slice(&rollout.observations[i * obs_size..(i + 1) * obs_size]);
                    mb.actions[k] = rollout.actions[i];
                    mb.log_probs[k] = rollout.log_probs[i];
                    mb.advantages[k] = rollout.advantages[i];
                    mb.returns[k] = rollout.returns[i];
                    mb.values[k] = rollout.values[i];
                }
                if s.norm_adv {
                    normalise(&mut mb.advantages);
                }
                let logits = self
                    .policy
                    .forward(&mb.observations, size, &mut policy_cache);
                let policy_out = policy_loss(
                    &PolicyLossInput {
                        logits,
                        n_actions: self.n_actions,
                        actions: &mb.actions,
                        old_log_probs: &mb.log_probs,
                        advantages: &mb.advantages,
                        clip_coef: phase.clip_coef as f32,
                        ent_coef: s.ent_coef as f32,
                    },
                    &mut mb.d_logits,
                );
                let values = self.value.forward(&mb.observations, size, &mut value_cache);
                let v_loss = value_loss(
                    &ValueLossInput {
                        values,
                        returns: &mb.returns,
                        clip: s.clip_vloss.then_some(ValueClip {
                            old_values: &mb.values,
                            clip_coef: phase.clip_coef as f32,
                        }),
                        vf_coef: s.vf_coef as f32,
                    },
                    &mut mb.d_values,
                );
                value_grad.fill(0.0);
                self.value.backward(
                    &mb.observations,
                    &mut value_cache,
                    &mb.d_values,
                    &mut value_grad,
                );
                if frozen {
                    clip_grad_norm_joint(&mut [&mut value_grad], s.max_grad_norm as f32);
                } else {
                    policy_grad.fill(0.0);
                    self.policy.backward(
                        &mb.observations,
                        &mut policy_cache,
                        &mb.d_logits,
                        &mut policy_grad,
                    );
                    clip_grad_norm_joint(
                        &mut [&mut policy_grad, &mut value_grad],
                        s.max_grad_norm as f32,
                    );
                    self.policy_adam
                        .step(self.policy.params_mut(), &policy_grad, learning_rate);
                }
                self.value_adam
                    .step(self.value.params_mut(), &value_grad, learning_rate);
                epoch_stats.add(
                    policy_out.approx_kl,
                    policy_out.clip_frac,
                    v_loss,
                    policy_out.entropy,
                );
            }
            stats = epoch_stats.mean();
            stats.epochs = epoch + 1;
            if !frozen && exceeds_target_kl(phase.target_kl, stats.approx_kl) {
                break;
            }
        }
        stats
    }
}

/// Whether an update should stop after an epoch whose mean approximate KL
/// was `approx_kl` (CleanRL checks once per epoch).
pub fn exceeds_target_kl(target_kl: Option<f64>, approx_kl: f64) -> bool {
    target_kl.is_some_and(|kl| approx_kl > kl)
}

#[derive(Default)]
struct UpdateStats {
    approx_kl: f64,
    clip_frac: f64,
    value_loss: f64,
    entropy: f64,
    minibatches: usize,
    epochs: usize,
}

impl UpdateStats {
    fn add(&mut self, approx_kl: f32, clip_frac: f32, value_loss: f32, entropy: f32) {
        self.approx_kl += f64::from(approx_kl);
        self.clip_frac += f64::from(clip_frac);
        self.value_loss += f64::from(value_loss);
        self.entropy += f64::from(entropy);
        self.minibatches += 1;
    }

    fn mean(&self) -> UpdateStats {
        let n = self.minibatches.max(1) as f64;
        UpdateStats {
            approx_kl: self.approx_kl / n,
            clip_frac: self.clip_frac / n,
            value_loss: self.value_loss / n,
            entropy: self.entropy / n,
            minibatches: self.minibatches,
            epochs: self.epochs,
        }
    }
}

#[derive(Default)]
struct EpisodeStats {
    returns: f64,
    lengths: f64,
    overflows: f64,
    count: usize,
}

impl EpisodeStats {
    fn add(&mut self, total_reward: f64, length: usize, overflowed: bool) {
        self.returns += total_reward;
        self.lengths += length as f64;
        self.overflows += f64::from(u8::from(overflowed));
        self.count += 1;
    }

    fn mean(&self, sum: f64) -> f64 {
        if self.count == 0 {
            f64::NAN
        } else {
            sum / self.count as f64
        }
    }

    fn mean_return(&self) -> f64 {
        self.mean(self.returns)
    }

    fn mean_length(&self) -> f64 {
        self.mean(self.lengths)
    }

    fn overflow_rate(&self) -> f64 {
        self.mean(self.overflows)
    }
}

/// Zero mean, unit standard deviation (CleanRL adds 1e-8 to the std).
fn normalise(values: &mut [f32]) {
    let centre = mean(values);
    let std = sample_variance(values).sqrt() + 1e-8;
    for v in values {
        *v = (*v - centre) / std;
    }
}

/// 1 − Var(returns − values) / Var(returns): how much of the return the
/// value network explains (NaN when the returns do not vary).
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f64 {
    let returns_f64: Vec<f64> = returns.iter().map(|&r| f64::from(r)).collect();
    let var_returns = population_variance(&returns_f64);
    if var_returns == 0.0 {
        return f64::NAN;
    }
    let residuals: Vec<f64> = values
        .iter()
        .zip(returns)
        .map(|(&v, &r)| f64::from(r - v))
        .collect();
    1.0 - population_variance(&residuals) / var_returns
}
