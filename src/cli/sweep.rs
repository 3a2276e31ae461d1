use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;

use super::collision::ModelBar;
use super::train::TrainingBars;
use crate::decision::Looks;
use crate::io;
use crate::report::{check_trace_steps, write_report, BesideStudy, IncompleteStore, ReportOptions};
use crate::sweep::make::{how_to_make, make_missing_inputs, train_command, GrowthInputs};
use crate::sweep::run::{missing_inputs, stale_policies};
use crate::sweep::{
    lock_merge_target, plan, run_sweep, store_path, Grid, Shard, Store, SweepOptions, SweepResults,
};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// The scenario file (default: the embedded paper study).
    scenario: Option<PathBuf>,
    /// Output folder of the store and the report (default: reports/<name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Delete the store in --out and start over. Without it, a store of
    /// the same scenario and grid is resumed (finished cells are kept) and
    /// any other store is refused.
    #[arg(long)]
    fresh: bool,
    /// Worker threads, 1 to 256 (default: one per core).
    #[arg(long, value_parser = crate::limits::parse_jobs)]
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
    /// Where trained policies and collision models live (default: models/
    /// for a study of the shipped roster, models/<scenario name>/ for any
    /// other).
    #[arg(long)]
    models: Option<PathBuf>,
    /// Train policies and fit collision models that are missing, first.
    #[arg(long)]
    train_missing: bool,
    /// Let --train-missing replace models that are refused (damaged, or
    /// made for another facility).
    #[arg(long, requires = "train_missing")]
    force: bool,
    /// Policy seeds per learned agent and layout (default: the scenario's
    /// evaluation.policy_seeds), for a quick study.
    #[arg(long, value_name = "N")]
    train_seeds: Option<u64>,
    /// Env steps per seed of the learned agents' policies (default: their
    /// schedules'); the phases keep their proportions and the report says
    /// the policies were trained on a shorter schedule.
    #[arg(long, value_name = "STEPS")]
    train_budget: Option<u64>,
    #[command(flatten)]
    report: ReportFlags,
    /// Abort after this many committed cells (to test resuming).
    #[arg(long, hide = true)]
    fail_after: Option<usize>,
}

pub fn sweep(args: SweepArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    if let Some(steps) = args.report.trace_steps {
        check_trace_steps(steps, scenario.file.episode.steps).context("in --trace-steps")?;
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scenario.file.name));
    io::refuse_file_as_folder("--out", &out, "the study's store and report")?;
    let beside = args.report.beside_study(&out)?;
    let models = args
        .models
        .clone()
        .unwrap_or_else(|| scenario.default_models_dir());
    io::refuse_file_as_folder("--models", &models, "<layout>/<agent>/seedK.json, …")?;
    let grid = grid_of(&args, &scenario)?;
    let mut groups = grid.groups();
    let all = groups.len();
    if let Some(shard) = args.shard {
        groups = shard.select(groups);
    }
    let looks = Looks::new(&scenario.file.sizing);
    eprintln!(
        "{}: {} groups ({} layouts × {} variants × {} agents{}); tuning: {} cells of {} shifts ({} θ × {} seeds per override agent); evaluation: looks at {} shifts",
        scenario.source,
        groups.len(),
        grid.layouts.len(),
        grid.variants.len(),
        grid.agents.len(),
        args.shard.map_or(String::new(), |s| format!(", shard {}/{} of {all}", s.index, s.count)),
        groups.iter().map(|g| crate::sweep::plan::tuning_cells(&grid, g).len()).sum::<usize>(),
        scenario.file.evaluation.rollouts,
        grid.thetas.len(),
        grid.seeds,
        looks.sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", "),
    );
    if args.train_missing {
        make_missing_inputs(
            &scenario,
            &grid,
            &models,
            args.force,
            &TrainingBars::default(),
            &ModelBar::default(),
        )?;
    }
    for stale in stale_policies(&scenario, &grid, &models)? {
        eprintln!(
            "warning: {} seeds {:?} were trained with other settings than {} and are used as they are; to replace them: {} --force",
            stale.dir.display(),
            stale.seeds,
            scenario.source,
            train_command(&stale, &scenario, &grid)
        );
    }
    let options = SweepOptions {
        out_dir: out.clone(),
        models_dir: models.clone(),
        fresh: args.fresh,
        fail_after: args.fail_after,
        progress: true,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()?;
    let missing = missing_inputs(&scenario, &grid, &models)?;
    if !missing.is_empty() {
        let list: Vec<String> = missing
            .iter()
            .map(|input| how_to_make(input, &scenario, &grid))
            .collect();
        anyhow::bail!(
            "the sweep needs inputs that are missing or refused (or add --train-missing to make the missing ones first, and --force to replace the refused ones):\n{}",
            list.join("\n")
        );
    }
    let (training_bars, model_bar) = (TrainingBars::default(), ModelBar::default());
    // A shard's groups are part of the grid: the range grows once the
    // shards are merged and the merged store is resumed.
    let growing = args.shard.is_none().then_some(GrowthInputs {
        train_missing: args.train_missing,
        force: args.force,
        training: &training_bars,
        fitting: &model_bar,
    });
    let outcome =
        pool.install(|| run_sweep(&scenario, &grid, groups, &options, growing.as_ref()))?;
    let studies = if outcome.studied > 0 {
        format!(" and {} θ-by-hour studies", outcome.studied)
    } else {
        String::new()
    };
    eprintln!(
        "{}: ran {} cells{studies}, kept {} finished cells, in {:.1} s",
        outcome.store.display(),
        outcome.ran,
        outcome.skipped,
        start.elapsed().as_secs_f64()
    );
    if args.shard.is_some() {
        eprintln!(
            "a shard's store holds part of the grid: merge the shards with `bunkerlab merge OUT SHARD_DIRS...`, then resume the merged store with `bunkerlab sweep{} --out OUT` (it grows the range and writes the report)",
            sweep_argument(&scenario)
        );
        return Ok(());
    }
    report_dir(
        &out,
        &ReportOptions {
            incomplete: IncompleteStore::Refuse,
            trace_steps: args.report.trace_steps,
            beside: beside.as_ref(),
            statuses: Some(&outcome.statuses),
        },
    )
}

