//! `bunkerlab compare`: two or more studies side by side (docs/compare.md).
//!
//! A *column* is one variant of one study's store; the first column is the
//! baseline and every other column is compared with it. Layouts are matched
//! by containers per press, so one press serving 12 containers meets two
//! presses serving 24. Each difference is "column − baseline" of a metric's
//! figure on the deployed policies' evaluation shifts, with the interval of
//! [`crate::decision::difference`]: paired when both ran the same layout on
//! the same facility seeds, unpaired otherwise.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure};

use crate::agent_kind::SweepAgent;
use crate::decision::{difference, Pairing, Target};
use crate::metrics::Metric;
use crate::render::chart::{self, LineSeries, Panel};
use crate::report::analysis::{Analysis, ConfigAnalysis, VariantAnalysis};
use crate::report::charts::Chart;
use crate::report::content::Element;
use crate::report::csv::document as csv_document;
use crate::report::format::{self, csv_float};
use crate::report::tables::Table;
use crate::report::wording::VerdictWording;
use crate::report::{exports, write_exports, Export};
use crate::rng::derive_seed;
use crate::stats::{ConfidenceInterval, CONFIDENCE_LEVEL};
use crate::sweep::{Answer, EpisodeRecord, Stage, SweepResults};

/// A study to compare: a store's contents under the name it is shown by.
pub struct Study {
    pub label: String,
    pub results: SweepResults,
}

/// The metrics the comparison's tables show; `compare.csv` holds them all.
const SHOWN: [Metric; 11] = [
    Metric::Overflow,
    Metric::SafetyPct,
    Metric::Collisions,
    Metric::DevPct,
    Metric::Throughput,
    Metric::HigherPeakPct,
    Metric::Volume,
    Metric::Bales,
    Metric::Utilisation,
    Metric::Empties,
    Metric::InvalidRequests,
];

/// What `compare` prints once it has written its files.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonSummary {
    /// Column labels, the baseline first.
    pub columns: Vec<String>,
    /// Compared (size, agent) pairs per column after the baseline.
    pub compared: Vec<usize>,
    pub paired: usize,
    pub unpaired: usize,
    pub files: Vec<PathBuf>,
}

/// A layout of a column: name, containers, presses.
type LayoutShape = (String, usize, usize);

/// One variant of one study.
struct Column<'a> {
    label: String,
    study: &'a Study,
    variant: &'a VariantAnalysis,
    /// By containers per press.
    layouts: Vec<LayoutShape>,
}

/// One metric of one agent at one size, a column against the baseline.
#[derive(Debug, Clone)]
struct Difference {
    column: usize,
    per_press: f64,
    agent: SweepAgent,
    layouts: (String, String),
    metric: Metric,
    figures: [(f64, ConfidenceInterval); 2],
    shifts: (usize, usize),
    pairing: Pairing,
    difference: f64,
    ci: ConfidenceInterval,
}

/// Writes `compare.md`, `compare.html`, `compare.pdf`, `compare.csv` and
/// `differences.svg` into `dir`. Refuses an incomplete store, fewer than
/// two columns, and a column that shares no containers-per-press size or
/// no agent with the baseline; it then writes nothing.
pub fn write_comparison(studies: &[Study], dir: &Path) -> anyhow::Result<ComparisonSummary> {
    let analyses: Vec<Analysis> = studies
        .iter()
        .map(|s| Analysis::of(&s.results, None))
        .collect();
    for (study, analysis) in studies.iter().zip(&analyses) {
        ensure!(
            analysis.completeness.is_complete(),
            "{}: the store holds part of its grid ({}); finish its sweep (rerunning it resumes) before comparing",
            study.label,
            analysis.completeness.text()
        );
    }
    let columns = columns(studies, &analyses)?;
    ensure!(
        columns.len() >= 2,
        "nothing to compare: {} holds a single variant; name two or more stores, or one swept with several variants",
        columns.first().map_or("the store", |c| c.label.as_str())
    );
    let mut differences = Vec::new();
    for (index, column) in columns.iter().enumerate().skip(1) {
        differences.extend(compare_columns(&columns[0], column, index)?);
    }
    let chart = differences_chart(&columns, &differences)?;
    let elements = document(&columns, &differences, &chart);

    let files = write_exports(
        dir,
        &elements,
        exports(
            "compare",
            [
                Export::new("compare.csv", |_| {
                    Ok(csv(&columns, &differences).into_bytes())
                }),
                Export::chart(&chart),
            ],
        ),
    )?;

    // One row per compared (size, agent): its overflow-rate difference.
    let compared: Vec<&Difference> = differences
        .iter()
        .filter(|d| d.metric == Metric::Overflow)
        .collect();
    Ok(ComparisonSummary {
        columns: columns.iter().map(|c| c.label.clone()).collect(),
        compared: (1..columns.len())
            .map(|i| compared.iter().filter(|d| d.column == i).count())
            .collect(),
        paired: compared
            .iter()
            .filter(|d| d.pairing == Pairing::Paired)
            .count(),
        unpaired: compared
            .iter()
            .filter(|d| d.pairing == Pairing::Unpaired)
            .count(),
        files,
    })
}

