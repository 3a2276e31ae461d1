//! The θ-by-hour study's report directory (docs/theta-by-hour.md):
//! `README.md`, `summary.json`, `differences.csv` (the paired differences)
//! and `theta-by-hour.svg` (θ by hour, constant and schedule, with the
//! inflow profile), from the studies alone.

use std::path::Path;

use serde_json::json;

use super::format::{csv_float, metric_value, theta};
use crate::metrics::Metric;
use crate::render::chart::{panel_grid, LineSeries, Panel};
use crate::render::markdown::{table, Align, Rule};
use crate::report::charts::Chart;
use crate::report::tables::Table;
use crate::scenario::Scenario;
use crate::sweep::theta_hour::{Reading, ThetaHourStudy, THETA_HOUR_METRICS};

/// The report's files, by name, in writing order.
pub fn theta_hour_files(
    studies: &[ThetaHourStudy],
    scenario: &Scenario,
    command: &str,
    models: &Path,
) -> anyhow::Result<Vec<(&'static str, String)>> {
    Ok(vec![
        ("README.md", readme(studies, scenario, command, models)),
        ("summary.json", summary(studies, scenario, command)?),
        ("differences.csv", differences_csv(studies)),
        (
            "theta-by-hour.svg",
            chart(studies, &default_title(studies))?,
        ),
    ])
}

fn metric_of(name: &str) -> Metric {
    THETA_HOUR_METRICS
        .into_iter()
        .find(|m| m.name() == name)
        .expect("a study's figures are of THETA_HOUR_METRICS")
}

