//! Training seeds end to end: one seed (train, evaluate, write its
//! artifacts), or several in parallel after a warm-up that says how long
//! they should take.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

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

/// What [`train_seeds`] is about to train, and how long it should take here.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingPlan {
    pub agent: LearnedAgent,
    pub layout: String,
    /// The folder of the seeds' files.
    pub dir: PathBuf,
    pub seeds: usize,
    /// Env steps per seed.
    pub budget: u64,
    /// Seeds trained at once: at most one per thread.
    pub at_once: usize,
    /// Env steps per second of one seed's training, measured in a warm-up.
    pub rate: f64,
}

impl TrainingPlan {
    pub fn total_steps(&self) -> u64 {
        self.budget * self.seeds as u64
    }

    /// The expected wall-clock seconds: every seed's steps at the warm-up's
    /// rate, [`TrainingPlan::at_once`] seeds at a time.
    pub fn expected_seconds(&self) -> f64 {
        self.total_steps() as f64 / (self.rate * self.at_once as f64)
    }
}

/// What [`train_seeds`] tells whoever shows its progress (the command line
/// words it and draws bars).
pub trait TrainingProgress: Sync {
    /// Before any seed starts.
    fn planned(&self, plan: &TrainingPlan);
    /// `seed` starts training.
    fn seed_started(&self, seed: u64);
    /// `seed` has trained `steps` env steps, `new` of them since it last
    /// reported.
    fn seed_advanced(&self, seed: u64, steps: u64, new: u64);
    /// `seed` is trained, evaluated and written, with its record.
    fn seed_finished(&self, seed: u64, meta: &PolicyMeta);
    /// Every seed of `plan` is written.
    fn finished(&self, plan: &TrainingPlan);
}

/// Trains `seeds` of `agent` on `layout` into `dir`, in parallel, after a
/// warm-up that measures how fast one seed trains here.
pub fn train_seeds(
    scenario: &Scenario,
    layout: &Layout,
    agent: LearnedAgent,
    schedule: &Schedule,
    seeds: &[u64],
    dir: &Path,
    progress: &dyn TrainingProgress,
) -> anyhow::Result<()> {
    if seeds.is_empty() {
        return Ok(());
    }
    let plan = TrainingPlan {
        agent,
        layout: layout.name.clone(),
        dir: dir.to_path_buf(),
        seeds: seeds.len(),
        budget: schedule.total_budget(),
        at_once: seeds.len().min(rayon::current_num_threads()).max(1),
        rate: warm_up_rate(scenario, layout, schedule)?,
    };
    progress.planned(&plan);
    seeds.par_iter().try_for_each(|&seed| {
        progress.seed_started(seed);
        let mut last = 0;
        let job = TrainJob {
            scenario,
            layout,
            agent,
            schedule: schedule.clone(),
            seed,
        };
        let meta = job.run(dir, |steps| {
            progress.seed_advanced(seed, steps, steps - last);
            last = steps;
        })?;
        progress.seed_finished(seed, &meta);
        anyhow::Ok(())
    })?;
    progress.finished(&plan);
    Ok(())
}

/// Env steps per second of one seed's training on this machine, from a
/// warm-up of one rollout batch per phase (nothing is written).
fn warm_up_rate(scenario: &Scenario, layout: &Layout, schedule: &Schedule) -> anyhow::Result<f64> {
    let batch = (scenario.file.ppo.num_envs * scenario.file.ppo.num_steps) as u64;
    let steps = (batch * schedule.phases.len() as u64).min(schedule.total_budget());
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let start = Instant::now();
    let trainer = Trainer::new(Arc::new(layout.clone()), config, &scenario.file.ppo, 0);
    trainer.train(&schedule.with_total_budget(steps), |_| {});
    Ok(steps as f64 / start.elapsed().as_secs_f64().max(1e-9))
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;

    #[test]
    fn the_expected_time_is_every_step_at_the_warm_ups_rate_in_parallel() {
        let plan = TrainingPlan {
            agent: LearnedAgent::PpoCl,
            layout: "2b1p".into(),
            dir: PathBuf::from("models/2b1p/ppo-cl"),
            seeds: 3,
            budget: 1_000,
            at_once: 2,
            rate: 500.0,
        };
        assert_eq!(plan.total_steps(), 3_000);
        assert_eq!(plan.expected_seconds(), 3.0);
    }

    /// Every report, as text, in order per seed.
    #[derive(Default)]
    struct Recorded(Mutex<Vec<String>>);

    impl Recorded {
        fn push(&self, event: String) {
            self.0.lock().unwrap().push(event);
        }
    }

    impl TrainingProgress for Recorded {
        fn planned(&self, plan: &TrainingPlan) {
            self.push(format!("planned {} × {}", plan.seeds, plan.budget));
        }
        fn seed_started(&self, seed: u64) {
            self.push(format!("{seed} started"));
        }
        fn seed_advanced(&self, seed: u64, steps: u64, new: u64) {
            self.push(format!("{seed} at {steps} (+{new})"));
        }
        fn seed_finished(&self, seed: u64, meta: &PolicyMeta) {
            self.push(format!("{seed} finished as seed {}", meta.seed));
        }
        fn finished(&self, plan: &TrainingPlan) {
            self.push(format!("finished {}", plan.seeds));
        }
    }

    #[test]
    fn seeds_train_into_their_folder_reporting_each_step() {
        let scenario = Scenario::embedded();
        let layout = scenario.layout("2b1p").unwrap();
        let batch = (scenario.file.ppo.num_envs * scenario.file.ppo.num_steps) as u64;
        let schedule = LearnedAgent::PpoCl
            .schedule(&scenario)
            .with_total_budget(3 * batch);
        let dir = tempfile::tempdir().unwrap();
        let recorded = Recorded::default();
        let train = |seeds: &[u64]| {
            train_seeds(
                &scenario,
                &layout,
                LearnedAgent::PpoCl,
                &schedule,
                seeds,
                dir.path(),
                &recorded,
            )
        };
        train(&[]).unwrap();
        assert!(recorded.0.lock().unwrap().is_empty(), "no seed, no plan");
        train(&[4, 9]).unwrap();
        let events = recorded.0.into_inner().unwrap();
        assert_eq!(
            events.first().unwrap(),
            &format!("planned 2 × {}", 3 * batch)
        );
        assert_eq!(events.last().unwrap(), "finished 2");
        for seed in [4, 9] {
            let of_seed: Vec<&String> = events
                .iter()
                .filter(|e| e.starts_with(&format!("{seed} ")))
                .collect();
            assert_eq!(of_seed.first().unwrap().as_str(), format!("{seed} started"));
            assert_eq!(
                of_seed.last().unwrap().as_str(),
                format!("{seed} finished as seed {seed}")
            );
            let advanced: Vec<(u64, u64)> = of_seed[1..of_seed.len() - 1]
                .iter()
                .map(|e| {
                    let (steps, new) = e
                        .strip_prefix(&format!("{seed} at "))
                        .unwrap()
                        .split_once(" (+")
                        .unwrap();
                    (
                        steps.parse().unwrap(),
                        new.trim_end_matches(')').parse().unwrap(),
                    )
                })
                .collect();
            // Whole rollout batches, so a phase may overrun its share a little.
            let trained = advanced.last().unwrap().0;
            assert!(
                trained >= 3 * batch && trained.is_multiple_of(batch),
                "{trained}"
            );
            assert_eq!(advanced.iter().map(|(_, new)| new).sum::<u64>(), trained);
            assert!(SeedFiles::new(dir.path(), seed).check().is_ok());
        }
    }
}
