//! The trained seeds of one agent on one layout, as a scenario sees them,
//! and which of them `bunkerlab models` shows.

use std::path::Path;

use super::artifacts::{PolicyMeta, SeedFiles, SeedProblem, TrainingSpec};
use crate::metrics::Metric;

/// A seed in a policy folder against the [`TrainingSpec`] asked for.
#[derive(Debug, Clone)]
pub enum SeedStatus {
    /// Finished, with these settings and this schedule.
    Done(PolicyMeta),
    /// Finished with other settings or another schedule: usable, but not
    /// the model asked for.
    Stale(PolicyMeta),
    /// Finished on another facility, or recording none (why): never used.
    Foreign(String),
    /// Not finished (an interrupted run leaves no metadata).
    Missing,
    /// Its files disagree (why): trained again by `train`, named by `models`.
    Damaged(String),
}

impl SeedStatus {
    pub fn read(dir: &Path, seed: u64, spec: &TrainingSpec) -> Self {
        match SeedFiles::new(dir, seed).check() {
            Ok(meta) => match meta.facility_mismatch(&spec.facility) {
                Some(why) => Self::Foreign(why),
                None if spec.matches(&meta) => Self::Done(meta),
                None => Self::Stale(meta),
            },
            Err(SeedProblem::Absent) => Self::Missing,
            Err(SeedProblem::Damaged(why)) => Self::Damaged(why),
        }
    }
}

/// The status of each seed of a list, in its order.
pub struct SeedStatuses {
    seeds: Vec<(u64, SeedStatus)>,
}

impl SeedStatuses {
    pub fn read(dir: &Path, spec: &TrainingSpec, seeds: impl IntoIterator<Item = u64>) -> Self {
        Self {
            seeds: seeds
                .into_iter()
                .map(|seed| (seed, SeedStatus::read(dir, seed, spec)))
                .collect(),
        }
    }

    /// Seeds 0, 1, … up to the first missing one: the seeds of a folder,
    /// which `bunkerlab train` fills from 0.
    pub fn read_finished(dir: &Path, spec: &TrainingSpec) -> Self {
        let seeds = (0..)
            .map(|seed| (seed, SeedStatus::read(dir, seed, spec)))
            .take_while(|(_, status)| !matches!(status, SeedStatus::Missing))
            .collect();
        Self { seeds }
    }

    pub fn done(&self) -> Vec<u64> {
        self.seeds_where(|status| matches!(status, SeedStatus::Done(_)))
    }

    pub fn stale(&self) -> Vec<u64> {
        self.seeds_where(|status| matches!(status, SeedStatus::Stale(_)))
    }

    pub fn missing(&self) -> Vec<u64> {
        self.seeds_where(|status| matches!(status, SeedStatus::Missing))
    }

    /// The seeds a sweep cannot use: missing, damaged or of another
    /// facility.
    pub fn unusable(&self) -> Vec<u64> {
        self.seeds_where(|status| {
            matches!(
                status,
                SeedStatus::Missing | SeedStatus::Damaged(_) | SeedStatus::Foreign(_)
            )
        })
    }

    /// The damaged seeds with what is wrong with each.
    pub fn damaged(&self) -> Vec<(u64, &str)> {
        self.seeds_with_reason(|status| match status {
            SeedStatus::Damaged(why) => Some(why),
            _ => None,
        })
    }

    /// The seeds of another facility with why each is refused.
    pub fn foreign(&self) -> Vec<(u64, &str)> {
        self.seeds_with_reason(|status| match status {
            SeedStatus::Foreign(why) => Some(why),
            _ => None,
        })
    }

    /// The seeds to train for the spec: every one not done.
    pub fn to_train(&self) -> Vec<u64> {
        self.seeds_where(|status| !matches!(status, SeedStatus::Done(_)))
    }

    /// The seeds whose finished files training them would replace (stale,
    /// damaged or of another facility), which only `--force` allows.
    pub fn to_overwrite(&self) -> Vec<u64> {
        self.seeds_where(|status| !matches!(status, SeedStatus::Done(_) | SeedStatus::Missing))
    }

