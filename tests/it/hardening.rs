//! Bad input and damaged files (docs/limits.md): the command line refuses
//! each with its own message and a non-zero exit, before any work and
//! without writing anything; random mutations of scenario and roster files
//! and random corruptions of model files and result stores never panic.

use std::sync::{Arc, OnceLock};

use proptest::prelude::*;

use crate::common::{bunkerlab_in as bunkerlab, fixed_cases, refused, repo, scenario_dir};

use bunkerlab::agent::Baseline;
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::collision::CollisionModel;
use bunkerlab::evaluate::Evaluation;
use bunkerlab::ppo::artifacts::{load_policy, SeedFiles, SeedProblem};
use bunkerlab::scenario::Scenario;
use bunkerlab::sweep::{run_sweep, store_path, Grid, Store, SweepOptions};

#[test]
fn counts_beyond_their_limits_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    let cases: [(&[&str], &str); 12] = [
        (
            &[
                "simulate",
                "--layout",
                "7b1p",
                "--policy",
                "greedy-high",
                "--episodes",
                "18446744073709551615",
            ],
            "--episodes 18446744073709551615: must be from 1 to 100000",
        ),
        (
            &[
                "simulate",
                "--layout",
                "7b1p",
                "--policy",
                "greedy-high",
                "--episodes",
                "2000000000",
            ],
            "must be from 1 to 100000",
        ),
        (
            &[
                "collision",
                "generate",
                "--layout",
                "7b1p",
                "--repetitions",
                "18446744073709551615",
                "--out",
                "x.bin",
            ],
            "--repetitions 18446744073709551615: must be from 10 to 10000000",
        ),
        (
            &["sweep", "--jobs", "100000"],
            "100000 threads: use 1 to 256",
        ),
        (&["sweep", "--jobs", "0"], "0 threads: use 1 to 256"),
        (
            &[
                "train", "--layout", "7b1p", "--agent", "ppo-cl", "--budget", "1", "--out", "m",
            ],
            "--budget 1: must be from 6144",
        ),
        (
            &["sweep", "--agents", "ppo-cl", "--train-budget", "1"],
            "--train-budget 1: must be from 6144",
        ),
        (
            &[
                "train",
                "--layout",
                "7b1p",
                "--agent",
                "ppo-cl",
                "--seeds",
                "0..18446744073709551615",
            ],
            "at most 1000 seeds",
        ),
        (
            &[
                "train", "--layout", "7b1p", "--agent", "ppo-cl", "--seeds", "1,1",
            ],
            "seed 1 is named twice",
        ),
        (&["bench", "--steps", "0"], "--steps 0: must be from 1"),
        (&["bench", "--repeat", "0"], "--repeat 0: must be from 1"),
        (
            &["report", "study", "--beside", "elsewhere"],
            "in --beside: elsewhere/results.sqlite: no result store there",
        ),
    ];
    for (args, expected) in cases {
        refused(bunkerlab(here, args), expected);
    }
    assert_eq!(
        std::fs::read_dir(here).unwrap().count(),
        0,
        "nothing written"
    );

    for (key, value, expected) in [
        (
            "rollouts = 10 ",
            "rollouts = 1000000000000 ",
            "`evaluation.rollouts` = 1000000000000: must be an integer from 1 to 10000",
        ),
        (
            "rollouts = 16 ",
            "rollouts = 1000000 ",
            "`planner.rollouts` = 1000000: must be an integer from 1 to 4096",
        ),
        (
            "horizon = 30 ",
            "horizon = 0 ",
            "`planner.horizon` = 0: must be an integer from 1 to 10000",
        ),
        (
            "policy_seeds = 15",
            "policy_seeds = 1000000000000",
            "`evaluation.policy_seeds` = 1000000000000: must be an integer from 1 to 1000",
        ),
        (
            "repetitions = 2_000_000",
            "repetitions = 18446744073709551615",
            "s.toml",
        ),
        (
            "theta_grid = [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9]",
            "theta_grid = []",
            "`collision.theta_grid` = []",
        ),
        (
            "theta_grid = [0.05, 0.1,",
            "theta_grid = [0.1, 0.1,",
            "must not repeat a θ",
        ),
        (
            "bootstrap_resamples = 2000",
            "bootstrap_resamples = 1000000000",
            "must be an integer from 100 to 100000",
        ),
        (
            "hidden = [64, 64]",
            "hidden = [1000000, 64]",
            "`ppo.hidden`",
        ),
        (
            "num_envs = 16",
            "num_envs = 1000000",
            "`ppo.num_envs` = 1000000",
        ),
    ] {
        let study = scenario_dir(&[(key, value)]);
        refused(bunkerlab(study.path(), &["validate", "s.toml"]), expected);
        refused(
            bunkerlab(study.path(), &["sweep", "s.toml", "--out", "r"]),
            expected,
        );
        assert!(!study.path().join("r").exists());
    }
}

