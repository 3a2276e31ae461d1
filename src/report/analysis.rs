//! The statistics a report shows (docs/sweep.md): per-configuration
//! figures with the interval right for each kind of figure
//! ([`crate::decision::figure`]), the published protocol's seed tables, and
//! the sizing answers from the sequential evaluation
//! ([`crate::decision::recommend_size`]).
//!
//! Rules the report states and tests pin down:
//! - **Configurations**: tuning configurations (every θ of every agent over
//!   all seeds' tuning shifts) feed the threshold study and the published
//!   protocol; evaluation configurations (an agent's deployed policy, or its
//!   seeds as a population, on fresh shifts) feed every other table, chart
//!   and the sizing.
//! - **Published protocol**: θ\* by the lowest CV% of collision steps; each
//!   seed scored by its mean collision steps over its rollouts; the best
//!   seed has the lowest score (ties: smaller seed), the median seed is the
//!   median of the other seeds (for an even count the lower middle one).

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::agent_kind::SweepAgent;
use crate::decision::{
    cost_figure, figure, select, select_seeds, Candidate, CostFigure, SeedChoice, SeedScore,
};
use crate::metrics::Metric;
use crate::ppo::convergence::TrainingConvergence;
use crate::report::costs::{variant_costs, CostRow};
use crate::report::headroom::{variant_headroom, Headroom};
use crate::report::order::Order;
use crate::report::override_effect::{override_effects, OverrideEffect};
use crate::report::press_time::{press_times, PressTime};
use crate::report::sizing::{variant_sizing, AgentSizing};
use crate::report::theta_range::{theta_ranges, ThetaRange};
use crate::rng::derive_seed;
use crate::scenario::{Scenario, ThetaCriterion};
use crate::stats::{summarize, ConfidenceInterval, Summary};
use crate::sweep::growth::range_end;
use crate::sweep::plan::Completeness;
use crate::sweep::theta_hour::ThetaHourStudy;
use crate::sweep::{
    Answer, CellKey, EpisodeRecord, Grid, GroupKey, GroupStatus, MissingForGrowth, Stage,
    SweepResults,
};

/// A metric over the episodes of one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricAnalysis {
    /// Per-shift values (mean ± std, CV).
    pub summary: Summary,
    /// The figure: the rate, pooled ratio or mean ([`figure`]).
    pub estimate: f64,
    /// Its 95% interval, of the kind right for the figure.
    pub ci: ConfidenceInterval,
}

/// One cell (a seed) of a configuration: every metric over its rollouts.
#[derive(Debug, Clone, PartialEq)]
pub struct CellAnalysis {
    pub seed: u64,
    pub rollouts: usize,
    /// In [`Metric::ALL`] order.
    pub metrics: Vec<Summary>,
}

impl CellAnalysis {
    pub fn metric(&self, metric: Metric) -> &Summary {
        &self.metrics[metric.index()]
    }
}

/// A configuration of one variant: a (layout, agent, θ) over every seed's
/// tuning shifts, or an agent's answer on a layout over its evaluation shifts.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigAnalysis {
    pub layout: String,
    pub containers: usize,
    pub presses: usize,
    pub agent: SweepAgent,
    pub theta: Option<f64>,
    /// `None` for a tuning configuration.
    pub answer: Option<Answer>,
    pub episodes: usize,
    /// In [`Metric::ALL`] order, over every episode of every seed.
    pub metrics: Vec<MetricAnalysis>,
    /// Tuning: this θ is the published protocol's θ\* (lowest CV%).
    pub protocol_theta_star: bool,
    /// Tuning: this θ is the sweep's θ\*, the one its plan chose (by
    /// `sweep.theta_star`) and evaluated.
    pub theta_star: bool,
    /// Sorted by seed.
    pub cells: Vec<CellAnalysis>,
    pub seeds: Option<SeedChoice>,
    /// Σ higher-peak hits / Σ lower-peak hits; `NaN` without a lower hit.
    pub peak_ratio: f64,
    /// Valid empties per container per episode.
    pub empties_per_container: f64,
    /// Lost requests per container per episode.
    pub invalid_per_container: f64,
    /// The configuration's figures as a tuning choice sees them.
    pub candidate: Candidate,
    /// Each press's time, for an evaluation of a layout of several presses.
    pub press_times: Vec<PressTime>,
    /// The deployed policy's cost, when the scenario has `[costs]`.
    pub cost: Option<CostFigure>,
}

