//! Growing the studied range (docs/sweep.md, "Growing the range"): once
//! every group of an agent in a variant is decided and one of its answers
//! passes on every layout studied so far, the agent is studied on the next
//! layout of the grid's [`Growth`], unless that passes the cap or its inputs
//! are missing. What grows is a function of the stored records and of the
//! inputs the last run found missing, so the sweep and the report agree.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::grid::Grid;
use super::plan::GroupStatus;
use super::record::GroupKey;
use crate::agent_kind::SweepAgent;
use crate::decision::{RangeEnd, Sequential, Verdict};

/// The inputs an agent lacked on a grown layout, so the range stopped
/// growing for it there.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissingForGrowth {
    pub layout: String,
    pub agent: SweepAgent,
    /// E.g. `trained policies` or `a collision model`.
    pub inputs: String,
    /// The command that makes them.
    pub command: String,
}

/// Where the range of one agent in one variant stands.
enum Next {
    /// A group is undecided yet, or no answer passes everywhere: nothing grows.
    Stays,
    Layout(String, usize),
    End(RangeEnd),
}

fn next(
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    missing: &[MissingForGrowth],
    variant: &str,
    agent: SweepAgent,
) -> Next {
    let groups: Vec<(&GroupKey, &GroupStatus)> = statuses
        .iter()
        .filter(|(g, _)| g.variant == variant && g.agent == agent)
        .collect();
    let mut verdicts: Vec<Vec<Verdict>> = Vec::new();
    for (_, status) in &groups {
        let GroupStatus::Evaluating { answers, .. } = status else {
            return Next::Stays;
        };
        let mut decided = Vec::new();
        for (_, state) in answers {
            let Sequential::Done(assessment) = state else {
                return Next::Stays;
            };
            decided.push(assessment.verdict);
        }
        verdicts.push(decided);
    }
    let answers = verdicts.first().map_or(0, Vec::len);
    let passes_everywhere =
        (0..answers).any(|a| verdicts.iter().all(|group| group[a] == Verdict::Pass));
    if !passes_everywhere {
        return Next::Stays;
    }
    let Some(growth) = &grid.growth else {
        return Next::End(RangeEnd::Listed);
    };
    let largest = groups.iter().map(|(g, _)| g.containers).max().unwrap_or(0);
    let Some((layout, containers)) = growth.after(largest) else {
        return Next::End(RangeEnd::Cap {
            max_per_press: growth.max_per_press(),
        });
    };
    match missing
        .iter()
        .find(|m| m.layout == layout && m.agent == agent)
    {
        Some(lacking) => Next::End(RangeEnd::Missing {
            layout,
            inputs: lacking.inputs.clone(),
            command: lacking.command.clone(),
        }),
        None => Next::Layout(layout, containers),
    }
}

/// The groups the range grows by after `statuses`: per variant and agent
/// whose answer passes every layout studied so far, the next layout,
/// unless its inputs are among `missing`.
pub fn grown_groups(
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    missing: &[MissingForGrowth],
) -> Vec<GroupKey> {
    let mut grown = Vec::new();
    for variant in &grid.variants {
        for &agent in &grid.agents {
            if let Next::Layout(layout, containers) = next(grid, statuses, missing, variant, agent)
            {
                grown.push(GroupKey {
                    layout,
                    containers,
                    variant: variant.clone(),
                    agent,
                });
            }
        }
    }
    grown
}

/// Why the range of `agent` in `variant` ends where it does; `None` while
/// an answer of it does not pass every studied layout (its answer is
/// exact), a group of it is undecided, or (not after [`super::plan::statuses`],
/// which grows it) the range has a layout to grow into.
pub fn range_end(
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    missing: &[MissingForGrowth],
    variant: &str,
    agent: SweepAgent,
) -> Option<RangeEnd> {
    match next(grid, statuses, missing, variant, agent) {
        Next::Stays | Next::Layout(..) => None,
        Next::End(end) => Some(end),
    }
}
