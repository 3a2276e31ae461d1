//! Running a sweep: load (or make) the inputs, evaluate every pending cell
//! in parallel, and commit each finished cell to the store.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{bail, Context};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;

use super::grid::Grid;
use super::record::{CellKey, EpisodeRecord, TraceContainer, TraceRecord};
use super::store::{store_path, Store};
use crate::agent::{Baseline, CollisionOverride, OverrideSettings, Policy};
use crate::agent_kind::{Composition, LearnedAgent, OverrideBase};
use crate::collision::CollisionModel;
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::metrics::Metric;
use crate::ppo::artifacts::{load_policy, SeedFiles, TrainingSpec};
use crate::rng::derive_seed;
use crate::scenario::Scenario;
use crate::sim::{Env, EnvConfig};

/// How to run a sweep.
pub struct SweepOptions {
    pub out_dir: PathBuf,
    pub models_dir: PathBuf,
    pub resume: bool,
    /// Abort the process after this many committed cells (fault injection
    /// for the resume tests).
    pub fail_after: Option<usize>,
    pub progress: bool,
}

/// What a finished (or partly resumed) sweep did.
pub struct SweepOutcome {
    pub total_cells: usize,
    pub skipped: usize,
    pub ran: usize,
    pub store: PathBuf,
}

/// Where the sweep expects its inputs, and the commands that make them.
pub fn policy_dir(models: &Path, layout: &str, agent: LearnedAgent) -> PathBuf {
    models.join(layout).join(agent.name())
}

pub fn collision_model_path(models: &Path, layout: &str) -> PathBuf {
    models.join(format!("cm-{layout}.json"))
}

/// Seeds `0..seeds` of `agent` on `layout` without a finished policy.
pub fn missing_seeds(models: &Path, layout: &str, agent: LearnedAgent, seeds: u64) -> Vec<u64> {
    let dir = policy_dir(models, layout, agent);
    (0..seeds)
        .filter(|&s| !SeedFiles::new(&dir, s).is_complete())
        .collect()
}

/// Finished seeds `0..seeds` of `agent` on `layout` that were trained with
/// other settings or another schedule than `scenario`'s default: a sweep
/// can use them, but they are not the scenario's models.
fn stale_seeds(
    scenario: &Scenario,
    models: &Path,
    layout: &str,
    agent: LearnedAgent,
    seeds: u64,
) -> anyhow::Result<Vec<u64>> {
    let spec = TrainingSpec::new(scenario, &agent.schedule(scenario))?;
    let dir = policy_dir(models, layout, agent);
    Ok((0..seeds)
        .filter(|&s| {
            SeedFiles::new(&dir, s)
                .finished_meta()
                .is_some_and(|meta| !spec.matches(&meta))
        })
        .collect())
}

/// One warning line per layout and agent with stale seeds, naming the
/// command that retrains them.
pub fn stale_warnings(
    scenario: &Scenario,
    models: &Path,
    layouts: &[&str],
    agents: &[LearnedAgent],
    seeds: u64,
) -> anyhow::Result<Vec<String>> {
    let mut warnings = Vec::new();
    for &layout in layouts {
        for &agent in agents {
            let stale = stale_seeds(scenario, models, layout, agent, seeds)?;
            if !stale.is_empty() {
                let dir = policy_dir(models, layout, agent);
                warnings.push(format!(
                    "warning: {} seeds {stale:?} were trained with other settings than {}; retrain them with: \
                     bunkerlab train{} --layout {layout} --agent {} --seeds 0..{seeds} --out {}",
                    dir.display(),
                    scenario.source,
                    scenario.scenario_flag(),
                    agent.name(),
                    dir.display(),
                ));
            }
        }
    }
    Ok(warnings)
}

/// Every input the grid needs that is missing, with the command that makes it.
pub fn missing_inputs(scenario: &Scenario, grid: &Grid, models: &Path) -> Vec<(String, String)> {
    let mut missing = Vec::new();
    let flag = scenario.scenario_flag();
    for (layout, _) in &grid.layouts {
        for agent in grid.learned_agents() {
            let dir = policy_dir(models, layout, agent);
            let absent = missing_seeds(models, layout, agent, grid.seeds);
            if !absent.is_empty() {
                missing.push((
                    format!("{} seeds {absent:?}", dir.display()),
                    format!(
                        "bunkerlab train{flag} --layout {layout} --agent {} --seeds 0..{} --out {}",
                        agent.name(),
                        grid.seeds,
                        dir.display()
                    ),
                ));
            }
        }
        let path = collision_model_path(models, layout);
        if grid.uses_override() && !path.is_file() {
            missing.push((
                path.display().to_string(),
                format!(
                    "bunkerlab collision generate{flag} --layout {layout} --out data/cm-{layout}.bin && bunkerlab collision fit{flag} --data data/cm-{layout}.bin --out {}",
                    path.display()
                ),
            ));
        }
    }
    missing
}