fn columns<'a>(studies: &'a [Study], analyses: &'a [Analysis]) -> anyhow::Result<Vec<Column<'a>>> {
    let mut columns: Vec<Column> = Vec::new();
    for (study, analysis) in studies.iter().zip(analyses) {
        for variant in &analysis.variants {
            let label = if analysis.variants.len() == 1 {
                study.label.clone()
            } else {
                format!("{} / {}", study.label, variant.name)
            };
            if columns.iter().any(|c| c.label == label) {
                bail!("two studies are both called `{label}`: give their folders different names");
            }
            if let Some(base) = columns
                .first()
                .filter(|c| c.variant.volume_unit != variant.volume_unit)
            {
                bail!(
                    "`{label}` measures volume in {} and `{}` in {}: studies compare only in one volume unit",
                    variant.volume_unit,
                    base.label,
                    base.variant.volume_unit
                );
            }
            let mut layouts = Vec::new();
            for layout in &variant.layouts {
                let presses = study.results.scenario.layout(&layout.name)?.presses;
                layouts.push((layout.name.clone(), layout.containers, presses));
            }
            layouts.sort_by(|a, b| per_press(a).total_cmp(&per_press(b)));
            columns.push(Column {
                label,
                study,
                variant,
                layouts,
            });
        }
    }
    Ok(columns)
}

fn per_press((_, containers, presses): &LayoutShape) -> f64 {
    *containers as f64 / *presses as f64
}

fn layouts_text(column: &Column) -> String {
    column
        .layouts
        .iter()
        .map(|(name, ..)| name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The deployed policy's evaluation shifts of `agent` on `layout`, by
/// facility seed.
fn evaluation_shifts<'a>(
    column: &Column<'a>,
    layout: &str,
    agent: SweepAgent,
) -> Vec<&'a EpisodeRecord> {
    let mut shifts: Vec<&EpisodeRecord> = column
        .study
        .results
        .episodes
        .iter()
        .filter(|e| {
            matches!(e.cell.stage, Stage::Deployed(_))
                && e.cell.variant == column.variant.name
                && e.cell.layout == layout
                && e.cell.agent == agent
        })
        .collect();
    shifts.sort_by_key(|e| (e.shift_seed, e.episode));
    shifts
}

fn compare_columns(base: &Column, other: &Column, index: usize) -> anyhow::Result<Vec<Difference>> {
    let matches: Vec<(&LayoutShape, &LayoutShape)> = base
        .layouts
        .iter()
        .flat_map(|a| {
            other
                .layouts
                .iter()
                .filter(move |b| a.1 * b.2 == b.1 * a.2)
                .map(move |b| (a, b))
        })
        .collect();
    ensure!(
        !matches.is_empty(),
        "{} ({}) and {} ({}) share no layout size (containers per press): there is nothing to compare",
        base.label,
        layouts_text(base),
        other.label,
        layouts_text(other)
    );
    let agents: Vec<SweepAgent> = base
        .variant
        .agents
        .iter()
        .copied()
        .filter(|a| other.variant.agents.contains(a))
        .collect();
    ensure!(
        !agents.is_empty(),
        "{} and {} share no agent: there is nothing to compare",
        base.label,
        other.label
    );
    let scenario = &base.study.results.scenario.file;
    let mut differences = Vec::new();
    for (a, b) in matches {
        for &agent in &agents {
            let (Some(config_a), Some(config_b)) = (
                base.variant.reported(&a.0, agent),
                other.variant.reported(&b.0, agent),
            ) else {
                continue;
            };
            let (shifts_a, shifts_b) = (
                evaluation_shifts(base, &a.0, agent),
                evaluation_shifts(other, &b.0, agent),
            );
            let same_shifts = shifts_a.len() == shifts_b.len()
                && shifts_a
                    .iter()
                    .zip(&shifts_b)
                    .all(|(x, y)| x.shift_seed == y.shift_seed);
            let pairing = if a.0 == b.0 && same_shifts {
                Pairing::Paired
            } else {
                Pairing::Unpaired
            };
            for metric in Metric::ALL {
                let seed = derive_seed(
                    scenario.seed,
                    &format!("compare/{}/{}/{agent}/{}", other.label, b.0, metric.name()),
                    index as u64,
                );
                let (value, ci) = difference(
                    metric,
                    &shifts_a,
                    &shifts_b,
                    pairing,
                    CONFIDENCE_LEVEL,
                    scenario.sweep.bootstrap_resamples,
                    seed,
                );
                let figure = |config: &ConfigAnalysis| {
                    let m = config.metric(metric);
                    (m.estimate, m.ci)
                };
                differences.push(Difference {
                    column: index,
                    per_press: per_press(a),
                    agent,
                    layouts: (a.0.clone(), b.0.clone()),
                    metric,
                    figures: [figure(config_a), figure(config_b)],
                    shifts: (shifts_a.len(), shifts_b.len()),
                    pairing,
                    difference: value,
                    ci,
                });
            }
        }
    }
    Ok(differences)
}

