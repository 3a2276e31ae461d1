//! The report's tables as text cells, shared by the Markdown and the PDF
//! exporters so that both show the same numbers.

use crate::agent_kind::SweepAgent;
use crate::metrics::Metric;
use crate::report::analysis::{
    Analysis, CellAnalysis, ConfigAnalysis, LayoutSize, VariantAnalysis,
};
use crate::report::format;

/// A header row and body rows of text cells.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// `None` without rows: the report says there is no data instead.
    fn new(header: Vec<String>, rows: Vec<Vec<String>>) -> Option<Table> {
        (!rows.is_empty()).then_some(Table { header, rows })
    }
}

/// Agents of the main table: the curriculum agent without and with the override.
pub(crate) const MAIN_AGENTS: [SweepAgent; 2] = [SweepAgent::PpoCl, SweepAgent::PpoClCm];
pub(crate) const PEAK_AGENTS: [SweepAgent; 3] =
    [SweepAgent::NaivePpo, SweepAgent::PpoCl, SweepAgent::PpoClCm];
pub(crate) const BASELINE_AGENTS: [SweepAgent; 3] = [
    SweepAgent::GreedyHigh,
    SweepAgent::GreedyDual,
    SweepAgent::GreedyDualCm,
];
const MAIN_METRICS: [Metric; 3] = [Metric::Collisions, Metric::DevPct, Metric::RewardPerAction];
/// What the baselines add to the main table's metrics.
const SAFETY_METRICS: [Metric; 2] = [Metric::Overflow, Metric::SafetyPct];
const THROUGHPUT_METRICS: [Metric; 4] = [
    Metric::Idle,
    Metric::Volume,
    Metric::Overflow,
    Metric::SafetyPct,
];
const THETA_CURVE_METRICS: [Metric; 4] = [
    Metric::Collisions,
    Metric::Overflow,
    Metric::Volume,
    Metric::Overrides,
];

/// Key columns, then one column per metric. Metric labels break over two
/// lines so that a table fits the PDF page at its full font size.
fn header(first: &[&str], metrics: &[Metric]) -> Vec<String> {
    first
        .iter()
        .map(|s| s.to_string())
        .chain(metrics.iter().map(|m| two_lines(m.label())))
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

/// θ\* of an override configuration, a dash for the others.
fn theta_star(config: &ConfigAnalysis) -> String {
    config.theta.map_or("—".to_string(), format::theta)
}

/// The reported configuration of each of `agents` on each layout, in
/// layout then agent order.
fn reported<'a>(
    variant: &'a VariantAnalysis,
    agents: &'a [SweepAgent],
) -> impl Iterator<Item = (&'a LayoutSize, &'a ConfigAnalysis)> + 'a {
    variant.layouts.iter().flat_map(move |layout| {
        agents
            .iter()
            .filter_map(move |&agent| Some((layout, variant.reported(&layout.name, agent)?)))
    })
}

/// Largest N and binding target per variant and agent.
pub(crate) fn sizing(analysis: &Analysis) -> Option<Table> {
    let rows = analysis
        .variants
        .iter()
        .flat_map(|variant| {
            variant.sizing.iter().map(|sizing| {
                vec![
                    variant.name.clone(),
                    sizing.agent.to_string(),
                    sizing.verdict.largest_text(),
                    sizing.verdict.binding_text(),
                ]
            })
        })
        .collect();
    Table::new(
        ["variant", "agent", "largest N (layout)", "binding target"]
            .map(String::from)
            .to_vec(),
        rows,
    )
}

/// Best and median seed of `agents`, each `metrics` as mean ± std over the
/// seed's rollouts.
pub(crate) fn seed_protocol(
    variant: &VariantAnalysis,
    agents: &[SweepAgent],
    metrics: &[Metric],
) -> Option<Table> {
    let row = |layout: &LayoutSize, config: &ConfigAnalysis, role: &str, cell: &CellAnalysis| {
        [
            layout.name.clone(),
            config.agent.to_string(),
            theta_star(config),
            format!("{role} ({})", cell.seed),
        ]
        .into_iter()
        .chain(metrics.iter().map(|&m| format::mean_std(m, cell.metric(m))))
        .collect::<Vec<String>>()
    };
    let rows = reported(variant, agents)
        .flat_map(|(layout, config)| {
            [
                ("best", config.best_seed()),
                ("median", config.median_seed()),
            ]
            .into_iter()
            .filter_map(move |(role, cell)| Some(row(layout, config, role, cell?)))
        })
        .collect();
    Table::new(header(&["layout", "agent", "θ*", "seed"], metrics), rows)
}

/// PPO-CL and PPO-CL-CM: collisions, volume deviation, reward per action.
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

/// Higher/lower peak ratio and actions per container of the learned agents.
pub(crate) fn peaks(variant: &VariantAnalysis) -> Option<Table> {
    let rows = reported(variant, &PEAK_AGENTS)
        .map(|(layout, config)| {
            vec![
                layout.name.clone(),
                config.agent.to_string(),
                theta_star(config),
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

/// Idle time, volume, overflow and safety of every agent, mean [95% CI].
pub(crate) fn throughput(variant: &VariantAnalysis) -> Option<Table> {
    let rows = reported(variant, &variant.agents)
        .map(|(layout, config)| {
            [
                layout.name.clone(),
                config.agent.to_string(),
                theta_star(config),
            ]
            .into_iter()
            .chain(THROUGHPUT_METRICS.iter().map(|&m| {
                let metric = config.metric(m);
                format::mean_ci(m, metric.summary.mean, &metric.ci)
            }))
            .collect()
        })
        .collect();
    Table::new(
        header(&["layout", "agent", "θ*"], &THROUGHPUT_METRICS),
        rows,
    )
}

/// Every θ of every override agent and layout, θ\* marked.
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
            [
                config.layout.clone(),
                config.agent.to_string(),
                config.theta.map_or_else(String::new, format::theta),
                format::number(config.metric(Metric::Collisions).summary.cv_pct, 1),
            ]
            .into_iter()
            .chain(
                THETA_CURVE_METRICS
                    .iter()
                    .map(|&m| format::metric_value(m, config.metric(m).summary.mean)),
            )
            .chain([if config.theta_star { "✓" } else { "" }.to_string()])
            .collect()
        })
        .collect();
    let mut columns = header(&["layout", "agent", "θ", "CV (%)"], &THETA_CURVE_METRICS);
    columns.push("θ*".to_string());
    Table::new(columns, rows)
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
