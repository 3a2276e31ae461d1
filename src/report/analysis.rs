//! The statistics a report shows (docs/model.md, "Evaluation protocol and the report"): per-configuration summaries
//! with bootstrap confidence intervals, the override threshold θ\*, the seed
//! protocol and the sizing recommendation.
//!
//! Rules the report states and tests pin down:
//! - **θ\***: the θ with the lowest CV% of per-episode collision steps (or,
//!   with `sweep.theta_star = "min_collisions"`, the fewest mean collision
//!   steps); ties go to the smaller θ. A θ whose CV is undefined (no collision step in any
//!   episode, so mean 0) ranks after every defined CV; among several such,
//!   the smaller θ again.
//! - **Seeds**: each seed is scored by its mean collision steps over its
//!   rollouts. The best seed has the lowest score (ties: smaller seed), the
//!   median seed is the median of the other seeds; for an even count the
//!   lower middle one (the better of the two). With one seed there is no
//!   median seed.
//! - **Bootstrap**: percentile bootstrap of the mean, 95%, undefined
//!   per-episode values skipped; quantiles interpolate linearly between
//!   order statistics.
//! - **Sizing**: the largest N such that N and every smaller evaluated N
//!   meet every target with their CI upper bounds; layouts sharing an N must
//!   all pass. An undefined upper bound fails its target.

use std::cmp::Ordering;

use serde::Serialize;

use crate::agent_kind::SweepAgent;
use crate::metrics::Metric;
use crate::report::format;
use crate::rng::derive_seed;
use crate::scenario::{Scenario, SizingSettings, ThetaCriterion};
use crate::stats::{bootstrap_mean_ci, nan_last, summarize, ConfidenceInterval, Summary};
use crate::sweep::{CellKey, EpisodeRecord};

/// One threshold of an override agent with the CV% of its collision steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThetaCandidate {
    pub theta: f64,
    pub cv_pct: f64,
    pub mean_collisions: f64,
}

/// θ\*: by `criterion` (the published method's lowest CV%, or the fewest mean collision
/// steps), ties to the smaller θ, undefined figures last.
pub fn select_theta_star(candidates: &[ThetaCandidate], criterion: ThetaCriterion) -> Option<f64> {
    let figure = |c: &ThetaCandidate| match criterion {
        ThetaCriterion::MinCv => c.cv_pct,
        ThetaCriterion::MinCollisions => c.mean_collisions,
    };
    candidates
        .iter()
        .min_by(|a, b| nan_last(figure(a), figure(b)).then(a.theta.total_cmp(&b.theta)))
        .map(|c| c.theta)
}

/// A policy seed scored by its mean collision steps over its rollouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedScore {
    pub seed: u64,
    pub mean_collisions: f64,
}

/// The seeds the tables report.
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

/// A target of the sizing recommendation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SizingTarget {
    Overflow,
    Safety,
    Collisions,
}

impl SizingTarget {
    pub const ALL: [SizingTarget; 3] = [
        SizingTarget::Overflow,
        SizingTarget::Safety,
        SizingTarget::Collisions,
    ];

    /// The per-episode metric whose CI upper bound is checked.
    pub fn metric(self) -> Metric {
        match self {
            SizingTarget::Overflow => Metric::Overflow,
            SizingTarget::Safety => Metric::SafetyPct,
            SizingTarget::Collisions => Metric::Collisions,
        }
    }

    /// Short name, as the binding target is reported.
    pub fn name(self) -> &'static str {
        match self {
            SizingTarget::Overflow => "overflow",
            SizingTarget::Safety => "safety",
            SizingTarget::Collisions => "collisions",
        }
    }

    /// The largest allowed upper bound.
    pub fn limit(self, targets: &SizingSettings) -> f64 {
        match self {
            SizingTarget::Overflow => targets.max_overflow_rate,
            SizingTarget::Safety => targets.max_safety_pct,
            SizingTarget::Collisions => targets.max_collisions_per_shift,
        }
    }

    /// E.g. `overflow rate ≤ 0.050`.
    pub fn describe(self, targets: &SizingSettings) -> String {
        let metric = self.metric();
        format!(
            "{} ≤ {}",
            metric.label(),
            format::metric_value(metric, self.limit(targets))
        )
    }
}