#[test]
fn names_that_would_leave_their_folder_are_refused() {
    for (from, to) in [
        ("name = \"paper\"", "name = \"..\""),
        ("name = \"paper\"", "name = \".\""),
        ("name = \"paper\"", "name = \"\""),
        ("name = \"nominal\"", "name = \"../up\""),
        (
            "layouts = [\"7b1p\",",
            "layouts = [{ name = \"../../evil\", containers = [\"C1-20\"] }, \"7b1p\",",
        ),
        (
            "layouts = [\"7b1p\",",
            "layouts = [{ name = \"\", containers = [\"C1-20\"] }, \"7b1p\",",
        ),
        ("layouts = [\"7b1p\",", "layouts = [\"07b1p\","),
    ] {
        let study = scenario_dir(&[(from, to)]);
        let out = bunkerlab(study.path(), &["sweep", "s.toml", "--train-missing"]);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        refused(out, "s.toml");
        assert!(
            err.contains("it becomes part of file paths")
                || err.contains("so one layout has one name"),
            "{to}: {err}"
        );
        let entries: Vec<_> = std::fs::read_dir(study.path()).unwrap().collect();
        assert_eq!(
            entries.len(),
            2,
            "{to}: only the scenario and roster remain"
        );
    }
}

#[test]
fn foreign_or_broken_models_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    let model_12 = repo("models/cm-12b1p.json");
    let model_12 = model_12.to_str().unwrap();
    refused(
        bunkerlab(
            here,
            &[
                "simulate",
                "--layout",
                "7b1p",
                "--policy",
                "greedy-high",
                "--override",
                model_12,
                "--episodes",
                "1",
            ],
        ),
        "a collision model of layout 12b1p",
    );
    // Copied under another layout's name, the model still names its own.
    let paper = Scenario::embedded();
    std::fs::copy(model_12, here.join("cm-7b1p.json")).unwrap();
    let seven = paper.facility(&paper.layout("7b1p").unwrap());
    let error = CollisionModel::load_for(&here.join("cm-7b1p.json"), &seven).unwrap_err();
    assert!(format!("{error:#}").contains("not of 7b1p"), "{error:#}");
    // A model without trees.
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model_12).unwrap()).unwrap();
    json["booster"]["trees"] = serde_json::json!([]);
    std::fs::write(here.join("empty.json"), json.to_string()).unwrap();
    let error = CollisionModel::load(&here.join("empty.json")).unwrap_err();
    assert!(format!("{error:#}").contains("0 trees"), "{error:#}");
    // θ outside [0, 1] is refused by bench as by simulate.
    let model_7 = repo("models/cm-7b1p.json");
    refused(
        bunkerlab(
            here,
            &[
                "bench",
                "--override",
                model_7.to_str().unwrap(),
                "--layout",
                "7b1p",
                "--theta",
                "5",
            ],
        ),
        "θ = 5: the override threshold must lie in [0, 1]",
    );
    refused(
        bunkerlab(here, &["sweep", "--agents", ""]),
        "--agents ``: name at least one",
    );
    refused(
        bunkerlab(here, &["sweep", "--layouts", "7b1p,7b1p"]),
        "7b1p is named twice",
    );
    refused(
        bunkerlab(
            here,
            &[
                "train",
                "--layout",
                "7b1p",
                "--agent",
                "ppo-cl",
                "--out",
                "/proc/version/x",
            ],
        ),
        "--out /proc/version/x",
    );
}

/// A copy of seed 0 of the committed ppo-cl policies on 7b1p in a folder of its own.
fn seed_copy() -> (tempfile::TempDir, SeedFiles) {
    let dir = tempfile::tempdir().unwrap();
    let from = SeedFiles::new(&repo("models/7b1p/ppo-cl"), 0);
    let to = SeedFiles::new(dir.path(), 0);
    std::fs::copy(&from.weights, &to.weights).unwrap();
    std::fs::copy(&from.meta, &to.meta).unwrap();
    (dir, to)
}

