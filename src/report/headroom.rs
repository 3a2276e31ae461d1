//! Growth headroom in the report (docs/sweep.md, "Growth headroom"): per
//! layout and agent, the largest inflow multiplier shown to meet every
//! target and the smallest above it shown to fail, with what each
//! multiplier tried found; a table, a capacity chart and CSV rows.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::agent_kind::SweepAgent;
use crate::decision::{Assessment, Target, Verdict};
use crate::render::chart::{self, LineSeries};
use crate::report::charts::Chart;
use crate::report::tables::Table;
use crate::scenario::Scenario;
use crate::sweep::headroom::{group_at, search, verdicts};
use crate::sweep::{Answer, Grid, GroupKey, GroupStatus};

/// One multiplier a search tried on a layout, and what its evaluation found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadroomPoint {
    pub multiplier: f64,
    pub verdict: Verdict,
    pub shifts: usize,
    /// The targets failing there (for a fail) or too close to call (for
    /// an undecided verdict).
    pub deciding: Vec<Target>,
}

/// The headroom of one agent's controller to install on one layout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Headroom {
    pub layout: String,
    pub containers: usize,
    pub presses: usize,
    pub agent: SweepAgent,
    /// The largest multiplier shown to meet every target; `None` when none
    /// tried does.
    pub holds: Option<f64>,
    /// The smallest multiplier above `holds` shown to fail; `None` when
    /// none tried up to the largest does.
    pub fails: Option<f64>,
    /// Multipliers between them the shifts could not decide.
    pub undecided: Vec<f64>,
    /// The search has multipliers still to evaluate (a store that does not
    /// hold it whole).
    pub searching: bool,
    /// For a learned agent, the variant its policies were trained on: at
    /// another inflow it is judged on material it was not trained for.
    pub trained_on: Option<String>,
    /// Every multiplier tried, ascending.
    pub tried: Vec<HeadroomPoint>,
}

impl Headroom {
    /// E.g. `×1.25 (+25%)–×1.30 (+30%)`, `at least ×2.00 (+100%)`,
    /// `below ×1.10 (+10%)`: where the limit lies.
    pub fn bracket_text(&self) -> String {
        match (self.holds, self.fails) {
            (Some(holds), Some(fails)) => format!("{}–{}", times(holds), times(fails)),
            (Some(holds), None) => format!("at least {}", times(holds)),
            (None, Some(1.0)) => "none: fails at today's inflow".to_string(),
            (None, Some(fails)) => format!("below {}", times(fails)),
            (None, None) => "none decided".to_string(),
        }
    }

    /// E.g. `On 7b1p it meets every target with 20% more material and
    /// fails one with 35% more (growth headroom).`; `None` when nothing
    /// is decided.
    pub fn sentence(&self) -> Option<String> {
        let more = |k: f64| {
            let change = (k - 1.0) * 100.0;
            if change >= 0.0 {
                format!("{change:.0}% more material")
            } else {
                format!("{:.0}% less material", -change)
            }
        };
        let what = match (self.holds, self.fails) {
            (Some(holds), Some(fails)) => format!(
                "meets every target with {} and fails one with {}",
                more(holds),
                more(fails)
            ),
            (Some(holds), None) => {
                format!("meets every target with {}, the most tried", more(holds))
            }
            (None, Some(fails)) => format!("fails a target even with {}", more(fails)),
            (None, None) => return None,
        };
        Some(format!("On {} it {what} (growth headroom).", self.layout))
    }

    fn deciding_at_fail(&self) -> String {
        let Some(fails) = self.fails else {
            return "—".into();
        };
        self.tried
            .iter()
            .find(|p| p.multiplier == fails)
            .map_or_else(String::new, |p| targets_text(&p.deciding))
    }
}

/// `×1.25 (+25%)`.
fn times(k: f64) -> String {
    let change = (k - 1.0) * 100.0;
    format!("×{k:.2} ({change:+.0}%)")
}

fn targets_text(targets: &[Target]) -> String {
    targets
        .iter()
        .map(|t| t.name())
        .collect::<Vec<_>>()
        .join(", ")
}

fn point(multiplier: f64, assessment: &Assessment) -> HeadroomPoint {
    let deciding = match assessment.verdict {
        Verdict::Pass => Vec::new(),
        verdict => assessment
            .checks
            .iter()
            .filter(|c| c.verdict == verdict)
            .map(|c| c.target)
            .collect(),
    };
    HeadroomPoint {
        multiplier,
        verdict: assessment.verdict,
        shifts: assessment.shifts,
        deciding,
    }
}

