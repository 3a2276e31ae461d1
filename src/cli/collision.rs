use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Context;
use clap::Subcommand;
use indicatif::ProgressBar;

use crate::agent::{Baseline, Policy};
use crate::collision::data::{self, BackgroundLoad, JOB_QUANTILES};
use crate::collision::make::{self, ModelProgress, BACKGROUND_POLICY};
use crate::collision::CollisionModel;
use crate::facility::Layout;
use crate::progress;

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
    let progress = ModelBar::default();
    let mut rule = Baseline::new(BACKGROUND_POLICY);
    let settings = make::generation_settings(
        &scenario,
        &layout,
        &model,
        seed,
        |env| rule.act(env),
        &progress,
    )?;
    crate::io::check_writable(&args.out)?;
    if let Some(csv) = &args.csv {
        crate::io::check_writable(csv)?;
    }
    let start = Instant::now();
    let data = make::generate(&layout, &settings, &progress)?;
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

/// The making of a collision model on stderr: the layout and its measured
/// press load in words, and a bar of the pair simulations.
#[derive(Default)]
pub(crate) struct ModelBar {
    bar: Mutex<Option<ProgressBar>>,
}

impl ModelBar {
    fn bar(&self) -> std::sync::MutexGuard<'_, Option<ProgressBar>> {
        self.bar.lock().expect("no panic while drawing")
    }
}

impl ModelProgress for ModelBar {
    fn making(&self, layout: &str) {
        eprintln!("fitting the collision model of {layout}");
    }

    fn background_measured(&self, layout: &Layout, load: &BackgroundLoad) {
        eprintln!(
            "{}: presses busy {:.1}% of the time under {} ({} shifts), median job {:.0} s",
            layout.name,
            100.0 * load.occupancy,
            load.policy,
            load.shifts,
            load.job_seconds[JOB_QUANTILES / 2]
        );
    }

    fn generating(&self, total: u64) {
        *self.bar() = Some(progress::lone(
            total,
            "pair simulations [{bar:30}] {human_pos}/{human_len} {per_sec}, ETA {eta}",
        ));
    }

    fn simulated(&self, pairs: u64) {
        if let Some(bar) = self.bar().as_ref() {
            bar.inc(pairs);
        }
    }

    fn generated(&self) {
        if let Some(bar) = self.bar().take() {
            bar.finish_and_clear();
        }
    }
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
    let report = make::fit_and_save(&scenario, &data, &args.out)?;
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
