//! The sweep's grid: layouts × fill-rate variants × agents × θ (override
//! agents only) × policy seeds, in one canonical order.

use anyhow::Context;

use super::record::CellKey;
use crate::agent_kind::{LearnedAgent, SweepAgent};
use crate::scenario::Scenario;

/// What to sweep.
#[derive(Debug, Clone)]
pub struct Grid {
    pub layouts: Vec<(String, usize)>,
    pub variants: Vec<String>,
    pub agents: Vec<SweepAgent>,
    pub thetas: Vec<f64>,
    pub seeds: u64,
}

impl Grid {
    /// The scenario's grid, narrowed by optional comma-separated lists.
    pub fn from_scenario(
        scenario: &Scenario,
        layouts: Option<&str>,
        variants: Option<&str>,
        agents: Option<&str>,
    ) -> anyhow::Result<Self> {
        let f = &scenario.file;
        let layouts = match layouts {
            None => scenario
                .layouts
                .iter()
                .map(|l| (l.name.clone(), l.len()))
                .collect(),
            Some(list) => split(list)
                .map(|name| scenario.layout(name).map(|l| (l.name.clone(), l.len())))
                .collect::<anyhow::Result<_>>()?,
        };
        let variants: Vec<String> = match variants {
            Some("all") => f.variants.iter().map(|v| v.name.clone()).collect(),
            Some(list) => split(list)
                .map(|v| scenario.variant(Some(v)).map(|v| v.name))
                .collect::<anyhow::Result<_>>()?,
            None if f.sweep.variants.is_empty() => {
                f.variants.iter().map(|v| v.name.clone()).collect()
            }
            None => f.sweep.variants.clone(),
        };
        let agents = match agents {
            Some(list) => split(list)
                .map(str::parse)
                .collect::<Result<Vec<SweepAgent>, _>>()
                .context("in --agents")?,
            None => f.sweep.agents.clone(),
        };
        Ok(Self {
            layouts,
            variants,
            agents,
            thetas: f.collision.theta_grid.clone(),
            seeds: f.evaluation.policy_seeds as u64,
        })
    }

    /// The learned agents whose policies the grid needs.
    pub fn learned_agents(&self) -> Vec<LearnedAgent> {
        LearnedAgent::ALL
            .into_iter()
            .filter(|&agent| self.agents.iter().any(|a| a.learned() == Some(agent)))
            .collect()
    }

    pub fn uses_override(&self) -> bool {
        self.agents.iter().any(|a| a.uses_override())
    }

    /// Every cell, in canonical order: layout, variant, agent, θ, seed.
    pub fn cells(&self) -> Vec<CellKey> {
        let mut cells = Vec::new();
        for (layout, containers) in &self.layouts {
            for variant in &self.variants {
                for agent in &self.agents {
                    let thetas: Vec<Option<f64>> = if agent.uses_override() {
                        self.thetas.iter().copied().map(Some).collect()
                    } else {
                        vec![None]
                    };
                    for theta in thetas {
                        for seed in 0..self.seeds {
                            cells.push(CellKey {
                                layout: layout.clone(),
                                containers: *containers,
                                variant: variant.clone(),
                                agent: *agent,
                                theta,
                                seed,
                            });
                        }
                    }
                }
            }
        }
        cells
    }
}

fn split(list: &str) -> impl Iterator<Item = &str> {
    list.split(',').map(str::trim).filter(|s| !s.is_empty())
}

/// `--shard K/N`: shard K (0-based, as Slurm's `SLURM_ARRAY_TASK_ID` with
/// `--array=0-(N-1)`) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;

    fn from_str(text: &str) -> anyhow::Result<Self> {
        let bad = || format!("--shard `{text}`: use K/N with 0 <= K < N, e.g. 0/4");
        let (k, n) = text.split_once('/').with_context(bad)?;
        let (index, count): (usize, usize) = (
            k.trim().parse().with_context(bad)?,
            n.trim().parse().with_context(bad)?,
        );
        anyhow::ensure!(count >= 1 && index < count, "{}", bad());
        Ok(Self { index, count })
    }
}

impl Shard {
    /// Cells `index`, `index + count`, … of the canonical order: every shard
    /// gets a mix of cheap and expensive cells.
    pub fn select(&self, cells: Vec<CellKey>) -> Vec<CellKey> {
        cells
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % self.count == self.index)
            .map(|(_, c)| c)
            .collect()
    }
}
