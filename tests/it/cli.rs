//! The command line end to end, through the built binary.

use std::process::{Command, Output};

use crate::common::{bunkerlab_in, refused};

fn bunkerlab(args: &[&str], threads: Option<&str>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_bunkerlab"));
    cmd.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    if let Some(n) = threads {
        cmd.env("RAYON_NUM_THREADS", n);
    }
    cmd.output().expect("the binary runs")
}

fn stdout(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

const SIMULATE: &[&str] = &[
    "simulate",
    "--scenario",
    "scenarios/paper.toml",
    "--layout",
    "9b1p",
    "--policy",
    "greedy-dual",
    "--episodes",
    "60",
    "--seed",
    "1",
    "--json",
];

#[test]
fn simulate_json_has_every_metric_and_is_byte_identical_across_runs_and_threads() {
    let one = stdout(&bunkerlab(SIMULATE, Some("1")));
    let two = stdout(&bunkerlab(SIMULATE, Some("2")));
    let again = stdout(&bunkerlab(SIMULATE, Some("2")));
    assert_eq!(one, two, "1 thread and 2 threads must agree");
    assert_eq!(two, again, "same seed, same output");
    let v: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert_eq!(v["layout"], "9b1p");
    assert_eq!(v["policy"], "greedy-dual");
    assert_eq!(v["episodes"], 60);
    assert_eq!(v["seed"], 1);
    for name in [
        "steps",
        "idle",
        "collisions",
        "empties",
        "volume",
        "dev_pct",
        "hits_hi",
        "hits_lo",
        "safety_pct",
        "overflow",
        "reward_per_empty",
        "invalid_requests",
    ] {
        let m = &v["metrics"][name];
        assert!(
            m["mean"].is_number() && m["std"].is_number() && m["se"].is_number(),
            "{name}: {m}"
        );
    }
    let steps = v["metrics"]["steps"]["mean"].as_f64().unwrap();
    assert!(steps > 0.0 && steps <= 600.0);
    let overflow = v["metrics"]["overflow"]["mean"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&overflow));

    let other_seed: Vec<&str> = SIMULATE
        .iter()
        .map(|a| if *a == "1" { "2" } else { a })
        .collect();
    assert_ne!(one, stdout(&bunkerlab(&other_seed, None)));
}

#[test]
fn init_max_changes_the_start_and_noop_never_empties() {
    let args = [
        "simulate",
        "--layout",
        "7b1p",
        "--policy",
        "noop",
        "--episodes",
        "40",
        "--init-max",
        "12",
        "--json",
    ];
    let v: serde_json::Value = serde_json::from_str(&stdout(&bunkerlab(&args, None))).unwrap();
    assert_eq!(v["metrics"]["empties"]["mean"], 0.0);
    // Waiting forever, every episode overflows before the shift ends.
    assert_eq!(v["metrics"]["overflow"]["mean"], 1.0);
    assert!(
        v["metrics"]["dev_pct"]["mean"].is_null(),
        "undefined without empties"
    );
}

#[test]
fn the_table_and_the_trace() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    let args = [
        "simulate",
        "--layout",
        "3b1p",
        "--policy",
        "greedy-high",
        "--episodes",
        "1",
        "--trace",
        trace.to_str().unwrap(),
    ];
    let table = stdout(&bunkerlab(&args, None));
    assert!(
        table.contains("overflow rate") && table.contains("volume per shift (volume units)"),
        "{table}"
    );
    let csv = std::fs::read_to_string(&trace).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("step,action,emptied_container"));
    assert!(header.contains("volume_C1-20") && header.ends_with(",press1_remaining_s"));
    let rows: Vec<&str> = lines.collect();
    let steps_line = table
        .lines()
        .find(|l| l.starts_with("steps survived"))
        .unwrap();
    let steps: f64 = steps_line
        .split_whitespace()
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(rows.len() as f64, steps, "one row per step");
    assert!(rows
        .iter()
        .all(|r| r.split(',').count() == header.split(',').count()));
    assert!(
        rows.iter()
            .any(|r| !r.split(',').nth(2).unwrap().is_empty()),
        "some empties"
    );
}

