//! Training one seed end to end: train, evaluate, write its artifacts.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use super::artifacts::{
    file_sha256, save_weights, write_log, write_meta, PolicyMeta, SeedFiles, POLICY_FORMAT,
};
use super::{Schedule, Trainer};
use crate::agent::PpoPolicy;
use crate::agent_kind::LearnedAgent;
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::metrics::EpisodeSummaries;
use crate::rng::derive_seed;
use crate::scenario::Scenario;
use crate::sim::EnvConfig;

/// What to train.
pub struct TrainJob<'a> {
    pub scenario: &'a Scenario,
    pub layout: &'a Layout,
    pub agent: LearnedAgent,
    pub schedule: Schedule,
    pub seed: u64,
}

/// The episodes every trained seed is scored on (its metadata's
/// `evaluation`); `bunkerlab models` runs the rule-based agents on the same.
pub fn final_evaluation(
    scenario: &Scenario,
    layout: Arc<Layout>,
    config: Arc<EnvConfig>,
) -> Evaluation {
    Evaluation {
        layout,
        config,
        root_seed: derive_seed(scenario.file.seed, "train-evaluation", 0),
        safety_margin: scenario.file.evaluation.safety_margin,
    }
}

/// The episodes of the checkpoint evaluations during training (other
/// episodes than the final evaluation's, the same for every seed).
pub fn checkpoint_evaluation(
    scenario: &Scenario,
    layout: Arc<Layout>,
    config: Arc<EnvConfig>,
) -> Evaluation {
    Evaluation {
        root_seed: derive_seed(scenario.file.seed, "train-checkpoint", 0),
        ..final_evaluation(scenario, layout, config)
    }
}

impl TrainJob<'_> {
    /// Trains, evaluates deterministically on the scenario's evaluation
    /// episodes, and writes the seed's files into `dir` (JSON last).
    pub fn run(&self, dir: &Path, progress: impl FnMut(u64)) -> anyhow::Result<PolicyMeta> {
        let start = Instant::now();
        let s = self.scenario;
        let layout = Arc::new(self.layout.clone());
        let variant = s.variant(None)?;
        let config = Arc::new(s.env_config(&variant));
        let root = derive_seed(
            s.file.seed,
            &format!("train-{}", self.agent.name()),
            self.seed,
        );
        let checkpoints = checkpoint_evaluation(s, layout.clone(), config.clone());
        let trained = Trainer::new(layout.clone(), config.clone(), &s.file.ppo, root)
            .with_checkpoints(checkpoints)
            .train(&self.schedule, progress);

        let network = Arc::new(trained.policy.clone());
        let policy = PpoPolicy::new(self.agent.name().to_string(), network, false);
        let evaluation = final_evaluation(s, layout.clone(), config);
        let episodes = evaluation.run(&policy, 0..s.file.ppo.eval_episodes);
        let meta = PolicyMeta {
            format: POLICY_FORMAT.to_string(),
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: s.file.name.clone(),
            training_hash: s.training_hash(),
            layout: layout.name.clone(),
            containers: layout.containers.iter().map(|k| k.name.clone()).collect(),
            observation_size: layout.observation_size(),
            agent: self.agent.name().to_string(),
            seed: self.seed,
            schedule: serde_json::to_value(&self.schedule)?,
            hyperparameters: serde_json::to_value(&s.file.ppo)?,
            env_steps: trained.log.last().map_or(0, |r| r.env_steps),
            wall_time_s: start.elapsed().as_secs_f64(),
            evaluation: EpisodeSummaries::of(&episodes),
            checkpoints: trained.checkpoints.clone(),
            weights_sha256: String::new(),
            facility: Some(s.facility(&layout)),
        };
        let files = SeedFiles::new(dir, self.seed);
        write_log(&files.log, &trained.log)?;
        crate::io::write_atomic(
            &files.curve,
            super::curve::learning_curve_svg(&meta, &trained.log)?.as_bytes(),
        )?;
        save_weights(&files.weights, &trained.policy, &trained.value, &meta)?;
        let meta = PolicyMeta {
            weights_sha256: file_sha256(&files.weights)?,
            ..meta
        };
        write_meta(&files.meta, &meta)?;
        Ok(meta)
    }
}
