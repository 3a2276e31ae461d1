//! What every reader of a result store checks before trusting it: each
//! stored cell is one the grid's plan can ask for, and holds exactly the
//! shifts that plan gives it, from the right random stream. A store that
//! was edited, truncated or written by something else fails here, with the
//! first problems named, instead of being reported as results.

use std::collections::BTreeMap;

use super::grid::Grid;
use super::plan::{cell_shifts, race_rounds, shift_seed};
use super::record::{CellKey, EpisodeRecord, Stage, TraceRecord};
use crate::decision::Looks;
use crate::scenario::Scenario;

/// How many problems a refusal names before it says "and N more".
const SHOWN: usize = 8;

/// The problems of a store's rows (`episodes` by cell id, in rollout
/// order); empty when every row is sound.
pub fn problems(
    scenario: &Scenario,
    grid: &Grid,
    cells: &BTreeMap<String, CellKey>,
    episodes: &BTreeMap<String, Vec<&EpisodeRecord>>,
    traces: &[TraceRecord],
) -> Vec<String> {
    let mut problems = Vec::new();
    let looks = Looks::new(&scenario.file.sizing);
    let rounds = race_rounds(scenario);
    for (id, cell) in cells {
        if *id != cell.id() {
            problems.push(format!("cell {id} holds the fields of {}", cell.id()));
        }
        if let Some(why) = outside_grid(grid, &looks, &rounds, cell) {
            problems.push(format!("cell {id} is not in the store's grid: {why}"));
        }
    }
    for (id, cell) in cells {
        let stored = episodes.get(id).map_or(&[][..], Vec::as_slice);
        let expected = cell_shifts(scenario, grid.seeds, cell);
        // A layout the scenario cannot resolve is outside the grid, named above.
        let presses = scenario.layout(&cell.layout).ok().map(|l| l.presses);
        if stored.len() != expected.len() {
            problems.push(format!(
                "cell {id} holds {} of its {} shifts",
                stored.len(),
                expected.len()
            ));
            continue;
        }
        for (rollout, (record, &index)) in stored.iter().zip(&expected).enumerate() {
            if let Some(why) = unsound_shift(scenario, record, rollout, index, presses) {
                problems.push(format!("cell {id}, shift {}: {why}", record.rollout));
            }
        }
    }
    for trace in traces {
        let steps = scenario.file.episode.steps;
        if trace.containers.len() != trace.cell.containers
            || trace.volumes.len() > steps
            || trace
                .volumes
                .iter()
                .any(|v| v.len() != trace.cell.containers || v.iter().any(|x| !x.is_finite()))
        {
            problems.push(format!(
                "the trace of {} does not match its layout of {} containers and {steps} steps",
                trace.cell.id(),
                trace.cell.containers
            ));
        }
    }
    problems
}

/// The problems as one message: the first few, and how many more.
pub fn describe(problems: &[String]) -> String {
    let mut text = problems
        .iter()
        .take(SHOWN)
        .map(|p| format!("\n  {p}"))
        .collect::<String>();
    if problems.len() > SHOWN {
        text.push_str(&format!("\n  … and {} more", problems.len() - SHOWN));
    }
    text
}

fn outside_grid(grid: &Grid, looks: &Looks, rounds: &Looks, cell: &CellKey) -> Option<String> {
    if !grid.holds_layout(&cell.layout, cell.containers) {
        return Some(format!(
            "layout {} of {} containers",
            cell.layout, cell.containers
        ));
    }
    if !grid.holds_variant(&cell.variant) {
        return Some(format!("variant {}", cell.variant));
    }
    if !grid.agents.contains(&cell.agent) {
        return Some(format!("agent {}", cell.agent));
    }
    if cell.seed >= grid.seeds {
        return Some(format!("seed {} (the grid has {})", cell.seed, grid.seeds));
    }
    let without_override = matches!(cell.stage, Stage::WithoutOverride(_));
    match cell.theta {
        Some(theta)
            if !cell.agent.uses_override() || without_override || !grid.thetas.contains(&theta) =>
        {
            return Some(format!("θ = {theta}"));
        }
        None if cell.agent.uses_override() && !without_override => {
            return Some("an override agent without θ".into())
        }
        _ => {}
    }
    let rule = cell.agent.learned().is_none();
    match cell.stage {
        Stage::Tuning | Stage::Race(_) if rule && cell.seed != 0 => Some(format!(
            "a rule's tuning seed {} (a rule has seed 0)",
            cell.seed
        )),
        Stage::Race(r) if r == 0 || r >= rounds.sizes.len() => Some(format!(
            "race round {r} (the race has rounds 1 to {})",
            rounds.sizes.len() - 1
        )),
        Stage::WithoutOverride(_) if !cell.agent.uses_override() => {
            Some("a run without the override of an agent without one".into())
        }
        Stage::Tuning | Stage::Race(_) => None,
        Stage::Deployed(k) | Stage::Population(k) | Stage::WithoutOverride(k)
            if k >= looks.sizes.len() =>
        {
            Some(format!(
                "evaluation batch {k} (the sizing has {} looks)",
                looks.sizes.len()
            ))
        }
        Stage::Population(_) if rule => Some("a population evaluation of a rule".into()),
        Stage::Deployed(_) | Stage::WithoutOverride(_) if rule && cell.seed != 0 => Some(format!(
            "a rule's deployed seed {} (a rule has seed 0)",
            cell.seed
        )),
        _ => None,
    }
}

fn unsound_shift(
    scenario: &Scenario,
    record: &EpisodeRecord,
    rollout: usize,
    index: u64,
    presses: Option<usize>,
) -> Option<String> {
    let containers = record.cell.containers;
    if record.rollout != rollout {
        return Some(format!("a gap before shift {}", record.rollout));
    }
    if record.episode != index {
        return Some(format!(
            "shift {} where the plan has {index}",
            record.episode
        ));
    }
    if record.shift_seed != shift_seed(scenario, &record.cell, index) {
        return Some(format!(
            "seed {} is not shift {index}'s seed",
            record.shift_seed
        ));
    }
    if record.valid_per_container.len() != containers
        || record.invalid_per_container.len() != containers
    {
        return Some(format!(
            "per-container counts of {} and {} entries for {containers} containers",
            record.valid_per_container.len(),
            record.invalid_per_container.len()
        ));
    }
    let stored = record.busy_seconds_per_press.len();
    if let Some(presses) = presses.filter(|&presses| presses != stored) {
        return Some(format!(
            "busy seconds of {stored} presses for a layout of {presses}"
        ));
    }
    None
}
