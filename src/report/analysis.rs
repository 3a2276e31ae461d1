//! The statistics a report shows (docs/sweep.md): per-configuration
//! figures with the interval right for each kind of figure, the published
//! protocol's seed tables, and the sizing answers from the sequential
//! evaluation.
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
//! - **Sizing**: walking up the studied N, the recommendation is the
//!   largest N such that it and every smaller N pass (layouts sharing an N
//!   must all pass); the first N that fails or stays undecided stops the
//!   walk and is named. A layout without a finished evaluation is undecided.

use std::cmp::Ordering;
use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;

use crate::agent_kind::SweepAgent;
use crate::decision::{
    pooled_estimate, pooled_interval, select, Assessment, Candidate, Sequential, Target,
    TargetCheck, Verdict,
};
use crate::metrics::Metric;
use crate::ppo::convergence::TrainingConvergence;
use crate::report::format;
use crate::rng::derive_seed;
use crate::scenario::{RateInterval, Scenario, ThetaCriterion};
use crate::sim::hours;
use crate::stats::{
    mean, nan_last, summarize, t_interval, ConfidenceInterval, Summary, CONFIDENCE_LEVEL,
};
use crate::sweep::plan::{Choice, Completeness};
use crate::sweep::{Answer, CellKey, EpisodeRecord, Grid, GroupKey, GroupStatus};

/// A policy seed scored by its mean collision steps over its rollouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedScore {
    pub seed: u64,
    pub mean_collisions: f64,
}

/// The seeds the published protocol's tables report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeedChoice {
    pub best: u64,
    /// `None` with a single seed.
    pub median: Option<u64>,
}

/// Best seed (fewest collisions, ties to the smaller seed) and the median
/// of the remaining seeds (lower middle for an even count).
pub fn select_seeds(scores: &[SeedScore]) -> Option<SeedChoice> {
    let mut ranked = scores.to_vec();
    ranked.sort_by(|a, b| nan_last(a.mean_collisions, b.mean_collisions).then(a.seed.cmp(&b.seed)));
    let (best, rest) = ranked.split_first()?;
    Some(SeedChoice {
        best: best.seed,
        median: (!rest.is_empty()).then(|| rest[(rest.len() - 1) / 2].seed),
    })
}

/// E.g. `overflow rate ≤ 0.050`; the collision target also in hours of
/// queueing, e.g. `collision steps ≤ 5.0 (0.014 h of queueing)`.
pub fn describe_target(target: Target, scenario: &Scenario) -> String {
    let metric = target.metric();
    let limit = target.limit(&scenario.file.sizing);
    let text = format!(
        "{} {} {}",
        metric.label(&scenario.volume_unit),
        target.relation(),
        format::metric_value(metric, limit)
    );
    match target {
        Target::Collisions => format!(
            "{text} ({} h of queueing)",
            format::metric_value(Metric::QueueHours, hours(limit, scenario.file.episode.dt))
        ),
        _ => text,
    }
}

/// Where the sequential evaluation of one answer on one layout stands.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum EvaluationState {
    /// Tuning cells are missing: nothing is chosen yet.
    Untuned { missing_cells: usize },
    /// Stopped before a decision (a killed run or a shard): more shifts due.
    Unfinished { shifts: usize },
    /// Decided at a look, or undecided at the cap.
    Finished { assessment: Assessment },
}

impl EvaluationState {
    /// The verdict the sizing counts: an unfinished evaluation is undecided.
    pub fn verdict(&self) -> Verdict {
        match self {
            EvaluationState::Finished { assessment } => assessment.verdict,
            _ => Verdict::Undecided,
        }
    }

    pub fn assessment(&self) -> Option<&Assessment> {
        match self {
            EvaluationState::Finished { assessment } => Some(assessment),
            _ => None,
        }
    }

    pub fn is_finished(&self) -> bool {
        matches!(self, EvaluationState::Finished { .. })
    }
}

/// One answer of one agent on one layout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LayoutEvaluation {
    pub layout: String,
    pub containers: usize,
    pub answer: Answer,
    /// The deployed seed (learned agents' deployed answer only).
    pub seed: Option<u64>,
    pub theta: Option<f64>,
    /// Evaluation shifts stored.
    pub shifts: usize,
    pub state: EvaluationState,
}

/// The passing target closest to its limit at the recommended N.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Binding {
    pub layout: String,
    pub check: TargetCheck,
}

