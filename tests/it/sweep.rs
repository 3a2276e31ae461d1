//! The sweep end to end on a small study: grid, shards, crash and resume,
//! merge, and report regeneration.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Output;

use bunkerlab::ppo::convergence::ConvergenceVerdict;
use bunkerlab::scenario::Scenario;
use bunkerlab::sweep::plan::tuning_cells;
use bunkerlab::sweep::{store_path, CellKey, Grid, GroupKey, Shard, Stage, Store};

use crate::common::bunkerlab_in as bunkerlab;
use crate::common::{dump, ok, partial_report_is_refused, small_scenario, study_dir};

#[test]
fn grid_expansion_counts_every_group_and_tuning_cell() {
    let paper = Scenario::embedded();
    let grid = Grid::from_scenario(&paper, None, None, None).unwrap();
    assert_eq!(grid.groups().len(), 6 * 7);
    // 6 layouts × 1 variant × (3 learned agents' 15 seeds, ppo-cl+cm's at
    // each of 9 θ; 3 rules once; greedy-dual+cm once per θ).
    assert_eq!(grid.tuning_cells(), 6 * (2 * 15 + 9 * 15 + 3 + 9));
    let all_variants = Grid::from_scenario(
        &paper,
        Some("7b1p,12b1p"),
        Some("all"),
        Some("greedy-high,ppo-cl+cm"),
    )
    .unwrap();
    assert_eq!(all_variants.tuning_cells(), 2 * 3 * (1 + 9 * 15));
    let ids: BTreeSet<String> = grid
        .groups()
        .iter()
        .flat_map(|g| tuning_cells(&grid, g))
        .map(|c| c.id())
        .collect();
    assert_eq!(ids.len(), grid.tuning_cells(), "cell ids are unique");
    assert!(Grid::from_scenario(&paper, None, None, Some("smart")).is_err());
}

#[test]
fn shards_partition_the_groups() {
    let grid = Grid::from_scenario(&Scenario::embedded(), None, None, None).unwrap();
    let all: BTreeSet<GroupKey> = grid.groups().into_iter().collect();
    for count in [1, 3, 7] {
        let mut seen = BTreeSet::new();
        for index in 0..count {
            let shard: Shard = format!("{index}/{count}").parse().unwrap();
            for group in shard.select(grid.groups()) {
                assert!(seen.insert(group.clone()), "{group:?} in two shards");
            }
        }
        assert_eq!(seen, all, "no gap with {count} shards");
    }
    assert!("3/3".parse::<Shard>().is_err() && "x".parse::<Shard>().is_err());
}

/// The study with its inputs made once (`--train-missing`) and a full run
/// in `full/`, which the checks below share: they run in turn in one test,
/// so that the folder is removed with it.
#[test]
fn a_prepared_study_resumes_merges_rebuilds_and_flags_stale_policies() {
    let study = study_dir(7);
    let dir = study.path();
    let log = ok(bunkerlab(
        dir,
        &["sweep", "small.toml", "--out", "full", "--train-missing"],
    ));
    // greedy-high once per layout, ppo-cl per seed, ppo-cl+cm per θ and seed.
    assert!(log.contains("tuning: 14 cells"), "{log}");
    tuning_shifts_are_common_and_disjoint_from_evaluation(dir);
    press_time_adds_up_to_the_shift_in_every_stored_episode(dir);
    the_report_shows_what_the_override_does_on_every_layout(dir);
    the_store_and_report_say_how_training_ended(dir);
    a_crashed_sweep_resumes_to_the_same_store(dir);
    shards_merge_into_the_full_store_and_mismatched_scenarios_are_refused(dir);
    the_report_is_rebuilt_byte_for_byte_from_the_store(dir);
    damaged_or_busy_stores_are_refused(dir);
    policies_from_other_training_settings_are_flagged(dir);
}

