//! The report's tables as text cells, shared by the Markdown and the PDF
//! exporters so that both show the same numbers.

use crate::agent_kind::SweepAgent;
use crate::decision::{EvaluationState, Verdict};
use crate::metrics::Metric;
use crate::ppo::convergence::TrainingConvergence;
use crate::report::analysis::{
    Analysis, CellAnalysis, ConfigAnalysis, LayoutSize, VariantAnalysis,
};
use crate::report::format;
use crate::report::override_effect::{Pairs, EFFECT_METRICS};
use crate::report::wording::{self, VerdictWording};
use crate::sweep::Answer;

/// A header row and body rows of text cells.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// `None` without rows: the report says there is no data instead.
    pub(crate) fn new(header: Vec<String>, rows: Vec<Vec<String>>) -> Option<Table> {
        (!rows.is_empty()).then_some(Table { header, rows })
    }
}

/// Agents of the published protocol's main table: the curriculum agent
/// without and with the override.
pub(crate) const MAIN_AGENTS: [SweepAgent; 2] = [SweepAgent::PpoCl, SweepAgent::PpoClCm];
pub(crate) const PEAK_AGENTS: [SweepAgent; 3] =
    [SweepAgent::NaivePpo, SweepAgent::PpoCl, SweepAgent::PpoClCm];
pub(crate) const BASELINE_AGENTS: [SweepAgent; 3] = [
    SweepAgent::GreedyHigh,
    SweepAgent::GreedyDual,
    SweepAgent::GreedyDualCm,
];
const MAIN_METRICS: [Metric; 3] = [Metric::Collisions, Metric::DevPct, Metric::RewardPerEmpty];
/// What the baselines add to the main table's metrics.
const SAFETY_METRICS: [Metric; 2] = [Metric::Overflow, Metric::SafetyPct];
/// The sizing targets' figures, split in two tables that fit a PDF page.
const TARGET_METRICS: [Metric; 3] = [Metric::Overflow, Metric::SafetyPct, Metric::Collisions];
const QUALITY_METRICS: [Metric; 3] = [Metric::DevPct, Metric::Throughput, Metric::HigherPeakPct];
/// Where a shift's hours go: each press busy or free (the two add up to
/// the shift), its utilisation, and containers queueing for a press
/// (collision steps in hours).
const HOURS_METRICS: [Metric; 4] = [
    Metric::BusyHours,
    Metric::FreeHours,
    Metric::Utilisation,
    Metric::QueueHours,
];
/// Output per shift and per press-hour, in the roster's volume unit and in
/// bales: layouts with different numbers of presses compare per press-hour.
const OUTPUT_METRICS: [Metric; 4] = [
    Metric::Volume,
    Metric::Throughput,
    Metric::Bales,
    Metric::BaleThroughput,
];
const THETA_CURVE_METRICS: [Metric; 4] = [
    Metric::Collisions,
    Metric::Overflow,
    Metric::Volume,
    Metric::SafetyPct,
];

/// Key columns, then one column per metric. Metric labels break over two
/// lines so that a table fits the PDF page at its full font size.
fn header(first: &[&str], metrics: &[Metric], volume_unit: &str) -> Vec<String> {
    first
        .iter()
        .map(|s| s.to_string())
        .chain(metrics.iter().map(|m| two_lines(&m.label(volume_unit))))
        .collect()
}

/// Breaks a label of several words at the space nearest its middle; the
/// Markdown exporter joins the lines again.
fn two_lines(label: &str) -> String {
    let middle = label.chars().count() / 2;
    let nearest_space = label
        .char_indices()
        .filter(|(_, c)| *c == ' ')
        .map(|(byte, _)| (label[..byte].chars().count().abs_diff(middle), byte))
        .min();
    match nearest_space {
        Some((_, byte)) => format!("{}\n{}", &label[..byte], &label[byte + 1..]),
        None => label.to_string(),
    }
}

/// θ of a configuration, a dash without an override.
fn theta_text(theta: Option<f64>) -> String {
    theta.map_or("—".to_string(), format::theta)
}