/// One evaluated layout of one agent, as the sizing rule sees it: the
/// upper ends of the 95% CIs of the targets' metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingPoint {
    pub layout: String,
    pub containers: usize,
    pub overflow: f64,
    pub safety_pct: f64,
    pub collisions: f64,
}

impl SizingPoint {
    pub fn upper(&self, target: SizingTarget) -> f64 {
        match target {
            SizingTarget::Overflow => self.overflow,
            SizingTarget::Safety => self.safety_pct,
            SizingTarget::Collisions => self.collisions,
        }
    }
}

/// A target not met, with the worst upper bound among the layouts of that N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TargetMiss {
    pub target: SizingTarget,
    pub upper: f64,
    pub limit: f64,
}

/// The first (smallest) N that fails, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizeFailure {
    pub containers: usize,
    pub misses: Vec<TargetMiss>,
}

/// The sizing answer for one agent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingVerdict {
    /// Largest recommended N; `None` when the smallest N fails or no layout
    /// was evaluated.
    pub largest: Option<usize>,
    /// The layouts of that N.
    pub layouts: Vec<String>,
    /// The next larger evaluated N, which fails; `None` when every
    /// evaluated N passes.
    pub binding: Option<SizeFailure>,
}

impl SizingVerdict {
    /// E.g. `10 (10b1p)`, or `none`.
    pub fn largest_text(&self) -> String {
        match self.largest {
            Some(n) => format!("{n} ({})", self.layouts.join(", ")),
            None => "none".to_string(),
        }
    }

    /// Which target binds, with the failing upper bounds: e.g. `safety 6.10
    /// > 5.00 at N = 11`, or `none within the studied layouts`.
    pub fn binding_text(&self) -> String {
        let Some(failure) = &self.binding else {
            return match self.largest {
                Some(_) => "none within the studied layouts".to_string(),
                None => "no data".to_string(),
            };
        };
        let misses: Vec<String> = failure
            .misses
            .iter()
            .map(|miss| {
                let metric = miss.target.metric();
                format!(
                    "{} {} > {}",
                    miss.target.name(),
                    format::metric_value(metric, miss.upper),
                    format::metric_value(metric, miss.limit)
                )
            })
            .collect();
        let place = if self.largest.is_some() {
            "at"
        } else {
            "already at the smallest"
        };
        format!("{} {place} N = {}", misses.join(", "), failure.containers)
    }
}

/// The largest N such that it and every smaller evaluated N meet every
/// target; layouts sharing an N must all pass.
pub fn recommend_size(points: &[SizingPoint], targets: &SizingSettings) -> SizingVerdict {
    let mut sorted: Vec<&SizingPoint> = points.iter().collect();
    sorted.sort_by(|a, b| {
        a.containers
            .cmp(&b.containers)
            .then_with(|| a.layout.cmp(&b.layout))
    });
    let mut verdict = SizingVerdict {
        largest: None,
        layouts: Vec::new(),
        binding: None,
    };
    for group in sorted.chunk_by(|a, b| a.containers == b.containers) {
        let misses = target_misses(group, targets);
        if !misses.is_empty() {
            verdict.binding = Some(SizeFailure {
                containers: group[0].containers,
                misses,
            });
            break;
        }
        verdict.largest = Some(group[0].containers);
        verdict.layouts = group.iter().map(|p| p.layout.clone()).collect();
    }
    verdict
}

fn target_misses(group: &[&SizingPoint], targets: &SizingSettings) -> Vec<TargetMiss> {
    SizingTarget::ALL
        .iter()
        .filter_map(|&target| {
            let worst = group
                .iter()
                .map(|p| p.upper(target))
                .max_by(|a, b| nan_last(*a, *b))?;
            let limit = target.limit(targets);
            // An undefined bound compares as neither, so it fails.
            let meets = matches!(
                worst.partial_cmp(&limit),
                Some(Ordering::Less | Ordering::Equal)
            );
            (!meets).then_some(TargetMiss {
                target,
                upper: worst,
                limit,
            })
        })
        .collect()
}

/// A metric over the episodes of one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricAnalysis {
    pub summary: Summary,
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
        &self.metrics[metric_index(metric)]
    }
}