/// Every stored shift: the presses' busy and free hours add up to the
/// shift's hours, busy within it, and a press's jobs may run longer than
/// its busy time within the shift (the last one past its end) but it is
/// never busy without a job.
fn press_time_adds_up_to_the_shift_in_every_stored_episode(dir: &Path) {
    use bunkerlab::metrics::Metric;
    let results = Store::open(&store_path(&dir.join("full")))
        .unwrap()
        .contents()
        .unwrap();
    let dt = results.scenario.file.episode.dt;
    assert!(!results.episodes.is_empty());
    for record in &results.episodes {
        let value = |m: Metric| record.metrics[m.index()];
        let shift = value(Metric::Steps) * dt / 3600.0;
        let (busy, free) = (value(Metric::BusyHours), value(Metric::FreeHours));
        let presses = results
            .scenario
            .layout(&record.cell.layout)
            .unwrap()
            .presses as f64;
        assert!(
            (busy + free - shift).abs() < 1e-9 && busy >= 0.0 && free >= -1e-9,
            "{}: busy {busy} + free {free} h vs a shift of {shift} h",
            record.cell.id()
        );
        assert!(busy * presses <= value(Metric::PressHours) + 1e-9);
        assert!((value(Metric::Utilisation) - 100.0 * busy / shift).abs() < 1e-9);
    }
}

/// Per layout, the deployed PPO-CL+CM policy and every trained seed with
/// and without the override, paired, with intervals around the differences.
fn the_report_shows_what_the_override_does_on_every_layout(dir: &Path) {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("full/summary.json")).unwrap())
            .unwrap();
    let effects = summary["override_effects"].as_array().unwrap();
    let mut seen = BTreeSet::new();
    for effect in effects {
        assert_eq!(effect["agent"], "ppo-cl+cm");
        assert!(effect["paired_shifts"].as_u64().unwrap() >= 20, "{effect}");
        seen.insert((
            effect["layout"].as_str().unwrap().to_string(),
            effect["policies"].as_str().unwrap().to_string(),
        ));
        let collisions = &effect["figures"]["collisions"];
        let (lo, d, hi) = (
            collisions["ci_lo"].as_f64().unwrap(),
            collisions["difference"].as_f64().unwrap(),
            collisions["ci_hi"].as_f64().unwrap(),
        );
        assert!(lo <= d && d <= hi, "{collisions}");
        let with_minus_without =
            collisions["with"].as_f64().unwrap() - collisions["without"].as_f64().unwrap();
        assert!((with_minus_without - d).abs() < 1e-9, "{collisions}");
    }
    for layout in ["2b1p", "3b1p"] {
        for policies in ["deployed", "every_seed"] {
            assert!(
                seen.contains(&(layout.to_string(), policies.to_string())),
                "{layout} {policies}: {seen:?}"
            );
        }
    }
    let report = std::fs::read_to_string(dir.join("full/report.md")).unwrap();
    assert!(report.contains("### What the override does"), "{report}");
    assert!(dir.join("full/override.svg").exists());
}

