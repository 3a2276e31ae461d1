//! `fit-roster` (a roster from a plant's logs) and `plant-logs` (logs of a
//! simulated plant, to try it on).

use std::path::PathBuf;

use anyhow::Context;

use crate::agent::Baseline;
use crate::agent_kind::BaselineKind;
use crate::fit::synthetic::{plant_logs, Sampling};
use crate::fit::{fit_roster, FitInputs, IncrementRules};
use crate::io;

#[derive(clap::Args)]
pub struct FitArgs {
    /// Fill-level log: CSV `timestamp,container,volume` (docs/fit.md).
    #[arg(long)]
    fill: PathBuf,
    /// Press log: CSV `timestamp,container,volume,duration_s` (or `bales`
    /// in place of `volume`).
    #[arg(long)]
    press: PathBuf,
    /// Plant facts: volume unit, capacities, bale sizes, ideal volumes.
    #[arg(long)]
    facts: PathBuf,
    /// The roster to write.
    #[arg(long)]
    out: PathBuf,
    /// Folder of the fit report (default: beside --out, `<stem>.fit/`).
    #[arg(long)]
    report: Option<PathBuf>,
    /// A fall by more than this volume between two samples is an emptying.
    #[arg(long, default_value_t = IncrementRules::default().drop_threshold)]
    drop_threshold: f64,
    /// Fewer usable increments than this for a container is an error.
    #[arg(long, default_value_t = IncrementRules::default().min_increments)]
    min_increments: usize,
    /// Replace a roster that exists at --out.
    #[arg(long)]
    force: bool,
}

pub fn fit(args: FitArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.drop_threshold.is_finite() && args.drop_threshold > 0.0,
        "--drop-threshold {}: must be a positive volume",
        args.drop_threshold
    );
    anyhow::ensure!(
        args.min_increments >= 2,
        "--min-increments {}: must be at least 2",
        args.min_increments
    );
    let report = args.report.clone().unwrap_or_else(|| {
        let stem = args
            .out
            .file_stem()
            .map_or_else(|| "roster".into(), |s| s.to_string_lossy().into_owned());
        args.out.with_file_name(format!("{stem}.fit"))
    });
    let inputs = [
        ("--fill", args.fill.as_path()),
        ("--press", args.press.as_path()),
        ("--facts", args.facts.as_path()),
    ];
    io::refuse_output_among_inputs(("--out", &args.out), &inputs)?;
    io::refuse_output_among_inputs(("--report", &report), &inputs)?;
    io::refuse_file_as_folder("--report", &report, "fit.json and the fit's charts")?;
    anyhow::ensure!(
        args.force || !args.out.exists(),
        "{} exists: add --force to replace it",
        args.out.display()
    );
    let fit = fit_roster(&FitInputs {
        fill_log: args.fill,
        press_log: args.press,
        facts: args.facts,
        rules: IncrementRules {
            drop_threshold: args.drop_threshold,
            min_increments: args.min_increments,
            ..IncrementRules::default()
        },
    })?;
    let written = fit.write(&args.out, &report)?;
    for warning in &fit.warnings {
        eprintln!("warning: {warning}");
    }
    print!("{}", fit.comment());
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct LogsArgs {
    /// Scenario whose roster and step the plant runs (default: the
    /// embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    #[arg(long)]
    layout: String,
    /// Rule that runs the plant.
    #[arg(long, default_value = "greedy-dual")]
    policy: String,
    /// Decision steps to simulate.
    #[arg(long, default_value_t = 10_000)]
    steps: usize,
    /// Chance that a container's volume is logged at a step.
    #[arg(long, default_value_t = 0.6)]
    sample_probability: f64,
    /// Standard deviation of the press log's noise, seconds.
    #[arg(long, default_value_t = 20.0)]
    press_noise: f64,
    /// Root seed (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Folder for fill.csv and press.csv.
    #[arg(long)]
    out: PathBuf,
}

pub fn logs(args: LogsArgs) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let layout = scenario.layout(&args.layout)?;
    let kind = BaselineKind::from_name(&args.policy).with_context(|| {
        format!(
            "--policy {}: use one of {}",
            args.policy,
            BaselineKind::ALL.map(|k| k.name()).join(", ")
        )
    })?;
    crate::limits::check_flag("--steps", args.steps, 2, crate::limits::MAX_STEPS)?;
    anyhow::ensure!(
        args.sample_probability > 0.0 && args.sample_probability <= 1.0,
        "--sample-probability {}: must be in (0, 1]",
        args.sample_probability
    );
    anyhow::ensure!(
        args.press_noise.is_finite() && args.press_noise >= 0.0,
        "--press-noise {}: must be a finite number of seconds >= 0",
        args.press_noise
    );
    let sampling = Sampling {
        steps: args.steps,
        sample_probability: args.sample_probability,
        press_noise_s: args.press_noise,
        seed: args.seed.unwrap_or(scenario.file.seed),
    };
    let config = scenario.env_config(&scenario.variant(None)?);
    let logs = plant_logs(&layout, &config, &mut Baseline::new(kind), &sampling);
    io::refuse_file_as_folder("--out", &args.out, "fill.csv and press.csv")?;
    let fill = args.out.join("fill.csv");
    let press = args.out.join("press.csv");
    crate::io::check_writable(&fill)?;
    crate::io::write_atomic(&fill, logs.fill_csv.as_bytes())?;
    crate::io::write_atomic(&press, logs.press_csv.as_bytes())?;
    eprintln!(
        "{}, {}: {} steps of {} under {}",
        fill.display(),
        press.display(),
        logs.steps,
        layout.name,
        kind.name()
    );
    Ok(())
}
