//! What each layout costs under each agent's deployed policy, and the
//! cheapest layout meeting every target (docs/costs.md), for a scenario
//! with a `[costs]` table: the rows the report's "Costs" section, its
//! summary line, `summary.json` and `costs.csv` show.

use crate::agent_kind::SweepAgent;
use crate::decision::{CostFigure, MeanFigure, Verdict};
use crate::report::analysis::VariantAnalysis;
use crate::report::format;
use crate::report::tables::Table;
use crate::scenario::CostSettings;
use crate::stats::nan_last;
use crate::sweep::Answer;

/// One layout under one agent's deployed policy.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    pub layout: String,
    pub containers: usize,
    pub presses: usize,
    pub agent: SweepAgent,
    /// Evaluation shifts the cost is the mean of.
    pub shifts: usize,
    pub figure: CostFigure,
    /// The deployed policy's sizing verdict on the layout.
    pub verdict: Verdict,
}

impl CostRow {
    /// Whether the layout meets every sizing target: its verdict passes
    /// (an undecided one does not, as in the sizing).
    pub fn meets_targets(&self) -> bool {
        self.verdict == Verdict::Pass
    }
}

/// Every deployed policy's cost, in layout then agent order; empty without
/// `[costs]`.
pub(crate) fn variant_costs(variant: &VariantAnalysis) -> Vec<CostRow> {
    variant
        .deployed_configs()
        .filter_map(|config| {
            let verdict = variant
                .sizing_of(config.agent, Answer::Deployed)?
                .evaluations
                .iter()
                .find(|e| e.layout == config.layout)?
                .state
                .verdict();
            Some(CostRow {
                layout: config.layout.clone(),
                containers: config.containers,
                presses: config.presses,
                agent: config.agent,
                shifts: config.episodes,
                figure: config.cost?,
                verdict,
            })
        })
        .collect()
}

/// The row of the lowest estimated cost per shift among those meeting
/// every target, of `agent` or (`None`) of any agent; on a tie the first,
/// the smaller layout. `None` when no layout meets every target.
pub(crate) fn cheapest(rows: &[CostRow], agent: Option<SweepAgent>) -> Option<&CostRow> {
    rows.iter()
        .filter(|row| row.meets_targets() && agent.is_none_or(|a| a == row.agent))
        .min_by(|a, b| nan_last(a.figure.per_shift.estimate, b.figure.per_shift.estimate))
}

/// Money at `decimals` decimals, the interval on its own line.
fn money(figure: &MeanFigure, decimals: usize) -> String {
    match format::fixed(figure.estimate, decimals) {
        Some(text) => format!(
            "{text}\n[{}, {}]",
            format::number(figure.ci.lo, decimals),
            format::number(figure.ci.hi, decimals)
        ),
        None => format::MISSING.to_string(),
    }
}

/// Per shift to the cent, per year to the unit.
fn per_shift_text(figure: &CostFigure) -> String {
    money(&figure.per_shift, 2)
}

fn per_year_text(figure: &CostFigure) -> String {
    figure
        .per_year
        .map_or(format::MISSING.to_string(), |year| money(&year, 0))
}

fn verdict_text(row: &CostRow) -> &'static str {
    match row.verdict {
        Verdict::Pass => "yes",
        Verdict::Fail => "no (fails)",
        Verdict::Undecided => "no (too close to call)",
    }
}