/// The deployed seed of a learned agent, a dash for a rule.
fn seed_text(seed: Option<u64>) -> String {
    seed.map_or("—".to_string(), |s| s.to_string())
}

/// The configuration `pick` chooses for each of `agents` on each layout, in
/// layout then agent order.
fn per_layout<'a>(
    variant: &'a VariantAnalysis,
    agents: &'a [SweepAgent],
    pick: impl Fn(&'a VariantAnalysis, &str, SweepAgent) -> Option<&'a ConfigAnalysis> + Copy + 'a,
) -> impl Iterator<Item = (&'a LayoutSize, &'a ConfigAnalysis)> + 'a {
    variant.layouts.iter().flat_map(move |layout| {
        agents
            .iter()
            .filter_map(move |&agent| Some((layout, pick(variant, &layout.name, agent)?)))
    })
}

/// Page 1: per agent of the main variant, both answers, θ\*, the deployed
/// seed and the binding target with its margin.
pub(crate) fn summary(analysis: &Analysis) -> Option<Table> {
    let variant = analysis.variants.first()?;
    let rows = variant
        .agents
        .iter()
        .filter_map(|&agent| {
            let deployed = variant.sizing_of(agent, Answer::Deployed)?;
            let population = variant
                .sizing_of(agent, Answer::Population)
                .unwrap_or(deployed);
            // The deployed policy at the recommended N, else at the smallest.
            let chosen = deployed
                .evaluations
                .iter()
                .rfind(|e| Some(e.containers) == deployed.verdict.largest)
                .or_else(|| deployed.evaluations.first());
            Some(vec![
                agent.to_string(),
                deployed.verdict.largest_text(),
                population.verdict.largest_text(),
                chosen.map_or("—".into(), |e| {
                    let alike = variant
                        .theta_range(&e.layout, agent)
                        .filter(|r| r.alike.0 != r.alike.1)
                        .map_or(String::new(), |r| {
                            format!(
                                "\n(alike: {} on {}, {} shifts)",
                                r.text(),
                                r.target.name(),
                                r.shifts
                            )
                        });
                    format!("{}{alike}", theta_text(e.theta))
                }),
                chosen.map_or("—".into(), |e| seed_text(e.seed)),
                deployed.verdict.margin_text(),
                deployed.verdict.kind_text().replacen(": ", ":\n", 1),
            ])
        })
        .collect();
    Table::new(
        vec![
            "agent".into(),
            format!("containers\n({})", Answer::Deployed.label()),
            Answer::Population.label().into(),
            "override threshold\nθ* at that N".into(),
            "seed to install".into(),
            "binding target\n(estimate, bound, limit)".into(),
            "kind of answer".into(),
        ],
        rows,
    )
}

