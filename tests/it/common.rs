//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use bunkerlab::decision::{sequential, Assessment, Looks, Sequential};
use bunkerlab::evaluate::Evaluation;
use bunkerlab::facility::{ContainerSpec, Layout};
use bunkerlab::metrics::{Metric, ShiftMetrics};
use bunkerlab::rng::derive_seed;
use bunkerlab::scenario::Scenario;
use bunkerlab::scenario::SizingSettings;
use bunkerlab::sim::{Env, EnvConfig};

/// A container with round numbers: press time = 100 + 100·e/10 seconds.
pub fn container(name: &str, mu: f64, sigma: f64) -> ContainerSpec {
    ContainerSpec {
        name: name.into(),
        capacity: 40.0,
        mu,
        sigma,
        bale_size: 10.0,
        press_slope: 100.0,
        press_offset: 100.0,
        hi: 20.0,
        lo: 10.0,
    }
}

pub fn paper_config() -> EnvConfig {
    let s = Scenario::embedded();
    s.env_config(&s.variant(None).unwrap())
}

/// Shifts of the embedded paper study's `layout` under its first variant,
/// from `root_seed`, judged with its safety margin.
pub fn paper_evaluation(layout: &str, root_seed: u64) -> Evaluation {
    let s = Scenario::embedded();
    Evaluation {
        layout: Arc::new(s.layout(layout).unwrap()),
        config: Arc::new(paper_config()),
        root_seed,
        safety_margin: s.file.evaluation.safety_margin,
    }
}

pub fn env_with(containers: Vec<ContainerSpec>, config: EnvConfig) -> Env {
    Env::new(
        Arc::new(Layout::new("test".into(), containers)),
        Arc::new(config),
    )
}

pub fn paper_env(layout: &str) -> Env {
    let s = Scenario::embedded();
    Env::new(
        Arc::new(s.layout(layout).unwrap()),
        Arc::new(paper_config()),
    )
}

/// The binary run with `args` in `dir`.
pub fn bunkerlab_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bunkerlab"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// A path inside the repository.
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The command failed with exit 2 and an `error:` line containing `expected`.
pub fn refused(out: Output, expected: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "not refused: {err}");
    assert!(
        err.starts_with("error: ") && err.contains(expected),
        "expected `{expected}` in: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// The edits of paper.toml to a quick study of the two rules on `layouts`
/// (a TOML list's items), two seeds of two tuning shifts, no growth, and
/// one look of `shifts` evaluation shifts.
pub fn rule_study_edits(layouts: &str, shifts: usize) -> Vec<(&'static str, String)> {
    vec![
        (
            r#"layouts = ["7b1p", "8b1p", "9b1p", "10b1p", "11b1p", "12b1p"]"#,
            format!("layouts = [{layouts}]"),
        ),
        ("policy_seeds = 15", "policy_seeds = 2".into()),
        ("rollouts = 10 ", "rollouts = 2 ".into()),
        ("race_budget = 640", "race_budget = 8".into()),
        ("grow = true", "grow = false".into()),
        (
            r#"agents = ["greedy-high", "greedy-dual", "naive-ppo", "ppo-cl", "ppo-cl+cm", "greedy-dual+cm", "mc-planner"]"#,
            r#"agents = ["greedy-high", "greedy-dual"]"#.into(),
        ),
        ("first_look = 75", format!("first_look = {shifts}")),
        ("max_episodes = 2000", format!("max_episodes = {shifts}")),
        (
            "bootstrap_resamples = 2000",
            "bootstrap_resamples = 200".into(),
        ),
    ]
}

/// A folder with the paper roster and a scenario `s.toml` made from
/// paper.toml by replacing `from` with `to` (each must occur).
pub fn scenario_dir(replacements: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let mut text = std::fs::read_to_string(repo("scenarios/paper.toml")).unwrap();
    for (from, to) in replacements {
        assert!(text.contains(from), "fixture: `{from}` not in paper.toml");
        text = text.replacen(from, to, 1);
    }
    std::fs::write(dir.path().join("s.toml"), text).unwrap();
    std::fs::copy(
        repo("scenarios/roster.toml"),
        dir.path().join("roster.toml"),
    )
    .unwrap();
    dir
}

/// A small study: 2 layouts, 3 agents (one with the override at 2 θ),
/// 2 seeds × 2 rollouts, tiny training budgets.
pub fn small_scenario(seed: u64) -> String {
    let paper =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml"))
            .unwrap();
    let replace = |text: String, from: &str, to: &str| {
        assert!(text.contains(from), "fixture: `{from}` not in paper.toml");
        text.replacen(from, to, 1)
    };
    let mut s = paper;
    s = replace(s, "seed = 20240917", &format!("seed = {seed}"));
    s = replace(
        s,
        "layouts = [\"7b1p\", \"8b1p\", \"9b1p\", \"10b1p\", \"11b1p\", \"12b1p\"]",
        "layouts = [\"2b1p\", \"3b1p\"]",
    );
    s = replace(
        s,
        "theta_grid = [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9]",
        "theta_grid = [0.1, 0.5]",
    );
    s = replace(s, "repetitions = 2_000_000", "repetitions = 20_000");
    s = replace(s, "policy_seeds = 15", "policy_seeds = 2");
    s = replace(s, "rollouts = 10 ", "rollouts = 2 ");
    s = replace(s, "race_budget = 640", "race_budget = 8");
    s = replace(s, "grow = true", "grow = false");
    s = replace(s, "first_look = 75 ", "first_look = 20 ");
    s = replace(s, "max_episodes = 2000 ", "max_episodes = 80 ");
    s = replace(
        s,
        "agents = [\"greedy-high\", \"greedy-dual\", \"naive-ppo\", \"ppo-cl\", \"ppo-cl+cm\", \"greedy-dual+cm\", \"mc-planner\"]",
        "agents = [\"greedy-high\", \"ppo-cl\", \"ppo-cl+cm\"]",
    );
    s = replace(s, "num_envs = 16", "num_envs = 4");
    s = replace(s, "num_steps = 128", "num_steps = 64");
    s = replace(s, "num_minibatches = 32", "num_minibatches = 4");
    s = replace(s, "eval_episodes = 50", "eval_episodes = 2");
    s = replace(s, "checkpoint_episodes = 16", "checkpoint_episodes = 2");
    s = s
        .replace("budget = 3_000_000", "budget = 1024")
        .replace("budget = 6_000_000", "budget = 2048")
        .replace("budget = 12_000_000", "budget = 4096");
    assert!(
        !s.lines()
            .any(|l| l.starts_with("budget = ") && l.contains("_000")),
        "fixture: paper.toml budgets changed"
    );
    s
}

/// A temporary folder with the small study of root seed `seed` (and the
/// roster it names).
pub fn study_dir(seed: u64) -> tempfile::TempDir {
    let study = tempfile::tempdir().unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/roster.toml"),
        study.path().join("roster.toml"),
    )
    .unwrap();
    std::fs::write(study.path().join("small.toml"), small_scenario(seed)).unwrap();
    study
}