#[test]
fn a_seed_whose_files_disagree_is_damaged_not_finished() {
    let (_dir, files) = seed_copy();
    assert!(files.check().is_ok(), "the committed seed is sound");
    let weights = std::fs::read(&files.weights).unwrap();
    std::fs::write(&files.weights, &weights[..weights.len() / 2]).unwrap();
    let Err(SeedProblem::Damaged(why)) = files.check() else {
        panic!("a truncated weights file passed");
    };
    assert!(why.contains("does not match the digest"), "{why}");

    let (_dir, files) = seed_copy();
    let meta = std::fs::read(&files.meta).unwrap();
    std::fs::write(&files.meta, &meta[..meta.len() / 2]).unwrap();
    assert!(matches!(files.check(), Err(SeedProblem::Damaged(_))));
    // `models` names the damaged seed instead of tabulating the others silently.
    let models = tempfile::tempdir().unwrap();
    let target = models.path().join("7b1p/ppo-cl");
    std::fs::create_dir_all(&target).unwrap();
    for seed in 0..2 {
        let from = SeedFiles::new(&repo("models/7b1p/ppo-cl"), seed);
        let to = SeedFiles::new(&target, seed);
        std::fs::copy(&from.weights, &to.weights).unwrap();
        std::fs::copy(&from.meta, &to.meta).unwrap();
    }
    std::fs::write(SeedFiles::new(&target, 1).meta, "{").unwrap();
    let out = bunkerlab(
        models.path(),
        &["models", "--models", models.path().to_str().unwrap()],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("ppo-cl seed 1 is left out, its files are damaged"),
        "{err}"
    );
}

/// `text` with 1 to 3 random mutations applied.
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the `leaf`-th value (mod the count) with extreme `value`.
    Replace { leaf: usize, value: usize },
    /// Drop the `leaf`-th key or array entry.
    Drop { leaf: usize },
    /// Empty the `array`-th array.
    Empty { array: usize },
    /// Repeat the entries of the `array`-th array `times` over.
    Lengthen { array: usize, times: usize },
    /// Duplicate the `line`-th line of the text (a duplicated key, or a
    /// repeated table).
    DuplicateLine { line: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<usize>())
            .prop_map(|(leaf, value)| Mutation::Replace { leaf, value }),
        any::<usize>().prop_map(|leaf| Mutation::Drop { leaf }),
        any::<usize>().prop_map(|array| Mutation::Empty { array }),
        (any::<usize>(), 2..40usize).prop_map(|(array, times)| Mutation::Lengthen { array, times }),
        any::<usize>().prop_map(|line| Mutation::DuplicateLine { line }),
    ]
}

fn extremes() -> Vec<toml::Value> {
    use toml::Value;
    vec![
        Value::Float(f64::NAN),
        Value::Float(f64::INFINITY),
        Value::Float(f64::NEG_INFINITY),
        Value::Float(1e300),
        Value::Float(-1e300),
        Value::Float(-0.0),
        Value::Integer(0),
        Value::Integer(-1),
        Value::Integer(i64::MAX),
        Value::Integer(1_000_000_000_000),
        Value::String(String::new()),
        Value::String(".".into()),
        Value::String("..".into()),
        Value::String("../../evil".into()),
        Value::String("/etc".into()),
        Value::String("a,b".into()),
        Value::String("x".repeat(5000)),
        Value::Boolean(true),
        Value::Array(Vec::new()),
        Value::Table(toml::map::Map::new()),
    ]
}

/// Paths to every value (leaves and containers) of a TOML document.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn paths(value: &toml::Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match value {
        toml::Value::Table(table) => {
            for (key, child) in table {
                at.push(Step::Key(key.clone()));
                out.push(at.clone());
                paths(child, at, out);
                at.pop();
            }
        }
        toml::Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                at.push(Step::Index(i));
                out.push(at.clone());
                paths(child, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn parent_mut<'a>(root: &'a mut toml::Value, path: &[Step]) -> &'a mut toml::Value {
    path.iter().fold(root, |value, step| match step {
        Step::Key(key) => value.get_mut(key.as_str()).unwrap(),
        Step::Index(i) => value.get_mut(*i).unwrap(),
    })
}

