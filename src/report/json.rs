//! `summary.json`: the summary rows of `summary.csv` plus θ\* and the sizing
//! answers, for programs. Undefined values are `null`.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::decision::{
    EvaluationState, LayoutEvaluation, MeanFigure, RaceSummary, SizingVerdict, Verdict,
};
use crate::metrics::Metric;
use crate::ppo::convergence::TrainingConvergence;
use crate::report::analysis::{Analysis, VariantAnalysis};
use crate::report::beside::Beside;
use crate::report::costs::{cheapest, CostRow};
use crate::report::headroom::Headroom;
use crate::report::override_effect::Pairs;
use crate::report::press_time::PressTime;
use crate::report::verdict::{study_verdict, StudyVerdict};
use crate::report::wording::VerdictWording;
use crate::scenario::{CostSettings, Scenario, SizingSettings};
use crate::stats::CONFIDENCE_LEVEL;
use crate::sweep::plan::Completeness;
use crate::sweep::theta_hour::ThetaHourStudy;
use crate::sweep::Answer;

#[derive(Serialize)]
struct SummaryFile<'a> {
    /// The study's answer in one paragraph, and its recommended controller
    /// and size (the first variant's deployed answers).
    verdict: Option<StudyVerdict>,
    scenario: ScenarioInfo<'a>,
    protocol: Protocol<'a>,
    targets: &'a SizingSettings,
    completeness: Completeness,
    /// The sweep's θ per variant, layout and override agent, chosen on tuning shifts.
    theta_star: Vec<ThetaStar<'a>>,
    /// How the evaluated policies' training ended, per layout and agent.
    training: &'a [TrainingConvergence],
    sizing: Vec<Sizing<'a>>,
    /// What the override does to one policy (with minus without, paired).
    override_effects: Vec<EffectSummary<'a>>,
    /// What each layout costs under each deployed policy, when the
    /// scenario has `[costs]`; else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    costs: Option<CostsSummary<'a>>,
    /// The inflow each layout holds its targets at, per variant, agent and
    /// layout, when the scenario has `[sizing.headroom]`; else absent.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    headroom: Vec<HeadroomEntry<'a>>,
    /// θ by hour against the best constant θ, per variant, layout and
    /// override agent, when the scenario has `[sweep.theta_by_hour]`;
    /// else absent.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    theta_by_hour: Vec<&'a ThetaHourStudy>,
    /// Another study's sizing answers beside these (`--beside`), else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    beside: Option<&'a Beside>,
    /// One object per variant, layout, agent and θ.
    summary: Vec<ConfigSummary<'a>>,
}

#[derive(Serialize)]
struct HeadroomEntry<'a> {
    variant: &'a str,
    #[serde(flatten)]
    headroom: &'a Headroom,
}

/// Every variant's headroom, per agent and layout.
fn headroom_entries(analysis: &Analysis) -> Vec<HeadroomEntry<'_>> {
    analysis
        .variants
        .iter()
        .flat_map(|v| {
            v.headroom.iter().map(|headroom| HeadroomEntry {
                variant: &v.name,
                headroom,
            })
        })
        .collect()
}

#[derive(Serialize)]
struct EffectSummary<'a> {
    variant: &'a str,
    layout: &'a str,
    containers: usize,
    agent: &'static str,
    theta: Option<f64>,
    #[serde(flatten)]
    pairs: Pairs,
    paired_shifts: usize,
    figures: BTreeMap<&'static str, EffectValues>,
}

#[derive(Serialize)]
struct EffectValues {
    without: f64,
    with: f64,
    difference: f64,
    ci_lo: f64,
    ci_hi: f64,
}

#[derive(Serialize)]
struct ScenarioInfo<'a> {
    name: &'a str,
    source: &'a str,
    hash: &'a str,
    /// The unit of every volume figure.
    volume_unit: &'a str,
    /// Seconds per step: step counts (`idle`, `collisions`) times this / 3600 are hours.
    step_seconds: f64,
}

#[derive(Serialize)]
struct Protocol<'a> {
    policy_seeds: usize,
    rollouts: usize,
    theta_grid: &'a [f64],
    bootstrap_resamples: usize,
    confidence_level: f64,
    safety_margin: f64,
}

#[derive(Serialize)]
struct ThetaStar<'a> {
    variant: &'a str,
    layout: &'a str,
    agent: &'a str,
    theta: Option<f64>,
    /// The lowest and highest θ the tuning shifts cannot tell from θ on
    /// the binding target (`alike_on`), paired.
    alike: Option<(f64, f64)>,
    alike_on: Option<&'static str>,
    alike_shifts: Option<usize>,
}

#[derive(Serialize)]
struct Sizing<'a> {
    variant: &'a str,
    agent: &'a str,
    answer: &'a str,
    #[serde(flatten)]
    verdict: &'a SizingVerdict,
    recommendation: String,
    /// Exact, or a lower bound (the cap, or inputs missing for the next layout).
    kind: String,
    binding_text: String,
    next_text: String,
    evaluations: Vec<Evaluation<'a>>,
}