#[test]
fn validate_reports_a_good_file_and_refuses_a_bad_one() {
    let good = stdout(&bunkerlab(&["validate", "scenarios/paper.toml"], None));
    assert!(
        good.contains("valid scenario `paper`") && good.contains("12b1p"),
        "{good}"
    );

    let temp = tempfile::tempdir().unwrap();
    let dir = temp.path();
    std::fs::copy("scenarios/roster.toml", dir.join("roster.toml")).unwrap();
    let bad = std::fs::read_to_string("scenarios/paper.toml")
        .unwrap()
        .replace("rollouts = 10", "rollouts = 0");
    let path = dir.join("bad.toml");
    std::fs::write(&path, bad).unwrap();
    let out = bunkerlab(&["validate", path.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("evaluation.rollouts"),
        "{err}"
    );
}

#[test]
fn unknown_names_are_clear_errors() {
    for (args, needle) in [
        (
            vec!["simulate", "--layout", "12b1p", "--policy", "smart"],
            "unknown policy `smart`",
        ),
        (
            vec!["simulate", "--layout", "99b1p", "--policy", "noop"],
            "layout `99b1p` uses 99 containers (allowed: 1 ..= 64)",
        ),
        (
            vec!["simulate", "--layout", "seven", "--policy", "noop"],
            "unknown layout `seven`",
        ),
        (
            vec![
                "simulate",
                "--layout",
                "7b1p",
                "--policy",
                "noop",
                "--variant",
                "x",
            ],
            "unknown variant `x`",
        ),
    ] {
        let out = bunkerlab(&args, None);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{err}");
    }
}

#[test]
fn a_trained_policy_runs_on_its_layout_and_is_refused_on_another() {
    let temp = tempfile::tempdir().unwrap();
    let dir = temp.path();
    let out = dir.to_str().unwrap();
    let log = bunkerlab(
        &[
            "train", "--layout", "3b1p", "--agent", "ppo-cl", "--seeds", "0", "--budget", "6144",
            "--out", out,
        ],
        None,
    );
    assert!(
        log.status.success(),
        "{}",
        String::from_utf8_lossy(&log.stderr)
    );
    for file in [
        "seed0.safetensors",
        "seed0.json",
        "seed0.log.csv.gz",
        "seed0.curve.svg",
    ] {
        assert!(dir.join(file).is_file(), "{file} written");
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("seed0.json")).unwrap()).unwrap();
    assert_eq!(meta["layout"], "3b1p");
    // 6144 steps (the least: one rollout per phase) over three phases
    // (1536, 1536, 3072): a phase runs whole rollouts of 16 × 128 = 2048
    // steps until its budget is reached, so one, one and two.
    assert_eq!(meta["env_steps"], 4 * 2048);
    assert!(meta["hyperparameters"]["gamma"].is_number() && meta["schedule"]["phases"].is_array());
    // Checkpoints: before training and after every rollout (250k steps
    // never come; a schedule this short checkpoints every eighth of its
    // budget, 768 steps, so after each rollout of 2048).
    let checkpoints = meta["checkpoints"].as_array().unwrap();
    let steps: Vec<u64> = checkpoints
        .iter()
        .map(|c| c["env_steps"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, [0, 2048, 2 * 2048, 3 * 2048, 4 * 2048]);
    // One CSV row per update, every field a number of at most five
    // significant digits (the log is committed; more digits are noise).
    let mut log_text = String::new();
    std::io::Read::read_to_string(
        &mut flate2::read::GzDecoder::new(
            std::fs::File::open(dir.join("seed0.log.csv.gz")).unwrap(),
        ),
        &mut log_text,
    )
    .unwrap();
    assert_eq!(log_text.lines().count(), 1 + 4);
    for row in log_text.lines().skip(1) {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), 14, "{row}");
        for field in &fields[4..12] {
            let value: f64 = field.parse().unwrap_or_else(|_| panic!("{field} in {row}"));
            let digits = field
                .trim_start_matches('-')
                .replace('.', "")
                .trim_start_matches('0')
                .len();
            assert!(value.is_nan() || digits <= 5, "{field} in {row}");
        }
    }

    // Re-running skips the finished seed.
    let again = bunkerlab(
        &[
            "train", "--layout", "3b1p", "--agent", "ppo-cl", "--seeds", "0", "--budget", "6144",
            "--out", out,
        ],
        None,
    );
    assert!(String::from_utf8_lossy(&again.stderr).contains("complete, skipping"));
    // Another budget is another training: the finished seed is neither
    // kept as the model asked for nor overwritten without --force.
    let budget_of = || {
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("seed0.json")).unwrap())
                .unwrap();
        meta["schedule"]["phases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["budget"].as_u64().unwrap())
            .sum::<u64>()
    };
    let longer = [
        "train", "--layout", "3b1p", "--agent", "ppo-cl", "--seeds", "0", "--budget", "8192",
        "--out", out,
    ];
    refused(
        bunkerlab(&longer, None),
        "seeds [0] exist and are not the model asked for; add --force",
    );
    assert_eq!(budget_of(), 6144, "the refused run left the seed as it was");
    let forced = bunkerlab(&[&longer[..], &["--force"]].concat(), None);
    let err = String::from_utf8_lossy(&forced.stderr);
    assert!(
        forced.status.success() && err.contains("replacing seeds [0] (--force)"),
        "{err}"
    );
    assert_eq!(budget_of(), 8192);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("seed0.json")).unwrap()).unwrap();
    assert_eq!(meta["env_steps"], 4 * 2048);
    assert_eq!(meta["facility"]["layout"], "3b1p");
    assert_eq!(meta["facility"]["containers"].as_array().unwrap().len(), 3);

    let policy = dir.join("seed0.safetensors");
    let policy = policy.to_str().unwrap();
    let ok = bunkerlab(
        &[
            "simulate",
            "--layout",
            "3b1p",
            "--policy",
            policy,
            "--episodes",
            "5",
            "--json",
        ],
        None,
    );
    let v: serde_json::Value = serde_json::from_str(&stdout(&ok)).unwrap();
    assert_eq!(v["policy"], "ppo-cl/seed0");
    let wrong = bunkerlab(
        &[
            "simulate",
            "--layout",
            "4b1p",
            "--policy",
            policy,
            "--episodes",
            "5",
        ],
        None,
    );
    assert_eq!(wrong.status.code(), Some(2));
    let err = String::from_utf8_lossy(&wrong.stderr);
    assert!(
        err.contains("seed0.safetensors is refused: it was trained on another facility than layout `4b1p`: 3 containers, not 4"),
        "{err}"
    );
}

