//! The report's SVG charts, drawn with [`crate::render::chart`]. Error bars
//! are 95% bootstrap confidence intervals of the mean; override agents are
//! shown at their θ\* on every layout.

use std::collections::BTreeMap;

use crate::decision::{EvaluationState, Side, Target, Verdict};
use crate::metrics::Metric;
use crate::render::chart::{
    self, Context, GridCell, GridRow, LineSeries, Mark, Panel, Series, Zoom,
};
use crate::report::analysis::{ConfigAnalysis, LayoutSize, VariantAnalysis};
use crate::report::headroom;
use crate::report::override_effect::Pairs;
use crate::report::theta_by_hour;
use crate::report::verdict::{presses_phrase, study_verdict};
use crate::report::wording::{self, describe_target};
use crate::scenario::Scenario;
use crate::sweep::Answer;
use crate::sweep::{TraceContainer, TraceRecord};

/// One chart file of the report.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Chart {
    pub file_name: String,
    pub title: String,
    pub svg: String,
}

/// The charts of one variant, grouped by the report section showing them.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct VariantCharts {
    /// Pass, too close to call or fail per agent and layout, one grid per
    /// press count.
    pub decision: Vec<Chart>,
    pub sizing: Option<Chart>,
    /// Idle time, volume, safety and collisions.
    pub throughput: Vec<Chart>,
    pub cv_theta: Option<Chart>,
    /// The override's paired effect on collision steps.
    pub override_effect: Option<Chart>,
    /// The threshold study, one chart per layout.
    pub threshold: Vec<Chart>,
    pub traces: Vec<Chart>,
    /// Containers per press against the inflow each layout holds.
    pub headroom: Option<Chart>,
    /// The θ schedules tuned against the best constant θ, with the inflow.
    pub theta_by_hour: Option<Chart>,
}

impl VariantCharts {
    pub fn all(&self) -> impl Iterator<Item = &Chart> {
        self.decision
            .iter()
            .chain(&self.sizing)
            .chain(&self.throughput)
            .chain(&self.override_effect)
            .chain(&self.threshold)
            .chain(&self.cv_theta)
            .chain(&self.traces)
            .chain(&self.headroom)
            .chain(&self.theta_by_hour)
    }
}

/// Draws every chart of `variant`; `file_suffix` tells its files from other
/// variants' (empty for the main variant).
pub(crate) fn variant_charts(
    variant: &VariantAnalysis,
    file_suffix: &str,
    scenario: &Scenario,
    traces: &[TraceRecord],
    trace_steps: (usize, usize),
) -> anyhow::Result<VariantCharts> {
    let namer = ChartNamer {
        variant: &variant.name,
        file_suffix,
    };
    let unit = &scenario.volume_unit;
    let bars = [
        (
            "utilisation",
            Metric::Utilisation,
            "Press utilisation",
            "press busy (% of the shift)".to_string(),
        ),
        (
            "volume",
            Metric::Volume,
            "Total volume processed",
            format!("volume processed per shift ({unit})"),
        ),
        (
            "safety",
            Metric::SafetyPct,
            "Safety-limit violations",
            "empties above the critical limit (%)".to_string(),
        ),
    ];
    let mut throughput = Vec::new();
    for (stem, metric, title, y_label) in bars {
        let limits = target_lines(metric, scenario);
        throughput.extend(layout_bars(
            variant, &namer, stem, metric, title, &y_label, &limits,
        )?);
    }
    throughput.extend(collisions_by_size(variant, &namer, scenario)?);
    Ok(VariantCharts {
        decision: decision_charts(variant, &namer, scenario)?,
        sizing: sizing_chart(variant, &namer, scenario)?,
        throughput,
        cv_theta: cv_theta_chart(variant, &namer)?,
        override_effect: override_effect_chart(variant, &namer)?,
        threshold: threshold_charts(variant, &namer, scenario)?,
        traces: trace_charts(variant, &namer, scenario, traces, trace_steps)?,
        headroom: headroom::capacity_chart(
            &variant.headroom,
            format!("headroom{file_suffix}.svg"),
            namer.title("Growth headroom: the most material each layout holds"),
        )?,
        theta_by_hour: theta_by_hour::schedule_chart(
            &variant.theta_by_hour,
            format!("theta-by-hour{file_suffix}.svg"),
            namer.title("θ by hour: a threshold that follows the day"),
        )?,
    })
}