/// Both answers per variant and agent: recommended N, what stops it, the
/// binding target's margin and the evaluation shifts used per layout.
pub(crate) fn sizing(analysis: &Analysis) -> Option<Table> {
    let rows = analysis
        .variants
        .iter()
        .flat_map(|variant| {
            variant.sizing.iter().map(|sizing| {
                vec![
                    variant.name.clone(),
                    sizing.agent.to_string(),
                    sizing.answer.label().to_string(),
                    sizing.verdict.largest_text(),
                    sizing.verdict.kind_text().replacen(": ", ":\n", 1),
                    sizing.verdict.margin_text(),
                    sizing.verdict.stop_text(),
                    sizing
                        .evaluations
                        .iter()
                        .map(|e| e.shifts.to_string())
                        .collect::<Vec<_>>()
                        .join(" / "),
                ]
            })
        })
        .collect();
    Table::new(
        [
            "variant",
            "agent",
            "answer",
            "recommended N",
            "kind of answer",
            "binding target\n(estimate, bound, limit)",
            "next N",
            "shifts used\n(per layout)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Per layout, agent and answer: the verdict and the interval of the
/// target that decided it.
pub(crate) fn evaluations(variant: &VariantAnalysis) -> Option<Table> {
    let rows = variant
        .sizing
        .iter()
        .flat_map(|sizing| sizing.evaluations.iter().map(move |e| (sizing, e)))
        .map(|(sizing, e)| {
            let (verdict, deciding) = match &e.state {
                EvaluationState::Untuned { missing_cells } => (
                    wording::verdict_word(Verdict::Undecided).to_string(),
                    format!("tuning incomplete ({missing_cells} cells missing)"),
                ),
                EvaluationState::Unfinished { .. } => (
                    wording::verdict_word(Verdict::Undecided).to_string(),
                    "evaluation unfinished".to_string(),
                ),
                EvaluationState::Finished { assessment } => {
                    let deciding = assessment.binding().map_or(String::new(), |c| {
                        let metric = c.target.metric();
                        format!(
                            "{} {}\n[{}, {}] vs {}",
                            c.target.name(),
                            format::metric_value(metric, c.estimate),
                            format::metric_value(metric, c.interval.lo),
                            format::metric_value(metric, c.interval.hi),
                            format::metric_value(metric, c.limit)
                        )
                    });
                    (
                        wording::verdict_word(assessment.verdict).to_string(),
                        deciding,
                    )
                }
            };
            vec![
                e.layout.clone(),
                sizing.agent.to_string(),
                sizing.answer.label().to_string(),
                seed_text(e.seed),
                theta_text(e.theta),
                e.race.map_or("—".to_string(), |r| {
                    format!(
                        "{} of {} left after {} shifts\n({})",
                        r.left,
                        r.entrants,
                        r.shifts,
                        r.finish.describe()
                    )
                }),
                e.shifts.to_string(),
                verdict,
                deciding,
            ]
        })
        .collect();
    Table::new(
        [
            "layout",
            "agent",
            "answer",
            "seed",
            "θ*",
            "race on tuning shifts",
            "shifts",
            "verdict",
            "deciding target\n[interval] vs limit",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Per layout and override agent: θ\* and the thresholds alike it.
pub(crate) fn theta_ranges(variant: &VariantAnalysis) -> Option<Table> {
    let rows = variant
        .theta_ranges
        .iter()
        .map(|r| {
            vec![
                r.layout.clone(),
                r.agent.to_string(),
                theta_text(Some(r.theta_star)),
                r.text(),
                r.target.name().to_string(),
                r.shifts.to_string(),
            ]
        })
        .collect();
    Table::new(
        [
            "layout",
            "agent",
            "θ*",
            "θ alike θ*",
            "compared on",
            "common shifts",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Estimate [95% interval] of `metrics` for every agent's `answer` per layout.
pub(crate) fn evaluated(
    variant: &VariantAnalysis,
    answer: Answer,
    metrics: &[Metric],
) -> Option<Table> {
    let agents: Vec<SweepAgent> = variant
        .agents
        .iter()
        .copied()
        .filter(|a| answer == Answer::Deployed || a.learned().is_some())
        .collect();
    let rows = per_layout(variant, &agents, move |v, layout, agent| {
        v.evaluated(layout, agent, answer)
    })
    .map(|(layout, config)| {
        [
            layout.name.clone(),
            config.agent.to_string(),
            seed_text(config.deployed_seed()),
            theta_text(config.theta),
            config.episodes.to_string(),
        ]
        .into_iter()
        .chain(metrics.iter().map(|&m| {
            let metric = config.metric(m);
            format::mean_ci(m, metric.estimate, &metric.ci)
        }))
        .collect()
    })
    .collect::<Vec<Vec<String>>>();
    Table::new(
        header(
            &["layout", "agent", "seed", "θ*", "shifts"],
            metrics,
            &variant.volume_unit,
        ),
        rows,
    )
}

/// The deployed policies' sizing figures.
pub(crate) fn deployed_targets(variant: &VariantAnalysis) -> Vec<Table> {
    [TARGET_METRICS.as_slice(), QUALITY_METRICS.as_slice()]
        .into_iter()
        .filter_map(|metrics| evaluated(variant, Answer::Deployed, metrics))
        .collect()
}

/// The trained seeds' sizing figures, as a population.
pub(crate) fn population_targets(variant: &VariantAnalysis) -> Vec<Table> {
    [TARGET_METRICS.as_slice(), QUALITY_METRICS.as_slice()]
        .into_iter()
        .filter_map(|metrics| evaluated(variant, Answer::Population, metrics))
        .collect()
}

/// Hours (idle, pressing, queueing) and output (per shift and per
/// press-hour, in volume and in bales) of every deployed policy.
pub(crate) fn throughput(variant: &VariantAnalysis) -> Vec<Table> {
    [HOURS_METRICS.as_slice(), OUTPUT_METRICS.as_slice()]
        .into_iter()
        .filter_map(|metrics| evaluated(variant, Answer::Deployed, metrics))
        .collect()
}

/// What the override does: per layout and override agent, each figure
/// without → with the override and the paired difference with its 95%
/// interval; the risk figures in one table, the output in the other.
pub(crate) fn override_effects(variant: &VariantAnalysis) -> Vec<Table> {
    let (risk, output) = EFFECT_METRICS.split_at(3);
    [risk, output]
        .into_iter()
        .filter_map(|metrics| {
            let header = header(
                &["layout", "agent", "policies", "θ", "paired shifts"],
                metrics,
                &variant.volume_unit,
            );
            let rows = variant
                .override_effects
                .iter()
                .map(|effect| {
                    let policies = match effect.pairs {
                        Pairs::Deployed { seed: Some(seed) } => {
                            format!("controller to install (seed {seed})")
                        }
                        Pairs::Deployed { seed: None } => "controller to install".to_string(),
                        Pairs::EverySeed { seeds } => format!("every seed ({seeds})"),
                    };
                    [
                        effect.layout.clone(),
                        effect.agent.to_string(),
                        policies,
                        theta_text(effect.theta),
                        effect.shifts.to_string(),
                    ]
                    .into_iter()
                    .chain(metrics.iter().map(|&metric| {
                        let figure = effect
                            .figures
                            .iter()
                            .find(|f| f.metric == metric)
                            .expect("an effect has every figure");
                        let value = |v| format::metric_value(metric, v);
                        let sign = if figure.difference > 0.0 { "+" } else { "" };
                        format!(
                            "{} → {}\n{sign}{} [{}, {}]",
                            value(figure.without),
                            value(figure.with),
                            value(figure.difference),
                            value(figure.ci.lo),
                            value(figure.ci.hi)
                        )
                    }))
                    .collect()
                })
                .collect();
            Table::new(header, rows)
        })
        .collect()
}

/// Best and median seed of `agents` under the published protocol, each
/// `metrics` as mean ± std over the seed's rollouts.
pub(crate) fn seed_protocol(
    variant: &VariantAnalysis,
    agents: &[SweepAgent],
    metrics: &[Metric],
) -> Option<Table> {
    let row = |layout: &LayoutSize, config: &ConfigAnalysis, role: &str, cell: &CellAnalysis| {
        [
            layout.name.clone(),
            config.agent.to_string(),
            theta_text(config.theta),
            format!("{role} ({})", cell.seed),
        ]
        .into_iter()
        .chain(metrics.iter().map(|&m| format::mean_std(m, cell.metric(m))))
        .collect::<Vec<String>>()
    };
    let rows = per_layout(variant, agents, VariantAnalysis::protocol)
        .flat_map(|(layout, config)| {
            [
                ("best", config.best_seed()),
                ("median", config.median_seed()),
            ]
            .into_iter()
            .filter_map(move |(role, cell)| Some(row(layout, config, role, cell?)))
        })
        .collect();
    Table::new(
        header(
            &["layout", "agent", "θ*", "seed"],
            metrics,
            &variant.volume_unit,
        ),
        rows,
    )
}

/// PPO-CL and PPO-CL+CM: collisions, volume deviation, reward per empty.
pub(crate) fn main(variant: &VariantAnalysis) -> Option<Table> {
    seed_protocol(variant, &MAIN_AGENTS, &MAIN_METRICS)
}

/// The rule-based agents: the main table's metrics, then overflow and
/// safety in a second table (all five do not fit a PDF page's width).
pub(crate) fn baselines(variant: &VariantAnalysis) -> Vec<Table> {
    [MAIN_METRICS.as_slice(), SAFETY_METRICS.as_slice()]
        .into_iter()
        .filter_map(|metrics| seed_protocol(variant, &BASELINE_AGENTS, metrics))
        .collect()
}

/// Higher/lower peak ratio and actions per container of the learned
/// agents' deployed policies.
pub(crate) fn peaks(variant: &VariantAnalysis) -> Option<Table> {
    let rows = per_layout(variant, &PEAK_AGENTS, VariantAnalysis::reported)
        .map(|(layout, config)| {
            vec![
                layout.name.clone(),
                config.agent.to_string(),
                theta_text(config.theta),
                format::number(config.peak_ratio, 2),
                format::number(config.empties_per_container, 2),
                format::number(config.invalid_per_container, 2),
            ]
        })
        .collect();
    Table::new(
        [
            "layout",
            "agent",
            "θ*",
            "higher/lower\npeak hits",
            "empties per\ncontainer, shift",
            "lost requests per\ncontainer, shift",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Every θ of every override agent and layout on tuning shifts, with
/// intervals; the sweep's θ\* marked ✓, the published protocol's (lowest
/// CV) marked "cv".
pub(crate) fn theta_curve(variant: &VariantAnalysis) -> Option<Table> {
    let agents = variant.override_agents();
    let rows = variant
        .layouts
        .iter()
        .flat_map(|layout| {
            agents
                .iter()
                .flat_map(move |&agent| variant.theta_curve(&layout.name, agent))
        })
        .map(|config| {
            let marks = [
                config.theta_star.then_some("✓"),
                config.protocol_theta_star.then_some("cv"),
            ];
            [
                config.layout.clone(),
                config.agent.to_string(),
                config.theta.map_or_else(String::new, format::theta),
            ]
            .into_iter()
            .chain(THETA_CURVE_METRICS.iter().map(|&m| {
                let metric = config.metric(m);
                format::mean_ci(m, metric.estimate, &metric.ci)
            }))
            .chain([marks
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
                .join(" ")])
            .collect()
        })
        .collect();
    let mut columns = header(
        &["layout", "agent", "θ"],
        &THETA_CURVE_METRICS,
        &variant.volume_unit,
    );
    columns.push("θ*".to_string());
    Table::new(columns, rows)
}

/// Per layout and learned agent, how its seeds' training ended.
pub(crate) fn training(training: &[TrainingConvergence]) -> Option<Table> {
    let rows = training
        .iter()
        .map(|t| {
            let (final_return, gain) = match &t.figures {
                Some(f) => (
                    format!(
                        "{} ± {}",
                        format::number(f.final_return, 1),
                        format::number(f.final_return_se, 1)
                    ),
                    format!(
                        "{}\n[{}, {}]",
                        format::number(f.gain, 1),
                        format::number(f.gain_lo, 1),
                        format::number(f.gain_hi, 1)
                    ),
                ),
                None => (format::MISSING.to_string(), format::MISSING.to_string()),
            };
            vec![
                t.layout.clone(),
                t.agent.name().to_string(),
                t.seeds.to_string(),
                t.steps_text(),
                final_return,
                gain,
                t.verdict.text().to_string(),
            ]
        })
        .collect();
    Table::new(
        [
            "layout",
            "agent",
            "seeds",
            "env steps\nper seed",
            "final return",
            "gain over the\nlast quarter",
            "returns",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_break_at_the_space_nearest_the_middle() {
        assert_eq!(two_lines("volume deviation (%)"), "volume\ndeviation (%)");
        assert_eq!(two_lines("overrides"), "overrides");
    }
}
