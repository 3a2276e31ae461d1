//! The sweep's grid: layouts × fill-rate variants × agents (groups), each
//! with θ (override agents only) × policy seeds of tuning cells, in one
//! canonical order.

use anyhow::Context;

use serde::{Deserialize, Serialize};

use super::record::GroupKey;
use crate::agent_kind::{LearnedAgent, SweepAgent};
use crate::ppo::Schedule;
use crate::scenario::{parse_headroom_variant, HeadroomSettings, Scenario};

/// What to sweep; stored with the results, so that a report knows what a
/// complete store holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub layouts: Vec<(String, usize)>,
    pub variants: Vec<String>,
    pub agents: Vec<SweepAgent>,
    pub thetas: Vec<f64>,
    pub seeds: u64,
    /// Env steps per seed of the learned agents' policies when shorter
    /// than their schedules' (`sweep --train-budget`, a quick study);
    /// absent for the scenario's own schedules.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_budget: Option<u64>,
    /// The layouts past the listed ones an undecided answer grows into
    /// (`sizing.grow`); absent when the study keeps to its list.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth: Option<Growth>,
    /// The inflow multipliers a headroom search may try on each group
    /// (`sizing.headroom`); absent when none is searched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headroom: Option<HeadroomSettings>,
}

/// The layouts past a grid's listed ones (docs/sweep.md, "Growing the
/// range"): `NbMp` layouts (the roster's first N containers, cycled) with
/// the presses of the largest listed layout, one container per press more
/// each time, up to a cap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Growth {
    pub presses: usize,
    /// Containers of the largest listed layout.
    pub from: usize,
    /// The most containers a grown layout has: `sizing.max_per_press` per press.
    pub cap: usize,
}

impl Growth {
    /// The grown layout after one of `containers`, with its containers;
    /// none past the cap.
    pub fn after(&self, containers: usize) -> Option<(String, usize)> {
        let next = containers + self.presses;
        (next <= self.cap).then(|| (format!("{next}b{}p", self.presses), next))
    }

    /// Whether `name` of `containers` is one of the grown layouts.
    pub fn holds(&self, name: &str, containers: usize) -> bool {
        containers > self.from
            && containers <= self.cap
            && (containers - self.from).is_multiple_of(self.presses)
            && name == format!("{containers}b{}p", self.presses)
    }

