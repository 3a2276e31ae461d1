use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use clap::Subcommand;

use crate::agent::{Baseline, Policy};
use crate::agent_kind::BaselineKind;
use crate::collision::data::{self, BackgroundLoad, GenerationSettings, JOB_QUANTILES};
use crate::collision::model::{fit_with_holdout, gbt_params, reliability_svg};
use crate::collision::CollisionModel;
use crate::facility::Layout;
use crate::progress;
use crate::scenario::{CollisionModelSettings, Scenario};
use crate::sim::Env;

#[derive(Subcommand)]
pub enum Command {
    /// Simulate container pairs and write labelled rows (docs/collision.md).
    Generate(GenerateArgs),
    /// Fit the boosted-tree classifier, evaluate it on held-out rows.
    Fit(FitArgs),
    /// Evaluate a fitted model on another data file.
    Eval(EvalArgs),
}

#[derive(clap::Args)]
pub struct GenerateArgs {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    #[arg(long)]
    layout: String,
    /// Pair simulations (default: the scenario's collision.model.repetitions).
    #[arg(long)]
    repetitions: Option<u64>,
    /// Root seed (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Output data file (compact binary).
    #[arg(long)]
    out: PathBuf,
    /// Also write the rows as CSV here.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
}

#[derive(clap::Args)]
pub struct FitArgs {
    /// Scenario file whose collision.model settings to use (default: embedded).
    #[arg(long)]
    scenario: Option<PathBuf>,
    #[arg(long)]
    data: PathBuf,
    /// Model file; the metrics JSON and reliability SVG go beside it.
    #[arg(long)]
    out: PathBuf,
    /// Replace a model file that exists at --out.
    #[arg(long)]
    force: bool,
}

#[derive(clap::Args)]
pub struct EvalArgs {
    #[arg(long)]
    model: PathBuf,
    #[arg(long)]
    data: PathBuf,
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Generate(args) => generate(args),
        Command::Fit(args) => fit(args),
        Command::Eval(args) => eval(args),
    }
}

fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let mut model = scenario.file.collision.model.clone();
    if let Some(r) = args.repetitions {
        crate::limits::check_flag("--repetitions", r, 10, crate::limits::MAX_REPETITIONS)?;
        model.repetitions = r;
    }
    let layout = scenario.layout(&args.layout)?;
    let seed = args.seed.unwrap_or(scenario.file.seed);
    let settings = generation_settings(&scenario, &layout, &model, seed)?;
    crate::io::check_writable(&args.out)?;
    if let Some(csv) = &args.csv {
        crate::io::check_writable(csv)?;
    }
    let start = Instant::now();
    let data = generate_with_progress(&layout, &settings)?;
    data::save(&data, &args.out)?;
    if let Some(csv) = &args.csv {
        let mut out = std::io::BufWriter::new(
            std::fs::File::create(csv).with_context(|| format!("creating {}", csv.display()))?,
        );
        data::write_csv(&data, &mut out)?;
    }
    println!(
        "{}: {} rows of {} features, positive rate {:.4}, {:.1} s",
        args.out.display(),
        data.rows(),
        settings.feature_count(),
        data.positive_rate(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Shifts of the base policy that measure a layout's press load.
const BACKGROUND_SHIFTS: u64 = 200;

/// The base policy whose press load a pair's background presses carry.
const BACKGROUND_POLICY: BaselineKind = BaselineKind::GreedyHigh;

/// The generation settings of `layout`'s pair data with root seed `seed`;
/// with several presses, with the background load measured on
/// [`BACKGROUND_SHIFTS`] nominal shifts of the layout under greedy-high.
pub(crate) fn generation_settings(
    scenario: &Scenario,
    layout: &Layout,
    model: &CollisionModelSettings,
    seed: u64,
) -> anyhow::Result<GenerationSettings> {
    let mut settings = GenerationSettings::new(scenario, layout, model);
    settings.seed = seed;
    if layout.presses > 1 {
        let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
        let mut env = Env::new(Arc::new(layout.clone()), config);
        let mut policy = Baseline::new(BACKGROUND_POLICY);
        let load =
            BackgroundLoad::measure(&mut env, &policy.name(), BACKGROUND_SHIFTS, seed, |env| {
                policy.act(env)
            })?;
        eprintln!(
            "{}: presses busy {:.1}% of the time under {} ({} shifts), median job {:.0} s",
            layout.name,
            100.0 * load.occupancy,
            load.policy,
            load.shifts,
            load.job_seconds[JOB_QUANTILES / 2]
        );
        settings.background = Some(load);
    }
    Ok(settings)
}

/// Generates pair data with a progress bar.
pub(crate) fn generate_with_progress(
    layout: &Layout,
    settings: &GenerationSettings,
) -> anyhow::Result<data::Dataset> {
    let bar = progress::lone(
        settings.repetitions,
        "pair simulations [{bar:30}] {human_pos}/{human_len} {per_sec}, ETA {eta}",
    );
    let data = data::generate(layout, settings, |n| bar.inc(n))?;
    bar.finish_and_clear();
    Ok(data)
}

fn fit(args: FitArgs) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    anyhow::ensure!(
        args.force || !args.out.exists(),
        "{} exists: a model is never replaced without --force",
        args.out.display()
    );
    crate::io::check_writable(&args.out)?;
    let data = data::load(&args.data)?;
    anyhow::ensure!(
        data.settings.scenario_hash == scenario.hash,
        "{} was generated from another scenario (hash {}) than the one given to fit it (hash {}): pass the scenario it was made with (`--scenario`), so the model records the settings it was fitted with",
        args.data.display(),
        data.settings.scenario_hash,
        scenario.hash
    );
    let report = fit_and_save(&scenario, &data, &args.out)?;
    println!(
        "{}: AUC {:.4}, Brier {:.4}, log-loss {:.4}, base rate {:.4} on {} held-out rows; fitted on {} rows in {:.1} s",
        args.out.display(),
        report.holdout.auc.unwrap_or(f64::NAN),
        report.holdout.brier,
        report.holdout.log_loss,
        report.holdout.base_rate,
        report.holdout_rows,
        report.training_rows,
        report.fit_seconds
    );
    Ok(())
}

/// `cm-12b1p.json` → `cm-12b1p.metrics.json` / `cm-12b1p.reliability.svg`.
pub(crate) fn sibling(model: &Path, suffix: &str) -> PathBuf {
    let stem = model
        .file_stem()
        .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned());
    model.with_file_name(format!("{stem}{suffix}"))
}

/// Fits a model on `data`, writes it with its metrics JSON and reliability SVG.
pub(crate) fn fit_and_save(
    scenario: &Scenario,
    data: &data::Dataset,
    out: &Path,
) -> anyhow::Result<crate::collision::model::FitReport> {
    let settings = &scenario.file.collision.model;
    let (mut model, report) = fit_with_holdout(
        data,
        &gbt_params(settings, data.settings.seed),
        settings.holdout,
    )?;
    model.facility = Some(scenario.facility(&scenario.layout(&data.settings.layout)?));
    model.save(out)?;
    crate::io::write_atomic(
        &sibling(out, ".metrics.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    crate::io::write_atomic(
        &sibling(out, ".reliability.svg"),
        reliability_svg(&report)?.as_bytes(),
    )?;
    Ok(report)
}

fn eval(args: EvalArgs) -> anyhow::Result<()> {
    let model = CollisionModel::load(&args.model)?;
    let data = data::load(&args.data)?;
    anyhow::ensure!(
        data.settings.features == model.generation.features,
        "{} has features {:?}, the model takes {:?}",
        args.data.display(),
        data.settings.features,
        model.generation.features
    );
    anyhow::ensure!(
        data.settings.layout == model.generation.layout
            && data.settings.containers == model.generation.containers,
        "{} holds pairs of layout {}, the model is of layout {}: evaluate a model on its own layout's data",
        args.data.display(),
        data.settings.layout,
        model.generation.layout
    );
    let labels: Vec<f32> = data.labels.iter().map(|&l| f32::from(l)).collect();
    let evaluation = model.classifier.evaluate(&data.features, &labels)?;
    println!("{}", serde_json::to_string_pretty(&evaluation)?);
    Ok(())
}