/// A (layout, agent, θ) configuration of one variant over all its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigAnalysis {
    pub layout: String,
    pub containers: usize,
    pub agent: SweepAgent,
    pub theta: Option<f64>,
    pub episodes: usize,
    /// In [`Metric::ALL`] order, over every episode of every seed.
    pub metrics: Vec<MetricAnalysis>,
    /// This θ is the agent's θ\* on this layout (override agents only).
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
}

impl ConfigAnalysis {
    pub fn metric(&self, metric: Metric) -> &MetricAnalysis {
        &self.metrics[metric_index(metric)]
    }

    /// The configuration that stands for its agent: θ\* of an override agent,
    /// the only one of any other.
    pub fn is_reported(&self) -> bool {
        self.theta.is_none() || self.theta_star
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
}

/// A layout as the report lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayoutSize {
    pub name: String,
    pub containers: usize,
}

/// An agent's sizing inputs and answer in one variant.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSizing {
    pub agent: SweepAgent,
    pub points: Vec<SizingPoint>,
    pub verdict: SizingVerdict,
}

/// Everything the report says about one fill-rate variant.
#[derive(Debug, Clone, PartialEq)]
pub struct VariantAnalysis {
    pub name: String,
    /// By container count, then name.
    pub layouts: Vec<LayoutSize>,
    /// In [`SweepAgent`] order.
    pub agents: Vec<SweepAgent>,
    /// By layout, agent, θ.
    pub configs: Vec<ConfigAnalysis>,
    pub sizing: Vec<AgentSizing>,
}

impl VariantAnalysis {
    /// The configuration standing for `agent` on `layout`.
    pub fn reported(&self, layout: &str, agent: SweepAgent) -> Option<&ConfigAnalysis> {
        self.configs
            .iter()
            .find(|c| c.layout == layout && c.agent == agent && c.is_reported())
    }

    /// Every θ of an override agent on a layout, ascending.
    pub fn theta_curve<'a>(
        &'a self,
        layout: &'a str,
        agent: SweepAgent,
    ) -> impl Iterator<Item = &'a ConfigAnalysis> + 'a {
        self.configs
            .iter()
            .filter(move |c| c.layout == layout && c.agent == agent && c.theta.is_some())
    }

    /// Agents with an override threshold.
    pub fn override_agents(&self) -> Vec<SweepAgent> {
        self.agents
            .iter()
            .copied()
            .filter(|&agent| {
                self.configs
                    .iter()
                    .any(|c| c.agent == agent && c.theta.is_some())
            })
            .collect()
    }
}

/// The statistics of a whole sweep, variants in scenario order.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub variants: Vec<VariantAnalysis>,
    /// Distinct cells among the episodes.
    pub cells: usize,
    pub episodes: usize,
}

impl Analysis {
    /// Summarises `episodes` with the scenario's bootstrap settings and
    /// sizing targets; bootstrap streams derive from the scenario seed and
    /// the configuration, so the result does not depend on record order.
    pub fn new(scenario: &Scenario, episodes: &[EpisodeRecord]) -> Analysis {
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
        let variants = sorted
            .chunk_by(|a, b| a.cell.variant == b.cell.variant)
            .map(|records| analyse_variant(scenario, &order, records))
            .collect();
        Analysis {
            variants,
            cells,
            episodes: episodes.len(),
        }
    }
}

