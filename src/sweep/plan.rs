//! What a group (an agent on a layout under a variant) needs next: its
//! tuning cells, then the choice of θ\* and the deployed seed on them, then
//! the batches of its sequential evaluation until each answer is decided or
//! reaches the cap (docs/sweep.md). The sweep runs these cells; the report
//! reads the same plan to say what is finished.

use std::collections::{BTreeMap, BTreeSet};

use rayon::prelude::*;
use serde::Serialize;

use super::grid::Grid;
use super::record::{CellKey, EpisodeRecord, GroupKey, Stage};
use crate::decision::{select, Assessment, Candidate, Looks, Sequential};
use crate::rng::derive_seed;
use crate::scenario::{tuning_thetas, Scenario};

/// The two sizing answers (docs/sweep.md, "Two answers").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Answer {
    /// The seed (and θ) chosen on tuning shifts: what the plant installs.
    Deployed,
    /// Every trained seed in turn: how reliably training makes a good operator.
    Population,
}

impl Answer {
    pub const ALL: [Answer; 2] = [Answer::Deployed, Answer::Population];

    pub fn name(self) -> &'static str {
        match self {
            Answer::Deployed => "deployed",
            Answer::Population => "population",
        }
    }

    /// The answer as a report's summary names it.
    pub fn label(self) -> &'static str {
        match self {
            Answer::Deployed => "deployed policy",
            Answer::Population => "any trained seed",
        }
    }

    fn stage(self, batch: usize) -> Stage {
        match self {
            Answer::Deployed => Stage::Deployed(batch),
            Answer::Population => Stage::Population(batch),
        }
    }

    pub fn of(stage: Stage) -> Option<Answer> {
        match stage {
            Stage::Tuning => None,
            Stage::Deployed(_) => Some(Answer::Deployed),
            Stage::Population(_) => Some(Answer::Population),
        }
    }
}

/// What the tuning shifts chose for a group.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// θ\* over every seed's tuning shifts (override agents only).
    pub theta: Option<f64>,
    /// The deployed seed (at θ\*), and its tuning figures.
    pub deployed: Candidate,
}

/// The cells of the grid's tuning stage for `group`, in canonical order.
pub fn tuning_cells(grid: &Grid, group: &GroupKey) -> Vec<CellKey> {
    tuning_thetas(group.agent, &grid.thetas)
        .into_iter()
        .flat_map(|theta| (0..grid.seeds).map(move |seed| group.cell(Stage::Tuning, theta, seed)))
        .collect()
}

/// θ\* and the deployed seed, by `sweep.theta_star`, from a group's tuning
/// records (all of them present).
fn choose(scenario: &Scenario, records: &[&EpisodeRecord]) -> Choice {
    let criterion = scenario.file.sweep.theta_star;
    let tuning: Vec<&EpisodeRecord> = records
        .iter()
        .copied()
        .filter(|r| r.cell.stage == Stage::Tuning)
        .collect();
    let pooled = select(&candidates(scenario, &tuning, false), criterion)
        .expect("a group has tuning records");
    let deployed = if tuning[0].cell.agent.learned().is_some() {
        // The seed is chosen at the group's θ*, itself chosen over every
        // seed's shifts: choosing seed and θ jointly among every pair, on
        // a few shifts each, picked pairs whose luck did not last on fresh
        // shifts (docs/sweep.md, "Tuning and evaluation").
        let at_theta: Vec<Candidate> = candidates(scenario, &tuning, true)
            .into_iter()
            .filter(|c| c.theta == pooled.theta)
            .collect();
        select(&at_theta, criterion).expect("a group has tuning records")
    } else {
        // A rule has no seed to choose: its tuning seeds are only groups of shifts.
        Candidate { seed: 0, ..pooled }
    };
    Choice {
        theta: pooled.theta,
        deployed,
    }
}

/// A candidate per θ (over every seed), or per (seed, θ).
fn candidates(scenario: &Scenario, tuning: &[&EpisodeRecord], by_seed: bool) -> Vec<Candidate> {
    /// The seed (when by seed) and the bits of θ (positive, so they sort as θ).
    type Key = (Option<u64>, Option<u64>);
    let mut shifts: BTreeMap<Key, Vec<&EpisodeRecord>> = BTreeMap::new();
    for &record in tuning {
        let key = (
            by_seed.then_some(record.cell.seed),
            record.cell.theta.map(f64::to_bits),
        );
        shifts.entry(key).or_default().push(record);
    }
    shifts
        .iter()
        .map(|((seed, _), shifts)| {
            Candidate::new(
                shifts[0].cell.theta,
                seed.unwrap_or(0),
                shifts,
                &scenario.file.sizing,
            )
        })
        .collect()
}