fn mutate(text: &str, mutations: &[Mutation]) -> Option<String> {
    let mut doc: toml::Value = toml::from_str(text).unwrap();
    let mut lines: Option<usize> = None;
    for m in mutations {
        let mut all = Vec::new();
        paths(&doc, &mut Vec::new(), &mut all);
        let arrays: Vec<&Vec<Step>> = all
            .iter()
            .filter(|p| parent_mut(&mut doc.clone(), p).is_array())
            .collect();
        match *m {
            Mutation::Replace { leaf, value } => {
                let path = &all[leaf % all.len()];
                let extremes = extremes();
                *parent_mut(&mut doc, path) = extremes[value % extremes.len()].clone();
            }
            Mutation::Drop { leaf } => {
                let path = &all[leaf % all.len()];
                let (last, parent) = path.split_last().unwrap();
                match (parent_mut(&mut doc, parent), last) {
                    (toml::Value::Table(t), Step::Key(k)) => {
                        t.remove(k);
                    }
                    (toml::Value::Array(a), Step::Index(i)) => {
                        a.remove(*i);
                    }
                    _ => unreachable!("paths follow the document"),
                }
            }
            Mutation::Empty { array } if !arrays.is_empty() => {
                let path = arrays[array % arrays.len()].clone();
                *parent_mut(&mut doc, &path) = toml::Value::Array(Vec::new());
            }
            Mutation::Lengthen { array, times } if !arrays.is_empty() => {
                let path = arrays[array % arrays.len()].clone();
                let target = parent_mut(&mut doc, &path);
                let items = target.as_array().unwrap().clone();
                *target = toml::Value::Array(std::iter::repeat_n(items, times).flatten().collect());
            }
            Mutation::DuplicateLine { line } => lines = Some(line),
            _ => {}
        }
    }
    let mut out = toml::to_string(&doc).ok()?;
    if let Some(line) = lines {
        let all: Vec<&str> = out.lines().collect();
        let chosen = all[line % all.len()].to_string();
        out = all
            .iter()
            .flat_map(|l| if *l == chosen { vec![*l, *l] } else { vec![*l] })
            .collect::<Vec<_>>()
            .join("\n");
    }
    Some(out)
}

/// A scenario that validates runs a shift; one that does not is refused
/// with the tool's own message naming the file.
fn validate_or_run(scenario_text: &str, roster_text: &str) -> Result<(), TestCaseError> {
    match Scenario::from_texts("s.toml", scenario_text, "r.toml", roster_text) {
        Ok(scenario) => {
            let grid = Grid::from_scenario(&scenario, None, None, None).unwrap();
            prop_assert!(grid.tuning_cells() >= 1);
            let layout = Arc::new(scenario.layouts[0].clone());
            let config = Arc::new(scenario.env_config(&scenario.variant(None).unwrap()));
            let evaluation = Evaluation {
                layout,
                config,
                root_seed: 1,
                safety_margin: scenario.file.evaluation.safety_margin,
            };
            let shift = evaluation.run(&Baseline::new(BaselineKind::GreedyHigh), 0..1u64);
            prop_assert_eq!(shift.len(), 1);
        }
        Err(error) => {
            let message = error.to_string();
            prop_assert!(
                message.contains("s.toml") || message.contains("r.toml"),
                "{}",
                message
            );
        }
    }
    Ok(())
}

fn paper_texts() -> (String, String) {
    (
        std::fs::read_to_string(repo("scenarios/paper.toml")).unwrap(),
        std::fs::read_to_string(repo("scenarios/roster.toml")).unwrap(),
    )
}

/// SQLite keeps a value's type per row: a flipped byte can turn a text column
/// into a blob, which the store must report as its own damage.
#[test]
fn a_store_value_of_the_wrong_type_is_refused_naming_the_store() {
    let (_study, original) = small_store();
    let dir = tempfile::tempdir().unwrap();
    let path = store_path(dir.path());
    for edit in [
        "UPDATE cells SET digest = x'00ff'",
        "UPDATE meta SET value = x'00ff' WHERE key = 'grid'",
    ] {
        std::fs::write(&path, original).unwrap();
        rusqlite::Connection::open(&path)
            .unwrap()
            .execute(edit, [])
            .unwrap();
        let error = Store::open(&path)
            .and_then(|store| store.contents())
            .unwrap_err();
        assert!(
            format!("{error:#}").contains("results.sqlite"),
            "{edit}: {error:#}"
        );
    }
}