fn analyse_variant(
    scenario: &Scenario,
    order: &Order,
    records: &[&EpisodeRecord],
) -> VariantAnalysis {
    let name = records[0].cell.variant.clone();
    let mut configs: Vec<ConfigAnalysis> = records
        .chunk_by(|a, b| order.config(&a.cell, &b.cell).is_eq())
        .map(|episodes| analyse_config(scenario, episodes))
        .collect();
    mark_theta_stars(&mut configs, scenario.file.sweep.theta_star);

    let mut layouts: Vec<LayoutSize> = Vec::new();
    let mut agents: Vec<SweepAgent> = Vec::new();
    for config in &configs {
        if !layouts.iter().any(|l| l.name == config.layout) {
            layouts.push(LayoutSize {
                name: config.layout.clone(),
                containers: config.containers,
            });
        }
        if !agents.contains(&config.agent) {
            agents.push(config.agent);
        }
    }
    agents.sort();

    let sizing = agents
        .iter()
        .map(|agent| {
            let points: Vec<SizingPoint> = configs
                .iter()
                .filter(|c| c.agent == *agent && c.is_reported())
                .map(|c| {
                    let upper = |metric: Metric| c.metric(metric).ci.hi;
                    SizingPoint {
                        layout: c.layout.clone(),
                        containers: c.containers,
                        overflow: upper(Metric::Overflow),
                        safety_pct: upper(Metric::SafetyPct),
                        collisions: upper(Metric::Collisions),
                    }
                })
                .collect();
            AgentSizing {
                agent: *agent,
                verdict: recommend_size(&points, &scenario.file.sizing),
                points,
            }
        })
        .collect();
    VariantAnalysis {
        name,
        layouts,
        agents,
        configs,
        sizing,
    }
}

/// Flags θ\* within each (layout, agent) run of override configurations.
fn mark_theta_stars(configs: &mut [ConfigAnalysis], criterion: ThetaCriterion) {
    for group in configs.chunk_by_mut(|a, b| a.layout == b.layout && a.agent == b.agent) {
        let candidates: Vec<ThetaCandidate> = group
            .iter()
            .filter_map(|c| {
                Some(ThetaCandidate {
                    theta: c.theta?,
                    cv_pct: c.metric(Metric::Collisions).summary.cv_pct,
                    mean_collisions: c.metric(Metric::Collisions).summary.mean,
                })
            })
            .collect();
        let star = select_theta_star(&candidates, criterion);
        for config in group {
            config.theta_star = config.theta.is_some() && config.theta == star;
        }
    }
}

/// `episodes` share a configuration and are sorted by seed.
fn analyse_config(scenario: &Scenario, episodes: &[&EpisodeRecord]) -> ConfigAnalysis {
    let key = &episodes[0].cell;
    let resamples = scenario.file.sweep.bootstrap_resamples;
    let metrics = Metric::ALL
        .iter()
        .enumerate()
        .map(|(index, metric)| {
            let values: Vec<f64> = episodes.iter().map(|e| metric_at(e, index)).collect();
            let stream = format!("report-bootstrap/{}/{}", config_id(key), metric.name());
            MetricAnalysis {
                summary: summarize(values.iter().copied()),
                ci: bootstrap_mean_ci(
                    &values,
                    resamples,
                    derive_seed(scenario.file.seed, &stream, 0),
                ),
            }
        })
        .collect();
    let cells: Vec<CellAnalysis> = episodes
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
        episodes: episodes.len(),
        metrics,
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
    }
}

/// A configuration's stable text key (a cell id without the seed).
fn config_id(key: &CellKey) -> String {
    let theta = key.theta.map_or(String::new(), |t| format!("/theta={t}"));
    format!("{}/{}/{}{theta}", key.layout, key.variant, key.agent)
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
/// in [`SweepAgent`] order, θ ascending, seeds ascending.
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
        self.variant(&a.variant, &b.variant)
            .then(a.containers.cmp(&b.containers))
            .then_with(|| a.layout.cmp(&b.layout))
            .then(a.agent.cmp(&b.agent))
            .then_with(|| theta(a.theta, b.theta))
    }

    fn cell(&self, a: &CellKey, b: &CellKey) -> Ordering {
        self.config(a, b).then(a.seed.cmp(&b.seed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_layout_sharing_its_size_with_a_failing_one_is_not_recommended() {
        let point = |layout: &str, containers, collisions| SizingPoint {
            layout: layout.into(),
            containers,
            overflow: 0.0,
            safety_pct: 0.0,
            collisions,
        };
        let targets = SizingSettings::default();
        let verdict = recommend_size(
            &[
                point("7b1p", 7, 10.0),
                point("8a", 8, 10.0),
                point("8b", 8, 500.0),
            ],
            &targets,
        );
        assert_eq!(verdict.largest, Some(7));
        let failure = verdict.binding.expect("N = 8 fails");
        assert_eq!(failure.containers, 8);
        assert_eq!(failure.misses[0].upper, 500.0);
    }
}
