//! What the report says, in order, independent of the output format: the
//! Markdown and the PDF exporters render the same elements.

use crate::agent_kind::SweepAgent;
use crate::report::analysis::{Analysis, SizingTarget, VariantAnalysis};
use crate::report::charts::{Chart, VariantCharts, TRACE_WINDOW_STEPS};
use crate::report::format;
use crate::report::tables::{self, Table, BASELINE_AGENTS, MAIN_AGENTS, PEAK_AGENTS};
use crate::scenario::{Scenario, ThetaCriterion};
use crate::stats::CONFIDENCE_LEVEL;

/// One piece of report content.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Element<'a> {
    /// Level 1 is the document title, level 2 a part (the sizing answer or a
    /// variant), level 3 a section within it.
    Heading(u8, String),
    Paragraph(String),
    /// How to read a section: after its heading in Markdown, after its
    /// tables and charts in the PDF, where a note between a heading and a
    /// table could strand both at the foot of a page.
    Note(String),
    Bullets(Vec<String>),
    Table(Table),
    Chart(&'a Chart),
}

/// Headings of the report's parts and sections, also checked by tests.
pub(crate) mod headings {
    pub const SIZING: &str = "Sizing recommendation";
    pub const MAIN: &str = "PPO-CL and PPO-CL-CM: best and median seed";
    pub const PEAKS: &str = "Peak hits and actions per container";
    pub const BASELINES: &str = "Rule-based baselines";
    pub const THROUGHPUT: &str = "Throughput and safety";
    pub const THETA: &str = "Override threshold θ";
    pub const TRACES: &str = "Sample volume traces";
}

/// The whole report; `charts` holds each variant's charts in analysis order.
pub(crate) fn document<'a>(
    scenario: &Scenario,
    analysis: &Analysis,
    charts: &'a [VariantCharts],
) -> Vec<Element<'a>> {
    let mut elements = vec![
        Element::Heading(1, format!("Sweep report: {}", scenario.file.name)),
        Element::Bullets(overview(scenario, analysis)),
    ];
    if analysis.variants.is_empty() {
        elements.push(Element::Paragraph(
            "The sweep has no episodes yet: there is nothing to report.".into(),
        ));
        return elements;
    }
    sizing_part(&mut elements, scenario, analysis, charts);
    for (index, (variant, charts)) in analysis.variants.iter().zip(charts).enumerate() {
        variant_part(&mut elements, scenario, variant, index == 0, charts);
    }
    elements
}

fn overview(scenario: &Scenario, analysis: &Analysis) -> Vec<String> {
    let file = &scenario.file;
    let mut layouts: Vec<String> = Vec::new();
    let mut agents: Vec<SweepAgent> = Vec::new();
    for variant in &analysis.variants {
        for layout in &variant.layouts {
            if !layouts.contains(&layout.name) {
                layouts.push(layout.name.clone());
            }
        }
        for agent in &variant.agents {
            if !agents.contains(agent) {
                agents.push(*agent);
            }
        }
    }
    let hash: String = scenario.hash.chars().take(16).collect();
    vec![
        format!("Scenario: {} ({}), hash {hash}", file.name, scenario.source),
        format!(
            "Results: {} cells, {} episodes",
            analysis.cells, analysis.episodes
        ),
        format!(
            "Variants: {} (the first is the main one)",
            join(analysis.variants.iter().map(|v| v.name.clone()))
        ),
        format!("Layouts: {}", join(layouts)),
        format!("Agents: {}", join(agents.iter().map(SweepAgent::to_string))),
        format!(
            "Protocol: {} policy seeds × {} rollouts per configuration; θ grid {}; shift of {} steps of {} s",
            file.evaluation.policy_seeds,
            file.evaluation.rollouts,
            join(file.collision.theta_grid.iter().map(|t| format::theta(*t))),
            file.episode.steps,
            file.episode.dt,
        ),
        format!(
            "Statistics: {:.0}% percentile-bootstrap intervals of the mean from {} resamples; critical limit = higher peak + {}",
            100.0 * CONFIDENCE_LEVEL,
            file.sweep.bootstrap_resamples,
            file.evaluation.safety_margin,
        ),
    ]
}

fn join(items: impl IntoIterator<Item = String>) -> String {
    items.into_iter().collect::<Vec<_>>().join(", ")
}