proptest! {
    #![proptest_config(fixed_cases(384))]

    #[test]
    fn mutated_scenario_and_roster_files_validate_and_run_or_are_refused(
        roster_mutated in any::<bool>(),
        mutations in proptest::collection::vec(mutation(), 1..4)
    ) {
        let (mut scenario, mut roster) = paper_texts();
        let target = if roster_mutated { &mut roster } else { &mut scenario };
        if let Some(text) = mutate(target, &mutations) {
            *target = text;
            validate_or_run(&scenario, &roster)?;
        }
    }
}

/// Byte edits: `(position, byte)` overwrites, then an optional cut.
fn corrupt(bytes: &[u8], edits: &[(usize, u8)], cut: Option<usize>) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for &(at, byte) in edits {
        let at = at % out.len();
        out[at] = byte;
    }
    if let Some(cut) = cut {
        out.truncate(cut % (out.len() + 1));
    }
    out
}

fn edits() -> impl Strategy<Value = (Vec<(usize, u8)>, Option<usize>)> {
    (
        proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
        proptest::option::of(any::<usize>()),
    )
}

/// A small finished store (one rule-based agent on 2 containers), made once.
fn small_store() -> &'static (tempfile::TempDir, Vec<u8>) {
    static STORE: OnceLock<(tempfile::TempDir, Vec<u8>)> = OnceLock::new();
    STORE.get_or_init(|| {
        let study = scenario_dir(&[
            (
                "layouts = [\"7b1p\", \"8b1p\", \"9b1p\", \"10b1p\", \"11b1p\", \"12b1p\"]",
                "layouts = [\"2b1p\"]",
            ),
            ("policy_seeds = 15", "policy_seeds = 2"),
            ("rollouts = 10 ", "rollouts = 2 "),
            ("race_budget = 640", "race_budget = 8"),
            ("grow = true", "grow = false"),
            ("first_look = 75 ", "first_look = 10 "),
            ("max_episodes = 2000 ", "max_episodes = 20 "),
        ]);
        let scenario = Scenario::load(&study.path().join("s.toml")).unwrap();
        let grid = Grid::from_scenario(&scenario, None, None, Some("greedy-high")).unwrap();
        let options = SweepOptions {
            out_dir: study.path().join("out"),
            models_dir: study.path().join("models"),
            fresh: false,
            fail_after: None,
            progress: false,
        };
        run_sweep(&scenario, &grid, grid.groups(), &options, None).unwrap();
        let bytes = std::fs::read(store_path(&study.path().join("out"))).unwrap();
        (study, bytes)
    })
}

proptest! {
    #![proptest_config(fixed_cases(64))]

    #[test]
    fn corrupted_policy_files_are_refused_or_load_and_never_pass_as_finished(
        (edits, cut) in edits()
    ) {
        let (_dir, files) = seed_copy();
        let original = std::fs::read(&files.weights).unwrap();
        let corrupted = corrupt(&original, &edits, cut);
        std::fs::write(&files.weights, &corrupted).unwrap();
        let paper = Scenario::embedded();
        let layout = paper.layout("7b1p").unwrap();
        if let Err(error) = load_policy(&files.weights, &layout, &paper.facility(&layout), false) {
            prop_assert!(format!("{error:#}").contains("seed0.safetensors"), "{:#}", error);
        }
        prop_assert_eq!(files.check().is_ok(), corrupted == original);
    }

    #[test]
    fn corrupted_collision_models_are_refused_or_load(
        (edits, cut) in edits()
    ) {
        let dir = tempfile::tempdir().unwrap();
        let original = std::fs::read(repo("models/cm-7b1p.json")).unwrap();
        let path = dir.path().join("cm-7b1p.json");
        std::fs::write(&path, corrupt(&original, &edits, cut)).unwrap();
        let paper = Scenario::embedded();
        let facility = paper.facility(&paper.layout("7b1p").unwrap());
        if let Err(error) = CollisionModel::load_for(&path, &facility) {
            prop_assert!(format!("{error:#}").contains("cm-7b1p.json"), "{:#}", error);
        }
    }

    #[test]
    fn corrupted_stores_are_refused_or_read_the_same(
        (edits, cut) in edits()
    ) {
        let (study, original) = small_store();
        let expected = Store::open(&store_path(&study.path().join("out")))
            .unwrap()
            .contents()
            .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = store_path(dir.path());
        std::fs::write(&path, corrupt(original, &edits, cut)).unwrap();
        match Store::open(&path).and_then(|store| store.contents()) {
            Ok(read) => {
                prop_assert_eq!(read.scenario.hash, expected.scenario.hash);
                prop_assert_eq!(read.grid, expected.grid);
                prop_assert_eq!(format!("{:?}", read.episodes), format!("{:?}", expected.episodes));
                prop_assert_eq!(read.traces, expected.traces);
            }
            Err(error) => {
                prop_assert!(format!("{error:#}").contains("results.sqlite"), "{:#}", error);
            }
        }
    }
}