/// The scenario as `bunkerlab sweep` takes it, e.g. ` scenarios/paper.toml`
/// (nothing for the embedded one).
fn sweep_argument(scenario: &crate::scenario::Scenario) -> String {
    scenario.scenario_flag().replacen(" --scenario", "", 1)
}

/// The scenario's grid narrowed and set by the flags.
fn grid_of(args: &SweepArgs, scenario: &crate::scenario::Scenario) -> anyhow::Result<Grid> {
    let mut grid = Grid::from_scenario(
        scenario,
        args.layouts.as_deref(),
        args.variants.as_deref(),
        args.agents.as_deref(),
    )?;
    if let Some(seeds) = args.train_seeds {
        crate::limits::check_flag(
            "--train-seeds",
            seeds,
            1,
            crate::limits::MAX_POLICY_SEEDS as u64,
        )?;
        grid.seeds = seeds;
    }
    if let Some(budget) = args.train_budget {
        grid.set_training_budget(budget, scenario)
            .map_err(|why| anyhow::anyhow!("--train-budget {budget}: {why}"))?;
        if !args.train_missing {
            eprintln!(
                "warning: --train-budget {budget} without --train-missing trains nothing: it only sets the schedule the seeds found are checked against; the report gives the env steps each seed records"
            );
        }
    }
    Ok(grid)
}

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A sweep output folder (holding results.sqlite).
    dir: PathBuf,
    /// Write the report of a store that holds part of its grid (a shard,
    /// or an interrupted sweep), marked incomplete; without it such a store
    /// is refused.
    #[arg(long)]
    incomplete: bool,
    #[command(flatten)]
    report: ReportFlags,
}

/// How the report is drawn, for `sweep` and `report` alike.
#[derive(clap::Args)]
struct ReportFlags {
    /// Draw the sample traces over decision steps FROM-TO only (default:
    /// the whole shift).
    #[arg(long, value_name = "FROM-TO", value_parser = parse_trace_steps)]
    trace_steps: Option<(usize, usize)>,
    /// Show the sizing answers of the study in DIR (a sweep output folder)
    /// beside this one's in the summary, e.g. `--beside reports/paper` for
    /// two presses against one.
    #[arg(long, value_name = "DIR")]
    beside: Option<PathBuf>,
}

impl ReportFlags {
    /// The study `--beside` names, read before any work so that a wrong
    /// folder is refused at once; the report's own store (`own`, however
    /// spelled) would set every answer beside itself.
    fn beside_study(&self, own: &Path) -> anyhow::Result<Option<BesideStudy>> {
        let Some(dir) = &self.beside else {
            return Ok(None);
        };
        anyhow::ensure!(
            !io::same_place(&store_path(dir), &store_path(own)),
            "--beside {} is the report's own study ({}): name another sweep's output folder",
            dir.display(),
            own.display()
        );
        let store = Store::open(&store_path(dir)).context("in --beside")?;
        Ok(Some(BesideStudy {
            label: dir.display().to_string(),
            results: store.contents()?,
        }))
    }
}

pub fn report(args: ReportArgs) -> anyhow::Result<()> {
    let incomplete = if args.incomplete {
        IncompleteStore::Mark
    } else {
        IncompleteStore::Refuse
    };
    let beside = args.report.beside_study(&args.dir)?;
    report_dir(
        &args.dir,
        &ReportOptions {
            incomplete,
            trace_steps: args.report.trace_steps,
            beside: beside.as_ref(),
            statuses: None,
        },
    )
}

