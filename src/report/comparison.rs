//! `bunkerlab compare`: two or more studies side by side (docs/compare.md).
//!
//! A *column* is one variant of one study's store; the first column is the
//! baseline and every other column is compared with it. Layouts are matched
//! by containers per press (one press serving 12 containers meets two
//! presses serving 24: how far one press goes), or by their containers (12
//! containers with one press meets the same 12 with two: what a second
//! press buys). Each difference is "column − baseline" of a metric's
//! figure on the deployed policies' evaluation shifts, with the interval of
//! [`crate::decision::difference`]: paired when both ran the same layout on
//! the same facility seeds, unpaired otherwise.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure};

use crate::agent_kind::SweepAgent;
use crate::decision::{difference, Pairing, Target};
use crate::facility::ContainerSpec;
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

/// The figures of a press that is down, shown when a study has outages.
const OUTAGE_METRICS: [Metric; 3] = [
    Metric::DownHours,
    Metric::DownOverflow,
    Metric::DownCollisions,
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

/// How layouts of two studies are matched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Matching {
    /// Equal containers per press: 7b1p meets 14b2p.
    PerPress,
    /// The same containers, whatever the presses: 12b1p meets 12b2p.
    Containers,
}

impl Matching {
    fn size(self, shape: &LayoutShape) -> f64 {
        match self {
            Matching::PerPress => shape.containers.len() as f64 / shape.presses as f64,
            Matching::Containers => shape.containers.len() as f64,
        }
    }

    fn matches(self, a: &LayoutShape, b: &LayoutShape) -> bool {
        match self {
            Matching::PerPress => a.containers.len() * b.presses == b.containers.len() * a.presses,
            Matching::Containers => a.containers == b.containers,
        }
    }

    /// The other matching, which a refusal suggests.
    fn other(self) -> Matching {
        match self {
            Matching::PerPress => Matching::Containers,
            Matching::Containers => Matching::PerPress,
        }
    }

    /// The value of `compare --match`, as clap spells it.
    fn flag(self) -> String {
        clap::ValueEnum::to_possible_value(&self)
            .expect("every matching is a --match value")
            .get_name()
            .to_string()
    }

    /// The size axis, as tables and charts name it.
    fn axis(self) -> &'static str {
        match self {
            Matching::PerPress => "containers per press",
            Matching::Containers => "containers",
        }
    }

    fn column_header(self) -> &'static str {
        match self {
            Matching::PerPress => "per press",
            Matching::Containers => "containers",
        }
    }

    fn csv_name(self) -> &'static str {
        match self {
            Matching::PerPress => "containers_per_press",
            Matching::Containers => "containers",
        }
    }

    /// What two matched layouts share, for the notes.
    fn shared(self) -> &'static str {
        match self {
            Matching::PerPress => "at the same number of containers per press",
            Matching::Containers => "with the same containers (the presses may differ)",
        }
    }
}

/// A layout of a column.
struct LayoutShape {
    name: String,
    containers: Vec<ContainerSpec>,
    presses: usize,
}

/// One variant of one study.
struct Column<'a> {
    label: String,
    study: &'a Study,
    variant: &'a VariantAnalysis,
    /// By the matching's size.
    layouts: Vec<LayoutShape>,
}