/// An output that is one of the inputs, however spelled, is refused with
/// or without `--force`, and the input is left as it was; one study named
/// twice is not compared with itself.
#[test]
fn no_command_writes_over_its_inputs_or_compares_a_study_with_itself() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    for file in ["fill.csv", "press.csv", "plant.toml"] {
        std::fs::copy(
            repo(&format!("scenarios/example-plant/{file}")),
            here.join(file),
        )
        .unwrap();
    }
    let fill = std::fs::read(here.join("fill.csv")).unwrap();
    for out in ["fill.csv", "./fill.csv"] {
        let args = [
            "fit-roster",
            "--fill",
            "fill.csv",
            "--press",
            "press.csv",
            "--facts",
            "plant.toml",
            "--out",
            out,
            "--force",
        ];
        refused(
            bunkerlab(here, &args),
            "is the same place as --fill fill.csv",
        );
    }
    assert_eq!(
        std::fs::read(here.join("fill.csv")).unwrap(),
        fill,
        "the log is untouched"
    );

    std::fs::create_dir(here.join("st")).unwrap();
    std::os::unix::fs::symlink(here.join("st"), here.join("alias")).unwrap();
    for twice in ["./st/", "st/../st", "alias"] {
        let out = bunkerlab(here, &["compare", "st", twice, "--out", "cmp"]);
        refused(out, "are the same study");
        assert!(
            !here.join("cmp").exists(),
            "a refused compare writes nothing"
        );
    }
    refused(
        bunkerlab(here, &["compare", "st", "other", "--out", "st/"]),
        "--out st/ is the same place as study st",
    );
    refused(
        bunkerlab(here, &["merge", "st", "shard0", "./st"]),
        "is the same place as shard",
    );
}

/// A scenario of one layout (7b1p) and 2 policy seeds whose sweep takes
/// about a second, in `s.toml` of the folder.
fn quick_study() -> tempfile::TempDir {
    scenario_dir(&[
        ("name = \"paper\"", "name = \"quick\""),
        (
            "layouts = [\"7b1p\", \"8b1p\", \"9b1p\", \"10b1p\", \"11b1p\", \"12b1p\"]",
            "layouts = [\"7b1p\"]",
        ),
        ("policy_seeds = 15", "policy_seeds = 2"),
        ("rollouts = 10 ", "rollouts = 2 "),
        ("race_budget = 640", "race_budget = 8"),
        ("grow = true", "grow = false"),
        ("first_look = 75 ", "first_look = 10 "),
        ("max_episodes = 2000 ", "max_episodes = 20 "),
    ])
}