/// Gives every chart of a variant its file name and a title naming the variant.
struct ChartNamer<'a> {
    variant: &'a str,
    file_suffix: &'a str,
}

impl ChartNamer<'_> {
    fn chart(&self, stem: &str, title: &str, svg: String) -> Chart {
        Chart {
            file_name: format!("{stem}{}.svg", self.file_suffix),
            title: title.to_string(),
            svg,
        }
    }

    fn title(&self, text: &str) -> String {
        format!("{text} (variant {})", self.variant)
    }
}

const LAYOUT_AXIS: &str = "layout (NbMp: N containers, M presses)";
const THETA_AXIS: &str = "override threshold θ (collision probability)";
const SIZE_AXIS: &str = "layout size N (containers)";

/// The configuration standing for each agent on each layout, agents with
/// no data dropped.
fn reported_by_layout(
    variant: &VariantAnalysis,
) -> Vec<(&'static str, Vec<Option<&ConfigAnalysis>>)> {
    variant
        .agents
        .iter()
        .map(|&agent| {
            let configs = variant
                .layouts
                .iter()
                .map(|layout| variant.reported(&layout.name, agent))
                .collect::<Vec<_>>();
            (agent.name(), configs)
        })
        .filter(|(_, configs)| configs.iter().any(Option::is_some))
        .collect()
}

fn layout_bars(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    stem: &str,
    metric: Metric,
    title: &str,
    y_label: &str,
    limits: &[(String, f64)],
) -> anyhow::Result<Option<Chart>> {
    let series: Vec<Series> = reported_by_layout(variant)
        .into_iter()
        .map(|(agent, configs)| {
            let values = |value: fn(&ConfigAnalysis, Metric) -> f64| {
                configs
                    .iter()
                    .map(|c| c.map_or(f64::NAN, |c| value(c, metric)))
                    .collect::<Vec<f64>>()
            };
            Series {
                name: agent.to_string(),
                values: values(|c, m| c.metric(m).estimate),
                err_lo: Some(values(|c, m| c.metric(m).ci.lo)),
                err_hi: Some(values(|c, m| c.metric(m).ci.hi)),
            }
        })
        .collect();
    if series.is_empty() {
        return Ok(None);
    }
    let categories: Vec<String> = variant.layouts.iter().map(|l| l.name.clone()).collect();
    let title = namer.title(&format!(
        "{title}, controllers to install, estimate and 95% interval"
    ));
    let svg = chart::grouped_bars(&title, LAYOUT_AXIS, y_label, &categories, &series, limits)?;
    Ok(Some(namer.chart(stem, &title, svg)))
}

fn collisions_by_size(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    scenario: &Scenario,
) -> anyhow::Result<Option<Chart>> {
    let series: Vec<LineSeries> = reported_by_layout(variant)
        .into_iter()
        .map(|(agent, configs)| {
            let (points, err) = configs
                .into_iter()
                .flatten()
                .map(|c| {
                    let collisions = c.metric(Metric::Collisions);
                    let n = c.containers as f64;
                    (
                        (n, collisions.estimate),
                        (collisions.ci.lo, collisions.ci.hi),
                    )
                })
                .unzip();
            LineSeries {
                name: agent.to_string(),
                points,
                err: Some(err),
            }
        })
        .collect();
    if series.is_empty() {
        return Ok(None);
    }
    let title = namer
        .title("Collision steps by layout size, controllers to install, mean and 95% interval");
    let svg = chart::lines(
        &title,
        SIZE_AXIS,
        "collision steps per shift",
        &series,
        &target_lines(Metric::Collisions, scenario),
    )?;
    Ok(Some(namer.chart("collisions", &title, svg)))
}