    /// The metadata of the finished seeds, done or stale, in seed order.
    pub fn into_finished(self) -> Vec<PolicyMeta> {
        self.seeds
            .into_iter()
            .filter_map(|(_, status)| match status {
                SeedStatus::Done(meta) | SeedStatus::Stale(meta) => Some(meta),
                SeedStatus::Missing | SeedStatus::Damaged(_) | SeedStatus::Foreign(_) => None,
            })
            .collect()
    }

    fn seeds_with_reason<'a>(
        &'a self,
        reason: impl Fn(&'a SeedStatus) -> Option<&'a String>,
    ) -> Vec<(u64, &'a str)> {
        self.seeds
            .iter()
            .filter_map(|(seed, status)| Some((*seed, reason(status)?.as_str())))
            .collect()
    }

    fn seeds_where(&self, keep: impl Fn(&SeedStatus) -> bool) -> Vec<u64> {
        self.seeds
            .iter()
            .filter(|(_, status)| keep(status))
            .map(|&(seed, _)| seed)
            .collect()
    }
}

/// The best, median and worst of a set of seeds.
#[derive(Debug, Clone, Copy)]
pub struct SeedRange<'a> {
    pub best: &'a PolicyMeta,
    /// The lower middle for an even count.
    pub median: &'a PolicyMeta,
    pub worst: &'a PolicyMeta,
}