/// The "Costs" section's tables: every layout and agent, then the cheapest
/// layout meeting every target per agent and over all agents.
pub(crate) fn tables(variant: &VariantAnalysis, costs: &CostSettings) -> Vec<Table> {
    let currency = &costs.currency;
    let all = Table::new(
        vec![
            "layout".into(),
            "agent".into(),
            "shifts".into(),
            "meets every\ntarget".into(),
            format!("presses and\ncontainers\n({currency} per shift)"),
            format!("cost per shift\n({currency})"),
            format!("cost per year\n({currency})"),
        ],
        variant
            .costs
            .iter()
            .map(|row| {
                vec![
                    row.layout.clone(),
                    row.agent.to_string(),
                    row.shifts.to_string(),
                    verdict_text(row).to_string(),
                    format::number(row.figure.fixed_per_shift, 2),
                    per_shift_text(&row.figure),
                    per_year_text(&row.figure),
                ]
            })
            .collect(),
    );
    let agents = variant.agents.iter().map(|&agent| Some(agent));
    let cheapest_rows = agents
        .chain([None])
        .map(|agent| {
            let name = agent.map_or("any agent".to_string(), |a| a.to_string());
            match cheapest(&variant.costs, agent) {
                Some(row) => vec![
                    name,
                    if agent.is_none() {
                        format!("{} ({})", row.layout, row.agent)
                    } else {
                        row.layout.clone()
                    },
                    per_shift_text(&row.figure),
                    per_year_text(&row.figure),
                ],
                None => vec![
                    name,
                    "none meets every target".into(),
                    format::MISSING.into(),
                    format::MISSING.into(),
                ],
            }
        })
        .collect();
    let cheapest_table = Table::new(
        vec![
            "agent".into(),
            "cheapest layout\nmeeting every target".into(),
            format!("cost per shift\n({currency})"),
            format!("cost per year\n({currency})"),
        ],
        cheapest_rows,
    );
    all.into_iter()
        .chain(cheapest_table.filter(|_| !variant.costs.is_empty()))
        .collect()
}

/// Which keys the scenario gave and how the cost is made of them.
pub(crate) fn note(costs: &CostSettings) -> String {
    let given = costs.given();
    let missing = costs.missing();
    let missing = if missing.is_empty() {
        String::new()
    } else {
        format!(
            "; not given, so counted 0 (or, for shifts_per_year, no cost per year): {}",
            missing.join(", ")
        )
    };
    format!(
        "Given in [costs]: {}{missing}. Cost per shift = (presses × press_per_year + \
         containers × container_per_year) / shifts_per_year + overflow_stop × (1 if the \
         shift overflowed) + queue_hour × hours of collision queueing − the volume's value \
         (higher-peak volume × value_higher_peak + lower-peak volume × value_lower_peak + \
         the rest × value_other): its mean over the controller to install's evaluation shifts with \
         a 95% Student-t interval, and per year × shifts_per_year, in {}. A layout meets \
         every target when its sizing evaluation passes; the cheapest is the lowest \
         estimate among those, and where two intervals overlap the shifts do not show which \
         is cheaper. A cost below 0 is a net gain. A layout of more containers takes in more \
         of the plant's fractions, and their volume counts too: to compare only what running \
         a layout costs, compare layouts of the same containers (12b1p and 12b2p, say).",
        given.join(", "),
        costs.currency
    )
}

/// The summary's line: the cheapest layout meeting every target over all
/// agents, or that none does.
pub(crate) fn summary_line(variant: &VariantAnalysis, costs: &CostSettings) -> String {
    match cheapest(&variant.costs, None) {
        Some(row) => {
            let per_shift = &row.figure.per_shift;
            let per_year = row.figure.per_year.map_or(String::new(), |year| {
                format!(
                    ", {} {} a year",
                    format::number(year.estimate, 0),
                    costs.currency
                )
            });
            format!(
                "Cheapest layout meeting every target (variant {}): {} with {}, {} {} per shift \
                 [{}, {}]{per_year} (section Costs).",
                variant.name,
                row.layout,
                row.agent,
                format::number(per_shift.estimate, 2),
                costs.currency,
                format::number(per_shift.ci.lo, 2),
                format::number(per_shift.ci.hi, 2),
            )
        }
        None => format!(
            "No layout meets every target in variant {}, so none is the cheapest (section Costs).",
            variant.name
        ),
    }
}