/// The first studied N that does not pass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stop {
    pub containers: usize,
    pub layout: String,
    pub verdict: Verdict,
    /// The failing targets, or the undecided ones (empty when unfinished).
    pub checks: Vec<TargetCheck>,
    pub shifts: usize,
    pub finished: bool,
}

/// The sizing answer of one agent for one [`Answer`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingVerdict {
    /// Largest recommended N; `None` when the smallest N does not pass.
    pub largest: Option<usize>,
    /// The layouts of that N.
    pub layouts: Vec<String>,
    pub binding: Option<Binding>,
    /// `None` when every studied layout passes.
    pub stop: Option<Stop>,
}

impl SizingVerdict {
    /// E.g. `at least 12 (every studied layout passes)`, `10 (10b1p)`,
    /// `none (fails at 7)` or `undecided at 7`.
    pub fn largest_text(&self) -> String {
        match (self.largest, &self.stop) {
            (Some(n), None) => format!("at least {n} (every studied layout passes)"),
            (Some(n), Some(_)) => format!("{n} ({})", self.layouts.join(", ")),
            (None, Some(stop)) if stop.verdict == Verdict::Fail => {
                format!("none (fails at {})", stop.containers)
            }
            (None, Some(stop)) => format!("undecided at {}", stop.containers),
            (None, None) => "no data".to_string(),
        }
    }

    /// The binding target at the recommended N and its margin, e.g.
    /// `safety 3.10 ≤ 5.00 (margin 38.0%)`.
    pub fn margin_text(&self) -> String {
        let Some(binding) = &self.binding else {
            return "—".to_string();
        };
        let check = &binding.check;
        let metric = check.target.metric();
        format!(
            "{} {} {} {} (margin {}%)",
            check.target.name(),
            format::metric_value(metric, check.deciding_bound()),
            check.target.relation(),
            format::metric_value(metric, check.limit),
            format::number(100.0 * check.margin(), 1)
        )
    }

    /// What happens at the next N, e.g. `fails at 11: safety 5.2–7.3 > 5.00`
    /// or `undecided at 11 (overflow 0.031–0.068 around 0.050 after 2000
    /// shifts)`, or `none within the studied layouts`.
    pub fn stop_text(&self) -> String {
        let Some(stop) = &self.stop else {
            return "none within the studied layouts".to_string();
        };
        let interval = |c: &TargetCheck| {
            let metric = c.target.metric();
            format!(
                "{} {}–{}",
                c.target.name(),
                format::metric_value(metric, c.interval.lo),
                format::metric_value(metric, c.interval.hi)
            )
        };
        match (stop.verdict, stop.finished) {
            (Verdict::Fail, _) => format!(
                "fails at {} ({}): {} after {} shifts",
                stop.containers,
                stop.layout,
                stop.checks
                    .iter()
                    .map(|c| format!(
                        "{} {} limit {}",
                        interval(c),
                        if c.target.side() == crate::decision::Side::AtMost {
                            "above"
                        } else {
                            "below"
                        },
                        format::metric_value(c.target.metric(), c.limit)
                    ))
                    .collect::<Vec<_>>()
                    .join(", "),
                stop.shifts
            ),
            (_, true) => format!(
                "undecided at {} ({}): {} around {} after {} shifts",
                stop.containers,
                stop.layout,
                stop.checks
                    .iter()
                    .map(interval)
                    .collect::<Vec<_>>()
                    .join(", "),
                stop.checks
                    .iter()
                    .map(|c| format::metric_value(c.target.metric(), c.limit))
                    .collect::<Vec<_>>()
                    .join(", "),
                stop.shifts
            ),
            (_, false) => format!(
                "undecided at {} ({}): evaluation unfinished after {} shifts",
                stop.containers, stop.layout, stop.shifts
            ),
        }
    }
}