impl ConfigAnalysis {
    pub fn metric(&self, metric: Metric) -> &MetricAnalysis {
        &self.metrics[metric.index()]
    }

    /// The published protocol's configuration of its agent: θ\* (lowest
    /// CV%) of an override agent, the only tuning one of any other.
    pub fn is_protocol(&self) -> bool {
        self.answer.is_none() && (self.theta.is_none() || self.protocol_theta_star)
    }

    fn cell(&self, seed: u64) -> Option<&CellAnalysis> {
        self.cells.iter().find(|c| c.seed == seed)
    }

    /// The best seed's cell.
    pub fn best_seed(&self) -> Option<&CellAnalysis> {
        self.cell(self.seeds?.best)
    }

    /// The median seed's cell.
    pub fn median_seed(&self) -> Option<&CellAnalysis> {
        self.cell(self.seeds?.median?)
    }

    /// The deployed seed of an evaluation configuration of a learned agent.
    pub fn deployed_seed(&self) -> Option<u64> {
        (self.answer == Some(Answer::Deployed) && self.agent.learned().is_some())
            .then(|| self.cells.first().map(|c| c.seed))
            .flatten()
    }
}

/// A layout as the report lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayoutSize {
    pub name: String,
    pub containers: usize,
}

/// Everything the report says about one fill-rate variant.
#[derive(Debug, Clone, PartialEq)]
pub struct VariantAnalysis {
    pub name: String,
    /// The roster's volume unit, which the tables and charts name.
    pub volume_unit: String,
    /// By container count, then name.
    pub layouts: Vec<LayoutSize>,
    /// In [`SweepAgent`] order.
    pub agents: Vec<SweepAgent>,
    /// By layout, agent, answer (tuning first), θ.
    pub configs: Vec<ConfigAnalysis>,
    /// Per agent, its deployed answer then (learned agents) its population.
    pub sizing: Vec<AgentSizing>,
    /// What the override does to one policy, per layout and override agent.
    pub override_effects: Vec<OverrideEffect>,
    /// The thresholds alike θ\*, per layout and override agent.
    pub theta_ranges: Vec<ThetaRange>,
    /// Every deployed policy's cost, when the scenario has `[costs]`.
    pub costs: Vec<CostRow>,
    /// The inflow each layout holds its targets at, when the scenario has
    /// `[sizing.headroom]`.
    pub headroom: Vec<Headroom>,
    /// θ by hour against the best constant θ, per layout and override
    /// agent, when the scenario has `[sweep.theta_by_hour]`.
    pub theta_by_hour: Vec<ThetaHourStudy>,
}

impl VariantAnalysis {
    /// An agent's evaluation configuration for `answer` on `layout`; a
    /// rule's population is its deployed evaluation.
    pub fn evaluated(
        &self,
        layout: &str,
        agent: SweepAgent,
        answer: Answer,
    ) -> Option<&ConfigAnalysis> {
        let answer = if agent.learned().is_some() {
            answer
        } else {
            Answer::Deployed
        };
        self.configs
            .iter()
            .find(|c| c.layout == layout && c.agent == agent && c.answer == Some(answer))
    }

    /// The deployed policy's evaluation: what the tables and charts show.
    pub fn reported(&self, layout: &str, agent: SweepAgent) -> Option<&ConfigAnalysis> {
        self.evaluated(layout, agent, Answer::Deployed)
    }

    /// Every deployed policy's evaluation, in layout then agent order.
    pub fn deployed_configs(&self) -> impl Iterator<Item = &ConfigAnalysis> + '_ {
        self.layouts.iter().flat_map(move |layout| {
            self.agents
                .iter()
                .filter_map(move |&agent| self.reported(&layout.name, agent))
        })
    }

    /// The published protocol's configuration of `agent` on `layout`.
    pub fn protocol(&self, layout: &str, agent: SweepAgent) -> Option<&ConfigAnalysis> {
        self.configs
            .iter()
            .find(|c| c.layout == layout && c.agent == agent && c.is_protocol())
    }

    /// Every θ of an override agent on a layout (tuning shifts), ascending.
    pub fn theta_curve<'a>(
        &'a self,
        layout: &'a str,
        agent: SweepAgent,
    ) -> impl Iterator<Item = &'a ConfigAnalysis> + 'a {
        self.configs.iter().filter(move |c| {
            c.layout == layout && c.agent == agent && c.answer.is_none() && c.theta.is_some()
        })
    }

    /// Agents with an override threshold.
    pub fn override_agents(&self) -> Vec<SweepAgent> {
        self.agents
            .iter()
            .copied()
            .filter(|agent| agent.uses_override())
            .collect()
    }

    /// The thresholds alike θ\* of `agent` on `layout`.
    pub fn theta_range(&self, layout: &str, agent: SweepAgent) -> Option<&ThetaRange> {
        self.theta_ranges
            .iter()
            .find(|r| r.layout == layout && r.agent == agent)
    }

    pub fn sizing_of(&self, agent: SweepAgent, answer: Answer) -> Option<&AgentSizing> {
        self.sizing
            .iter()
            .find(|s| s.agent == agent && s.answer == answer)
    }
}

