//! What a sweep stores and a report reads: one record per finished episode,
//! plus sample traces. Reports are built from these alone.

use serde::{Deserialize, Serialize};

use crate::agent_kind::SweepAgent;
use crate::facility::ContainerSpec;
use crate::metrics::{Metric, ShiftMetrics};

/// What a cell's shifts are for (docs/sweep.md, "Tuning and evaluation").
/// Tuning and evaluation shifts come from disjoint random streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "stage", content = "batch")]
pub enum Stage {
    /// The grid: every θ and seed on the same `evaluation.rollouts` tuning
    /// shifts, from which θ\* is chosen, the race starts and the published
    /// protocol's tables are made.
    Tuning,
    /// Round `r` (from 1) of the race for the deployed policy: the
    /// candidates still in it on the next common tuning shifts.
    Race(usize),
    /// Batch `k` of the sequential evaluation of the deployed policy.
    Deployed(usize),
    /// Batch `k` of the sequential evaluation of the trained seeds as a
    /// population: shift `j` of the batch runs seed `j mod policy_seeds`.
    Population(usize),
    /// Batch `k` of an override agent's deployed policy with the override
    /// switched off, on the shifts of `Deployed(k)`: what the override does
    /// to one policy, paired shift by shift.
    WithoutOverride(usize),
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Tuning => "tuning",
            Stage::Race(_) => "race",
            Stage::Deployed(_) => "deployed",
            Stage::Population(_) => "population",
            Stage::WithoutOverride(_) => "without_override",
        }
    }

    /// The evaluation batch; `None` for tuning.
    pub fn batch(self) -> Option<usize> {
        match self {
            Stage::Tuning => None,
            Stage::Race(k)
            | Stage::Deployed(k)
            | Stage::Population(k)
            | Stage::WithoutOverride(k) => Some(k),
        }
    }

    /// From the store's `stage` and `batch` columns.
    pub fn from_parts(name: &str, batch: Option<usize>) -> Option<Stage> {
        match (name, batch) {
            ("tuning", None) => Some(Stage::Tuning),
            ("race", Some(k)) if k >= 1 => Some(Stage::Race(k)),
            ("deployed", Some(k)) => Some(Stage::Deployed(k)),
            ("population", Some(k)) => Some(Stage::Population(k)),
            ("without_override", Some(k)) => Some(Stage::WithoutOverride(k)),
            _ => None,
        }
    }
}

/// One cell: an agent (at a threshold, for override agents) and a policy
/// seed, on a layout under a fill-rate variant, for one [`Stage`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellKey {
    pub stage: Stage,
    pub layout: String,
    /// Containers of the layout (the sizing axis).
    pub containers: usize,
    pub variant: String,
    pub agent: SweepAgent,
    /// The override threshold θ, for `ppo-cl+cm` and `*+cm` agents only.
    pub theta: Option<f64>,
    /// Training seed of a learned agent; 0 for any other.
    pub seed: u64,
}

impl CellKey {
    /// A stable text key, e.g. `tuning/12b1p/nominal/ppo-cl+cm/theta=0.05/seed=3`
    /// or `deployed-2/12b1p/nominal/ppo-cl/seed=7`.
    pub fn id(&self) -> String {
        let theta = self.theta.map_or(String::new(), |t| format!("/theta={t}"));
        let stage = match self.stage.batch() {
            None => self.stage.name().to_string(),
            Some(k) => format!("{}-{k}", self.stage.name()),
        };
        format!(
            "{stage}/{}/{}/{}{theta}/seed={}",
            self.layout, self.variant, self.agent, self.seed
        )
    }

    /// The (layout, variant, agent) group the cell belongs to.
    pub fn group(&self) -> GroupKey {
        GroupKey {
            layout: self.layout.clone(),
            containers: self.containers,
            variant: self.variant.clone(),
            agent: self.agent,
        }
    }
}

/// An agent on a layout under a variant: the unit of θ\* and seed choice,
/// of sequential evaluation and of sharding.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct GroupKey {
    pub layout: String,
    pub containers: usize,
    pub variant: String,
    pub agent: SweepAgent,
}

impl GroupKey {
    /// The group's cell of `stage` at `theta` with `seed`.
    pub fn cell(&self, stage: Stage, theta: Option<f64>, seed: u64) -> CellKey {
        CellKey {
            stage,
            layout: self.layout.clone(),
            containers: self.containers,
            variant: self.variant.clone(),
            agent: self.agent,
            theta,
            seed,
        }
    }
}

/// One finished evaluation episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub cell: CellKey,
    /// 0-based rollout within the cell.
    pub rollout: usize,
    /// The shift's index in its stage's stream (shared by all agents: common
    /// random numbers).
    pub episode: u64,
    /// The facility's seed of the shift (its fill noise and initial volumes).
    pub shift_seed: u64,
    /// Values in [`Metric::ALL`] order (NaN where undefined).
    pub metrics: Vec<f64>,
    pub valid_per_container: Vec<usize>,
    pub invalid_per_container: Vec<usize>,
    /// Seconds each press of the layout pressed within the shift, by index.
    pub busy_seconds_per_press: Vec<f64>,
}

impl EpisodeRecord {
    pub fn metric(&self, metric: Metric) -> f64 {
        self.metrics
            .get(metric.index())
            .copied()
            .unwrap_or(f64::NAN)
    }
}

impl ShiftMetrics for EpisodeRecord {
    fn metric(&self, metric: Metric) -> f64 {
        EpisodeRecord::metric(self, metric)
    }
}

/// A container as a trace plot needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceContainer {
    pub name: String,
    pub hi: f64,
    pub lo: f64,
    pub capacity: f64,
}

impl From<&ContainerSpec> for TraceContainer {
    fn from(k: &ContainerSpec) -> Self {
        Self {
            name: k.name.clone(),
            hi: k.hi,
            lo: k.lo,
            capacity: k.capacity,
        }
    }
}

/// The volumes of one episode, step by step (state after each step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceRecord {
    pub cell: CellKey,
    pub containers: Vec<TraceContainer>,
    /// `volumes[t][i]`: container `i` after step `t + 1`.
    pub volumes: Vec<Vec<f64>>,
}

/// Everything a report is built from: what a result store holds, read back
/// whole (episodes in canonical order, by cell id, then rollout).
#[derive(Debug, Clone)]
pub struct SweepResults {
    pub scenario: crate::scenario::Scenario,
    /// The grid the sweep was made for: what a complete store holds.
    pub grid: super::grid::Grid,
    pub episodes: Vec<EpisodeRecord>,
    pub traces: Vec<TraceRecord>,
    /// How the training of the evaluated policies ended (empty without
    /// learned agents).
    pub training: Vec<crate::ppo::convergence::TrainingConvergence>,
    /// The inputs the last run lacked to grow the range (docs/sweep.md,
    /// "Growing the range").
    pub growth_missing: Vec<super::growth::MissingForGrowth>,
    /// The θ-by-hour studies run so far (docs/theta-by-hour.md, "In a
    /// sweep"), in the order they finished.
    pub theta_by_hour: Vec<super::theta_hour::ThetaHourStudy>,
}