#[test]
fn models_tabulates_the_seeds_and_charts_their_convergence() {
    let temp = tempfile::tempdir().unwrap();
    let dir = temp.path();
    let root = env!("CARGO_MANIFEST_DIR");
    std::fs::copy(
        format!("{root}/scenarios/roster.toml"),
        dir.join("roster.toml"),
    )
    .unwrap();
    let scenario = std::fs::read_to_string(format!("{root}/scenarios/paper.toml"))
        .unwrap()
        .replace(
            "layouts = [\"7b1p\", \"8b1p\", \"9b1p\", \"10b1p\", \"11b1p\", \"12b1p\"]",
            "layouts = [\"3b1p\"]",
        )
        .replace("checkpoint_every = 250_000", "checkpoint_every = 2048")
        .replace("checkpoint_episodes = 16", "checkpoint_episodes = 4")
        .replace("eval_episodes = 50", "eval_episodes = 4")
        // The default budget, so that these are the scenario's own models: 8192 steps.
        .replace("budget = 3_000_000", "budget = 2048")
        .replace("budget = 6_000_000", "budget = 4096")
        .replace("budget = 12_000_000", "budget = 8192");
    assert!(
        !scenario
            .lines()
            .any(|l| l.starts_with("budget = ") && l.contains("_000")),
        "fixture: paper.toml budgets changed"
    );
    let scenario_path = dir.join("small.toml");
    std::fs::write(&scenario_path, scenario).unwrap();
    let s = scenario_path.to_str().unwrap();
    for agent in ["ppo-cl", "naive-ppo"] {
        let out = dir.join("3b1p").join(agent);
        let trained = bunkerlab(
            &[
                "train",
                "--scenario",
                s,
                "--layout",
                "3b1p",
                "--agent",
                agent,
                "--seeds",
                "0..3",
                "--out",
                out.to_str().unwrap(),
            ],
            None,
        );
        assert!(
            trained.status.success(),
            "{}",
            String::from_utf8_lossy(&trained.stderr)
        );
    }
    let agent_dir = dir.join("3b1p").join("ppo-cl");

    // A checkpoint before training and one per 2048-step update.
    let returns: Vec<(f64, f64)> = (0..3)
        .map(|seed| {
            let text = std::fs::read_to_string(agent_dir.join(format!("seed{seed}.json"))).unwrap();
            let meta: serde_json::Value = serde_json::from_str(&text).unwrap();
            let checkpoints = meta["checkpoints"].as_array().unwrap();
            let steps: Vec<u64> = checkpoints
                .iter()
                .map(|c| c["env_steps"].as_u64().unwrap())
                .collect();
            assert_eq!(steps, [0, 2048, 4096, 6144, 8192]);
            let task_return = |k: usize| checkpoints[k]["task_return"].as_f64().unwrap();
            (task_return(3), task_return(4))
        })
        .collect();

    let table = stdout(&bunkerlab(
        &["models", "--scenario", s, "--models", dir.to_str().unwrap()],
        None,
    ));
    assert!(table.contains("| greedy-dual |") && table.contains("ppo-cl median (seed "));
    assert!(
        table.contains(" of 3) |") && table.contains("| naive-ppo (3 seeds) |"),
        "{table}"
    );
    let row = table
        .lines()
        .find(|l| l.starts_with("| ppo-cl (3 seeds) |"))
        .unwrap_or_else(|| panic!("no convergence row in\n{table}"));
    let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
    assert_eq!(cells.len(), 1 + 5 + 2, "{row}");
    let mean_at_end = returns.iter().map(|r| r.1).sum::<f64>() / 3.0;
    assert!(
        cells[5].starts_with(&format!("{mean_at_end:.1} ± ")),
        "{row} against {mean_at_end}"
    );
    let mean_gain = returns.iter().map(|r| r.1 - r.0).sum::<f64>() / 3.0;
    assert!(
        cells[6].starts_with(&format!("{mean_gain:+.1} ± ")),
        "{row} against a last-quarter gain of {mean_gain}"
    );
    // The rule itself is tested in ppo::convergence; three seeds give a verdict.
    assert!(
        ["levelled off", "still rising", "falling", "not settled"].contains(&cells[7]),
        "{row}"
    );
    assert!(!table.contains("Warning"), "{table}");

    // Under other training settings the same seeds are flagged, with the retrain command.
    let other_path = dir.join("other.toml");
    let other = std::fs::read_to_string(&scenario_path)
        .unwrap()
        .replace("gamma = 0.995", "gamma = 0.98");
    std::fs::write(&other_path, other).unwrap();
    let other_table = bunkerlab(
        &[
            "models",
            "--scenario",
            other_path.to_str().unwrap(),
            "--models",
            dir.to_str().unwrap(),
        ],
        None,
    );
    let flagged = stdout(&other_table);
    for agent in ["ppo-cl", "naive-ppo"] {
        let warning =
            format!("Warning: {agent} seeds [0, 1, 2] were trained with other settings than");
        assert!(flagged.contains(&warning), "{flagged}");
    }
    assert!(String::from_utf8_lossy(&other_table.stderr)
        .contains("warning: 3b1p: ppo-cl seeds [0, 1, 2]"));
    let svg = std::fs::read_to_string(dir.join("3b1p").join("convergence.svg")).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("ppo-cl (mean ± SE of 3 seeds)")
            && svg.contains("naive-ppo (mean ± SE of 3 seeds)")
            && svg.contains("greedy-high"),
        "{svg}"
    );
}

