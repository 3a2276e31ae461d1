//! What a sweep stores and a report reads: one record per finished episode,
//! plus sample traces. Reports are built from these alone.

use serde::{Deserialize, Serialize};

use crate::agent_kind::SweepAgent;
use crate::facility::ContainerSpec;
use crate::metrics::Metric;

/// One cell of the grid: an agent (at a threshold, for override agents) and
/// a policy seed, on a layout under a fill-rate variant. A cell runs the
/// scenario's `evaluation.rollouts` episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellKey {
    pub layout: String,
    /// Containers of the layout (the sizing axis).
    pub containers: usize,
    pub variant: String,
    pub agent: SweepAgent,
    /// The override threshold θ, for `ppo-cl-cm` and `*+cm` agents only.
    pub theta: Option<f64>,
    /// Training seed of a learned agent; for rule-based agents the index of
    /// an evaluation group with its own episodes, so every agent has the
    /// same number of seeds.
    pub seed: u64,
}

impl CellKey {
    /// A stable text key, e.g. `12b1p/nominal/ppo-cl-cm/theta=0.05/seed=3`.
    pub fn id(&self) -> String {
        let theta = self.theta.map_or(String::new(), |t| format!("/theta={t}"));
        format!(
            "{}/{}/{}{theta}/seed={}",
            self.layout, self.variant, self.agent, self.seed
        )
    }
}

/// One finished evaluation episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub cell: CellKey,
    /// 0-based rollout within the cell.
    pub rollout: usize,
    /// The facility's episode index (shared by all agents: common random numbers).
    pub episode: u64,
    /// Values in [`Metric::ALL`] order (NaN where undefined).
    pub metrics: Vec<f64>,
    pub valid_per_container: Vec<usize>,
    pub invalid_per_container: Vec<usize>,
}

impl EpisodeRecord {
    pub fn metric(&self, metric: Metric) -> f64 {
        let index = Metric::ALL
            .iter()
            .position(|&m| m == metric)
            .expect("every metric is in ALL");
        self.metrics[index]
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
    pub episodes: Vec<EpisodeRecord>,
    pub traces: Vec<TraceRecord>,
}