/// One metric of one agent at one size, a column against the baseline.
#[derive(Debug, Clone)]
struct Difference {
    column: usize,
    /// The matched layouts' size: containers per press, or containers.
    size: f64,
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
/// `differences.svg` into `dir`, layouts matched by `matching`. Refuses an
/// incomplete store, fewer than two columns, and a column that shares no
/// matched layout or no agent with the baseline; it then writes nothing.
pub fn write_comparison(
    studies: &[Study],
    dir: &Path,
    matching: Matching,
) -> anyhow::Result<ComparisonSummary> {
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
    let columns = columns(studies, &analyses, matching)?;
    ensure!(
        columns.len() >= 2,
        "nothing to compare: {} holds a single variant; name two or more stores, or one swept with several variants",
        columns.first().map_or("the store", |c| c.label.as_str())
    );
    let mut differences = Vec::new();
    for (index, column) in columns.iter().enumerate().skip(1) {
        differences.extend(compare_columns(&columns[0], column, index, matching)?);
    }
    let chart = differences_chart(&columns, &differences, matching)?;
    let elements = document(&columns, &differences, &chart, matching);

    let files = write_exports(
        dir,
        &elements,
        exports(
            "compare",
            [
                Export::new("compare.csv", |_| {
                    Ok(csv(&columns, &differences, matching).into_bytes())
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

fn columns<'a>(
    studies: &'a [Study],
    analyses: &'a [Analysis],
    matching: Matching,
) -> anyhow::Result<Vec<Column<'a>>> {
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
                let facility = study.results.scenario.layout(&layout.name)?;
                layouts.push(LayoutShape {
                    name: layout.name.clone(),
                    containers: facility.containers,
                    presses: facility.presses,
                });
            }
            layouts.sort_by(|a, b| matching.size(a).total_cmp(&matching.size(b)));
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

fn layouts_text(column: &Column) -> String {
    column
        .layouts
        .iter()
        .map(|shape| shape.name.as_str())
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

fn compare_columns(
    base: &Column,
    other: &Column,
    index: usize,
    matching: Matching,
) -> anyhow::Result<Vec<Difference>> {
    let matches: Vec<(&LayoutShape, &LayoutShape)> = base
        .layouts
        .iter()
        .flat_map(|a| {
            other
                .layouts
                .iter()
                .filter(move |b| matching.matches(a, b))
                .map(move |b| (a, b))
        })
        .collect();
    ensure!(
        !matches.is_empty(),
        "{} ({}) and {} ({}) share no layout of the same {}: there is nothing to compare (`--match {}` matches {})",
        base.label,
        layouts_text(base),
        other.label,
        layouts_text(other),
        matching.axis(),
        matching.other().flag(),
        matching.other().axis(),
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
                base.variant.reported(&a.name, agent),
                other.variant.reported(&b.name, agent),
            ) else {
                continue;
            };
            let (shifts_a, shifts_b) = (
                evaluation_shifts(base, &a.name, agent),
                evaluation_shifts(other, &b.name, agent),
            );
            let same_shifts = shifts_a.len() == shifts_b.len()
                && shifts_a
                    .iter()
                    .zip(&shifts_b)
                    .all(|(x, y)| x.shift_seed == y.shift_seed);
            let pairing = if a.name == b.name && same_shifts {
                Pairing::Paired
            } else {
                Pairing::Unpaired
            };
            for metric in Metric::ALL {
                let seed = derive_seed(
                    scenario.seed,
                    &format!(
                        "compare/{}/{}/{agent}/{}",
                        other.label,
                        b.name,
                        metric.name()
                    ),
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
                    size: matching.size(a),
                    agent,
                    layouts: (a.name.clone(), b.name.clone()),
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

fn size_text(size: f64) -> String {
    format::number(size, if size.fract() == 0.0 { 0 } else { 1 })
}

/// The comparison's document: the studies, their sizing answers side by
/// side, and the differences from the baseline (chart and tables).
fn document<'a>(
    columns: &[Column],
    differences: &[Difference],
    chart: &'a Chart,
    matching: Matching,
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
    if let Some(table) = headroom_answers(columns, matching) {
        elements.push(Element::Heading(2, "Growth headroom side by side".into()));
        elements.push(table);
        elements.push(Element::Note(format!(
            "Each study's bracket of the inflow multiplier its controller to install holds its \
             targets at (holds – fails), by its own headroom search, on its layouts of the same \
             {}; n/a where the study did not search it.",
            matching.axis()
        )));
    }
    if let Some(table) = theta_by_hour_answers(columns, matching) {
        elements.push(Element::Heading(2, "θ by hour side by side".into()));
        elements.push(table);
        elements.push(Element::Note(format!(
            "Each study's verdict on a θ schedule that follows the day against its best \
             constant θ, with the schedule it tuned, on its layouts of the same {}; n/a where the \
             study did not run it (docs/theta-by-hour.md).",
            matching.axis()
        )));
    }
    let base = &columns[0].label;
    elements.push(Element::Heading(2, format!("Differences from {base}")));
    elements.push(Element::Chart(chart));
    elements.push(Element::Note(format!(
        "Each difference is the study's figure minus the baseline's ({base}) for the same \
         agent's controller to install on its evaluation shifts, {}, with its {:.0}% interval. Paired: both ran the same layout on the same \
         facility seeds, and the interval is of the per-shift differences. Unpaired: \
         independent shifts. Overflow rate: Newcombe's score interval; pooled ratios: a \
         bootstrap over whole shifts; means per shift: Student's t (paired) or Welch \
         (unpaired). An interval that excludes 0 is a difference the data show.",
        matching.shared(),
        CONFIDENCE_LEVEL * 100.0
    )));
    // The outage figures only where a study takes presses out: elsewhere
    // they are 0 on both sides.
    let outages = differences
        .iter()
        .any(|d| d.metric == Metric::DownHours && d.figures.iter().any(|f| f.0 > 0.0));
    let outage_metrics = outages.then_some(OUTAGE_METRICS).into_iter().flatten();
    for metric in SHOWN.into_iter().chain(outage_metrics) {
        if let Some(table) = difference_table(columns, differences, metric, matching) {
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
            let mut row = vec![agent.to_string(), answer.label().to_string()];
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

/// Every (agent, size) a column searched the headroom of, with each
/// column's bracket there; `None` when no column searched any.
fn headroom_answers<'a>(columns: &[Column], matching: Matching) -> Option<Element<'a>> {
    side_by_side(columns, matching, |variant| {
        variant
            .headroom
            .iter()
            .map(|h| (h.agent, h.layout.as_str(), h.bracket_text()))
            .collect()
    })
}

/// Every (override agent, size) a column studied θ by hour on, with each
/// column's verdict and schedule; `None` when no column studied any.
fn theta_by_hour_answers<'a>(columns: &[Column], matching: Matching) -> Option<Element<'a>> {
    side_by_side(columns, matching, |variant| {
        variant
            .theta_by_hour
            .iter()
            .map(|st| {
                let thetas: Vec<String> = st
                    .tuning
                    .schedule
                    .thetas
                    .iter()
                    .map(|&t| format::theta(t))
                    .collect();
                let text = format!("{} (θ {})", st.verdict.words(), thetas.join(" / "));
                (st.agent, st.layout.as_str(), text)
            })
            .collect()
    })
}

/// A table of one text per (agent, size) per column, from each column's
/// (agent, layout, text) entries; `None` without any.
fn side_by_side<'a, 'v>(
    columns: &[Column<'v>],
    matching: Matching,
    entries: impl Fn(&'v VariantAnalysis) -> Vec<(SweepAgent, &'v str, String)>,
) -> Option<Element<'a>> {
    let sized: Vec<Vec<(SweepAgent, f64, String)>> = columns
        .iter()
        .map(|column| {
            entries(column.variant)
                .into_iter()
                .filter_map(|(agent, layout, text)| {
                    let shape = column.layouts.iter().find(|l| l.name == layout)?;
                    Some((agent, matching.size(shape), text))
                })
                .collect()
        })
        .collect();
    let mut rows: Vec<(SweepAgent, f64)> = Vec::new();
    for &(agent, size, _) in sized.iter().flatten() {
        if !rows.contains(&(agent, size)) {
            rows.push((agent, size));
        }
    }
    if rows.is_empty() {
        return None;
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let header = ["agent".to_string(), matching.column_header().to_string()]
        .into_iter()
        .chain(columns.iter().map(|c| c.label.clone()))
        .collect();
    let rows = rows
        .iter()
        .map(|&(agent, size)| {
            let mut row = vec![agent.to_string(), size_text(size)];
            row.extend(sized.iter().map(|column| {
                column
                    .iter()
                    .find(|(a, s, _)| (*a, *s) == (agent, size))
                    .map_or_else(|| format::MISSING.to_string(), |(_, _, text)| text.clone())
            }));
            row
        })
        .collect();
    Some(Element::Table(Table { header, rows }))
}

/// One row per difference of `metric`, with a study column when more than
/// one study is compared with the baseline; `None` without a difference.
fn difference_table(
    columns: &[Column],
    differences: &[Difference],
    metric: Metric,
    matching: Matching,
) -> Option<Table> {
    let several = columns.len() > 2;
    let rows: Vec<Vec<String>> = differences
        .iter()
        .filter(|d| d.metric == metric)
        .map(|d| {
            let mut row = vec![
                size_text(d.size),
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
    let mut header: Vec<String> = [matching.column_header(), "agent", "layout"]
        .map(String::from)
        .to_vec();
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
/// the matched size, one line per agent (and study), 0 drawn.
fn differences_chart(
    columns: &[Column],
    differences: &[Difference],
    matching: Matching,
) -> anyhow::Result<Chart> {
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
                            points: mine.iter().map(|d| (d.size, d.difference)).collect(),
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
    let svg = chart::panel_grid(&title, matching.axis(), &panels, 3)?;
    Ok(Chart {
        file_name: "differences.svg".into(),
        title,
        svg,
    })
}

/// Every metric of every compared pair, machine-readable.
fn csv(columns: &[Column], differences: &[Difference], matching: Matching) -> String {
    let header = [
        "baseline",
        "study",
        matching.csv_name(),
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
            csv_float(d.size),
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