/// The seeds ranked by how they run the facility on their final
/// evaluation: the lowest overflow rate first, then the most volume
/// processed (ties keep the seed order). `bunkerlab models` asks whether a
/// seed is a usable operator, and an overflow stops the line while volume is
/// its throughput; the sweep's paper protocol asks about collisions and
/// ranks by them instead (`decision::select_seeds`, a layer above).
pub fn rank_by_operation(metas: &[PolicyMeta]) -> Option<SeedRange<'_>> {
    let mut ranked: Vec<&PolicyMeta> = metas.iter().collect();
    ranked.sort_by(|a, b| {
        let figures = |m: &PolicyMeta| {
            (
                m.evaluation.mean(Metric::Overflow),
                m.evaluation.mean(Metric::Volume),
            )
        };
        let ((a_overflow, a_volume), (b_overflow, b_volume)) = (figures(a), figures(b));
        a_overflow
            .total_cmp(&b_overflow)
            .then(b_volume.total_cmp(&a_volume))
    });
    Some(SeedRange {
        best: ranked.first()?,
        median: ranked[(ranked.len() - 1) / 2],
        worst: ranked.last()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent_kind::LearnedAgent;
    use crate::ppo::artifacts::write_meta;
    use crate::scenario::Scenario;

    fn meta(seed: u64, overflow: f64, volume: f64) -> PolicyMeta {
        let summary = |mean: f64| serde_json::json!({"mean": mean, "n": 50, "se": 0.0, "std": 0.0});
        serde_json::from_value(serde_json::json!({
            "format": "bunkerlab-policy-v1",
            "crate_version": "0",
            "scenario": "test",
            "training_hash": "",
            "layout": "2b1p",
            "containers": [],
            "observation_size": 0,
            "agent": "ppo-cl",
            "seed": seed,
            "schedule": null,
            "hyperparameters": null,
            "env_steps": 0,
            "wall_time_s": 0.0,
            "evaluation": {"overflow": summary(overflow), "volume": summary(volume)},
        }))
        .unwrap()
    }

    fn seed_of(meta: &PolicyMeta) -> u64 {
        meta.seed
    }

    #[test]
    fn seeds_rank_by_overflow_then_volume_with_ties_in_seed_order() {
        let metas = [
            meta(0, 0.1, 900.0),
            meta(1, 0.0, 800.0),
            meta(2, 0.0, 950.0),
            meta(3, 0.0, 950.0),
            meta(4, 0.2, 1000.0),
        ];
        let range = rank_by_operation(&metas).unwrap();
        let seeds = [range.best, range.median, range.worst].map(seed_of);
        assert_eq!(seeds, [2, 1, 4]);
        // An even count takes the lower middle.
        let range = rank_by_operation(&metas[..4]).unwrap();
        assert_eq!(
            [range.best, range.median, range.worst].map(seed_of),
            [2, 3, 0]
        );
        assert!(rank_by_operation(&[]).is_none());
    }

    #[test]
    fn a_folder_sorts_into_done_stale_foreign_missing_and_damaged_seeds() {
        let scenario = Scenario::embedded();
        let layout = scenario.layout("7b1p").unwrap();
        let schedule = LearnedAgent::PpoCl.schedule(&scenario);
        let spec = TrainingSpec::new(&scenario, &layout, &schedule).unwrap();
        let own = |seed| PolicyMeta {
            training_hash: scenario.training_hash(),
            schedule: serde_json::to_value(&schedule).unwrap(),
            facility: Some(scenario.facility(&layout)),
            ..meta(seed, 0.0, 900.0)
        };
        let other = |seed| PolicyMeta {
            schedule: serde_json::to_value(schedule.with_total_budget(1000)).unwrap(),
            ..own(seed)
        };
        // The same settings on another plant's 7b1p; and a seed from before
        // models recorded their facility.
        let mut plant = scenario.facility(&layout);
        plant.containers[2].mu *= 1.5;
        let foreign = |seed| PolicyMeta {
            facility: Some(plant.clone()),
            ..own(seed)
        };
        let unrecorded = |seed| PolicyMeta {
            facility: None,
            ..own(seed)
        };
        let dir = tempfile::tempdir().unwrap();
        for meta in [
            own(0),
            other(1),
            own(3),
            own(4),
            own(5),
            foreign(7),
            unrecorded(8),
        ] {
            let files = SeedFiles::new(dir.path(), meta.seed);
            let weights = format!("weights of seed {}", meta.seed);
            std::fs::write(&files.weights, &weights).unwrap();
            let meta = PolicyMeta {
                weights_sha256: crate::scenario::sha256_hex(weights.as_bytes()),
                ..meta
            };
            write_meta(&files.meta, &meta).unwrap();
        }
        // Weights removed or changed after their metadata was written.
        std::fs::remove_file(SeedFiles::new(dir.path(), 4).weights).unwrap();
        std::fs::write(SeedFiles::new(dir.path(), 5).weights, "other weights").unwrap();
        // Weights without metadata are an interrupted seed.
        std::fs::write(SeedFiles::new(dir.path(), 6).weights, "half a seed").unwrap();

        let statuses = SeedStatuses::read(dir.path(), &spec, 0..9);
        assert_eq!(statuses.done(), [0, 3]);
        assert_eq!(statuses.stale(), [1]);
        assert_eq!(statuses.missing(), [2, 6]);
        let damaged: Vec<u64> = statuses.damaged().iter().map(|(seed, _)| *seed).collect();
        assert_eq!(damaged, [4, 5]);
        assert!(statuses.damaged()[1]
            .1
            .contains("does not match the digest"));
        let foreign = statuses.foreign();
        assert_eq!(
            foreign.iter().map(|(seed, _)| *seed).collect::<Vec<_>>(),
            [7, 8]
        );
        assert!(
            foreign[0].1.contains("container C1-40 has fill_mu"),
            "{}",
            foreign[0].1
        );
        assert!(
            foreign[1].1.contains("records no facility"),
            "{}",
            foreign[1].1
        );
        assert_eq!(statuses.to_train(), [1, 2, 4, 5, 6, 7, 8]);
        assert_eq!(statuses.to_overwrite(), [1, 4, 5, 7, 8]);
        assert_eq!(statuses.unusable(), [2, 4, 5, 6, 7, 8]);

        let finished = SeedStatuses::read_finished(dir.path(), &spec);
        assert_eq!(finished.stale(), [1]);
        let seeds: Vec<u64> = finished.into_finished().iter().map(seed_of).collect();
        assert_eq!(seeds, [0, 1], "up to the first missing seed");
    }
}