/// The loaded inputs of one layout.
struct LayoutInputs {
    layout: Arc<Layout>,
    policies: BTreeMap<(LearnedAgent, u64), Box<dyn Policy>>,
    collision: Option<Arc<CollisionModel>>,
}

fn load_inputs(
    grid: &Grid,
    scenario: &Scenario,
    models: &Path,
) -> anyhow::Result<BTreeMap<String, LayoutInputs>> {
    let mut inputs = BTreeMap::new();
    for (name, _) in &grid.layouts {
        let layout = Arc::new(scenario.layout(name)?);
        let mut policies = BTreeMap::new();
        for agent in grid.learned_agents() {
            let dir = policy_dir(models, name, agent);
            for seed in 0..grid.seeds {
                let files = SeedFiles::new(&dir, seed);
                let policy = load_policy(&files.weights, &layout, false)?;
                policies.insert((agent, seed), Box::new(policy) as Box<dyn Policy>);
            }
        }
        let collision = if grid.uses_override() {
            Some(Arc::new(CollisionModel::load(&collision_model_path(
                models, name,
            ))?))
        } else {
            None
        };
        inputs.insert(
            name.clone(),
            LayoutInputs {
                layout,
                policies,
                collision,
            },
        );
    }
    Ok(inputs)
}

/// Runs the pending cells of `cells` and commits each to the store.
pub fn run_sweep(
    scenario: &Scenario,
    grid: &Grid,
    cells: Vec<CellKey>,
    options: &SweepOptions,
) -> anyhow::Result<SweepOutcome> {
    let missing = missing_inputs(scenario, grid, &options.models_dir);
    if !missing.is_empty() {
        let list: Vec<String> = missing
            .iter()
            .map(|(what, how)| format!("  {what}\n    make it with: {how}"))
            .collect();
        bail!(
            "the sweep needs inputs that are missing (or add --train-missing to make them first):\n{}",
            list.join("\n")
        );
    }
    let path = store_path(&options.out_dir);
    let mut store = if options.resume && path.exists() {
        Store::resume(&path, scenario)?
    } else {
        Store::create(&path, scenario)?
    };
    let finished = store.finished_cells()?;
    let total_cells = cells.len();
    let pending: Vec<CellKey> = cells
        .into_iter()
        .filter(|c| !finished.contains(&c.id()))
        .collect();
    let skipped = total_cells - pending.len();
    let inputs = load_inputs(grid, scenario, &options.models_dir)?;
    let configs: BTreeMap<String, Arc<EnvConfig>> = grid
        .variants
        .iter()
        .map(|v| {
            Ok((
                v.clone(),
                Arc::new(scenario.env_config(&scenario.variant(Some(v))?)),
            ))
        })
        .collect::<anyhow::Result<_>>()?;
    let largest = grid
        .layouts
        .iter()
        .max_by_key(|(_, n)| *n)
        .map(|(name, _)| name.clone());

    let bars = Progress::new(options.progress, &pending);
    let store = Mutex::new(&mut store);
    let committed = AtomicUsize::new(0);
    pending
        .par_iter()
        .try_for_each(|cell| -> anyhow::Result<()> {
            let input = &inputs[&cell.layout];
            let (episodes, trace) = run_cell(
                scenario,
                cell,
                input,
                configs[&cell.variant].clone(),
                largest.as_deref() == Some(&cell.layout),
            )?;
            store
                .lock()
                .expect("no panic while holding the store")
                .commit_cell(cell, &episodes, trace.as_ref())?;
            bars.finish_cell(cell);
            let done = committed.fetch_add(1, Ordering::SeqCst) + 1;
            if options.fail_after == Some(done) {
                eprintln!("fault injection: aborting after {done} committed cells");
                std::process::abort();
            }
            Ok(())
        })?;
    bars.finish();
    Ok(SweepOutcome {
        total_cells,
        skipped,
        ran: pending.len(),
        store: path,
    })
}