/// The statistics of a whole sweep, variants in scenario order.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub variants: Vec<VariantAnalysis>,
    /// Distinct cells among the episodes.
    pub cells: usize,
    pub episodes: usize,
    pub completeness: Completeness,
    /// Policy seeds per learned agent and layout.
    pub policy_seeds: u64,
    /// How the evaluated policies' training ended, per layout and agent.
    pub training: Vec<TrainingConvergence>,
}

impl Analysis {
    /// Summarises `episodes` of a sweep over `grid`; bootstrap streams
    /// derive from the scenario seed and the configuration, so the result
    /// does not depend on record order. The groups' statuses are `known`
    /// (from the sweep that just ran) or worked out from the records.
    pub fn new(
        scenario: &Scenario,
        grid: &Grid,
        episodes: &[EpisodeRecord],
        growth_missing: &[MissingForGrowth],
        known: Option<&BTreeMap<GroupKey, GroupStatus>>,
    ) -> Analysis {
        let order = Order::new(scenario);
        let mut sorted: Vec<&EpisodeRecord> = episodes.iter().collect();
        sorted.sort_by(|a, b| {
            order
                .cell(&a.cell, &b.cell)
                .then(a.rollout.cmp(&b.rollout))
                .then(a.episode.cmp(&b.episode))
        });
        let cells = sorted
            .chunk_by(|a, b| order.cell(&a.cell, &b.cell).is_eq())
            .count();
        let statuses = match known {
            Some(statuses) => statuses.clone(),
            None => crate::sweep::plan::statuses(scenario, grid, &sorted, growth_missing),
        };
        let completeness = Completeness::of(grid, &statuses);
        let variants = grid
            .variants
            .iter()
            .map(|variant| {
                // A configuration is the grid's tuning or an answer's
                // evaluation; race rounds and runs without the override
                // are read through the plan's choice and the override's
                // paired measure.
                let all: Vec<&EpisodeRecord> = sorted
                    .iter()
                    .copied()
                    .filter(|r| &r.cell.variant == variant)
                    .collect();
                let records: Vec<&EpisodeRecord> = all
                    .iter()
                    .copied()
                    .filter(|r| r.cell.stage == Stage::Tuning || Answer::of(r.cell.stage).is_some())
                    .collect();
                let mut analysis = analyse_variant(scenario, variant, &order, &records, &statuses);
                analysis.sizing =
                    sizing_with_range_ends(grid, &statuses, growth_missing, &analysis);
                analysis.override_effects = override_effects(scenario, &all);
                analysis.theta_ranges = theta_ranges(scenario, &all, &analysis.sizing);
                analysis.costs = variant_costs(&analysis);
                analysis.headroom = variant_headroom(scenario, grid, &statuses, variant);
                analysis
            })
            .collect();
        Analysis {
            variants,
            cells,
            episodes: episodes.len(),
            completeness,
            policy_seeds: grid.seeds,
            training: Vec::new(),
        }
    }

    /// The statistics of a store's results, with its policies' training;
    /// the groups' statuses `known`, or worked out.
    pub fn of(results: &SweepResults, known: Option<&BTreeMap<GroupKey, GroupStatus>>) -> Analysis {
        Analysis::new(
            &results.scenario,
            &results.grid,
            &results.episodes,
            &results.growth_missing,
            known,
        )
        .with_training(&results.training)
        .with_theta_by_hour(&results.theta_by_hour)
    }

    /// With how the evaluated policies' training ended (the store's record).
    pub fn with_training(mut self, training: &[TrainingConvergence]) -> Self {
        self.training = training.to_vec();
        self
    }