/// A [`LayoutEvaluation`] as `summary.json` lists it, with the answer it
/// evaluates (a sweep's answer, which the decision layer does not know).
#[derive(Serialize)]
struct Evaluation<'a> {
    layout: &'a str,
    containers: usize,
    answer: Answer,
    seed: Option<u64>,
    theta: Option<f64>,
    /// The race that chose the deployed policy on common tuning shifts.
    race: Option<RaceSummary>,
    shifts: usize,
    state: &'a EvaluationState,
}

impl<'a> Evaluation<'a> {
    fn of(evaluation: &'a LayoutEvaluation, answer: Answer) -> Evaluation<'a> {
        Evaluation {
            layout: &evaluation.layout,
            containers: evaluation.containers,
            answer,
            seed: evaluation.seed,
            theta: evaluation.theta,
            race: evaluation.race,
            shifts: evaluation.shifts,
            state: &evaluation.state,
        }
    }
}

#[derive(Serialize)]
struct ConfigSummary<'a> {
    variant: &'a str,
    layout: &'a str,
    containers: usize,
    agent: &'a str,
    /// `tuning`, `deployed` or `population`.
    stage: &'a str,
    theta: Option<f64>,
    episodes: usize,
    /// Tuning only: this θ is the sweep's θ\*.
    theta_star: bool,
    /// Tuning only: this θ is the published rule's θ\* (lowest CV).
    protocol_theta_star: bool,
    metrics: BTreeMap<&'static str, MetricSummary>,
    /// Each press's hours, for an evaluation of a layout of several presses.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    press_times: Vec<PressTimeSummary>,
}

#[derive(Serialize)]
struct PressTimeSummary {
    /// From 1; a request goes to the free press of lowest number.
    press: usize,
    busy_hours: FigureSummary,
    free_hours: FigureSummary,
    utilisation: FigureSummary,
}

impl PressTimeSummary {
    fn of(index: usize, time: &PressTime) -> Self {
        Self {
            press: index + 1,
            busy_hours: FigureSummary::of(&time.busy_hours),
            free_hours: FigureSummary::of(&time.free_hours),
            utilisation: FigureSummary::of(&time.utilisation),
        }
    }
}

/// A mean per shift and its 95% interval.
#[derive(Serialize)]
struct FigureSummary {
    estimate: f64,
    ci_lo: f64,
    ci_hi: f64,
}

impl FigureSummary {
    fn of(figure: &MeanFigure) -> Self {
        Self {
            estimate: figure.estimate,
            ci_lo: figure.ci.lo,
            ci_hi: figure.ci.hi,
        }
    }
}

#[derive(Serialize)]
struct CostsSummary<'a> {
    currency: &'a str,
    /// The keys the scenario gives; every other amount counts 0.
    given: Vec<&'static str>,
    settings: &'a CostSettings,
    variants: Vec<VariantCosts<'a>>,
}

#[derive(Serialize)]
struct VariantCosts<'a> {
    variant: &'a str,
    /// Per layout and agent, the deployed policy's cost.
    layouts: Vec<CostEntry<'a>>,
    /// Per agent, its cheapest layout meeting every target (`null`: none meets them).
    cheapest: Vec<CheapestEntry<'a>>,
    /// The cheapest over every agent.
    cheapest_overall: Option<CostEntry<'a>>,
}

#[derive(Serialize)]
struct CheapestEntry<'a> {
    agent: &'static str,
    cheapest: Option<CostEntry<'a>>,
}

#[derive(Serialize)]
struct CostEntry<'a> {
    layout: &'a str,
    containers: usize,
    presses: usize,
    agent: &'static str,
    shifts: usize,
    /// The deployed policy's sizing verdict; the layout meets every target when it passes.
    verdict: Verdict,
    meets_targets: bool,
    /// The presses' and containers' yearly cost per shift.
    fixed_per_shift: f64,
    per_shift: FigureSummary,
    /// `null` without `shifts_per_year`.
    per_year: Option<FigureSummary>,
}

impl<'a> CostEntry<'a> {
    fn of(row: &'a CostRow) -> Self {
        let figure = &row.figure;
        Self {
            layout: &row.layout,
            containers: row.containers,
            presses: row.presses,
            agent: row.agent.name(),
            shifts: row.shifts,
            verdict: row.verdict,
            meets_targets: row.meets_targets(),
            fixed_per_shift: figure.fixed_per_shift,
            per_shift: FigureSummary::of(&figure.per_shift),
            per_year: figure.per_year.as_ref().map(FigureSummary::of),
        }
    }
}

/// The costs of every variant, when the scenario has `[costs]`.
fn costs_summary<'a>(
    settings: Option<&'a CostSettings>,
    analysis: &'a Analysis,
) -> Option<CostsSummary<'a>> {
    let settings = settings?;
    let variants = analysis
        .variants
        .iter()
        .map(|variant| VariantCosts {
            variant: &variant.name,
            layouts: variant.costs.iter().map(CostEntry::of).collect(),
            cheapest: variant
                .agents
                .iter()
                .map(|&agent| CheapestEntry {
                    agent: agent.name(),
                    cheapest: cheapest(&variant.costs, Some(agent)).map(CostEntry::of),
                })
                .collect(),
            cheapest_overall: cheapest(&variant.costs, None).map(CostEntry::of),
        })
        .collect();
    Some(CostsSummary {
        currency: &settings.currency,
        given: settings.given(),
        settings,
        variants,
    })
}