/// The answers a group is evaluated for: a rule is its own population.
pub fn answers(group: &GroupKey) -> &'static [Answer] {
    if group.agent.learned().is_some() {
        &Answer::ALL
    } else {
        &Answer::ALL[..1]
    }
}

/// The cells of batch `k` of an answer's sequential evaluation (empty
/// population cells left out).
fn batch_cells(
    scenario: &Scenario,
    grid: &Grid,
    group: &GroupKey,
    choice: &Choice,
    answer: Answer,
    k: usize,
) -> Vec<CellKey> {
    let cell = |seed: u64, theta: Option<f64>| group.cell(answer.stage(k), theta, seed);
    match answer {
        Answer::Deployed => vec![cell(choice.deployed.seed, choice.deployed.theta)],
        Answer::Population => (0..grid.seeds)
            .map(|seed| cell(seed, choice.theta))
            .filter(|c| !cell_shifts(scenario, grid.seeds, c).is_empty())
            .collect(),
    }
}

/// The shift indices a cell runs in its stage's stream: tuning cell `s`
/// runs shifts `s·R … s·R + R − 1` (R = `evaluation.rollouts`); deployed
/// batch `k` the shifts between looks `k − 1` and `k`; population batch
/// `k`, seed `s`, those of them with index ≡ `s` (mod `seeds`).
pub fn cell_shifts(scenario: &Scenario, seeds: u64, cell: &CellKey) -> Vec<u64> {
    let looks = Looks::new(&scenario.file.sizing);
    match cell.stage {
        Stage::Tuning => {
            let rollouts = scenario.file.evaluation.rollouts as u64;
            (cell.seed * rollouts..(cell.seed + 1) * rollouts).collect()
        }
        Stage::Deployed(k) => range(&looks, k).collect(),
        Stage::Population(k) => range(&looks, k)
            .filter(|j| j % seeds.max(1) == cell.seed)
            .collect(),
    }
}

/// The root of a stage's shift stream in a variant: tuning and evaluation
/// shifts never share a seed.
pub fn stage_root_seed(scenario: &Scenario, stage: Stage, variant: &str) -> u64 {
    let purpose = match stage {
        Stage::Tuning => "tuning",
        Stage::Deployed(_) | Stage::Population(_) => "evaluation",
    };
    derive_seed(scenario.file.seed, &format!("{purpose}/{variant}"), 0)
}

/// The facility seed of shift `index` of a cell's stream.
pub fn shift_seed(scenario: &Scenario, cell: &CellKey, index: u64) -> u64 {
    crate::evaluate::episode_seed(stage_root_seed(scenario, cell.stage, &cell.variant), index)
}

fn range(looks: &Looks, k: usize) -> std::ops::Range<u64> {
    if k >= looks.sizes.len() {
        return 0..0;
    }
    let batch = looks.batch(k);
    batch.start as u64..batch.end as u64
}

/// An answer's evaluation shifts in shift order.
fn answer_shifts<'a>(records: &[&'a EpisodeRecord], answer: Answer) -> Vec<&'a EpisodeRecord> {
    let mut shifts: Vec<&EpisodeRecord> = records
        .iter()
        .copied()
        .filter(|r| Answer::of(r.cell.stage) == Some(answer))
        .collect();
    shifts.sort_by_key(|r| r.episode);
    shifts
}

/// Judges the first shifts of an answer at a look, with a bootstrap stream
/// of its own.
fn assess(
    scenario: &Scenario,
    group: &GroupKey,
    answer: Answer,
    shifts: &[&EpisodeRecord],
    look: usize,
) -> Assessment {
    let file = &scenario.file;
    let looks = Looks::new(&file.sizing);
    let stream = format!(
        "sizing/{}/{}/{}/{}",
        group.variant,
        group.layout,
        group.agent,
        answer.name()
    );
    Assessment::new(
        shifts,
        &file.sizing,
        looks.level(),
        file.sweep.bootstrap_resamples,
        derive_seed(file.seed, &stream, look as u64),
    )
}