    /// Every variant's θ-by-hour studies, in analysis order.
    pub fn theta_by_hour(&self) -> Vec<&ThetaHourStudy> {
        self.variants
            .iter()
            .flat_map(|v| &v.theta_by_hour)
            .collect()
    }

    /// With the θ-by-hour studies (the store's record), each under its
    /// variant, by layout size then agent.
    pub fn with_theta_by_hour(mut self, studies: &[ThetaHourStudy]) -> Self {
        for variant in &mut self.variants {
            variant.theta_by_hour = studies
                .iter()
                .filter(|s| s.variant == variant.name)
                .cloned()
                .collect();
            variant.theta_by_hour.sort_by(|a, b| {
                (a.containers, &a.layout, a.agent).cmp(&(b.containers, &b.layout, b.agent))
            });
        }
        self
    }
}

fn analyse_variant(
    scenario: &Scenario,
    name: &str,
    order: &Order,
    records: &[&EpisodeRecord],
    statuses: &BTreeMap<GroupKey, GroupStatus>,
) -> VariantAnalysis {
    let chunks: Vec<&[&EpisodeRecord]> = records
        .chunk_by(|a, b| order.config(&a.cell, &b.cell).is_eq())
        .collect();
    let mut configs: Vec<ConfigAnalysis> = chunks
        .par_iter()
        .map(|episodes| analyse_config(scenario, episodes))
        .collect();
    mark_protocol_theta_stars(&mut configs);
    // The sweep's θ* is the one its plan chose and evaluated.
    for config in configs.iter_mut().filter(|c| c.answer.is_none()) {
        let chosen = statuses.iter().find_map(|(group, status)| match status {
            GroupStatus::Evaluating { choice, .. }
                if group.variant == name
                    && group.layout == config.layout
                    && group.agent == config.agent =>
            {
                Some(choice.theta)
            }
            _ => None,
        });
        config.theta_star = config.theta.is_some() && chosen == Some(config.theta);
    }

    // Every layout studied in the variant: listed, or grown.
    let mut layouts: Vec<LayoutSize> = statuses
        .keys()
        .filter(|g| g.variant == name)
        .map(|g| LayoutSize {
            name: g.layout.clone(),
            containers: g.containers,
        })
        .collect();
    layouts.sort_by(|a, b| a.containers.cmp(&b.containers).then(a.name.cmp(&b.name)));
    layouts.dedup();
    let mut agents: Vec<SweepAgent> = statuses
        .keys()
        .filter(|g| g.variant == name)
        .map(|g| g.agent)
        .collect();
    agents.sort();
    agents.dedup();
    VariantAnalysis {
        name: name.to_string(),
        volume_unit: scenario.volume_unit.clone(),
        layouts,
        agents,
        configs,
        sizing: Vec::new(),
        override_effects: Vec::new(),
        theta_ranges: Vec::new(),
        costs: Vec::new(),
        headroom: Vec::new(),
        theta_by_hour: Vec::new(),
    }
}

/// The sizing answers of `variant`'s agents, each saying where its range
/// ends when it passes everywhere.
fn sizing_with_range_ends(
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    growth_missing: &[MissingForGrowth],
    variant: &VariantAnalysis,
) -> Vec<AgentSizing> {
    let mut sizing = variant_sizing(statuses, &variant.name, &variant.agents, |group, answer| {
        variant
            .configs
            .iter()
            .find(|c| {
                c.layout == group.layout && c.agent == group.agent && c.answer == Some(answer)
            })
            .map_or(0, |c| c.episodes)
    });
    for answer in &mut sizing {
        if answer.verdict.stop.is_none() && answer.verdict.largest.is_some() {
            answer.verdict.range_end =
                range_end(grid, statuses, growth_missing, &variant.name, answer.agent);
        }
    }
    sizing
}

/// Flags the published protocol's θ\* (lowest CV%) within each (layout,
/// agent) run of tuning configurations of override agents.
fn mark_protocol_theta_stars(configs: &mut [ConfigAnalysis]) {
    for group in configs
        .chunk_by_mut(|a, b| a.layout == b.layout && a.agent == b.agent && a.answer == b.answer)
    {
        if group[0].answer.is_some() {
            continue;
        }
        let candidates: Vec<Candidate> = group
            .iter()
            .filter(|c| c.theta.is_some())
            .map(|c| c.candidate)
            .collect();
        let star = select(&candidates, ThetaCriterion::MinCv).and_then(|c| c.theta);
        for config in group {
            config.protocol_theta_star = config.theta.is_some() && config.theta == star;
        }
    }
}

