//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::Path;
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