/// `FROM-TO`, two step numbers from 1 with FROM ≤ TO; TO is checked
/// against the scenario's shift before any work.
fn parse_trace_steps(text: &str) -> Result<(usize, usize), String> {
    let parse = |s: &str| s.trim().parse::<usize>().ok();
    match text.split_once('-').map(|(a, b)| (parse(a), parse(b))) {
        Some((Some(first), Some(last))) if 1 <= first && first <= last => Ok((first, last)),
        Some((Some(first), Some(last))) => Err(format!(
            "`{text}`: the first step ({first}) must be at least 1 and at most the last ({last}), e.g. 1-120"
        )),
        _ => Err(format!(
            "`{text}`: give the first and last decision step as FROM-TO, e.g. 1-120"
        )),
    }
}

fn report_dir(dir: &std::path::Path, options: &ReportOptions) -> anyhow::Result<()> {
    let store = Store::open(&store_path(dir))?;
    let results = store.contents()?;
    let summary = write_report(&results, dir, options)
        .with_context(|| format!("{}: no report written", dir.display()))?;
    if !summary.completeness.is_complete() {
        eprintln!(
            "warning: {}: the store is {}; the report says so on its first page",
            dir.display(),
            summary.completeness.text()
        );
    }
    print!("{summary}");
    Ok(())
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Output folder of the merged store (an existing store there is
    /// merged too).
    out: PathBuf,
    /// Shard output folders (or their results.sqlite files).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Fail (after merging) unless the merged store holds every listed
    /// layout's results: every shard is in. Growing the range is left to
    /// the sweep that resumes it.
    #[arg(long)]
    every_shard: bool,
}

/// Merges into a new file beside the target and renames it into place at
/// the end, so a refused or interrupted merge leaves the target as it was.
pub fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let path_of = |p: &PathBuf| if p.is_dir() { store_path(p) } else { p.clone() };
    let target = store_path(&args.out);
    // Else the merge would wait on its own output's lock.
    let shard_stores: Vec<PathBuf> = args.shards.iter().map(path_of).collect();
    let inputs: Vec<(&str, &Path)> = shard_stores
        .iter()
        .map(|s| ("shard", s.as_path()))
        .collect();
    io::refuse_output_among_inputs(("OUT", &target), &inputs)?;
    io::refuse_file_as_folder("OUT", &args.out, "the merged store")?;
    let new_folder = !args.out.exists();
    let _held = lock_merge_target(&args.out)?;
    let partial = target.with_extension("sqlite.partial");
    if partial.exists() {
        // Left by a merge that was killed: the lock keeps out a running one.
        std::fs::remove_file(&partial)
            .with_context(|| format!("removing {}", partial.display()))?;
    }
    let result = merge_into(&args, &target, &partial, path_of);
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
        if new_folder {
            let _ = std::fs::remove_dir(&args.out);
        }
    }
    let results = result?;
    let statuses = plan::statuses(
        &results.scenario,
        &results.grid,
        &results.episodes.iter().collect::<Vec<_>>(),
        &results.growth_missing,
    );
    let completeness = plan::Completeness::of(&results.grid, &statuses);
    if completeness.is_complete() {
        eprintln!(
            "{}: {}; build the report with `bunkerlab report {}`",
            target.display(),
            completeness.text(),
            args.out.display()
        );
    } else if results
        .grid
        .groups()
        .iter()
        .all(|g| statuses.get(g).is_some_and(|s| s.next_cells().is_empty()))
    {
        eprintln!(
            "{}: every shard is in; {}: the studied range grows past the listed layouts, which shards do not do. Resume the merged store to grow it: `bunkerlab sweep{} --out {}`, which then writes the report",
            target.display(),
            completeness.text(),
            sweep_argument(&results.scenario),
            args.out.display()
        );
    } else {
        let advice = format!(
            "{}: {}; merge the remaining shards into it before `bunkerlab report {}` (which refuses an incomplete store without --incomplete)",
            target.display(),
            completeness.text(),
            args.out.display()
        );
        anyhow::ensure!(!args.every_shard, "--every-shard: {advice}");
        eprintln!("warning: {advice}");
    }
    Ok(())
}

/// The merge proper: the shards (and the store already at `target`) into
/// `partial`, then `partial` renamed to `target`; the merged contents.
fn merge_into(
    args: &MergeArgs,
    target: &std::path::Path,
    partial: &std::path::Path,
    path_of: impl Fn(&PathBuf) -> PathBuf,
) -> anyhow::Result<SweepResults> {
    let shards = args
        .shards
        .iter()
        .map(|shard| Store::open(&path_of(shard)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let existing = target
        .exists()
        .then(|| Store::open_to_write(target))
        .transpose()?;
    let mut merged = Store::create_like(partial, existing.as_ref().unwrap_or(&shards[0]))?;
    for (store, name) in existing
        .iter()
        .map(|s| (s, target.to_path_buf()))
        .chain(shards.iter().zip(args.shards.iter().cloned()))
    {
        let added = merged.merge_from(store)?;
        eprintln!("{}: {added} cells merged", name.display());
    }
    let results = merged.contents()?;
    drop(merged);
    drop(existing);
    std::fs::rename(partial, target)
        .with_context(|| format!("moving {} to {}", partial.display(), target.display()))?;
    Ok(results)
}