fn size_text(per_press: f64) -> String {
    format::number(per_press, if per_press.fract() == 0.0 { 0 } else { 1 })
}

/// The comparison's document: the studies, their sizing answers side by
/// side, and the differences from the baseline (chart and tables).
fn document<'a>(
    columns: &[Column],
    differences: &[Difference],
    chart: &'a Chart,
) -> Vec<Element<'a>> {
    let labels: Vec<&str> = columns.iter().map(|c| c.label.as_str()).collect();
    let mut elements = vec![
        Element::Heading(1, format!("Comparison: {}", labels.join(" vs "))),
        studies(columns),
        Element::Heading(2, "Sizing answers side by side".into()),
        sizing_answers(columns),
        Element::Note(
            "Each study's recommended number of containers, by its own targets and sequential \
             evaluation, as its report gives it; n/a where the study did not run the agent. A \
             layout NbMp has N containers and M presses."
                .into(),
        ),
    ];
    let base = &columns[0].label;
    elements.push(Element::Heading(2, format!("Differences from {base}")));
    elements.push(Element::Chart(chart));
    elements.push(Element::Note(format!(
        "Each difference is the study's figure minus the baseline's ({base}) for the same \
         agent's deployed policy on its evaluation shifts, at the same number of containers \
         per press, with its {:.0}% interval. Paired: both ran the same layout on the same \
         facility seeds, and the interval is of the per-shift differences. Unpaired: \
         independent shifts. Overflow rate: Newcombe's score interval; pooled ratios: a \
         bootstrap over whole shifts; means per shift: Student's t (paired) or Welch \
         (unpaired). An interval that excludes 0 is a difference the data show.",
        CONFIDENCE_LEVEL * 100.0
    )));
    for metric in SHOWN {
        if let Some(table) = difference_table(columns, differences, metric) {
            elements.push(Element::Heading(
                3,
                metric.label(&columns[0].variant.volume_unit),
            ));
            elements.push(Element::Table(table));
        }
    }
    elements
}

/// Each column's study: scenario, seed, variant and layouts.
fn studies<'a>(columns: &[Column]) -> Element<'a> {
    Element::Bullets(
        columns
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let scenario = &c.study.results.scenario.file;
                format!(
                    "{}{}: scenario `{}` (seed {}), variant `{}`, layouts {}",
                    c.label,
                    if i == 0 { " (baseline)" } else { "" },
                    scenario.name,
                    scenario.seed,
                    c.variant.name,
                    layouts_text(c)
                )
            })
            .collect(),
    )
}

/// Every (agent, answer) any column sized, with each column's answer.
fn sizing_answers<'a>(columns: &[Column]) -> Element<'a> {
    let mut answers: Vec<(SweepAgent, Answer)> = Vec::new();
    for column in columns {
        for sizing in &column.variant.sizing {
            if !answers.contains(&(sizing.agent, sizing.answer)) {
                answers.push((sizing.agent, sizing.answer));
            }
        }
    }
    answers.sort();
    let header = ["agent".to_string(), "answer".to_string()]
        .into_iter()
        .chain(columns.iter().map(|c| c.label.clone()))
        .collect();
    let rows = answers
        .iter()
        .map(|&(agent, answer)| {
            let mut row = vec![agent.to_string(), answer.name().to_string()];
            row.extend(columns.iter().map(|c| {
                c.variant
                    .sizing_of(agent, answer)
                    .map_or_else(|| format::MISSING.to_string(), |s| s.verdict.largest_text())
            }));
            row
        })
        .collect();
    Element::Table(Table { header, rows })
}