/// The command succeeded; its stderr, then its stdout.
pub fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout)
}

/// `report STORE` in `dir`, of a store holding part of its grid, is
/// refused with the advice to finish it or pass `--incomplete`, and
/// writes no report.
pub fn partial_report_is_refused(dir: &Path, store: &str) {
    let refused = bunkerlab_in(dir, &["report", store]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success()
            && err.contains("holds part of its grid")
            && err.contains("--incomplete"),
        "{err}"
    );
    assert!(
        !dir.join(store).join("report.md").exists(),
        "a refused report writes nothing"
    );
}

/// Every row of the result store in a sweep folder, as text.
pub fn dump(dir: &Path) -> Vec<String> {
    bunkerlab::sweep::Store::open(&bunkerlab::sweep::store_path(dir))
        .unwrap()
        .dump()
        .unwrap()
}

/// The same cases on every run, so a CI failure reproduces from its log; a
/// wider search by hand sets `PROPTEST_RNG_SEED` (one such search, 1500 cases
/// of each corruption test, found the unlabelled SQLite error fixed in 2026-12).
pub fn fixed_cases(cases: u32) -> proptest::test_runner::Config {
    let default = proptest::test_runner::Config::default();
    let rng_seed = match default.rng_seed {
        proptest::test_runner::RngSeed::Random => proptest::test_runner::RngSeed::Fixed(13),
        chosen => chosen,
    };
    proptest::test_runner::Config {
        cases,
        failure_persistence: None,
        rng_seed,
        ..default
    }
}

/// A shift of a synthetic agent that meets every sizing target but
/// overflow comfortably, for the sequential rules' tests.
pub struct SyntheticShift {
    pub overflow: bool,
    pub collisions: f64,
}

impl ShiftMetrics for SyntheticShift {
    fn metric(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Overflow => f64::from(u8::from(self.overflow)),
            Metric::Collisions => self.collisions,
            Metric::Empties => 60.0,
            Metric::SafetyViolations => 0.0,
            Metric::Volume => 1200.0,
            Metric::Deviation => 120.0,
            Metric::PressHours => 6.0,
            Metric::HitsHi => 30.0,
            _ => f64::NAN,
        }
    }
}

/// The sequential sizing rule run as the sweep runs it, batch by batch
/// until it stops, on shifts `shift(0)`, `shift(1)`, … made in that order;
/// the looks' bootstrap streams are `agent`'s.
pub fn sequential_assessment(
    targets: &SizingSettings,
    agent: u64,
    mut shift: impl FnMut(usize) -> SyntheticShift,
) -> Assessment {
    let looks = Looks::new(targets);
    let mut shifts: Vec<SyntheticShift> = Vec::new();
    loop {
        let state = sequential(&looks, &shifts, |prefix, look| {
            Assessment::new(
                prefix,
                targets,
                looks.level(),
                200,
                derive_seed(agent, "look", look as u64),
            )
        });
        match state {
            Sequential::Run(k) => shifts.extend(looks.batch(k).map(&mut shift)),
            Sequential::Done(assessment) => return assessment,
        }
    }
}