/// Collision steps with the override minus without, on the same policy and
/// shifts, by layout size: one line per override agent and pairing.
fn override_effect_chart(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
) -> anyhow::Result<Option<Chart>> {
    let mut series: Vec<LineSeries> = Vec::new();
    for effect in &variant.override_effects {
        let name = match effect.pairs {
            Pairs::Deployed { .. } => format!("{}, controller to install", effect.agent),
            Pairs::EverySeed { .. } => format!("{}, every trained seed", effect.agent),
        };
        let figure = &effect.figures[0];
        debug_assert_eq!(figure.metric, Metric::Collisions);
        let index = match series.iter().position(|s| s.name == name) {
            Some(index) => index,
            None => {
                series.push(LineSeries {
                    name,
                    points: Vec::new(),
                    err: Some(Vec::new()),
                });
                series.len() - 1
            }
        };
        let line = &mut series[index];
        line.points
            .push((effect.containers as f64, figure.difference));
        if let Some(err) = line.err.as_mut() {
            err.push((figure.ci.lo, figure.ci.hi));
        }
    }
    if series.is_empty() {
        return Ok(None);
    }
    let title = namer.title(
        "What the override does: collision steps with minus without it, same policy and shifts, 95% interval",
    );
    let zero = [("no effect".to_string(), 0.0)];
    let svg = chart::lines(
        &title,
        SIZE_AXIS,
        "collision steps per shift, with − without",
        &series,
        &zero,
    )?;
    Ok(Some(namer.chart("override", &title, svg)))
}

fn cv_theta_chart(variant: &VariantAnalysis, namer: &ChartNamer) -> anyhow::Result<Option<Chart>> {
    let agents = variant.override_agents();
    let panels: Vec<(String, Vec<LineSeries>)> = variant
        .layouts
        .iter()
        .map(|layout| {
            let series = agents
                .iter()
                .map(|&agent| LineSeries {
                    name: agent.to_string(),
                    points: variant
                        .theta_curve(&layout.name, agent)
                        .filter_map(|c| {
                            Some((c.theta?, c.metric(Metric::Collisions).summary.cv_pct))
                        })
                        .collect(),
                    err: None,
                })
                .filter(|s| !s.points.is_empty())
                .collect::<Vec<_>>();
            (layout.name.clone(), series)
        })
        .filter(|(_, series)| !series.is_empty())
        .collect();
    if panels.is_empty() {
        return Ok(None);
    }
    let title = namer.title("CV of collision steps against the override threshold θ");
    let columns = if panels.len() <= 4 { 2 } else { 3 };
    let svg = chart::small_multiples(
        &title,
        THETA_AXIS,
        "CV of collision steps (%)",
        &panels,
        columns,
    )?;
    Ok(Some(namer.chart("cv_theta", &title, svg)))
}

/// The decision grids, one per press count of the studied layouts
/// (`decision.svg`, or `decision-1p.svg`, `decision-2p.svg`, … when the
/// study has several).
fn decision_charts(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    scenario: &Scenario,
) -> anyhow::Result<Vec<Chart>> {
    let mut by_presses: BTreeMap<usize, Vec<&LayoutSize>> = BTreeMap::new();
    for layout in &variant.layouts {
        let presses = scenario.layout(&layout.name)?.presses;
        by_presses.entry(presses).or_default().push(layout);
    }
    let several = by_presses.len() > 1;
    Ok(by_presses
        .into_iter()
        .filter_map(|(presses, layouts)| {
            let (file, presses_text) = if several {
                (
                    format!("decision-{presses}p"),
                    wording::counted(presses, "press", "presses"),
                )
            } else {
                ("decision".to_string(), presses_phrase(scenario, variant))
            };
            decision_chart(variant, namer, scenario, &layouts, (&file, &presses_text))
        })
        .collect())
}