/// Walks up the studied N (see the module rules).
pub fn recommend_size(evaluations: &[&LayoutEvaluation]) -> SizingVerdict {
    let mut sorted: Vec<&LayoutEvaluation> = evaluations.to_vec();
    sorted.sort_by(|a, b| {
        a.containers
            .cmp(&b.containers)
            .then_with(|| a.layout.cmp(&b.layout))
    });
    let mut verdict = SizingVerdict {
        largest: None,
        layouts: Vec::new(),
        binding: None,
        stop: None,
    };
    for group in sorted.chunk_by(|a, b| a.containers == b.containers) {
        let worst = group
            .iter()
            .max_by_key(|e| e.state.verdict())
            .expect("chunks are not empty");
        if worst.state.verdict() != Verdict::Pass {
            let checks = worst.state.assessment().map_or(Vec::new(), |a| {
                a.checks
                    .iter()
                    .filter(|c| c.verdict == a.verdict)
                    .copied()
                    .collect()
            });
            verdict.stop = Some(Stop {
                containers: worst.containers,
                layout: worst.layout.clone(),
                verdict: worst.state.verdict(),
                checks,
                shifts: worst.shifts,
                finished: worst.state.is_finished(),
            });
            break;
        }
        verdict.largest = Some(group[0].containers);
        verdict.layouts = group.iter().map(|e| e.layout.clone()).collect();
        verdict.binding = group
            .iter()
            .filter_map(|e| {
                let check = e.state.assessment()?.binding()?;
                Some(Binding {
                    layout: e.layout.clone(),
                    check: *check,
                })
            })
            .min_by(|a, b| nan_last(a.check.margin(), b.check.margin()));
    }
    verdict
}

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

/// A metric's figure over shifts and its 95% interval: a sizing target's
/// metric is estimated and bounded as the target is (a Wilson interval for
/// the overflow rate, a bootstrap over shifts for pooled ratios), another
/// pooled ratio ([`Metric::pooled_ratio`], bales per press-hour) with a
/// bootstrap over shifts, any other metric is a mean per shift with a
/// Student-t interval. A metric that no
/// shift has below 0 (a count, a time) gets no interval below 0: the t
/// interval's symmetry would put one there near 0 collision steps.
pub fn figure(
    metric: Metric,
    shifts: &[&EpisodeRecord],
    rate: RateInterval,
    resamples: usize,
    seed: u64,
) -> (f64, ConfidenceInterval) {
    let (estimate, ci) = unclamped_figure(metric, shifts, rate, resamples, seed);
    let non_negative = shifts.iter().all(|s| {
        let value = s.metric(metric);
        value >= 0.0 || value.is_nan()
    });
    let lo = if non_negative && ci.lo < 0.0 {
        0.0
    } else {
        ci.lo
    };
    (estimate, ConfidenceInterval { lo, ..ci })
}

fn unclamped_figure(
    metric: Metric,
    shifts: &[&EpisodeRecord],
    rate: RateInterval,
    resamples: usize,
    seed: u64,
) -> (f64, ConfidenceInterval) {
    match Target::ALL.iter().find(|t| t.metric() == metric) {
        Some(target) => (
            target.estimate(shifts),
            target.interval(shifts, CONFIDENCE_LEVEL, rate, resamples, seed),
        ),
        None => match metric.pooled_ratio() {
            Some(pooled) => (
                pooled_estimate(shifts, pooled),
                pooled_interval(shifts, pooled, false, CONFIDENCE_LEVEL, resamples, seed),
            ),
            None => {
                let values: Vec<f64> = shifts.iter().map(|e| e.metric(metric)).collect();
                let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
                (mean(&finite), t_interval(&finite, CONFIDENCE_LEVEL))
            }
        },
    }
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
        &self.metrics[metric_index(metric)]
    }
}

/// A configuration of one variant: a (layout, agent, θ) over every seed's
/// tuning shifts, or an agent's answer on a layout over its evaluation shifts.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigAnalysis {
    pub layout: String,
    pub containers: usize,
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
}

impl ConfigAnalysis {
    pub fn metric(&self, metric: Metric) -> &MetricAnalysis {
        &self.metrics[metric_index(metric)]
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

/// An agent's sizing for one answer in one variant.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSizing {
    pub agent: SweepAgent,
    pub answer: Answer,
    /// By layout size.
    pub evaluations: Vec<LayoutEvaluation>,
    pub verdict: SizingVerdict,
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
    /// Env steps per seed when the policies were trained on a shorter
    /// schedule than the scenario's (`sweep --train-budget`).
    pub training_budget: Option<u64>,
    /// How the evaluated policies' training ended, per layout and agent.
    pub training: Vec<TrainingConvergence>,
}

impl Analysis {
    /// Summarises `episodes` of a sweep over `grid`; bootstrap streams
    /// derive from the scenario seed and the configuration, so the result
    /// does not depend on record order.
    pub fn new(scenario: &Scenario, grid: &Grid, episodes: &[EpisodeRecord]) -> Analysis {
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
        let statuses = crate::sweep::plan::statuses(scenario, grid, &sorted);
        let completeness = Completeness::of(grid, &statuses);
        let variants = grid
            .variants
            .iter()
            .map(|variant| {
                let records: Vec<&EpisodeRecord> = sorted
                    .iter()
                    .copied()
                    .filter(|r| &r.cell.variant == variant)
                    .collect();
                analyse_variant(scenario, grid, variant, &order, &records, &statuses)
            })
            .collect();
        Analysis {
            variants,
            cells,
            episodes: episodes.len(),
            completeness,
            policy_seeds: grid.seeds,
            training_budget: grid.training_budget,
            training: Vec::new(),
        }
    }