/// `episodes` share a configuration and are sorted by seed.
fn analyse_config(scenario: &Scenario, episodes: &[&EpisodeRecord]) -> ConfigAnalysis {
    let key = &episodes[0].cell;
    let resamples = scenario.file.sweep.bootstrap_resamples;
    let answer = Answer::of(key.stage);
    let metrics = Metric::ALL
        .iter()
        .enumerate()
        .map(|(index, &metric)| {
            let stream = format!("report-interval/{}/{}", config_id(key), metric.name());
            let (estimate, ci) = figure(
                metric,
                episodes,
                scenario.file.sizing.rate_interval,
                resamples,
                derive_seed(scenario.file.seed, &stream, 0),
            );
            MetricAnalysis {
                summary: summarize(episodes.iter().map(|e| metric_at(e, index))),
                estimate,
                ci,
            }
        })
        .collect();
    let mut by_seed: Vec<&EpisodeRecord> = episodes.to_vec();
    by_seed.sort_by_key(|e| (e.cell.seed, e.episode));
    let cells: Vec<CellAnalysis> = by_seed
        .chunk_by(|a, b| a.cell.seed == b.cell.seed)
        .map(|rollouts| CellAnalysis {
            seed: rollouts[0].cell.seed,
            rollouts: rollouts.len(),
            metrics: (0..Metric::ALL.len())
                .map(|index| summarize(rollouts.iter().map(|e| metric_at(e, index))))
                .collect(),
        })
        .collect();
    let scores: Vec<SeedScore> = cells
        .iter()
        .map(|c| SeedScore {
            seed: c.seed,
            mean_collisions: c.metric(Metric::Collisions).mean,
        })
        .collect();
    let total = |metric: Metric| {
        let index = metric.index();
        episodes
            .iter()
            .map(|e| metric_at(e, index))
            .filter(|v| v.is_finite())
            .sum::<f64>()
    };
    let (hits_hi, hits_lo) = (total(Metric::HitsHi), total(Metric::HitsLo));
    let container_episodes = (episodes.len() * key.containers) as f64;
    let presses = episodes[0].busy_seconds_per_press.len();
    let per_container_episode = |counts: fn(&EpisodeRecord) -> &[usize]| {
        let sum: usize = episodes.iter().flat_map(|e| counts(e).iter()).sum();
        if container_episodes > 0.0 {
            sum as f64 / container_episodes
        } else {
            f64::NAN
        }
    };
    ConfigAnalysis {
        layout: key.layout.clone(),
        containers: key.containers,
        presses,
        agent: key.agent,
        theta: key.theta,
        answer,
        episodes: episodes.len(),
        metrics,
        protocol_theta_star: false,
        theta_star: false,
        seeds: select_seeds(&scores),
        cells,
        peak_ratio: if hits_lo > 0.0 {
            hits_hi / hits_lo
        } else {
            f64::NAN
        },
        empties_per_container: per_container_episode(|e| e.valid_per_container.as_slice()),
        invalid_per_container: per_container_episode(|e| e.invalid_per_container.as_slice()),
        candidate: Candidate::new(key.theta, 0, episodes, &scenario.file.sizing),
        press_times: match answer {
            Some(_) => press_times(episodes, scenario.file.episode.dt),
            None => Vec::new(),
        },
        cost: scenario
            .file
            .costs
            .as_ref()
            .filter(|_| answer == Some(Answer::Deployed))
            .map(|costs| cost_figure(costs, presses, key.containers, episodes)),
    }
}

/// A configuration's stable text key (a cell id without seed and batch).
fn config_id(key: &CellKey) -> String {
    let theta = key.theta.map_or(String::new(), |t| format!("/theta={t}"));
    let stage = Answer::of(key.stage).map_or("tuning", Answer::name);
    format!(
        "{stage}/{}/{}/{}{theta}",
        key.layout, key.variant, key.agent
    )
}

/// A stored metric; `NaN` if a record predates the metric.
fn metric_at(episode: &EpisodeRecord, index: usize) -> f64 {
    episode.metrics.get(index).copied().unwrap_or(f64::NAN)
}