/// The decision grid: per agent (its deployed answer) and studied layout,
/// pass, too close to call or fail, with the binding target (of a pass) or
/// the deciding ones in small print and on hover; the recommended agent's
/// size outlined.
fn decision_chart(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    scenario: &Scenario,
    layouts: &[&LayoutSize],
    (file, presses_text): (&str, &str),
) -> Option<Chart> {
    let deployed: Vec<_> = variant
        .sizing
        .iter()
        .filter(|s| s.answer == Answer::Deployed)
        .collect();
    if deployed.is_empty() || layouts.is_empty() {
        return None;
    }
    let verdict = study_verdict(scenario, variant);
    let names = |checks: &[crate::decision::TargetCheck]| {
        checks
            .iter()
            .map(|c| c.target.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let rows = deployed
        .iter()
        .map(|sizing| GridRow {
            name: sizing.agent.to_string(),
            cells: layouts
                .iter()
                .map(|layout| {
                    let evaluation = sizing.evaluations.iter().find(|e| e.layout == layout.name);
                    let (mark, label, detail) = match evaluation.map(|e| &e.state) {
                        None => (Mark::Absent, "—", "not studied".to_string()),
                        Some(EvaluationState::Finished { assessment }) => {
                            let deciding: Vec<_> = assessment
                                .checks
                                .iter()
                                .filter(|c| c.verdict == assessment.verdict)
                                .copied()
                                .collect();
                            match assessment.verdict {
                                Verdict::Pass => (
                                    Mark::Good,
                                    "pass",
                                    assessment
                                        .binding()
                                        .map_or(String::new(), |c| c.target.name().to_string()),
                                ),
                                Verdict::Fail => (Mark::Bad, "fail", names(&deciding)),
                                Verdict::Undecided => (Mark::Unsure, "too close", names(&deciding)),
                            }
                        }
                        Some(_) => (Mark::Unsure, "unfinished", String::new()),
                    };
                    let outlined = verdict.agent == Some(sizing.agent.name())
                        && sizing.verdict.layouts.contains(&layout.name);
                    GridCell {
                        mark,
                        label: label.to_string(),
                        detail,
                        outlined,
                        data: vec![
                            ("agent", sizing.agent.to_string()),
                            ("layout", layout.name.clone()),
                            ("mark", label.to_string()),
                        ],
                    }
                })
                .collect(),
        })
        .collect::<Vec<_>>();
    let columns: Vec<String> = layouts.iter().map(|l| l.containers.to_string()).collect();
    let title = namer.title(&format!(
        "Decision grid of the controllers to install, {presses_text}"
    ));
    let close = format!(
        "too close to call after {} shifts",
        scenario.file.sizing.max_episodes
    );
    let svg = chart::status_grid(
        &title,
        &format!("containers, with {presses_text}"),
        &columns,
        &rows,
        [
            (Mark::Good, "meets every target"),
            (Mark::Unsure, close.as_str()),
            (Mark::Bad, "fails a target"),
            (Mark::Absent, "not studied"),
        ],
    );
    Some(namer.chart(file, &title, svg))
}

/// One panel per target: per N, the bound of each agent's deployed policy
/// that must meet the target (the upper end of its interval at the looks'
/// level, the lower end for a lower limit), with the limit as a dashed
/// line. Each panel keeps its metric's unit and axis.
fn sizing_chart(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    scenario: &Scenario,
) -> anyhow::Result<Option<Chart>> {
    let sized: Vec<_> = variant
        .sizing
        .iter()
        .filter(|s| s.answer == Answer::Deployed)
        .filter(|s| s.evaluations.iter().any(|e| e.state.assessment().is_some()))
        .collect();
    if sized.is_empty() {
        return Ok(None);
    }
    let panels: Vec<Panel> = Target::ALL
        .iter()
        .map(|&target| {
            let end = match target.side() {
                Side::AtMost => "upper",
                Side::AtLeast => "lower",
            };
            Panel {
                // A no-break space keeps "(upper bound)" on one line of a
                // wrapped caption.
                title: format!(
                    "{} ({end}\u{a0}bound)",
                    target.metric().label(&scenario.volume_unit)
                ),
                series: sized
                    .iter()
                    .map(|s| LineSeries {
                        name: s.agent.to_string(),
                        points: s
                            .evaluations
                            .iter()
                            .filter_map(|e| {
                                let check = e.state.assessment()?.check(target);
                                Some((e.containers as f64, check.deciding_bound()))
                            })
                            .collect(),
                        err: None,
                    })
                    .collect(),
                reference: vec![panel_target_line(target, scenario)],
                zoom: Some(target_zoom(target, scenario)),
            }
        })
        .collect();
    let title =
        namer.title("Sizing: interval bounds of the controllers to install against the targets");
    let svg = chart::panel_grid(&title, SIZE_AXIS, &panels, 3)?;
    Ok(Some(namer.chart("sizing", &title, svg)))
}

/// The limits of the sizing targets on `metric` as labelled reference
/// lines of a whole chart.
fn target_lines(metric: Metric, scenario: &Scenario) -> Vec<(String, f64)> {
    Target::ALL
        .iter()
        .filter(|t| t.metric() == metric)
        .map(|&t| (describe_target(t, scenario), t.limit(&scenario.file.sizing)))
        .collect()
}

/// A target's limit as a panel's reference line: its caption names the
/// metric, so the label is the relation and the limit, which fit the
/// panel's narrow margin.
fn panel_target_line(target: Target, scenario: &Scenario) -> (String, f64) {
    let limit = target.limit(&scenario.file.sizing);
    let value = crate::report::format::metric_value(target.metric(), limit);
    (format!("{} {value}", target.relation()), limit)
}

/// A target's panel is zoomed to its limit's neighbourhood, where the
/// verdicts are read: a limit of 0.05 on a 0-1 axis leaves the lines near
/// it flat on the floor. Shares cannot exceed the whole.
fn target_zoom(target: Target, scenario: &Scenario) -> Zoom {
    let ceiling = match target.metric() {
        Metric::Overflow => 1.0,
        Metric::SafetyPct | Metric::HigherPeakPct => 100.0,
        _ => f64::INFINITY,
    };
    Zoom {
        around: target.limit(&scenario.file.sizing),
        ceiling,
    }
}

/// Per layout, the threshold study on tuning shifts: collisions, overflow
/// rate, volume, safety % and empties against θ with their 95% intervals,
/// each override agent's θ\* as a marked point and the targets drawn.
fn threshold_charts(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    scenario: &Scenario,
) -> anyhow::Result<Vec<Chart>> {
    let agents = variant.override_agents();
    let panels = [
        (Metric::Collisions, Some(Target::Collisions)),
        (Metric::Overflow, Some(Target::Overflow)),
        (Metric::Volume, None),
        (Metric::SafetyPct, Some(Target::Safety)),
        (Metric::Empties, None),
    ];
    let mut charts = Vec::new();
    for layout in &variant.layouts {
        if !agents
            .iter()
            .any(|&a| variant.theta_curve(&layout.name, a).next().is_some())
        {
            continue;
        }
        let mut grid = Vec::new();
        for (metric, target) in panels {
            let mut series = Vec::new();
            for &agent in &agents {
                let curve: Vec<&ConfigAnalysis> =
                    variant.theta_curve(&layout.name, agent).collect();
                if curve.is_empty() {
                    continue;
                }
                let point =
                    |c: &ConfigAnalysis| (c.theta.unwrap_or(f64::NAN), c.metric(metric).estimate);
                series.push(LineSeries {
                    name: agent.to_string(),
                    points: curve.iter().map(|c| point(c)).collect(),
                    err: Some(
                        curve
                            .iter()
                            .map(|c| (c.metric(metric).ci.lo, c.metric(metric).ci.hi))
                            .collect(),
                    ),
                });
                series.push(LineSeries {
                    name: format!("θ* of {agent}"),
                    points: curve
                        .iter()
                        .filter(|c| c.theta_star)
                        .map(|c| point(c))
                        .collect(),
                    err: None,
                });
            }
            grid.push(Panel {
                title: metric.label(&scenario.volume_unit),
                series,
                reference: target
                    .map(|t| panel_target_line(t, scenario))
                    .into_iter()
                    .collect(),
                zoom: target.map(|t| target_zoom(t, scenario)),
            });
        }
        let title = namer.title(&format!(
            "Threshold study on {}: tuning shifts, estimate and 95% interval",
            layout.name
        ));
        let svg = chart::panel_grid(&title, THETA_AXIS, &grid, 3)?;
        charts.push(namer.chart(
            &format!("threshold-{}", file_safe(&layout.name)),
            &title,
            svg,
        ));
    }
    Ok(charts)
}

/// One chart per agent: an episode on the largest layout traced (the
/// largest listed one: grown layouts are not traced) over the decision
/// steps `first..=last`, every container as its volume minus its higher
/// peak (peaks differ between containers), with the higher peak at 0 and
/// the critical limit above it: the containers that came closest to their
/// capacity in colour, named with how close, the others thin and grey.
fn trace_charts(
    variant: &VariantAnalysis,
    namer: &ChartNamer,
    scenario: &Scenario,
    traces: &[TraceRecord],
    (first, last): (usize, usize),
) -> anyhow::Result<Vec<Chart>> {
    let traced = |layout: &&LayoutSize| {
        traces
            .iter()
            .any(|t| t.cell.variant == variant.name && t.cell.layout == layout.name)
    };
    let Some(largest) = variant
        .layouts
        .iter()
        .filter(traced)
        .max_by_key(|l| l.containers)
    else {
        return Ok(Vec::new());
    };
    let margin = scenario.file.evaluation.safety_margin;
    let mut charts = Vec::new();
    for &agent in &variant.agents {
        let Some(config) = variant.reported(&largest.name, agent) else {
            continue;
        };
        let Some(trace) = traces
            .iter()
            .filter(|t| {
                let cell = &t.cell;
                cell.variant == variant.name
                    && cell.layout == largest.name
                    && cell.agent == agent
                    && Answer::of(cell.stage) == Some(Answer::Deployed)
            })
            .min_by_key(|t| t.cell.seed)
        else {
            continue;
        };
        let steps: Vec<&[f64]> = trace
            .volumes
            .iter()
            .skip(first - 1)
            .take(last + 1 - first)
            .map(Vec::as_slice)
            .collect();
        let points = |i: usize, hi: f64| -> Vec<(f64, f64)> {
            (first..)
                .zip(&steps)
                .map(|(step, volumes)| {
                    let volume = volumes.get(i).copied().unwrap_or(f64::NAN);
                    (step as f64, volume - hi)
                })
                .collect()
        };
        let picked = nearest_capacity(&trace.containers, &steps);
        let series: Vec<LineSeries> = picked
            .iter()
            .map(|&(i, room)| {
                let container = &trace.containers[i];
                let why = if room <= 0.0 {
                    "overflowed".to_string()
                } else {
                    format!("came within {room:.1} of capacity")
                };
                LineSeries {
                    name: format!("{}: {why}", container.name),
                    points: points(i, container.hi),
                    err: None,
                }
            })
            .collect();
        let context = Context {
            name: "other containers, further from capacity".to_string(),
            lines: (0..trace.containers.len())
                .filter(|i| !picked.iter().any(|(p, _)| p == i))
                .map(|i| points(i, trace.containers[i].hi))
                .collect(),
        };
        let theta = config.theta.map_or(String::new(), |t| {
            format!(", θ* = {}", crate::report::format::theta(t))
        });
        let seed = config
            .deployed_seed()
            .map_or(String::new(), |s| format!(", seed {s}"));
        let title = namer.title(&format!(
            "Volume trace: {agent}'s controller to install on {}{theta}{seed}, first evaluation shift{}",
            largest.name,
            if (first, last) == (1, scenario.file.episode.steps) {
                String::new()
            } else {
                format!(", steps {first}-{last}")
            }
        ));
        let reference = [
            ("higher peak".to_string(), 0.0),
            ("critical limit".to_string(), margin),
        ];
        let x_label = format!("decision step ({} s each)", scenario.file.episode.dt);
        let svg = chart::lines_with_context(
            &title,
            &x_label,
            "volume − higher peak (volume units)",
            &series,
            &context,
            &reference,
        )?;
        charts.push(namer.chart(&format!("trace-{}", file_safe(agent.name())), &title, svg));
    }
    Ok(charts)
}

/// How many containers a trace draws in colour: few enough for distinct
/// colours that the eye can follow through a whole shift.
pub(crate) const TRACE_PICKED: usize = 4;

/// The containers a trace draws in colour, closest first: the
/// [`TRACE_PICKED`] that came closest to their capacity over the drawn
/// `steps` (each step's volumes), with the least room each had (≤ 0: it
/// overflowed). Those are the ones whose emptying mattered; ties go to
/// the roster's order.
fn nearest_capacity(containers: &[TraceContainer], steps: &[&[f64]]) -> Vec<(usize, f64)> {
    let mut rooms: Vec<(usize, f64)> = containers
        .iter()
        .enumerate()
        .map(|(i, container)| {
            let least = steps
                .iter()
                .filter_map(|volumes| volumes.get(i).copied())
                .filter(|v| v.is_finite())
                .map(|v| container.capacity - v)
                .fold(f64::INFINITY, f64::min);
            (i, least)
        })
        .filter(|(_, room)| room.is_finite())
        .collect();
    rooms.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    rooms.truncate(TRACE_PICKED);
    rooms
}

/// Keeps letters, digits and `._+-` (so `greedy-dual+cm` stays as it is)
/// and replaces anything else, which could be a path separator.
pub(crate) fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn container(name: &str, capacity: f64) -> TraceContainer {
        TraceContainer {
            name: name.into(),
            hi: 27.0,
            lo: 13.0,
            capacity,
        }
    }

    #[test]
    fn traces_pick_the_containers_that_came_closest_to_capacity() {
        let containers: Vec<TraceContainer> = ["A", "B", "C", "D", "E", "F"]
            .iter()
            .map(|n| container(n, 40.0))
            .collect();
        // Per step: A peaks at 30, B overflows, C at 39, D and E tie at 35,
        // F has no finite volume.
        let steps: Vec<Vec<f64>> = vec![
            vec![30.0, 38.0, 20.0, 35.0, 10.0, f64::NAN],
            vec![10.0, 40.5, 39.0, 1.0, 35.0, f64::NAN],
        ];
        let steps: Vec<&[f64]> = steps.iter().map(Vec::as_slice).collect();
        let picked = nearest_capacity(&containers, &steps);
        assert_eq!(picked, [(1, -0.5), (2, 1.0), (3, 5.0), (4, 5.0)]);
        // Only the steps drawn count: over the first step alone, C is far.
        let first = nearest_capacity(&containers, &steps[..1]);
        assert_eq!(first.iter().map(|p| p.0).collect::<Vec<_>>(), [1, 3, 0, 2]);
        // Room is to each container's own capacity.
        let mut small = containers.clone();
        small[0].capacity = 30.5;
        assert_eq!(nearest_capacity(&small, &steps)[..2], [(1, -0.5), (0, 0.5)]);
    }

    #[test]
    fn target_panels_zoom_with_the_ceiling_of_their_share() {
        let scenario = Scenario::embedded();
        let sizing = &scenario.file.sizing;
        let overflow = target_zoom(Target::Overflow, &scenario);
        assert_eq!(overflow.around, sizing.max_overflow_rate);
        assert_eq!(overflow.ceiling, 1.0);
        assert_eq!(target_zoom(Target::Safety, &scenario).ceiling, 100.0);
        assert!(target_zoom(Target::Collisions, &scenario)
            .ceiling
            .is_infinite());
        let (label, limit) = panel_target_line(Target::Overflow, &scenario);
        assert_eq!(limit, sizing.max_overflow_rate);
        assert!(label.starts_with("≤ ") && label.len() < 12, "{label}");
        let safety = target_lines(Metric::SafetyPct, &scenario);
        assert_eq!(safety.len(), 1);
        assert_eq!(safety[0].1, sizing.max_safety_pct);
        assert!(target_lines(Metric::Utilisation, &scenario).is_empty());
    }

    #[test]
    fn file_safe_names_are_portable() {
        assert_eq!(file_safe("greedy-dual+cm"), "greedy-dual+cm");
        assert_eq!(file_safe("mu x1.2/a"), "mu_x1.2_a");
    }
}
