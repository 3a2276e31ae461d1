//! What a group (an agent on a layout under a variant) needs next: its
//! tuning cells, then the choice of θ\* and the deployed seed on them, then
//! the batches of its sequential evaluation until each answer is decided or
//! reaches the cap (docs/sweep.md). The sweep runs these cells; the report
//! reads the same plan to say what is finished.

use std::collections::{BTreeMap, BTreeSet};

use rayon::prelude::*;
use serde::Serialize;

use super::grid::Grid;
use super::growth::{grown_groups, MissingForGrowth};
use super::headroom::headroom_groups;
use super::record::{CellKey, EpisodeRecord, GroupKey, Stage};
use crate::decision::{
    race, select, Assessment, Candidate, Looks, Outcome, Race, RaceSettings, Sequential,
};
use crate::rng::derive_seed;
use crate::scenario::{
    parse_headroom_variant, shift_stream_variant, tuning_seeds, tuning_thetas, Scenario,
    ThetaCriterion,
};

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
            Answer::Deployed => "controller to install",
            Answer::Population => "typical trained controller",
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
            Stage::Tuning | Stage::Race(_) | Stage::WithoutOverride(_) => None,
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
    /// The deployed seed (at θ\*), and its figures on the tuning shifts it ran.
    pub deployed: Candidate,
    /// The race that chose it, when there was a choice to race for.
    pub race: Option<RaceRecord>,
}

/// A finished race, with its candidates as (θ, seed).
#[derive(Debug, Clone, PartialEq)]
pub struct RaceRecord {
    pub entrants: Vec<(Option<f64>, u64)>,
    pub outcome: Outcome,
}

/// The cells of the grid's tuning stage for `group`, in canonical order:
/// every θ and tuning seed on the same shifts.
pub fn tuning_cells(grid: &Grid, group: &GroupKey) -> Vec<CellKey> {
    if is_headroom(group) {
        // Its choice is its base group's.
        return Vec::new();
    }
    let seeds = tuning_seeds(group.agent, grid.seeds);
    tuning_thetas(group.agent, &grid.thetas)
        .into_iter()
        .flat_map(|theta| (0..seeds).map(move |seed| group.cell(Stage::Tuning, theta, seed)))
        .collect()
}

/// The common tuning shifts after each round of a race: `evaluation.rollouts`,
/// doubled up to `sweep.race_budget`.
pub fn race_rounds(scenario: &Scenario) -> Looks {
    let file = &scenario.file;
    Looks::doubling(file.evaluation.rollouts, file.sweep.race_budget)
}

/// Where the choice of a group stands once its tuning cells are stored.
enum Choosing {
    /// Race cells of the next round still to run.
    Racing(Vec<CellKey>),
    Chosen(Choice),
}