#[derive(Serialize)]
struct MetricSummary {
    n: usize,
    /// The figure: a rate, a pooled ratio or a mean; the interval is its own.
    estimate: f64,
    mean: f64,
    std: f64,
    se: f64,
    cv_pct: f64,
    ci_lo: f64,
    ci_hi: f64,
}

/// The pretty-printed JSON document.
/// A variant's override effects as `summary.json` lists them.
fn effect_summaries(variant: &VariantAnalysis) -> impl Iterator<Item = EffectSummary<'_>> {
    variant.override_effects.iter().map(|e| EffectSummary {
        variant: &variant.name,
        layout: &e.layout,
        containers: e.containers,
        agent: e.agent.name(),
        theta: e.theta,
        pairs: e.pairs,
        paired_shifts: e.shifts,
        figures: e
            .figures
            .iter()
            .map(|f| {
                let values = EffectValues {
                    without: f.without,
                    with: f.with,
                    difference: f.difference,
                    ci_lo: f.ci.lo,
                    ci_hi: f.ci.hi,
                };
                (f.metric.name(), values)
            })
            .collect(),
    })
}

pub(crate) fn summary(
    scenario: &Scenario,
    analysis: &Analysis,
    beside: Option<&Beside>,
) -> anyhow::Result<String> {
    let file = &scenario.file;
    let mut theta_star = Vec::new();
    let mut sizing = Vec::new();
    let mut summary = Vec::new();
    let mut override_effects = Vec::new();
    for variant in &analysis.variants {
        override_effects.extend(effect_summaries(variant));
        for config in &variant.configs {
            if config.theta_star {
                let range = variant.theta_range(&config.layout, config.agent);
                theta_star.push(ThetaStar {
                    variant: &variant.name,
                    layout: &config.layout,
                    agent: config.agent.name(),
                    theta: config.theta,
                    alike: range.map(|r| r.alike),
                    alike_on: range.map(|r| r.target.name()),
                    alike_shifts: range.map(|r| r.shifts),
                });
            }
            let metrics = Metric::ALL
                .iter()
                .map(|&m| {
                    let metric = config.metric(m);
                    let s = &metric.summary;
                    let summary = MetricSummary {
                        n: s.n,
                        estimate: metric.estimate,
                        mean: s.mean,
                        std: s.std,
                        se: s.se,
                        cv_pct: s.cv_pct,
                        ci_lo: metric.ci.lo,
                        ci_hi: metric.ci.hi,
                    };
                    (m.name(), summary)
                })
                .collect();
            summary.push(ConfigSummary {
                variant: &variant.name,
                layout: &config.layout,
                containers: config.containers,
                agent: config.agent.name(),
                stage: config.answer.map_or("tuning", |a| a.name()),
                theta: config.theta,
                episodes: config.episodes,
                theta_star: config.theta_star,
                protocol_theta_star: config.protocol_theta_star,
                metrics,
                press_times: config
                    .press_times
                    .iter()
                    .enumerate()
                    .map(|(index, time)| PressTimeSummary::of(index, time))
                    .collect(),
            });
        }
        sizing.extend(variant.sizing.iter().map(|s| {
            Sizing {
                variant: &variant.name,
                agent: s.agent.name(),
                answer: s.answer.name(),
                verdict: &s.verdict,
                recommendation: s.verdict.largest_text(),
                kind: s.verdict.kind_text(),
                binding_text: s.verdict.margin_text(),
                next_text: s.verdict.stop_text(),
                evaluations: s
                    .evaluations
                    .iter()
                    .map(|e| Evaluation::of(e, s.answer))
                    .collect(),
            }
        }));
    }
    let document = SummaryFile {
        verdict: analysis
            .variants
            .first()
            .map(|main| study_verdict(scenario, main)),
        scenario: ScenarioInfo {
            name: &file.name,
            source: &scenario.source,
            hash: &scenario.hash,
            volume_unit: &scenario.volume_unit,
            step_seconds: file.episode.dt,
        },
        protocol: Protocol {
            policy_seeds: file.evaluation.policy_seeds,
            rollouts: file.evaluation.rollouts,
            theta_grid: &file.collision.theta_grid,
            bootstrap_resamples: file.sweep.bootstrap_resamples,
            confidence_level: CONFIDENCE_LEVEL,
            safety_margin: file.evaluation.safety_margin,
        },
        targets: &file.sizing,
        completeness: analysis.completeness,
        theta_star,
        training: &analysis.training,
        sizing,
        override_effects,
        costs: costs_summary(file.costs.as_ref(), analysis),
        headroom: headroom_entries(analysis),
        theta_by_hour: analysis.theta_by_hour(),
        beside,
        summary,
    };
    let mut text = serde_json::to_string_pretty(&document)?;
    text.push('\n');
    Ok(text)
}