fn sizing_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    analysis: &Analysis,
    charts: &'a [VariantCharts],
) {
    let targets = &scenario.file.sizing;
    elements.push(Element::Heading(2, headings::SIZING.into()));
    elements.push(Element::Paragraph(
        "The recommended size is the largest number of containers N such that this N and every \
         smaller evaluated N meet every target with the upper end of their 95% confidence \
         interval (layouts of equal N must all pass). Override agents are judged at their θ* of \
         each layout. The binding target is the one that fails at the next larger evaluated N."
            .into(),
    ));
    elements.push(Element::Bullets(
        SizingTarget::ALL
            .iter()
            .map(|t| format!("target: {}", t.describe(targets)))
            .collect(),
    ));
    push_table(elements, tables::sizing(analysis), "No agent has results.");
    elements.extend(
        charts
            .iter()
            .filter_map(|c| c.sizing.as_ref())
            .map(Element::Chart),
    );
}

fn variant_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    variant: &VariantAnalysis,
    is_main: bool,
    charts: &'a VariantCharts,
) {
    let main_note = if is_main { " (main)" } else { "" };
    elements.push(Element::Heading(
        2,
        format!("Variant {}{main_note}", variant.name),
    ));
    let seed_note = "Each seed is scored by its mean collision steps over its rollouts. The best \
                     seed has the fewest; the median seed is the median of the other seeds (of \
                     two middle ones the better). Cells are mean ± std over that seed's rollouts.";

    section(elements, headings::MAIN, seed_note);
    push_table(elements, tables::main(variant), &no_data(&MAIN_AGENTS));

    section(
        elements,
        headings::PEAKS,
        "Higher/lower peak hits is Σ higher-peak hits / Σ lower-peak hits over all episodes \
         (n/a without a lower-peak hit). Empties and lost requests are per container per shift.",
    );
    push_table(elements, tables::peaks(variant), &no_data(&PEAK_AGENTS));

    section(elements, headings::BASELINES, seed_note);
    let baselines = tables::baselines(variant);
    if baselines.is_empty() {
        elements.push(Element::Paragraph(no_data(&BASELINE_AGENTS)));
    }
    elements.extend(baselines.into_iter().map(Element::Table));

    section(
        elements,
        headings::THROUGHPUT,
        "Mean [95% CI] over every episode of every seed (policy seeds × rollouts). Per-episode \
         ratios that are undefined (no empties) are left out. With no overflow observed, the interval of the overflow \
         rate collapses to [0, 0]; it does not prove the rate is zero.",
    );
    push_table(elements, tables::throughput(variant), "No results.");
    elements.extend(charts.throughput.iter().map(Element::Chart));

    let criterion = match scenario.file.sweep.theta_star {
        ThetaCriterion::MinCv => "the lowest CV (MODEL.md's rule, `sweep.theta_star = \"min_cv\"`)",
        ThetaCriterion::MinCollisions => {
            "the fewest mean collision steps (`sweep.theta_star = \"min_collisions\"`)"
        }
    };
    section(
        elements,
        headings::THETA,
        &format!(
            "CV is the coefficient of variation of collision steps over all episodes; θ* (✓) is \
             the θ with {criterion}; ties go to the smaller θ and an undefined figure (a θ \
             without any collision step has no CV) ranks last. Other columns are means per shift."
        ),
    );
    push_table(
        elements,
        tables::theta_curve(variant),
        "No override agent in this variant.",
    );
    elements.extend(charts.cv_theta.iter().map(Element::Chart));

    section(
        elements,
        headings::TRACES,
        &format!(
            "One episode per agent on the largest layout (at θ* for override agents, the \
             smallest seed with a stored trace), first {TRACE_WINDOW_STEPS} steps. Each line is \
             a container's volume minus its higher peak: 0 is the higher peak, +{} the critical \
             limit.",
            scenario.file.evaluation.safety_margin
        ),
    );
    if charts.traces.is_empty() {
        elements.push(Element::Paragraph(
            "No trace was stored for this variant.".into(),
        ));
    }
    elements.extend(charts.traces.iter().map(Element::Chart));
}

fn section(elements: &mut Vec<Element>, heading: &str, note: &str) {
    elements.push(Element::Heading(3, heading.into()));
    elements.push(Element::Note(note.into()));
}

fn push_table(elements: &mut Vec<Element>, table: Option<Table>, missing: &str) {
    elements.push(match table {
        Some(table) => Element::Table(table),
        None => Element::Paragraph(missing.into()),
    });
}

fn no_data(agents: &[SweepAgent]) -> String {
    format!(
        "No results for {} in this variant.",
        join(agents.iter().map(SweepAgent::to_string))
    )
}