#[test]
fn two_press_collision_data_record_their_load_and_fit_only_with_their_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    let repo = env!("CARGO_MANIFEST_DIR");
    let two_presses = format!("{repo}/scenarios/two-presses.toml");
    let generate = bunkerlab_in(
        here,
        &[
            "collision",
            "generate",
            "--scenario",
            &two_presses,
            "--layout",
            "12b2p",
            "--repetitions",
            "20000",
            "--out",
            "pairs.bin",
        ],
    );
    assert!(generate.status.success(), "{}", stderr(&generate));
    assert!(
        stderr(&generate).contains("12b2p: presses busy"),
        "{}",
        stderr(&generate)
    );
    // Fitting with another scenario's settings is refused, naming the file.
    let wrong = bunkerlab_in(
        here,
        &[
            "collision",
            "fit",
            "--data",
            "pairs.bin",
            "--out",
            "cm.json",
        ],
    );
    assert!(!wrong.status.success());
    assert!(
        stderr(&wrong).contains("pairs.bin was generated from another scenario"),
        "{}",
        stderr(&wrong)
    );
    assert!(!here.join("cm.json").exists());
    let fit = bunkerlab_in(
        here,
        &[
            "collision",
            "fit",
            "--scenario",
            &two_presses,
            "--data",
            "pairs.bin",
            "--out",
            "cm.json",
        ],
    );
    assert!(fit.status.success(), "{}", stderr(&fit));
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(here.join("cm.metrics.json")).unwrap())
            .unwrap();
    let generation = &metrics["generation"];
    assert_eq!(generation["presses"], 2);
    let occupancy = generation["background"]["occupancy"].as_f64().unwrap();
    assert!(occupancy > 0.1 && occupancy < 0.9, "{occupancy}");
    assert_eq!(
        generation["features"].as_array().unwrap().last().unwrap(),
        "second_press_free_in_s"
    );
    // The model runs the override on its layout.
    let run = bunkerlab_in(
        here,
        &[
            "simulate",
            "--scenario",
            &two_presses,
            "--layout",
            "12b2p",
            "--policy",
            "greedy-high",
            "--override",
            "cm.json",
            "--theta",
            "0.05",
            "--episodes",
            "5",
            "--json",
        ],
    );
    assert!(run.status.success(), "{}", stderr(&run));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&run)).unwrap();
    assert!(summary["metrics"]["overrides"]["mean"].as_f64().unwrap() > 1.0);
}