/// The policy of a cell.
fn cell_policy(
    cell: &CellKey,
    input: &LayoutInputs,
    scenario: &Scenario,
) -> anyhow::Result<Box<dyn Policy>> {
    let base = |base: OverrideBase| -> Box<dyn Policy> {
        match base {
            OverrideBase::Baseline(kind) => Box::new(Baseline::new(kind)),
            OverrideBase::PpoCl => input.policies[&(LearnedAgent::PpoCl, cell.seed)].clone_box(),
        }
    };
    Ok(match cell.agent.composition() {
        Composition::Rule(kind) => Box::new(Baseline::new(kind)),
        Composition::Learned(learned) => input.policies[&(learned, cell.seed)].clone_box(),
        Composition::Overridden(b) => {
            let model = input
                .collision
                .clone()
                .context("override agent without a collision model")?;
            let settings = OverrideSettings {
                theta: cell.theta.context("override cell without θ")?,
                delta: scenario.file.collision.delta,
                risk: scenario.file.collision.risk,
            };
            Box::new(CollisionOverride::new(base(b), model, settings))
        }
    })
}

/// Runs a cell's rollouts. Episode `seed · rollouts + r` of the variant's
/// stream: every agent meets the same facility randomness in the same
/// (seed, rollout). Seed 0's first rollout on the largest layout is traced.
fn run_cell(
    scenario: &Scenario,
    cell: &CellKey,
    input: &LayoutInputs,
    config: Arc<EnvConfig>,
    trace_layout: bool,
) -> anyhow::Result<(Vec<EpisodeRecord>, Option<TraceRecord>)> {
    let mut policy = cell_policy(cell, input, scenario)?;
    let evaluation = Evaluation {
        layout: input.layout.clone(),
        config: config.clone(),
        root_seed: derive_seed(scenario.file.seed, &format!("sweep/{}", cell.variant), 0),
        safety_margin: scenario.file.evaluation.safety_margin,
    };
    let rollouts = scenario.file.evaluation.rollouts as u64;
    let mut env = Env::new(input.layout.clone(), config);
    let mut episodes = Vec::with_capacity(rollouts as usize);
    let mut trace = None;
    for r in 0..rollouts {
        let index = cell.seed * rollouts + r;
        let record_trace = trace_layout && cell.seed == 0 && r == 0;
        let mut volumes = Vec::new();
        let metrics = evaluation.run_episode(&mut env, policy.as_mut(), index, |env, _, _| {
            if record_trace {
                volumes.push(env.volumes().to_vec());
            }
        });
        if record_trace {
            trace = Some(TraceRecord {
                cell: cell.clone(),
                containers: input
                    .layout
                    .containers
                    .iter()
                    .map(TraceContainer::from)
                    .collect(),
                volumes,
            });
        }
        episodes.push(EpisodeRecord {
            cell: cell.clone(),
            rollout: r as usize,
            episode: index,
            metrics: Metric::ALL.iter().map(|&m| metrics.value(m)).collect(),
            valid_per_container: metrics.valid_per_container.clone(),
            invalid_per_container: metrics.invalid_per_container.clone(),
        });
    }
    Ok((episodes, trace))
}

/// An overall bar with ETA and a bar per layout.
struct Progress {
    overall: ProgressBar,
    layouts: BTreeMap<String, ProgressBar>,
    _bars: MultiProgress,
}

impl Progress {
    fn new(visible: bool, pending: &[CellKey]) -> Self {
        let bars = MultiProgress::new();
        if !visible {
            bars.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        }
        let overall = bars.add(ProgressBar::new(pending.len() as u64));
        overall.set_style(
            ProgressStyle::with_template(
                "sweep  [{bar:30}] {pos}/{len} cells, {per_sec}, ETA {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        overall.enable_steady_tick(Duration::from_millis(500));
        let mut counts: BTreeMap<String, u64> = BTreeMap::new();
        for cell in pending {
            *counts.entry(cell.layout.clone()).or_default() += 1;
        }
        let style = ProgressStyle::with_template("  {prefix:>6} [{bar:30}] {pos}/{len}")
            .expect("a valid template");
        let layouts = counts
            .into_iter()
            .map(|(layout, count)| {
                let bar = bars.add(ProgressBar::new(count));
                bar.set_style(style.clone());
                bar.set_prefix(layout.clone());
                (layout, bar)
            })
            .collect();
        Self {
            overall,
            layouts,
            _bars: bars,
        }
    }

    fn finish_cell(&self, cell: &CellKey) {
        self.overall.inc(1);
        if let Some(bar) = self.layouts.get(&cell.layout) {
            bar.inc(1);
        }
    }

    fn finish(&self) {
        for bar in self.layouts.values() {
            bar.finish();
        }
        self.overall.finish();
    }
}