    /// With how the evaluated policies' training ended (the store's record).
    pub fn with_training(mut self, training: &[TrainingConvergence]) -> Self {
        self.training = training.to_vec();
        self
    }
}

fn analyse_variant(
    scenario: &Scenario,
    grid: &Grid,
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

    let mut layouts: Vec<LayoutSize> = grid
        .layouts
        .iter()
        .map(|(name, containers)| LayoutSize {
            name: name.clone(),
            containers: *containers,
        })
        .collect();
    layouts.sort_by(|a, b| a.containers.cmp(&b.containers).then(a.name.cmp(&b.name)));
    let mut agents = grid.agents.clone();
    agents.sort();

    let mut sizing = Vec::new();
    for &agent in &agents {
        let groups: Vec<(&GroupKey, &GroupStatus)> = statuses
            .iter()
            .filter(|(g, _)| g.variant == name && g.agent == agent)
            .collect();
        let answers = groups
            .first()
            .map_or(&[][..], |(g, _)| crate::sweep::plan::answers(g));
        for &answer in answers {
            let mut evaluations: Vec<LayoutEvaluation> = groups
                .iter()
                .map(|(group, status)| layout_evaluation(group, status, answer, &configs))
                .collect();
            evaluations.sort_by(|a, b| {
                a.containers
                    .cmp(&b.containers)
                    .then_with(|| a.layout.cmp(&b.layout))
            });
            let verdict = recommend_size(&evaluations.iter().collect::<Vec<_>>());
            sizing.push(AgentSizing {
                agent,
                answer,
                evaluations,
                verdict,
            });
        }
    }
    VariantAnalysis {
        name: name.to_string(),
        volume_unit: scenario.volume_unit.clone(),
        layouts,
        agents,
        configs,
        sizing,
    }
}

fn layout_evaluation(
    group: &GroupKey,
    status: &GroupStatus,
    answer: Answer,
    configs: &[ConfigAnalysis],
) -> LayoutEvaluation {
    let shifts = configs
        .iter()
        .find(|c| c.layout == group.layout && c.agent == group.agent && c.answer == Some(answer))
        .map_or(0, |c| c.episodes);
    let (seed, theta, state) = match status {
        GroupStatus::Tuning { missing } => (
            None,
            None,
            EvaluationState::Untuned {
                missing_cells: missing.len(),
            },
        ),
        GroupStatus::Evaluating {
            choice, answers, ..
        } => {
            let Choice { theta, deployed } = choice;
            let (seed, theta) = match answer {
                Answer::Deployed => (group.agent.learned().map(|_| deployed.seed), deployed.theta),
                Answer::Population => (None, *theta),
            };
            let state = match answers.iter().find(|(a, _)| *a == answer) {
                Some((_, Sequential::Done(assessment))) => EvaluationState::Finished {
                    assessment: assessment.clone(),
                },
                _ => EvaluationState::Unfinished { shifts },
            };
            (seed, theta, state)
        }
    };
    LayoutEvaluation {
        layout: group.layout.clone(),
        containers: group.containers,
        answer,
        seed,
        theta,
        shifts,
        state,
    }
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
        let index = metric_index(metric);
        episodes
            .iter()
            .map(|e| metric_at(e, index))
            .filter(|v| v.is_finite())
            .sum::<f64>()
    };
    let (hits_hi, hits_lo) = (total(Metric::HitsHi), total(Metric::HitsLo));
    let container_episodes = (episodes.len() * key.containers) as f64;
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

fn metric_index(metric: Metric) -> usize {
    Metric::ALL
        .iter()
        .position(|&m| m == metric)
        .expect("every metric is in ALL")
}

/// A stored metric; `NaN` if a record predates the metric.
fn metric_at(episode: &EpisodeRecord, index: usize) -> f64 {
    episode.metrics.get(index).copied().unwrap_or(f64::NAN)
}

/// The report's order: variants as in the scenario, layouts by size, agents
/// in [`SweepAgent`] order, tuning before evaluation (deployed, then
/// population), θ ascending; tuning configurations split by θ, evaluation
/// ones by answer only (their θ is fixed).
struct Order {
    variants: Vec<String>,
}

impl Order {
    fn new(scenario: &Scenario) -> Order {
        Order {
            variants: scenario
                .file
                .variants
                .iter()
                .map(|v| v.name.clone())
                .collect(),
        }
    }