/// One row per difference of `metric`, with a study column when more than
/// one study is compared with the baseline; `None` without a difference.
fn difference_table(
    columns: &[Column],
    differences: &[Difference],
    metric: Metric,
) -> Option<Table> {
    let several = columns.len() > 2;
    let rows: Vec<Vec<String>> = differences
        .iter()
        .filter(|d| d.metric == metric)
        .map(|d| {
            let mut row = vec![
                size_text(d.per_press),
                d.agent.to_string(),
                format!("{} / {}", d.layouts.0, d.layouts.1),
            ];
            if several {
                row.push(columns[d.column].label.clone());
            }
            row.extend([
                format::mean_ci(metric, d.figures[0].0, &d.figures[0].1),
                format::mean_ci(metric, d.figures[1].0, &d.figures[1].1),
                format::mean_ci(metric, d.difference, &d.ci),
                d.pairing.name().to_string(),
                format!("{} / {}", d.shifts.0, d.shifts.1),
            ]);
            row
        })
        .collect();
    if rows.is_empty() {
        return None;
    }
    let mut header: Vec<String> = ["per press", "agent", "layout"].map(String::from).to_vec();
    if several {
        header.push("study".into());
    }
    header.extend([
        columns[0].label.clone(),
        if several {
            "study's".to_string()
        } else {
            columns[1].label.clone()
        },
        "difference".into(),
        "pairing".into(),
        "shifts".into(),
    ]);
    Some(Table { header, rows })
}

/// One panel per sizing target: the difference from the baseline against
/// containers per press, one line per agent (and study), 0 drawn.
fn differences_chart(columns: &[Column], differences: &[Difference]) -> anyhow::Result<Chart> {
    let mut lines: Vec<(usize, SweepAgent)> = Vec::new();
    for d in differences {
        if !lines.contains(&(d.column, d.agent)) {
            lines.push((d.column, d.agent));
        }
    }
    let panels: Vec<Panel> = Target::ALL
        .iter()
        .map(|target| {
            let metric = target.metric();
            Panel {
                title: format!(
                    "{} (difference)",
                    metric.label(&columns[0].variant.volume_unit)
                ),
                series: lines
                    .iter()
                    .map(|&(column, agent)| {
                        let mine: Vec<&Difference> = differences
                            .iter()
                            .filter(|d| {
                                d.metric == metric && d.column == column && d.agent == agent
                            })
                            .collect();
                        LineSeries {
                            name: if columns.len() > 2 {
                                format!("{}: {agent}", columns[column].label)
                            } else {
                                agent.to_string()
                            },
                            points: mine.iter().map(|d| (d.per_press, d.difference)).collect(),
                            err: Some(mine.iter().map(|d| (d.ci.lo, d.ci.hi)).collect()),
                        }
                    })
                    .collect(),
                reference: vec![("no difference".into(), 0.0)],
                zoom: None,
            }
        })
        .collect();
    let title = format!(
        "Differences from {} with {:.0}% intervals",
        columns[0].label,
        CONFIDENCE_LEVEL * 100.0
    );
    let svg = chart::panel_grid(&title, "containers per press", &panels, 3)?;
    Ok(Chart {
        file_name: "differences.svg".into(),
        title,
        svg,
    })
}

/// Every metric of every compared pair, machine-readable.
fn csv(columns: &[Column], differences: &[Difference]) -> String {
    let header = [
        "baseline",
        "study",
        "containers_per_press",
        "agent",
        "baseline_layout",
        "study_layout",
        "metric",
        "pairing",
        "baseline_shifts",
        "study_shifts",
        "baseline_value",
        "baseline_lo",
        "baseline_hi",
        "study_value",
        "study_lo",
        "study_hi",
        "difference",
        "difference_lo",
        "difference_hi",
    ]
    .map(String::from)
    .to_vec();
    let rows = differences.iter().map(|d| {
        let mut row = vec![
            columns[0].label.clone(),
            columns[d.column].label.clone(),
            csv_float(d.per_press),
            d.agent.to_string(),
            d.layouts.0.clone(),
            d.layouts.1.clone(),
            d.metric.name().to_string(),
            d.pairing.name().to_string(),
            d.shifts.0.to_string(),
            d.shifts.1.to_string(),
        ];
        for (value, ci) in &d.figures {
            row.extend([*value, ci.lo, ci.hi].map(csv_float));
        }
        row.extend([d.difference, d.ci.lo, d.ci.hi].map(csv_float));
        row
    });
    csv_document(header, rows)
}