/// What a report says about the policies comes from the seeds' own
/// records: `--train-budget` without `--train-missing` trains nothing, so
/// the report of the committed seeds says nothing of a shorter schedule
/// (and `report` does not either), while seeds trained shorter are named
/// with the env steps they record. A budget for a grid without a learned
/// agent is refused.
#[test]
fn a_report_says_what_the_seeds_record_not_what_the_flags_asked() {
    let study = quick_study();
    let here = study.path();
    let models = repo("models");
    let models = models.to_str().unwrap();
    let sweep = |models: &str, out: &str, extra: &[&str]| {
        let args = [
            &[
                "sweep", "s.toml", "--agents", "ppo-cl", "--models", models, "--out", out,
            ][..],
            extra,
        ]
        .concat();
        let run = bunkerlab(here, &args);
        let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
        assert!(run.status.success(), "{stderr}");
        let report = std::fs::read_to_string(here.join(out).join("report.md")).unwrap();
        (stderr, report)
    };
    let (stderr, report) = sweep(models, "asked", &["--train-budget", "6144"]);
    assert!(
        stderr.contains("warning: --train-budget 6144 without --train-missing trains nothing"),
        "{stderr}"
    );
    assert!(
        stderr.contains("--seeds 0..2 --budget 6144 --out"),
        "{stderr}"
    );
    for report in [report, {
        assert!(bunkerlab(here, &["report", "asked"]).status.success());
        std::fs::read_to_string(here.join("asked/report.md")).unwrap()
    }] {
        assert!(
            !report.contains("6144") && !report.contains("Policies: trained for fewer"),
            "{report}"
        );
        assert!(
            report.contains("| 7b1p | ppo-cl | 2 | 12001280 |"),
            "{report}"
        );
    }

    let trained = bunkerlab(
        here,
        &[
            "train",
            "--scenario",
            "s.toml",
            "--layout",
            "7b1p",
            "--agent",
            "ppo-cl",
            "--seeds",
            "0..2",
            "--budget",
            "6144",
            "--out",
            "short/7b1p/ppo-cl",
        ],
    );
    assert!(
        trained.status.success(),
        "{}",
        String::from_utf8_lossy(&trained.stderr)
    );
    let (_, report) = sweep("short", "short-run", &[]);
    assert!(
        report.contains("Policies: trained for fewer env steps per seed than the scenario's schedule (ppo-cl 12000000), as the seeds record: ppo-cl 8192 on 7b1p;"),
        "{report}"
    );

    refused(
        bunkerlab(
            here,
            &[
                "sweep",
                "s.toml",
                "--agents",
                "greedy-dual",
                "--train-budget",
                "0",
                "--out",
                "rule",
            ],
        ),
        "--train-budget 0: the grid's agents (greedy-dual) include no learned one",
    );
    assert!(!here.join("rule").exists(), "refused before any work");
}

/// Settings in range that cannot work are refused by the checker, and
/// `models` says when it found no model at all.
#[test]
fn settings_that_cannot_work_are_refused_and_no_models_is_said() {
    let study = quick_study();
    let here = study.path();
    let scenario = std::fs::read_to_string(here.join("s.toml")).unwrap();
    for (min_fill, refusal) in [
        ("1e308", Some("m.toml: `planner.min_fill` = 1e308: the planner takes a container from min_fill × its lower peak on, and for C1-20 (lower peak 13.36 volume units) that is past its capacity of 40 volume units")),
        ("2.3", Some("`planner.min_fill` = 2.3: ")),
        ("2.2", None),
    ] {
        let text = scenario.replacen("min_fill = 0.75", &format!("min_fill = {min_fill}"), 1);
        std::fs::write(here.join("m.toml"), text).unwrap();
        let out = bunkerlab(here, &["validate", "m.toml"]);
        match refusal {
            Some(expected) => {
                refused(out, expected);
                let again = bunkerlab(here, &["validate", "m.toml"]);
                assert!(
                    String::from_utf8_lossy(&again.stderr)
                        .contains("must be at most 2.2624 (the least capacity ÷ lower peak of the layouts' containers)")
                );
            }
            None => assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr)),
        }
    }

    let roster = std::fs::read_to_string(here.join("roster.toml")).unwrap();
    std::fs::write(
        here.join("roster.toml"),
        roster.replacen("peaks = [26.71, 13.36]", "peaks = [26.71, 13.36, 5.0]", 1),
    )
    .unwrap();
    refused(
        bunkerlab(here, &["validate", "s.toml"]),
        "`peaks` holds 3 values [26.71, 13.36, 5.0]: give two, [higher, lower]",
    );
    let error =
        String::from_utf8_lossy(&bunkerlab(here, &["validate", "s.toml"]).stderr).into_owned();
    let line = roster
        .lines()
        .position(|l| l.starts_with("peaks = [26.71, 13.36]"))
        .unwrap()
        + 1;
    assert!(error.contains(&format!("roster.toml:{line}:")), "{error}");
    std::fs::write(here.join("roster.toml"), roster).unwrap();

    std::fs::create_dir(here.join("none")).unwrap();
    let out = bunkerlab(
        here,
        &["models", "--scenario", "s.toml", "--models", "none"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains(
            "warning: none: found no trained seeds of any learned agent for the layouts of s.toml"
        ) && stderr.contains("the tables show the rule-based agents only"),
        "{stderr}"
    );
    let models = repo("models");
    let out = bunkerlab(
        here,
        &[
            "models",
            "--scenario",
            "s.toml",
            "--models",
            models.to_str().unwrap(),
        ],
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("found no trained seeds"));
}