/// The headroom of every agent on every layout of `variant` whose search
/// has begun, by layout size then agent.
pub(crate) fn variant_headroom(
    scenario: &Scenario,
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    variant: &str,
) -> Vec<Headroom> {
    let Some(settings) = &grid.headroom else {
        return Vec::new();
    };
    let multipliers = settings.multipliers();
    let trained_on = &scenario.file.variants[0].name;
    let mut rows: Vec<Headroom> = statuses
        .keys()
        .filter(|base| base.variant == variant)
        .filter_map(|base| {
            let (decided, running) = verdicts(grid, statuses, base)?;
            let state = search(&decided, multipliers.len());
            let tried = decided
                .keys()
                .filter_map(|&i| {
                    let k = multipliers[i];
                    let status = statuses.get(&group_at(base, k))?;
                    status.decided(Answer::Deployed).map(|a| point(k, a))
                })
                .collect();
            Some(Headroom {
                layout: base.layout.clone(),
                containers: base.containers,
                presses: scenario.layout(&base.layout).map_or(1, |l| l.presses),
                agent: base.agent,
                holds: state.passes.map(|i| multipliers[i]),
                fails: state.fails.map(|i| multipliers[i]),
                undecided: state.undecided.iter().map(|&i| multipliers[i]).collect(),
                searching: running || !state.next.is_empty(),
                trained_on: base.agent.learned().map(|_| trained_on.clone()),
                tried,
            })
        })
        .collect();
    rows.sort_by(|a, b| {
        (a.containers, &a.layout, a.agent).cmp(&(b.containers, &b.layout, b.agent))
    });
    rows
}

/// Per agent and layout: where the limit lies, what fails past it and
/// every multiplier tried.
pub(crate) fn table(rows: &[Headroom]) -> Option<Table> {
    let body = rows
        .iter()
        .map(|row| {
            let tried = row
                .tried
                .iter()
                .map(|p| format!("×{:.2} {} ({})", p.multiplier, p.verdict.name(), p.shifts))
                .collect::<Vec<_>>()
                .join("; ");
            let undecided = if row.undecided.is_empty() {
                "—".to_string()
            } else {
                row.undecided
                    .iter()
                    .map(|k| format!("×{k:.2}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            vec![
                row.agent.to_string(),
                row.layout.clone(),
                if row.searching {
                    format!("{} (search unfinished)", row.bracket_text())
                } else {
                    row.bracket_text()
                },
                undecided,
                row.deciding_at_fail(),
                tried,
            ]
        })
        .collect();
    Table::new(
        [
            "agent",
            "layout",
            "holds – fails",
            "too close to call",
            "what fails",
            "multipliers tried: verdict (shifts)",
        ]
        .map(String::from)
        .to_vec(),
        body,
    )
}

/// The agents whose policies were trained on another inflow than some
/// multiplier they are judged at, as a sentence; empty when none.
pub(crate) fn training_note(rows: &[Headroom]) -> String {
    let mut learned: Vec<(SweepAgent, &str)> = rows
        .iter()
        .filter_map(|r| r.trained_on.as_deref().map(|v| (r.agent, v)))
        .collect();
    learned.sort();
    learned.dedup();
    learned
        .iter()
        .map(|(agent, variant)| {
            format!(
                "{agent}'s policies were trained on variant {variant} only: at any other \
                 multiplier they are judged on inflow they were not trained for. "
            )
        })
        .collect::<String>()
        .trim_end()
        .to_string()
}

/// Containers per press against the largest multiplier shown to hold, one
/// line per agent, each bar up to the first multiplier shown to fail (to
/// the largest tried when none fails). Agents are drawn side by side
/// around each size, so that their bars do not hide each other.
pub(crate) fn capacity_chart(
    rows: &[Headroom],
    file_name: String,
    title: String,
) -> anyhow::Result<Option<Chart>> {
    let mut agents: Vec<SweepAgent> = rows.iter().map(|r| r.agent).collect();
    agents.sort();
    agents.dedup();
    let spread = 0.08;
    let series: Vec<LineSeries> = agents
        .iter()
        .enumerate()
        .map(|(index, &agent)| {
            let offset = (index as f64 - (agents.len() as f64 - 1.0) / 2.0) * spread;
            /// Points and their error bars, as (x, y) and (lo, hi).
            type Bars = (Vec<(f64, f64)>, Vec<(f64, f64)>);
            let (points, err): Bars = rows
                .iter()
                .filter(|r| r.agent == agent)
                .filter_map(|r| {
                    let holds = r.holds?;
                    let top = r.fails.or_else(|| r.tried.last().map(|p| p.multiplier))?;
                    let x = r.containers as f64 / r.presses as f64 + offset;
                    Some(((x, holds), (holds, top)))
                })
                .unzip();
            LineSeries {
                name: agent.to_string(),
                points,
                err: Some(err),
            }
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    if series.is_empty() {
        return Ok(None);
    }
    let svg = chart::lines(
        &title,
        "containers per press",
        "inflow multiplier k (× today's fill drift)",
        &series,
        &[("today's inflow".to_string(), 1.0)],
    )?;
    Ok(Some(Chart {
        file_name,
        title,
        svg,
    }))
}
