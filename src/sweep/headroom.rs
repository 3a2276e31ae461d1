//! Growth headroom (docs/sweep.md, "Growth headroom"): on each layout, the
//! largest inflow multiplier k at which an agent's deployed policy still
//! meets every sizing target. Each k tried is a group of its own under a
//! variant named `BASE@xK`: the base group's choice (θ\*, seed) evaluated
//! sequentially, as for sizing, on the base variant's evaluation shifts,
//! so every k meets the same shifts. Which k are tried is a function of
//! the verdicts stored ([`search`]), so the sweep and the report agree.

use std::collections::BTreeMap;

use serde::Serialize;

use super::grid::Grid;
use super::plan::{Answer, Choice, GroupStatus};
use super::record::GroupKey;
use crate::decision::Verdict;
use crate::scenario::{headroom_variant_name, parse_headroom_variant};

/// Where a search over the multipliers `0..len` (indices, ascending k)
/// stands, assuming more inflow never helps: the largest index shown to
/// pass, the smallest above it shown to fail, the undecided between them,
/// and the indices to evaluate next (none when the bracket is as narrow as
/// the verdicts allow).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Search {
    /// The largest passing index; `None` when none passes (the limit lies
    /// below the smallest multiplier, or at it).
    pub passes: Option<usize>,
    /// The smallest failing index above `passes`; `None` when none fails
    /// (the limit lies at or past the largest multiplier).
    pub fails: Option<usize>,
    /// Undecided indices between them, ascending.
    pub undecided: Vec<usize>,
    pub next: Vec<usize>,
}

/// The search after `verdicts` (by index, `start` among them) over `len`
/// multipliers. Each evaluation bisects an open gap: the one between the
/// largest pass and the smallest fail, or, once a verdict between them is
/// undecided, the gap below the lowest undecided one and the gap above
/// the highest (points between undecided ones are not tried: the data
/// there cannot tell either).
pub fn search(verdicts: &BTreeMap<usize, Verdict>, len: usize) -> Search {
    let passes = verdicts
        .iter()
        .filter(|(_, v)| **v == Verdict::Pass)
        .map(|(&i, _)| i)
        .max();
    let above = |i: usize| passes.is_none_or(|p| i > p);
    let fails = verdicts
        .iter()
        .filter(|(&i, v)| **v == Verdict::Fail && above(i))
        .map(|(&i, _)| i)
        .min();
    let below = |i: usize| fails.is_none_or(|f| i < f);
    let undecided: Vec<usize> = verdicts
        .iter()
        .filter(|(&i, v)| **v == Verdict::Undecided && above(i) && below(i))
        .map(|(&i, _)| i)
        .collect();
    // Gap ends as signed indices: -1 below the first, `len` past the last.
    let low = passes.map_or(-1, |p| p as isize);
    let high = fails.map_or(len as isize, |f| f as isize);
    let gaps = match (undecided.first(), undecided.last()) {
        (Some(&first), Some(&last)) => vec![(low, first as isize), (last as isize, high)],
        _ => vec![(low, high)],
    };
    let next = gaps
        .into_iter()
        .filter(|(a, b)| b - a > 1)
        .map(|(a, b)| ((a + b).div_euclid(2)) as usize)
        .collect();
    Search {
        passes,
        fails,
        undecided,
        next,
    }
}

/// The headroom group of a base group at multiplier `k`: its layout and
/// agent under the variant at `k`; the base group itself at `k` = 1.
pub fn group_at(base: &GroupKey, k: f64) -> GroupKey {
    if k == 1.0 {
        return base.clone();
    }
    GroupKey {
        variant: headroom_variant_name(&base.variant, k),
        ..base.clone()
    }
}

/// One base group's search as `statuses` stand: the verdict at each
/// multiplier index tried and decided, and whether a tried one is still
/// being evaluated. `None` before the base group's deployed answer is
/// decided.
pub fn verdicts(
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    base: &GroupKey,
) -> Option<(BTreeMap<usize, Verdict>, bool)> {
    let multipliers = grid.headroom.as_ref()?.multipliers();
    let start = multipliers.iter().position(|&k| k == 1.0)?;
    let verdict_of = |status: &GroupStatus| status.decided(Answer::Deployed).map(|a| a.verdict);
    let mut decided = BTreeMap::from([(start, verdict_of(statuses.get(base)?)?)]);
    let mut running = false;
    for (i, &k) in multipliers.iter().enumerate() {
        if i == start {
            continue;
        }
        match statuses.get(&group_at(base, k)).map(verdict_of) {
            Some(Some(verdict)) => {
                decided.insert(i, verdict);
            }
            Some(None) => running = true,
            None => {}
        }
    }
    Some((decided, running))
}

/// The headroom groups to open after `statuses`, each with the choice of
/// its base group: for every base group whose search has no evaluation
/// running, the multipliers it asks for next.
pub fn headroom_groups(
    grid: &Grid,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
) -> Vec<(GroupKey, Choice)> {
    let Some(settings) = &grid.headroom else {
        return Vec::new();
    };
    let multipliers = settings.multipliers();
    let mut open = Vec::new();
    for (base, status) in statuses {
        if parse_headroom_variant(&base.variant).is_some() {
            continue;
        }
        let (Some((decided, false)), Some(choice)) =
            (verdicts(grid, statuses, base), status.choice())
        else {
            continue;
        };
        for i in search(&decided, multipliers.len()).next {
            open.push((group_at(base, multipliers[i]), choice.clone()));
        }
    }
    open
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Verdicts of an agent whose limit lies between indices 6 and 7:
    /// decided everywhere but `undecided`.
    fn run(len: usize, start: usize, limit: usize, undecided: &[usize]) -> (Search, usize) {
        let verdict = |i: usize| {
            if undecided.contains(&i) {
                Verdict::Undecided
            } else if i <= limit {
                Verdict::Pass
            } else {
                Verdict::Fail
            }
        };
        let mut verdicts = BTreeMap::from([(start, verdict(start))]);
        let mut evaluations = 1;
        loop {
            let state = search(&verdicts, len);
            if state.next.is_empty() {
                return (state, evaluations);
            }
            for i in state.next {
                assert!(!verdicts.contains_key(&i), "index {i} tried twice");
                verdicts.insert(i, verdict(i));
                evaluations += 1;
            }
        }
    }

    #[test]
    fn a_search_brackets_the_limit_in_about_log2_evaluations() {
        for limit in 0..30 {
            let (state, evaluations) = run(31, 10, limit, &[]);
            assert_eq!(state.passes, Some(limit), "limit {limit}");
            assert_eq!(state.fails, Some(limit + 1), "limit {limit}");
            assert!(evaluations <= 6, "limit {limit}: {evaluations} evaluations");
        }
        let (past, _) = run(31, 10, 40, &[]);
        assert_eq!((past.passes, past.fails), (Some(30), None));
    }

    #[test]
    fn undecided_verdicts_stay_inside_the_bracket_and_both_sides_are_searched() {
        let (state, evaluations) = run(31, 10, 16, &[15, 16, 17]);
        assert_eq!(state.passes, Some(14));
        assert_eq!(state.fails, Some(18));
        assert!(state.undecided.iter().all(|i| (15..=17).contains(i)));
        assert!(evaluations <= 2 * 5 + 1, "{evaluations} evaluations");
        let (failing, _) = run(31, 10, 3, &[]);
        assert_eq!((failing.passes, failing.fails), (Some(3), Some(4)));
        let (none, _) = run(31, 10, 0, &[0]);
        assert_eq!((none.passes, none.fails), (None, Some(1)));
        assert_eq!(none.undecided, vec![0]);
    }
}