/// θ\* and the deployed seed, by `sweep.theta_star`, from a group's tuning
/// and race records (every tuning cell present). With `targets`, θ\* of
/// PPO-CL under the override is chosen over every seed's tuning shifts,
/// then a race on common shifts picks the seed at θ\*; a rule under the
/// override races its θ; a learned agent races its seeds
/// (docs/sweep.md, "The race"). The other criteria choose on the tuning
/// shifts alone, as the published protocol does.
fn choose(scenario: &Scenario, group: &GroupKey, records: &[&EpisodeRecord]) -> Choosing {
    let criterion = scenario.file.sweep.theta_star;
    let tuning: Vec<&EpisodeRecord> = records
        .iter()
        .copied()
        .filter(|r| r.cell.stage == Stage::Tuning)
        .collect();
    let pooled = select(&candidates(scenario, &tuning, false), criterion)
        .expect("a group has tuning records");
    let by_seed = candidates(scenario, &tuning, true);
    let learned = group.agent.learned().is_some();
    let entrants: Vec<(Option<f64>, u64)> = by_seed
        .iter()
        .filter(|c| !learned || c.theta == pooled.theta)
        .map(|c| (c.theta, c.seed))
        .collect();
    if criterion != ThetaCriterion::Targets || entrants.len() < 2 {
        let at_theta: Vec<Candidate> = by_seed
            .into_iter()
            .filter(|c| c.theta == pooled.theta)
            .collect();
        return Choosing::Chosen(Choice {
            theta: pooled.theta,
            deployed: select(&at_theta, criterion).expect("a group has tuning records"),
            race: None,
        });
    }
    let shifts: Vec<Vec<&EpisodeRecord>> = entrants
        .iter()
        .map(|&(theta, seed)| {
            let mut shifts: Vec<&EpisodeRecord> = records
                .iter()
                .copied()
                .filter(|r| {
                    matches!(r.cell.stage, Stage::Tuning | Stage::Race(_))
                        && r.cell.theta == theta
                        && r.cell.seed == seed
                })
                .collect();
            shifts.sort_by_key(|r| r.episode);
            shifts
        })
        .collect();
    let slices: Vec<&[&EpisodeRecord]> = shifts.iter().map(Vec::as_slice).collect();
    let file = &scenario.file;
    let stream = format!("race/{}/{}/{}", group.variant, group.layout, group.agent);
    let settings = RaceSettings {
        rounds: race_rounds(scenario),
        targets: &file.sizing,
        resamples: file.sweep.bootstrap_resamples,
        seed: derive_seed(file.seed, &stream, 0),
    };
    match race(&slices, &settings) {
        Race::Run { round, left } => Choosing::Racing(
            left.into_iter()
                .map(|i| {
                    let (theta, seed) = entrants[i];
                    group.cell(Stage::Race(round), theta, seed)
                })
                .collect(),
        ),
        Race::Done(outcome) => {
            let (theta, seed) = entrants[outcome.winner];
            let winner = &slices[outcome.winner][..outcome.shifts];
            Choosing::Chosen(Choice {
                theta,
                deployed: Candidate::new(theta, seed, winner, &file.sizing),
                race: Some(RaceRecord { entrants, outcome }),
            })
        }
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

/// Whether `group` evaluates a base group's choice at another inflow
/// (docs/sweep.md, "Growth headroom").
fn is_headroom(group: &GroupKey) -> bool {
    parse_headroom_variant(&group.variant).is_some()
}

/// The answers a group is evaluated for: a rule is its own population,
/// and the headroom of a layout is that of the policy it installs.
pub fn answers(group: &GroupKey) -> &'static [Answer] {
    if group.agent.learned().is_some() && !is_headroom(group) {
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
        Answer::Deployed if group.agent.uses_override() && !is_headroom(group) => vec![
            cell(choice.deployed.seed, choice.deployed.theta),
            group.cell(Stage::WithoutOverride(k), None, choice.deployed.seed),
        ],
        Answer::Deployed => vec![cell(choice.deployed.seed, choice.deployed.theta)],
        Answer::Population => (0..grid.seeds)
            .map(|seed| cell(seed, choice.theta))
            .filter(|c| !cell_shifts(scenario, grid.seeds, c).is_empty())
            .collect(),
    }
}

/// The shift indices a cell runs in its stage's stream: every tuning cell
/// the first R (= `evaluation.rollouts`), race round `r` those between
/// rounds `r − 1` and `r` (common random numbers: every candidate of a
/// group meets the same shifts); deployed batch `k` (and the same without
/// the override) the shifts between looks `k − 1` and `k`; population
/// batch `k`, seed `s`, those of them with index ≡ `s` (mod `seeds`).
pub fn cell_shifts(scenario: &Scenario, seeds: u64, cell: &CellKey) -> Vec<u64> {
    let looks = looks_of(scenario, &cell.variant);
    match cell.stage {
        Stage::Tuning => range(&race_rounds(scenario), 0).collect(),
        Stage::Race(r) => range(&race_rounds(scenario), r).collect(),
        Stage::Deployed(k) | Stage::WithoutOverride(k) => range(&looks, k).collect(),
        Stage::Population(k) => range(&looks, k)
            .filter(|j| j % seeds.max(1) == cell.seed)
            .collect(),
    }
}

/// The looks of an evaluation in `variant`: the sizing's, or up to
/// `sizing.headroom.max_episodes` (never past the sizing's cap) at a
/// headroom multiplier (docs/sweep.md, "Growth headroom").
pub fn looks_of(scenario: &Scenario, variant: &str) -> Looks {
    let sizing = &scenario.file.sizing;
    match (&sizing.headroom, parse_headroom_variant(variant)) {
        (Some(headroom), Some(_)) => Looks::doubling(
            sizing.first_look,
            headroom
                .max_episodes
                .map_or(sizing.max_episodes, |cap| cap.min(sizing.max_episodes)),
        ),
        _ => Looks::new(sizing),
    }
}

/// The root of a stage's shift stream in a variant: tuning and evaluation
/// shifts never share a seed, and every inflow multiplier of a headroom
/// search meets its base variant's shifts.
pub fn stage_root_seed(scenario: &Scenario, stage: Stage, variant: &str) -> u64 {
    let variant = shift_stream_variant(variant);
    let purpose = match stage {
        Stage::Tuning | Stage::Race(_) => "tuning",
        Stage::Deployed(_) | Stage::Population(_) | Stage::WithoutOverride(_) => "evaluation",
    };
    stream_root(scenario.file.seed, purpose, variant)
}

/// The root of the shift stream `purpose` of a variant in a study seeded
/// `seed`: `tuning` and `evaluation` are the sweep's.
pub fn stream_root(seed: u64, purpose: &str, variant: &str) -> u64 {
    derive_seed(seed, &format!("{purpose}/{variant}"), 0)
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
    let looks = looks_of(scenario, &group.variant);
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
    /// Tuning done; the race's cells of its next round still missing.
    Racing { missing: Vec<CellKey> },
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
        GroupStatus::after(scenario, grid, group, records, None)
    }

    /// As [`GroupStatus::new`], with the choice an earlier status of the
    /// same group made, if any: once chosen, only evaluation cells are
    /// added, so the choice stands and its race need not be replayed (a
    /// replay bootstraps every round again).
    pub fn after(
        scenario: &Scenario,
        grid: &Grid,
        group: &GroupKey,
        records: &[&EpisodeRecord],
        chosen: Option<&Choice>,
    ) -> GroupStatus {
        let finished: BTreeSet<String> = records.iter().map(|r| r.cell.id()).collect();
        let choice = match chosen {
            Some(choice) => choice.clone(),
            None => {
                let missing: Vec<CellKey> = tuning_cells(grid, group)
                    .into_iter()
                    .filter(|c| !finished.contains(&c.id()))
                    .collect();
                if !missing.is_empty() {
                    return GroupStatus::Tuning { missing };
                }
                match choose(scenario, group, records) {
                    Choosing::Chosen(choice) => choice,
                    Choosing::Racing(cells) => {
                        let missing = cells
                            .into_iter()
                            .filter(|c| !finished.contains(&c.id()))
                            .collect();
                        return GroupStatus::Racing { missing };
                    }
                }
            }
        };
        let looks = looks_of(scenario, &group.variant);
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

    /// The assessment that decided `answer`, once it is decided.
    pub fn decided(&self, answer: Answer) -> Option<&Assessment> {
        let GroupStatus::Evaluating { answers, .. } = self else {
            return None;
        };
        answers.iter().find_map(|(a, state)| match state {
            Sequential::Done(assessment) if *a == answer => Some(assessment),
            _ => None,
        })
    }

    /// What the tuning shifts chose, once they have.
    pub fn choice(&self) -> Option<&Choice> {
        match self {
            GroupStatus::Evaluating { choice, .. } => Some(choice),
            GroupStatus::Tuning { .. } | GroupStatus::Racing { .. } => None,
        }
    }

    /// The cells to run next (none when the group is done).
    pub fn next_cells(&self) -> &[CellKey] {
        match self {
            GroupStatus::Tuning { missing } | GroupStatus::Racing { missing } => missing,
            GroupStatus::Evaluating { pending, .. } => pending,
        }
    }
}

/// The status of every group of `grid` from a store's records: the listed
/// groups, and those the range grew by ([`grown_groups`]) given the
/// inputs the last run found `missing`.
pub fn statuses(
    scenario: &Scenario,
    grid: &Grid,
    records: &[&EpisodeRecord],
    missing: &[MissingForGrowth],
) -> BTreeMap<GroupKey, GroupStatus> {
    let mut by_group: BTreeMap<GroupKey, Vec<&EpisodeRecord>> = BTreeMap::new();
    for &record in records {
        by_group
            .entry(record.cell.group())
            .or_default()
            .push(record);
    }
    // Each group with the choice it inherits, if any (a headroom group's
    // is its base group's).
    let status_of = |groups: Vec<(GroupKey, Option<Choice>)>| -> Vec<(GroupKey, GroupStatus)> {
        groups
            .into_par_iter()
            .map(|(group, chosen)| {
                let records = by_group.get(&group).map_or(&[][..], Vec::as_slice);
                let status = GroupStatus::after(scenario, grid, &group, records, chosen.as_ref());
                (group, status)
            })
            .collect()
    };
    let fresh = |groups: Vec<GroupKey>| groups.into_iter().map(|g| (g, None)).collect();
    let mut statuses: BTreeMap<GroupKey, GroupStatus> =
        status_of(fresh(grid.groups())).into_iter().collect();
    loop {
        let grown = grown_groups(grid, &statuses, missing);
        if grown.is_empty() {
            break;
        }
        statuses.extend(status_of(fresh(grown)));
    }
    loop {
        let searched = headroom_groups(grid, &statuses);
        if searched.is_empty() {
            return statuses;
        }
        let searched = searched.into_iter().map(|(g, c)| (g, Some(c))).collect();
        statuses.extend(status_of(searched));
    }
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
    /// What `statuses` (one per group of `grid`, listed or grown) hold.
    pub fn of(grid: &Grid, statuses: &BTreeMap<GroupKey, GroupStatus>) -> Completeness {
        let mut completeness = Completeness {
            tuning_cells: 0,
            tuning_cells_expected: statuses.keys().map(|g| tuning_cells(grid, g).len()).sum(),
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
                GroupStatus::Racing { .. } => completeness.tuning_cells += tuning,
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