/// Refusals that name the real problem: a file given as a folder, a
/// `--beside` that is the report's own study, trace steps out of order or
/// past the shift (before any work), a store without its write-ahead log,
/// a merge into a folder another merge holds, and a refused comparison
/// that leaves no folder behind.
#[test]
fn weak_messages_name_the_real_problem() {
    let study = quick_study();
    let here = study.path();
    let sweep = |out: &str, extra: &[&str]| {
        let args = [
            &[
                "sweep",
                "s.toml",
                "--agents",
                "greedy-dual,greedy-high",
                "--out",
                out,
            ][..],
            extra,
        ]
        .concat();
        bunkerlab(here, &args)
    };
    assert!(sweep("st", &[]).status.success());
    std::fs::write(here.join("a-file"), "x").unwrap();
    refused(
        bunkerlab(here, &["report", "a-file"]),
        "a-file is a file, not a sweep's output folder (one holding results.sqlite)",
    );
    refused(
        sweep("elsewhere", &["--models", "a-file"]),
        "--models a-file is a file: it names a folder",
    );
    refused(
        sweep("a-file", &[]),
        "--out a-file is a file: it names a folder",
    );
    refused(
        bunkerlab(here, &["report", "st", "--beside", "./st/"]),
        "--beside ./st/ is the report's own study (st)",
    );

    for (steps, expected) in [
        (
            "10-5",
            "the first step (10) must be at least 1 and at most the last (5)",
        ),
        ("0-5", "the first step (0) must be at least 1"),
        (
            "1-601",
            "in --trace-steps: trace steps 1-601: must lie within 1-600",
        ),
    ] {
        let out = sweep("traced", &["--trace-steps", steps]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(expected), "{steps}: {stderr}");
        assert!(
            !here.join("traced").exists(),
            "{steps}: refused before any work"
        );
    }

    // A store whose run is still going has its tables in the log only.
    let scenario = Scenario::load(&here.join("s.toml")).unwrap();
    let grid = Grid::from_scenario(&scenario, None, None, Some("greedy-dual")).unwrap();
    let open = Store::create(&store_path(&here.join("running")), &scenario, &grid).unwrap();
    std::fs::create_dir(here.join("copied")).unwrap();
    std::fs::copy(
        store_path(&here.join("running")),
        store_path(&here.join("copied")),
    )
    .unwrap();
    drop(open);
    refused(
        bunkerlab(here, &["report", "copied"]),
        "copied/results.sqlite: the store is incomplete: it was written in write-ahead mode and its log copied/results.sqlite-wal",
    );

    for shard in ["0/2", "1/2"] {
        let out = format!("shard{}", &shard[..1]);
        assert!(sweep(&out, &["--shard", shard]).status.success());
    }
    let held = bunkerlab::sweep::lock_merge_target(&here.join("merged")).unwrap();
    refused(
        bunkerlab(here, &["merge", "merged", "shard0", "shard1"]),
        "merged is in use by another run (a merge into it): wait for it to finish",
    );
    drop(held);
    assert!(bunkerlab(here, &["merge", "merged", "shard0", "shard1"])
        .status
        .success());

    refused(
        bunkerlab(here, &["compare", "st", "shard0", "--out", "cmp"]),
        "the store holds part of its grid",
    );
    assert!(
        !here.join("cmp").exists(),
        "a refused compare leaves no folder"
    );
    let store = store_path(&here.join("st"));
    std::fs::create_dir(here.join("linked")).unwrap();
    std::fs::hard_link(&store, store_path(&here.join("linked"))).unwrap();
    refused(
        bunkerlab(here, &["compare", "st", "linked", "--out", "cmp"]),
        "st and linked are the same study",
    );
    assert!(
        !here.join("cmp").exists(),
        "a refused compare leaves no folder"
    );
}