/// Where a group stands.
#[derive(Debug, Clone, PartialEq)]
pub enum GroupStatus {
    /// Tuning cells still missing.
    Tuning { missing: Vec<CellKey> },
    /// Tuning done; per answer, its sequential state, and the cells of the
    /// batches due (none when every answer is done).
    Evaluating {
        choice: Choice,
        answers: Vec<(Answer, Sequential)>,
        pending: Vec<CellKey>,
    },
}

impl GroupStatus {
    /// A group's status from its stored records.
    pub fn new(
        scenario: &Scenario,
        grid: &Grid,
        group: &GroupKey,
        records: &[&EpisodeRecord],
    ) -> GroupStatus {
        let finished: BTreeSet<String> = records.iter().map(|r| r.cell.id()).collect();
        let missing: Vec<CellKey> = tuning_cells(grid, group)
            .into_iter()
            .filter(|c| !finished.contains(&c.id()))
            .collect();
        if !missing.is_empty() {
            return GroupStatus::Tuning { missing };
        }
        let choice = choose(scenario, records);
        let looks = Looks::new(&scenario.file.sizing);
        let answers: Vec<(Answer, Sequential)> = answers(group)
            .iter()
            .map(|&answer| {
                let shifts = answer_shifts(records, answer);
                let state = crate::decision::sequential(&looks, &shifts, |prefix, look| {
                    assess(scenario, group, answer, prefix, look)
                });
                (answer, state)
            })
            .collect();
        let pending = answers
            .iter()
            .filter_map(|(answer, state)| match state {
                Sequential::Run(k) => {
                    Some(batch_cells(scenario, grid, group, &choice, *answer, *k))
                }
                Sequential::Done(_) => None,
            })
            .flatten()
            .filter(|c| !finished.contains(&c.id()))
            .collect();
        GroupStatus::Evaluating {
            choice,
            answers,
            pending,
        }
    }

    /// The cells to run next (none when the group is done).
    pub fn next_cells(&self) -> &[CellKey] {
        match self {
            GroupStatus::Tuning { missing } => missing,
            GroupStatus::Evaluating { pending, .. } => pending,
        }
    }
}

/// The status of every group of `grid` from a store's records.
pub fn statuses(
    scenario: &Scenario,
    grid: &Grid,
    records: &[&EpisodeRecord],
) -> BTreeMap<GroupKey, GroupStatus> {
    let mut by_group: BTreeMap<GroupKey, Vec<&EpisodeRecord>> = BTreeMap::new();
    for &record in records {
        by_group
            .entry(record.cell.group())
            .or_default()
            .push(record);
    }
    grid.groups()
        .into_par_iter()
        .map(|group| {
            let records = by_group.get(&group).map_or(&[][..], Vec::as_slice);
            let status = GroupStatus::new(scenario, grid, &group, records);
            (group, status)
        })
        .collect()
}

/// How much of the grid the store holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Completeness {
    pub tuning_cells: usize,
    pub tuning_cells_expected: usize,
    pub evaluations_finished: usize,
    pub evaluations_expected: usize,
}

impl Completeness {
    /// What `statuses` (one per group of `grid`) hold.
    pub fn of(grid: &Grid, statuses: &BTreeMap<GroupKey, GroupStatus>) -> Completeness {
        let mut completeness = Completeness {
            tuning_cells: 0,
            tuning_cells_expected: grid.tuning_cells(),
            evaluations_finished: 0,
            evaluations_expected: 0,
        };
        for (group, status) in statuses {
            let tuning = tuning_cells(grid, group).len();
            completeness.evaluations_expected += answers(group).len();
            match status {
                GroupStatus::Tuning { missing } => {
                    completeness.tuning_cells += tuning - missing.len();
                }
                GroupStatus::Evaluating { answers, .. } => {
                    completeness.tuning_cells += tuning;
                    completeness.evaluations_finished += answers
                        .iter()
                        .filter(|(_, s)| matches!(s, Sequential::Done(_)))
                        .count();
                }
            }
        }
        completeness
    }

    pub fn is_complete(&self) -> bool {
        self.tuning_cells == self.tuning_cells_expected
            && self.evaluations_finished == self.evaluations_expected
    }

    /// E.g. `incomplete: 220 of 660 tuning cells; 12 of 54 sizing evaluations finished`.
    pub fn text(&self) -> String {
        format!(
            "{}: {} of {} tuning cells; {} of {} sizing evaluations finished",
            if self.is_complete() {
                "complete"
            } else {
                "incomplete"
            },
            self.tuning_cells,
            self.tuning_cells_expected,
            self.evaluations_finished,
            self.evaluations_expected
        )
    }
}