/// `0-1 h: 0.20, 1-4 h: 0.10, …`.
fn schedule_words(bounds: &[usize], thetas: &[f64]) -> String {
    bounds
        .windows(2)
        .zip(thetas)
        .map(|(w, t)| format!("{}-{} h: {}", w[0], w[1], theta(*t)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn reading_words(reading: Reading) -> &'static str {
    match reading {
        Reading::Better => "better",
        Reading::Worse => "worse",
        Reading::Unclear => "holds 0",
    }
}

fn readme(studies: &[ThetaHourStudy], scenario: &Scenario, command: &str, models: &Path) -> String {
    let unit = &scenario.volume_unit;
    let mut out = format!(
        "# θ by hour: {}\n\nShould the collision-model override's threshold θ follow the time of day? \
For each layout the best constant θ of `collision.theta_grid` and a schedule of one θ per block \
of hours are tuned on the same common tuning shifts by `sweep.theta_star = \"{}\"`, then run on \
fresh evaluation shifts that both share; the differences are schedule minus constant, paired \
shift by shift, each with the interval of its figure's kind. How it searches and decides: \
[docs/theta-by-hour.md](../../docs/theta-by-hour.md).\n\nMade by:\n\n```sh\n{command}\n```\n\n\
The collision models are `{}/cm-<layout>.json`; docs/theta-by-hour.md gives the commands that \
make the example plant's.\n",
        scenario.file.name,
        theta_star_name(scenario),
        models.display(),
    );
    if let Some(first) = studies.first() {
        let s = &first.settings;
        out.push_str(&format!(
            "\nVariant `{}`, blocks {} (hours; {}). Tuning: {} shifts of the sweep's tuning stream, \
at most {} passes over the blocks; evaluation: {} shifts of a stream of their own; intervals at \
{:.2}% each (95% over the six figures, Bonferroni); root seed {}.\n",
            first.variant,
            blocks_words(&first.blocks),
            blocks_source(scenario),
            s.tuning_shifts,
            s.passes,
            s.evaluation_shifts,
            100.0 * first.level,
            s.seed,
        ));
    }
    out.push_str("\n## Verdicts\n\n");
    let verdicts = verdict_table(studies);
    out.push_str(&table(&verdicts.header, &verdicts.rows, Rule::Plain));
    out.push_str("\n\n![θ by hour](theta-by-hour.svg)\n");
    for st in studies {
        out.push_str(&study_section(st, unit));
    }
    out
}

fn theta_star_name(scenario: &Scenario) -> String {
    serde_json::to_value(scenario.file.sweep.theta_star)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn blocks_words(bounds: &[usize]) -> String {
    bounds
        .windows(2)
        .map(|w| format!("{}-{}", w[0], w[1]))
        .collect::<Vec<_>>()
        .join(", ")
}

fn blocks_source(scenario: &Scenario) -> String {
    let collision = &scenario.file.collision;
    if collision.theta_blocks_hours.is_empty() {
        format!(
            "grouped from the variant's drift_by_hour, tolerance {}",
            collision.theta_block_tolerance
        )
    } else {
        "collision.theta_blocks_hours".to_string()
    }
}

/// One layout: the tuning's figures and moves, then the paired figures.
fn study_section(st: &ThetaHourStudy, unit: &str) -> String {
    let t = &st.tuning;
    let mut out = format!("\n## {} ({})\n\n", st.layout, st.agent);
    out.push_str(&format!(
        "Tuning on {} shifts: {} schedules scored in {} pass(es); ",
        st.settings.tuning_shifts, t.scored, t.passes
    ));
    if t.steps.is_empty() {
        out.push_str("no block moved from the constant θ.\n\n");
    } else {
        let moves: Vec<String> = t
            .steps
            .iter()
            .map(|s| {
                format!(
                    "pass {}, block {}-{} h: {} → {}",
                    s.pass + 1,
                    st.blocks[s.block],
                    st.blocks[s.block + 1],
                    theta(s.from),
                    theta(s.theta)
                )
            })
            .collect();
        out.push_str(&format!("moves: {}.\n\n", moves.join("; ")));
    }
    let tuned = |label: &str, f: &crate::sweep::theta_hour::TunedFigures| {
        vec![
            label.to_string(),
            f.misses.to_string(),
            metric_value(Metric::Volume, f.volume),
            metric_value(Metric::Collisions, f.mean_collisions),
        ]
    };
    let header = [
        "on the tuning shifts",
        "targets missed",
        &format!("volume ({unit})"),
        "collision steps",
    ];
    let rows = vec![
        tuned(
            &format!("constant θ = {}", theta(t.constant.thetas[0])),
            &t.constant,
        ),
        tuned("schedule", &t.schedule),
    ];
    out.push_str(&table(&header, &rows, Rule::Plain));
    out.push_str(&format!(
        "\n\nOn {} evaluation shifts (schedule − constant, {:.2}% intervals):\n\n",
        st.settings.evaluation_shifts,
        100.0 * st.level
    ));
    let figures = figure_table(st, unit);
    let aligns = [
        Align::Default,
        Align::Right,
        Align::Right,
        Align::Right,
        Align::Default,
        Align::Right,
    ];
    out.push_str(&table(
        &figures.header,
        &figures.rows,
        Rule::Aligned(&aligns),
    ));
    out.push_str(&format!(
        "\n\nVerdict: **{}** ({}).\n",
        st.verdict.words(),
        st.reason
    ));
    out
}

/// How the sweep report's θ-by-hour table was made and reads, from the
/// studies' own settings.
pub(crate) fn sweep_note(studies: &[ThetaHourStudy], scenario: &Scenario) -> String {
    let Some(first) = studies.first() else {
        return String::new();
    };
    let s = &first.settings;
    let learned = studies
        .iter()
        .find_map(|st| st.policy_seed.map(|seed| (st, seed)))
        .map_or(String::new(), |(st, seed)| {
            format!(
                " A learned base runs the seed the sweep deploys (e.g. seed {seed} of {} on {}).",
                st.agent, st.layout
            )
        });
    format!(
        "Should the override's θ follow the time of day? For each override agent's controller to \
         install, the best constant θ of collision.theta_grid and one θ per block of hours \
         (blocks {}, {}) are tuned by sweep.theta_star = \"{}\" on the same {} common tuning \
         shifts (at most {} passes of coordinate descent), then both run {} fresh evaluation \
         shifts of a stream of their own. A schedule helps when some figure's paired interval \
         (at {:.2}%, 95% over six figures) lies on its good side and none on its bad side; a \
         trade, or no interval away from 0, is undecided (docs/theta-by-hour.md).{learned}",
        blocks_words(&first.blocks),
        blocks_source(scenario),
        theta_star_name(scenario),
        s.tuning_shifts,
        s.passes,
        s.evaluation_shifts,
        100.0 * first.level,
    )
}

/// Per study its layout, agent, constant θ, schedule, verdict and why.
pub(crate) fn verdict_table(studies: &[ThetaHourStudy]) -> Table {
    let rows = studies
        .iter()
        .map(|st| {
            vec![
                st.layout.clone(),
                st.agent.to_string(),
                theta(st.tuning.constant.thetas[0]),
                schedule_words(&st.blocks, &st.tuning.schedule.thetas),
                st.verdict.words().to_string(),
                st.reason.clone(),
            ]
        })
        .collect();
    let header = [
        "layout",
        "agent",
        "constant θ",
        "schedule",
        "verdict",
        "why",
    ];
    Table {
        header: header.map(String::from).to_vec(),
        rows,
    }
}

/// A study's figures on the evaluation shifts: constant, schedule, their
/// paired difference with its interval, how it reads, the sizing target.
pub(crate) fn figure_table(st: &ThetaHourStudy, unit: &str) -> Table {
    let rows = st
        .figures
        .iter()
        .map(|f| {
            let metric = metric_of(&f.metric);
            vec![
                metric.label(unit),
                metric_value(metric, f.constant),
                metric_value(metric, f.schedule),
                format!(
                    "{} [{}, {}]",
                    metric_value(metric, f.difference),
                    metric_value(metric, f.lo),
                    metric_value(metric, f.hi)
                ),
                reading_words(f.reading).to_string(),
                f.target
                    .as_ref()
                    .map_or_else(String::new, |(relation, limit)| {
                        format!("{relation} {}", metric_value(metric, *limit))
                    }),
            ]
        })
        .collect();
    let header = [
        "figure",
        "constant",
        "schedule",
        "difference",
        "reading",
        "sizing target",
    ];
    Table {
        header: header.map(String::from).to_vec(),
        rows,
    }
}

fn summary(
    studies: &[ThetaHourStudy],
    scenario: &Scenario,
    command: &str,
) -> anyhow::Result<String> {
    let value = json!({
        "scenario": scenario.file.name,
        "scenario_hash": scenario.hash,
        "command": command,
        "theta_star": theta_star_name(scenario),
        "theta_grid": scenario.file.collision.theta_grid,
        "blocks_from": blocks_source(scenario),
        "volume_unit": scenario.volume_unit,
        "studies": studies,
    });
    let mut text = serde_json::to_string_pretty(&value)?;
    text.push('\n');
    Ok(text)
}

pub(crate) fn differences_csv<'a>(studies: impl IntoIterator<Item = &'a ThetaHourStudy>) -> String {
    let mut out = String::from(
        "variant,layout,containers,agent,metric,constant_theta,schedule,constant,with_schedule,difference,ci_lo,ci_hi,level,reading,shifts\n",
    );
    for st in studies {
        let schedule: Vec<String> = st
            .tuning
            .schedule
            .thetas
            .iter()
            .map(|t| theta(*t))
            .collect();
        for f in &st.figures {
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                st.variant,
                st.layout,
                st.containers,
                st.agent,
                f.metric,
                theta(st.tuning.constant.thetas[0]),
                schedule.join(" "),
                csv_float(f.constant),
                csv_float(f.schedule),
                csv_float(f.difference),
                csv_float(f.lo),
                csv_float(f.hi),
                csv_float(st.level),
                serde_json::to_value(f.reading)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
                st.settings.evaluation_shifts,
            ));
        }
    }
    out
}

