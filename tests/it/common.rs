//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use bunkerlab::facility::{ContainerSpec, Layout};
use bunkerlab::scenario::Scenario;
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