    fn variant(&self, a: &str, b: &str) -> Ordering {
        let rank = |name: &str| {
            self.variants
                .iter()
                .position(|v| v == name)
                .unwrap_or(usize::MAX)
        };
        rank(a).cmp(&rank(b)).then_with(|| a.cmp(b))
    }

    fn config(&self, a: &CellKey, b: &CellKey) -> Ordering {
        let theta = |t: Option<f64>, u: Option<f64>| match (t, u) {
            (Some(t), Some(u)) => t.total_cmp(&u),
            (t, u) => t.is_some().cmp(&u.is_some()),
        };
        let (answer_a, answer_b) = (Answer::of(a.stage), Answer::of(b.stage));
        self.variant(&a.variant, &b.variant)
            .then(a.containers.cmp(&b.containers))
            .then_with(|| a.layout.cmp(&b.layout))
            .then(a.agent.cmp(&b.agent))
            .then(answer_a.cmp(&answer_b))
            .then_with(|| {
                if answer_a.is_none() {
                    theta(a.theta, b.theta)
                } else {
                    Ordering::Equal
                }
            })
    }

    fn cell(&self, a: &CellKey, b: &CellKey) -> Ordering {
        self.config(a, b)
            .then(a.stage.cmp(&b.stage))
            .then(a.seed.cmp(&b.seed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decision::Side;

    fn evaluation(layout: &str, containers: usize, verdict: Verdict) -> LayoutEvaluation {
        let check = TargetCheck {
            target: Target::Collisions,
            limit: 120.0,
            estimate: 100.0,
            interval: ConfidenceInterval {
                lo: 90.0,
                hi: if verdict == Verdict::Pass {
                    110.0
                } else {
                    130.0
                },
            },
            verdict,
        };
        assert_eq!(check.target.side(), Side::AtMost);
        LayoutEvaluation {
            layout: layout.into(),
            containers,
            answer: Answer::Deployed,
            seed: None,
            theta: None,
            shifts: 75,
            state: EvaluationState::Finished {
                assessment: Assessment {
                    shifts: 75,
                    level: 0.99,
                    checks: vec![check],
                    verdict,
                },
            },
        }
    }

    #[test]
    fn a_layout_sharing_its_size_with_an_undecided_one_is_not_recommended() {
        let evaluations = [
            evaluation("7b1p", 7, Verdict::Pass),
            evaluation("8a", 8, Verdict::Pass),
            evaluation("8b", 8, Verdict::Undecided),
        ];
        let verdict = recommend_size(&evaluations.iter().collect::<Vec<_>>());
        assert_eq!(verdict.largest, Some(7));
        let stop = verdict.stop.as_ref().expect("N = 8 does not pass");
        assert_eq!((stop.containers, stop.layout.as_str()), (8, "8b"));
        assert_eq!(stop.verdict, Verdict::Undecided);
        assert!(verdict.stop_text().starts_with("undecided at 8 (8b)"));
    }

    #[test]
    fn when_every_layout_passes_the_answer_says_at_least() {
        let evaluations = [
            evaluation("7b1p", 7, Verdict::Pass),
            evaluation("12b1p", 12, Verdict::Pass),
        ];
        let verdict = recommend_size(&evaluations.iter().collect::<Vec<_>>());
        assert_eq!(
            verdict.largest_text(),
            "at least 12 (every studied layout passes)"
        );
        assert_eq!(verdict.binding.as_ref().unwrap().layout, "12b1p");
        // Upper bound 110 against 120: 8% of the limit to spare.
        assert_eq!(
            verdict.margin_text(),
            "collisions 110.0 ≤ 120.0 (margin 8.3%)"
        );
    }
}