/// The sweep records each learned agent's convergence on each layout from
/// its seeds' checkpoint curves, and the report tabulates it.
fn the_store_and_report_say_how_training_ended(dir: &Path) {
    let results = Store::open(&store_path(&dir.join("full")))
        .unwrap()
        .contents()
        .unwrap();
    let rows: Vec<(&str, &str, usize, u64)> = results
        .training
        .iter()
        .map(|t| (t.layout.as_str(), t.agent.name(), t.seeds, t.env_steps))
        .collect();
    assert_eq!(
        rows,
        [("2b1p", "ppo-cl", 2, 4096), ("3b1p", "ppo-cl", 2, 4096)]
    );
    for t in &results.training {
        let figures = t
            .figures
            .expect("a schedule of 4096 steps still checkpoints every 512");
        assert!(figures.gain_lo <= figures.gain && figures.gain <= figures.gain_hi);
        assert_eq!(t.verdict, figures.verdict());
        assert_ne!(t.verdict, ConvergenceVerdict::NoCurve);
    }
    let report = std::fs::read_to_string(dir.join("full/report.md")).unwrap();
    assert!(report.contains("### Training of the policies"), "{report}");
    for t in &results.training {
        let row = format!("| {} | ppo-cl | 2 | 4096 |", t.layout);
        let line = report
            .lines()
            .find(|l| l.starts_with(&row))
            .unwrap_or_else(|| panic!("no `{row}` in\n{report}"));
        assert!(
            line.ends_with(&format!("| {} |", t.verdict.text())),
            "{line}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("full/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["training"].as_array().unwrap().len(), 2);
    assert_eq!(summary["scenario"]["volume_unit"], "volume units");
}

/// θ\* and the deployed seeds are chosen on tuning shifts that every
/// tuning cell of a group shares (the same shift seeds, shift by shift),
/// as do the race's cells of a round; no evaluation shift repeats one of
/// them, every agent meets the same evaluation shift at the same index
/// (common random numbers), and the runs without the override hold the
/// deployed shifts exactly.
fn tuning_shifts_are_common_and_disjoint_from_evaluation(dir: &Path) {
    let results = Store::open(&store_path(&dir.join("full")))
        .unwrap()
        .contents()
        .unwrap();
    let mut tuning = std::collections::BTreeMap::new();
    let mut evaluation = std::collections::BTreeMap::new();
    let mut shifts_of = std::collections::BTreeMap::<String, Vec<(u64, u64)>>::new();
    for record in &results.episodes {
        let stream = if matches!(record.cell.stage, Stage::Tuning | Stage::Race(_)) {
            &mut tuning
        } else {
            &mut evaluation
        };
        let seed = *stream
            .entry((record.cell.variant.clone(), record.episode))
            .or_insert(record.shift_seed);
        assert_eq!(
            seed, record.shift_seed,
            "shift {} differs between cells",
            record.episode
        );
        shifts_of
            .entry(record.cell.id())
            .or_default()
            .push((record.episode, record.shift_seed));
    }
    let tuning_cells: Vec<&CellKey> = results
        .episodes
        .iter()
        .map(|r| &r.cell)
        .filter(|c| c.stage == Stage::Tuning)
        .collect();
    for cell in &tuning_cells {
        assert_eq!(
            shifts_of[&cell.id()],
            shifts_of[&tuning_cells[0].id()],
            "{} runs other tuning shifts than {}",
            cell.id(),
            tuning_cells[0].id()
        );
    }
    assert_eq!(shifts_of[&tuning_cells[0].id()].len(), 2, "rollouts = 2");
    let shared: Vec<_> = evaluation
        .values()
        .filter(|s| tuning.values().any(|t| t == *s))
        .collect();
    assert!(evaluation.len() >= 20, "at least one look");
    assert!(shared.is_empty(), "shared shift seeds {shared:?}");
    let mut without = 0;
    for record in &results.episodes {
        if let Stage::WithoutOverride(k) = record.cell.stage {
            without += 1;
            let deployed = CellKey {
                stage: Stage::Deployed(k),
                theta: results
                    .episodes
                    .iter()
                    .find(|r| {
                        r.cell.stage == Stage::Deployed(k) && r.cell.group() == record.cell.group()
                    })
                    .expect("a run without the override has its deployed twin")
                    .cell
                    .theta,
                ..record.cell.clone()
            };
            assert_eq!(shifts_of[&deployed.id()], shifts_of[&record.cell.id()]);
        }
    }
    assert!(without >= 20, "ppo-cl+cm ran without its override");
    let stages: BTreeSet<&str> = results
        .episodes
        .iter()
        .map(|r| r.cell.stage.name())
        .collect();
    for stage in ["deployed", "population", "tuning", "without_override"] {
        assert!(stages.contains(stage), "{stages:?}");
    }
}

fn a_crashed_sweep_resumes_to_the_same_store(dir: &Path) {
    let crashed = bunkerlab(
        dir,
        &[
            "sweep",
            "small.toml",
            "--out",
            "crashed",
            "--fail-after",
            "20",
        ],
    );
    assert!(!crashed.status.success(), "the fault injection aborts");
    let partial = Store::open(&store_path(&dir.join("crashed")))
        .unwrap()
        .finished_cells()
        .unwrap();
    let total = Store::open(&store_path(&dir.join("full")))
        .unwrap()
        .finished_cells()
        .unwrap()
        .len();
    // 16 tuning cells, then the crash in the middle of the evaluation.
    assert!(
        partial.len() >= 20 && partial.len() < total,
        "{} of {total} cells survived the crash",
        partial.len()
    );
    // Rerunning the same command resumes, and says so.
    let log = ok(bunkerlab(dir, &["sweep", "small.toml", "--out", "crashed"]));
    assert!(log.contains("exists: resuming it"), "{log}");
    assert!(
        log.contains(&format!("kept {} finished", partial.len())),
        "{log}"
    );
    assert_eq!(dump(&dir.join("crashed")), dump(&dir.join("full")));
    // Once more on the finished store: nothing to run, the same store.
    let log = ok(bunkerlab(dir, &["sweep", "small.toml", "--out", "crashed"]));
    assert!(
        log.contains(&format!("ran 0 cells, kept {total} finished")),
        "{log}"
    );
    assert_eq!(dump(&dir.join("crashed")), dump(&dir.join("full")));
    // --fresh starts over: every cell runs again, to the same results.
    let log = ok(bunkerlab(
        dir,
        &["sweep", "small.toml", "--out", "crashed", "--fresh"],
    ));
    assert!(log.contains(&format!("ran {total} cells, kept 0")), "{log}");
    assert_eq!(dump(&dir.join("crashed")), dump(&dir.join("full")));
}

fn shards_merge_into_the_full_store_and_mismatched_scenarios_are_refused(dir: &Path) {
    for k in 0..2 {
        ok(bunkerlab(
            dir,
            &[
                "sweep",
                "small.toml",
                "--out",
                &format!("shard{k}"),
                "--shard",
                &format!("{k}/2"),
            ],
        ));
    }
    // A single shard is refused, and reported only when asked, flagged as incomplete.
    partial_report_is_refused(dir, "shard0");
    let shard_report = ok(bunkerlab(dir, &["report", "shard0", "--incomplete"]));
    assert!(
        shard_report.contains("Store incomplete: ") && shard_report.contains("too close to call"),
        "{shard_report}"
    );
    let markdown = std::fs::read_to_string(dir.join("shard0/report.md")).unwrap();
    assert!(markdown.contains("## Warning: incomplete: "), "{markdown}");
    let partial = ok(bunkerlab(dir, &["merge", "half", "shard0"]));
    assert!(
        partial.contains("warning: half/results.sqlite: incomplete"),
        "{partial}"
    );
    let merged = ok(bunkerlab(dir, &["merge", "merged", "shard0", "shard1"]));
    assert!(!merged.contains("warning"), "{merged}");
    assert_eq!(dump(&dir.join("merged")), dump(&dir.join("full")));
    let training = |name: &str| {
        let store = Store::open(&store_path(&dir.join(name))).unwrap();
        store.contents().unwrap().training
    };
    assert_eq!(
        training("merged"),
        training("full"),
        "the merge keeps the record"
    );
    // Merging into an existing store adds the missing shard.
    ok(bunkerlab(dir, &["merge", "half", "shard1"]));
    assert_eq!(dump(&dir.join("half")), dump(&dir.join("full")));
    let merged_report = ok(bunkerlab(dir, &["report", "merged"]));
    assert!(
        merged_report.contains("Store complete: "),
        "{merged_report}"
    );

    std::fs::write(dir.join("other.toml"), small_scenario(8)).unwrap();
    ok(bunkerlab(
        dir,
        &[
            "sweep",
            "other.toml",
            "--out",
            "other",
            "--agents",
            "greedy-high",
        ],
    ));
    let refused = bunkerlab(dir, &["merge", "mixed", "shard0", "other"]);
    assert!(!refused.status.success());
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("different scenario"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    let resume_other = bunkerlab(dir, &["sweep", "other.toml", "--out", "full"]);
    assert!(!resume_other.status.success());
    let err = String::from_utf8_lossy(&resume_other.stderr);
    assert!(
        err.contains("different scenario") && err.contains("--fresh"),
        "{err}"
    );
}

fn the_report_is_rebuilt_byte_for_byte_from_the_store(dir: &Path) {
    let full = dir.join("full");
    let read_all = || {
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&full)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| !p.to_string_lossy().contains("results.sqlite"))
            .map(|p| {
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect();
        files.sort();
        files
    };
    let first = read_all();
    let names: Vec<&str> = first.iter().map(|(n, _)| n.as_str()).collect();
    for expected in [
        "report.md",
        "report.pdf",
        "cells.csv",
        "summary.csv",
        "summary.json",
        "utilisation.svg",
        "volume.svg",
        "sizing.svg",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    ok(bunkerlab(dir, &["report", "full"]));
    assert_eq!(read_all(), first);
    let cells = String::from_utf8(
        first
            .iter()
            .find(|(n, _)| n == "cells.csv")
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    assert!(cells.starts_with("variant,stage,"), "{cells}");
    assert_eq!(
        cells.lines().filter(|l| l.contains(",tuning,")).count(),
        14,
        "one row per tuning cell"
    );
    assert!(cells.lines().any(|l| l.contains(",deployed,")));
    assert!(cells.lines().any(|l| l.contains(",population,")));
}

/// A copy of `from`'s store in `to`, changed by `sql`.
fn altered_copy(dir: &Path, from: &str, to: &str, sql: &str) {
    std::fs::create_dir_all(dir.join(to)).unwrap();
    std::fs::copy(store_path(&dir.join(from)), store_path(&dir.join(to))).unwrap();
    let connection = rusqlite::Connection::open(store_path(&dir.join(to))).unwrap();
    connection.execute_batch(sql).unwrap();
}

fn refused(out: Output, expected: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted: {err}");
    assert!(err.contains(expected), "expected `{expected}` in: {err}");
}

fn damaged_or_busy_stores_are_refused(dir: &Path) {
    // Shifts deleted from a committed cell: every reader refuses the store.
    altered_copy(
        dir,
        "full",
        "truncated",
        "DELETE FROM episodes WHERE rowid IN (SELECT rowid FROM episodes ORDER BY rowid LIMIT 1)",
    );
    refused(
        bunkerlab(dir, &["report", "truncated", "--incomplete"]),
        "holds 1 of its 2 shifts",
    );
    refused(
        bunkerlab(dir, &["sweep", "small.toml", "--out", "truncated"]),
        "the store is damaged or was altered",
    );
    refused(
        bunkerlab(dir, &["merge", "m1", "truncated"]),
        "holds 1 of its 2 shifts",
    );
    assert!(!dir.join("m1").exists(), "a refused merge leaves nothing");
    // A shift moved to another seed, a cell of a layout the grid lacks, no cells at all.
    altered_copy(
        dir,
        "full",
        "reseeded-shift",
        "UPDATE episodes SET shift_seed = shift_seed + 1 WHERE rowid = 3",
    );
    refused(
        bunkerlab(dir, &["report", "reseeded-shift"]),
        "is not shift",
    );
    // Each press's busy time must be there for every press of the layout.
    altered_copy(
        dir,
        "full",
        "pressless",
        "UPDATE episodes SET busy_seconds_per_press = '[]' WHERE rowid = 2",
    );
    refused(
        bunkerlab(dir, &["report", "pressless"]),
        "busy seconds of 0 presses for a layout of 1",
    );
    altered_copy(
        dir,
        "full",
        "foreign-cell",
        "UPDATE cells SET layout = '9b1p' WHERE rowid = 1",
    );
    refused(
        bunkerlab(dir, &["report", "foreign-cell"]),
        "holds the fields of",
    );
    altered_copy(
        dir,
        "full",
        "emptied",
        "DELETE FROM traces; DELETE FROM episodes; DELETE FROM cells",
    );
    refused(
        bunkerlab(dir, &["report", "emptied"]),
        "incomplete: 0 of 14 tuning cells",
    );

    // An edited shard is refused by its digest; a sound store that disagrees
    // with the target on a cell is refused by the merge, which leaves the
    // target untouched.
    altered_copy(
        dir,
        "shard0",
        "shard0-edited",
        "UPDATE episodes SET collisions = collisions + 1 WHERE rowid = 2",
    );
    let before = dump(&dir.join("merged"));
    refused(
        bunkerlab(dir, &["merge", "merged", "shard0-edited"]),
        "its rows do not match their digest",
    );
    let shard = Store::open(&store_path(&dir.join("shard0"))).unwrap();
    let contents = shard.contents().unwrap();
    let cell = contents.episodes[0].cell.clone();
    let mut episodes: Vec<_> = contents
        .episodes
        .iter()
        .filter(|e| e.cell == cell)
        .cloned()
        .collect();
    episodes[0].metrics[0] += 1.0;
    std::fs::create_dir_all(dir.join("disagreeing")).unwrap();
    let mut other = Store::create_like(&store_path(&dir.join("disagreeing")), &shard).unwrap();
    other.commit_cell(&cell, &episodes, None).unwrap();
    drop((other, shard));
    refused(
        bunkerlab(dir, &["merge", "merged", "disagreeing"]),
        "with other results than a store merged before it",
    );
    assert_eq!(dump(&dir.join("merged")), before);
    assert!(!store_path(&dir.join("merged"))
        .with_extension("sqlite.partial")
        .exists());

    // A store in use by another run.
    let writer = Store::open_to_write(&store_path(&dir.join("merged"))).unwrap();
    refused(
        bunkerlab(dir, &["sweep", "small.toml", "--out", "merged"]),
        "in use by another run",
    );
    refused(
        bunkerlab(dir, &["sweep", "small.toml", "--out", "merged", "--fresh"]),
        "in use by another run",
    );
    refused(
        bunkerlab(dir, &["report", "merged"]),
        "in use by another run",
    );
    drop(writer);
    ok(bunkerlab(dir, &["report", "merged"]));
}

fn policies_from_other_training_settings_are_flagged(dir: &Path) {
    // The prepared study trained its own policies: a sweep of it warns of nothing.
    let own = ok(bunkerlab(
        dir,
        &[
            "sweep",
            "small.toml",
            "--out",
            "own",
            "--layouts",
            "2b1p",
            "--agents",
            "ppo-cl",
        ],
    ));
    assert!(!own.contains("warning"), "{own}");
    // Another root seed is another training: the same policies are flagged with the retrain command.
    std::fs::write(dir.join("reseeded.toml"), small_scenario(9)).unwrap();
    let reseeded = ok(bunkerlab(
        dir,
        &[
            "sweep",
            "reseeded.toml",
            "--out",
            "reseeded",
            "--layouts",
            "2b1p",
            "--agents",
            "ppo-cl",
        ],
    ));
    assert!(
        reseeded.contains("warning: models/2b1p/ppo-cl seeds [0, 1] were trained with other settings than reseeded.toml")
            && reseeded.contains("bunkerlab train --scenario reseeded.toml --layout 2b1p --agent ppo-cl --seeds 0..2"),
        "{reseeded}"
    );
}

#[test]
fn missing_inputs_name_the_command_that_makes_them() {
    let study = study_dir(7);
    let out = bunkerlab(
        study.path(),
        &["sweep", "small.toml", "--out", "x", "--models", "nowhere"],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bunkerlab train") && err.contains("--agent ppo-cl"),
        "{err}"
    );
    assert!(
        err.contains("bunkerlab collision generate") && err.contains("--train-missing"),
        "{err}"
    );
}

/// The planner is a sweep agent like the others, with and without the
/// override; its cells do not depend on the number of worker threads, and
/// its settings are on record in the store.
#[test]
fn the_planner_sweeps_with_and_without_the_override_on_any_number_of_threads() {
    let study = study_dir(5);
    let dir = study.path();
    let planner = small_scenario(5)
        .replacen(
            "agents = [\"greedy-high\", \"ppo-cl\", \"ppo-cl+cm\"]",
            "agents = [\"greedy-dual\", \"mc-planner\", \"mc-planner+cm\"]",
            1,
        )
        .replacen("rollouts = 16 ", "rollouts = 4 ", 1)
        .replacen("horizon = 30 ", "horizon = 20 ", 1);
    assert!(planner.contains("rollouts = 4 ") && planner.contains("\"mc-planner+cm\"]"));
    std::fs::write(dir.join("planner.toml"), planner).unwrap();
    for (out, jobs) in [("one", "1"), ("two", "2")] {
        ok(bunkerlab(
            dir,
            &[
                "sweep",
                "planner.toml",
                "--out",
                out,
                "--jobs",
                jobs,
                "--train-missing",
            ],
        ));
    }
    assert_eq!(dump(&dir.join("one")), dump(&dir.join("two")));

    let results = Store::open(&store_path(&dir.join("one")))
        .unwrap()
        .contents()
        .unwrap();
    let thetas = |agent: &str| -> BTreeSet<Option<u64>> {
        results
            .episodes
            .iter()
            .filter(|r| r.cell.agent.name() == agent && r.cell.stage == Stage::Tuning)
            .map(|r| r.cell.theta.map(f64::to_bits))
            .collect()
    };
    assert_eq!(thetas("mc-planner"), [None].into());
    assert_eq!(
        thetas("mc-planner+cm"),
        [Some(0.1f64.to_bits()), Some(0.5f64.to_bits())].into()
    );
    assert_eq!(results.scenario.file.planner.rollouts, 4);
    assert_eq!(results.scenario.file.planner.horizon, 20);
    let report = std::fs::read_to_string(dir.join("one/report.md")).unwrap();
    assert!(report.contains("| 3b1p | mc-planner+cm |"), "{report}");
    assert!(
        report.contains("Planner: 4 rollouts × 20 steps per candidate, then greedy-dual;"),
        "{report}"
    );
}