/// A step line: `values[k]` held from `bounds[k]` to `bounds[k + 1]`.
fn steps(bounds: &[usize], values: &[f64]) -> Vec<(f64, f64)> {
    bounds
        .windows(2)
        .zip(values)
        .flat_map(|(w, v)| [(w[0] as f64, *v), (w[1] as f64, *v)])
        .collect()
}

/// The sweep report's chart of a variant's studies; `None` without any.
pub(crate) fn schedule_chart(
    studies: &[ThetaHourStudy],
    file_name: String,
    title: String,
) -> anyhow::Result<Option<Chart>> {
    if studies.is_empty() {
        return Ok(None);
    }
    Ok(Some(Chart {
        svg: chart(studies, &title)?,
        file_name,
        title,
    }))
}

fn default_title(studies: &[ThetaHourStudy]) -> String {
    match studies.first() {
        Some(st) => format!(
            "θ by hour of the shift, variant {}: tuned on common shifts",
            st.variant
        ),
        None => "θ by hour of the shift".to_string(),
    }
}

/// One panel per study: the constant θ, the schedule and the inflow.
fn chart(studies: &[ThetaHourStudy], title: &str) -> anyhow::Result<String> {
    let panels: Vec<Panel> = studies
        .iter()
        .map(|st| {
            let hours: Vec<usize> = (0..=st.inflow_by_hour.len()).collect();
            let constant = st.tuning.constant.thetas[0];
            Panel {
                title: format!("{}, {} ({})", st.layout, st.agent, st.verdict.words()),
                series: vec![
                    LineSeries {
                        name: "constant θ".to_string(),
                        points: steps(&[0, *st.blocks.last().unwrap_or(&0)], &[constant]),
                        err: None,
                    },
                    LineSeries {
                        name: "θ schedule".to_string(),
                        points: steps(&st.blocks, &st.tuning.schedule.thetas),
                        err: None,
                    },
                    LineSeries {
                        name: "inflow multiplier".to_string(),
                        points: steps(&hours, &st.inflow_by_hour),
                        err: None,
                    },
                ],
                reference: vec![],
                zoom: None,
            }
        })
        .collect();
    // One panel a row: the hours need the chart's width.
    panel_grid(title, "hour of the shift", &panels, 1)
}