    pub fn max_per_press(&self) -> usize {
        self.cap / self.presses
    }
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
        let layouts: Vec<(String, usize)> = match layouts {
            None => scenario
                .layouts
                .iter()
                .map(|l| (l.name.clone(), l.len()))
                .collect(),
            Some(list) => split(list, "--layouts")?
                .into_iter()
                .map(|name| scenario.layout(name).map(|l| (l.name.clone(), l.len())))
                .collect::<anyhow::Result<_>>()?,
        };
        let variants: Vec<String> = match variants {
            Some("all") => f.variant_names().into_iter().map(String::from).collect(),
            Some(list) => split(list, "--variants")?
                .into_iter()
                .map(|v| scenario.variant(Some(v)).map(|v| v.name))
                .collect::<anyhow::Result<_>>()?,
            None => f.sweep_variants().into_iter().map(String::from).collect(),
        };
        let agents = match agents {
            Some(list) => split(list, "--agents")?
                .into_iter()
                .map(str::parse)
                .collect::<Result<Vec<SweepAgent>, _>>()
                .context("in --agents")?,
            None => f.sweep.agents.clone(),
        };
        let growth = match layouts.iter().max_by_key(|(_, n)| *n) {
            Some((largest, containers)) if f.sizing.grow => {
                let presses = scenario.layout(largest)?.presses;
                Some(Growth {
                    presses,
                    from: *containers,
                    cap: (f.sizing.max_per_press * presses).min(crate::limits::MAX_CONTAINERS),
                })
            }
            _ => None,
        };
        Ok(Self {
            layouts,
            variants,
            agents,
            thetas: f.collision.theta_grid.clone(),
            seeds: f.evaluation.policy_seeds as u64,
            training_budget: None,
            growth,
            headroom: f.sizing.headroom.clone(),
        })
    }

    /// Whether the grid studies layout `name` of `containers`: listed, or grown.
    pub fn holds_layout(&self, name: &str, containers: usize) -> bool {
        self.layouts
            .iter()
            .any(|(listed, n)| listed == name && *n == containers)
            || self
                .growth
                .as_ref()
                .is_some_and(|g| g.holds(name, containers))
    }

    /// Whether the grid studies variant `name`: listed, or one of a listed
    /// variant's headroom multipliers.
    pub fn holds_variant(&self, name: &str) -> bool {
        if self.variants.iter().any(|v| v == name) {
            return true;
        }
        match (parse_headroom_variant(name), &self.headroom) {
            (Some((base, k)), Some(headroom)) => {
                self.variants.iter().any(|v| v == base) && headroom.multipliers().contains(&k)
            }
            _ => false,
        }
    }

    /// Trains the grid's policies with `budget` env steps per seed, if every
    /// learned agent's schedule can be shortened to it (why not, if not).
    pub fn set_training_budget(&mut self, budget: u64, scenario: &Scenario) -> Result<(), String> {
        let learned = self.learned_agents();
        if learned.is_empty() {
            return Err(format!(
                "the grid's agents ({}) include no learned one, so it would train nothing: leave it out",
                self.agents
                    .iter()
                    .map(SweepAgent::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        for agent in learned {
            agent.schedule(scenario).shortened(budget, scenario)?;
        }
        self.training_budget = Some(budget);
        Ok(())
    }

    /// The schedule the grid's policies of `agent` are trained with: the
    /// scenario's, scaled to the grid's training budget if it has one.
    pub fn schedule(&self, agent: LearnedAgent, scenario: &Scenario) -> Schedule {
        let schedule = agent.schedule(scenario);
        match self.training_budget {
            Some(budget) => schedule.with_total_budget(budget),
            None => schedule,
        }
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

    /// Every group, in canonical order: layout, variant, agent.
    pub fn groups(&self) -> Vec<GroupKey> {
        let mut groups = Vec::new();
        for (layout, containers) in &self.layouts {
            for variant in &self.variants {
                for agent in &self.agents {
                    groups.push(GroupKey {
                        layout: layout.clone(),
                        containers: *containers,
                        variant: variant.clone(),
                        agent: *agent,
                    });
                }
            }
        }
        groups
    }

    /// Tuning cells of every listed group.
    pub fn tuning_cells(&self) -> usize {
        self.groups()
            .iter()
            .map(|g| super::plan::tuning_cells(self, g).len())
            .sum()
    }

    /// The grid narrowed to one layout and some of its agents (the inputs
    /// of grown groups are found and made this way).
    pub fn narrowed(&self, layout: (String, usize), agents: Vec<SweepAgent>) -> Grid {
        Grid {
            layouts: vec![layout],
            agents,
            growth: None,
            ..self.clone()
        }
    }
}

/// The names of a comma-separated `flag`, refusing an empty list (which
/// would sweep nothing and look like success) and a repeated name (which
/// would run cells twice).
fn split<'a>(list: &'a str, flag: &str) -> anyhow::Result<Vec<&'a str>> {
    let names: Vec<&str> = list
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    anyhow::ensure!(
        !names.is_empty(),
        "{flag} `{list}`: name at least one, or leave the flag out for the scenario's"
    );
    let mut seen = std::collections::BTreeSet::new();
    if let Some(repeated) = names.iter().find(|n| !seen.insert(**n)) {
        anyhow::bail!("{flag} `{list}`: {repeated} is named twice");
    }
    Ok(names)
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
    /// Groups `index`, `index + count`, … of the canonical order: a group's
    /// tuning decides its evaluation, so a group stays in one shard; every
    /// shard gets a mix of cheap and expensive agents.
    pub fn select(&self, groups: Vec<GroupKey>) -> Vec<GroupKey> {
        groups
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % self.count == self.index)
            .map(|(_, g)| g)
            .collect()
    }
}
