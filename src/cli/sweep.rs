use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use crate::collision::data::GenerationSettings;
use crate::ppo::job::TrainJob;
use crate::report::write_report;
use crate::scenario::Scenario;
use crate::sweep::run::{collision_model_path, missing_seeds, policy_dir, stale_warnings};
use crate::sweep::{run_sweep, store_path, Grid, Shard, Store, SweepOptions};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// The scenario file (default: the embedded paper study).
    scenario: Option<PathBuf>,
    /// Output folder of the store and the report (default: reports/<name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue an interrupted sweep in --out: finished cells are kept.
    #[arg(long)]
    resume: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run shard K of N (0-based), e.g. a Slurm array task; merge the shards' stores with `bunkerlab merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Comma-separated agents (default: the scenario's sweep.agents).
    #[arg(long)]
    agents: Option<String>,
    /// Comma-separated layouts (default: the scenario's).
    #[arg(long)]
    layouts: Option<String>,
    /// Comma-separated variants, or `all` (default: the scenario's sweep.variants).
    #[arg(long)]
    variants: Option<String>,
    /// Where trained policies and collision models live.
    #[arg(long, default_value = "models")]
    models: PathBuf,
    /// Train policies and fit collision models that are missing, first.
    #[arg(long)]
    train_missing: bool,
    /// Abort after this many committed cells (to test --resume).
    #[arg(long, hide = true)]
    fail_after: Option<usize>,
}

pub fn sweep(args: SweepArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scenario.file.name));
    let grid = Grid::from_scenario(
        &scenario,
        args.layouts.as_deref(),
        args.variants.as_deref(),
        args.agents.as_deref(),
    )?;
    let mut cells = grid.cells();
    let all = cells.len();
    if let Some(shard) = args.shard {
        cells = shard.select(cells);
    }
    eprintln!(
        "{}: {} cells ({} layouts × {} variants × {} agent configurations × {} seeds; {} episodes each){}",
        scenario.source,
        cells.len(),
        grid.layouts.len(),
        grid.variants.len(),
        grid.agents.iter().map(|a| if a.uses_override() { grid.thetas.len() } else { 1 }).sum::<usize>(),
        grid.seeds,
        scenario.file.evaluation.rollouts,
        args.shard.map_or(String::new(), |s| format!(", shard {}/{} of {all}", s.index, s.count))
    );
    if args.train_missing {
        make_missing_inputs(&scenario, &grid, &args.models)?;
    }
    let layouts: Vec<&str> = grid.layouts.iter().map(|(name, _)| name.as_str()).collect();
    for warning in stale_warnings(
        &scenario,
        &args.models,
        &layouts,
        &grid.learned_agents(),
        grid.seeds,
    )? {
        eprintln!("{warning}");
    }
    let options = SweepOptions {
        out_dir: out.clone(),
        models_dir: args.models.clone(),
        resume: args.resume,
        fail_after: args.fail_after,
        progress: true,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()?;
    let outcome = pool.install(|| run_sweep(&scenario, &grid, cells, &options))?;
    eprintln!(
        "{}: ran {} cells, kept {} finished ones, in {:.1} s",
        outcome.store.display(),
        outcome.ran,
        outcome.skipped,
        start.elapsed().as_secs_f64()
    );
    if args.shard.is_some() {
        eprintln!("a shard's store holds part of the grid: merge the shards with `bunkerlab merge OUT SHARD_DIRS...`, then `bunkerlab report OUT`");
        return Ok(());
    }
    report_dir(&out)
}

/// Trains missing seeds and fits missing collision models.
fn make_missing_inputs(
    scenario: &Scenario,
    grid: &Grid,
    models: &std::path::Path,
) -> anyhow::Result<()> {
    for (layout_name, _) in &grid.layouts {
        let layout = scenario.layout(layout_name)?;
        for agent in grid.learned_agents() {
            let dir = policy_dir(models, layout_name, agent);
            let missing = missing_seeds(models, layout_name, agent, grid.seeds);
            if !missing.is_empty() {
                eprintln!(
                    "training {} on {layout_name}, seeds {missing:?}",
                    agent.name()
                );
            }
            use rayon::prelude::*;
            missing.par_iter().try_for_each(|&seed| {
                let job = TrainJob {
                    scenario,
                    layout: &layout,
                    agent,
                    schedule: agent.schedule(scenario),
                    seed,
                };
                job.run(&dir, |_| {}).map(|_| ())
            })?;
        }
        let model_path = collision_model_path(models, layout_name);
        if grid.uses_override() && !model_path.is_file() {
            eprintln!("fitting the collision model of {layout_name}");
            let settings =
                GenerationSettings::new(scenario, &layout, &scenario.file.collision.model);
            let data = super::collision::generate_with_progress(&layout, &settings)?;
            super::collision::fit_and_save(scenario, &data, &model_path)?;
        }
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A sweep output folder (holding results.sqlite).
    dir: PathBuf,
}

pub fn report(args: ReportArgs) -> anyhow::Result<()> {
    report_dir(&args.dir)
}

fn report_dir(dir: &std::path::Path) -> anyhow::Result<()> {
    let store = Store::open(&store_path(dir))?;
    let results = store.contents()?;
    let summary = write_report(&results, dir)
        .with_context(|| format!("writing the report in {}", dir.display()))?;
    print!("{summary}");
    Ok(())
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Output folder of the merged store.
    out: PathBuf,
    /// Shard output folders (or their results.sqlite files).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
}

pub fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let path_of = |p: &PathBuf| if p.is_dir() { store_path(p) } else { p.clone() };
    let first = Store::open(&path_of(&args.shards[0]))?;
    let target = store_path(&args.out);
    let mut merged = if target.exists() {
        Store::open(&target)?
    } else {
        Store::create_like(&target, &first)?
    };
    for shard in &args.shards {
        let store = Store::open(&path_of(shard))?;
        let added = merged.merge_from(&store)?;
        eprintln!("{}: {added} cells merged", shard.display());
    }
    eprintln!(
        "{}: {} cells; build the report with `bunkerlab report {}`",
        target.display(),
        merged.finished_cells()?.len(),
        args.out.display()
    );
    Ok(())
}
