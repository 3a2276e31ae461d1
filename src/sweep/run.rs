//! Running a sweep: find the inputs that are missing or stale, load them,
//! then in rounds evaluate every pending cell in parallel (the tuning
//! cells, then each look of the sequential evaluation) and commit each
//! finished cell to the store.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use indicatif::ProgressBar;
use rayon::prelude::*;

use super::grid::Grid;
use super::growth::{grown_groups, MissingForGrowth};
use super::headroom::headroom_groups;
use super::make::{make_growth_inputs, GrowthInputs};
use super::plan::{cell_shifts, stage_root_seed, Answer, Choice, GroupStatus};
use super::record::{CellKey, EpisodeRecord, GroupKey, Stage, TraceContainer, TraceRecord};
use super::store::{store_path, Store};
use super::theta_hour::{
    planned_shifts, sweep_studies, theta_hour_study, StudyInputs, StudySettings,
};
use crate::agent::{self, Override, OverrideSettings, Policy, PolicySpec, PpoPolicy};
use crate::agent_kind::{LearnedAgent, SweepAgent};
use crate::collision::CollisionModel;
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::metrics::Metric;
use crate::ppo::artifacts::{load_policy_and_meta, policy_dir, SeedFiles, TrainingSpec};
use crate::ppo::convergence::TrainingConvergence;
use crate::ppo::seeds::SeedStatuses;
use crate::progress::Bars;
use crate::scenario::{parse_headroom_variant, Scenario};
use crate::sim::{Env, EnvConfig};

/// How to run a sweep.
pub struct SweepOptions {
    pub out_dir: PathBuf,
    pub models_dir: PathBuf,
    /// Replace an existing store instead of resuming it.
    pub fresh: bool,
    /// Abort the process after this many committed cells, as a crash
    /// would (for the resume test).
    pub fail_after: Option<usize>,
    pub progress: bool,
}

/// What a finished (or partly resumed) sweep did.
pub struct SweepOutcome {
    /// Cells already in the store.
    pub skipped: usize,
    pub ran: usize,
    /// θ-by-hour studies run (those already stored are not run again).
    pub studied: usize,
    pub store: PathBuf,
    /// Where every group it ran stands (a report of the store need not
    /// work them out again).
    pub statuses: BTreeMap<GroupKey, GroupStatus>,
}

/// Where the sweep expects the collision model of a layout.
pub fn collision_model_path(models: &Path, layout: &str) -> PathBuf {
    models.join(format!("cm-{layout}.json"))
}

/// Some of the seeds `0..grid.seeds` of a learned agent on a layout.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicySeeds {
    pub layout: String,
    pub agent: LearnedAgent,
    /// Their folder, [`policy_dir`].
    pub dir: PathBuf,
    pub seeds: Vec<u64>,
    /// Those of them whose files exist but are refused (damaged, or of
    /// another facility), with why: only `--force` retrains them.
    pub refused: Vec<(u64, String)>,
}

/// An input of the grid that is not there.
#[derive(Debug, Clone, PartialEq)]
pub enum MissingInput {
    /// Seeds without a finished policy.
    Policies(PolicySeeds),
    /// The collision model of a layout, which the override agents need:
    /// absent, or refused (why) because it was made for another facility
    /// or cannot be read.
    CollisionModel {
        layout: String,
        path: PathBuf,
        refused: Option<String>,
    },
}

/// Per learned agent of the grid, its seeds `0..grid.seeds` on `layout`
/// that `select` picks from their [`SeedStatuses`] (agents with none left out).
fn policy_seeds(
    scenario: &Scenario,
    grid: &Grid,
    models: &Path,
    layout: &str,
    select: impl Fn(&SeedStatuses) -> Vec<u64>,
) -> anyhow::Result<Vec<PolicySeeds>> {
    let mut found = Vec::new();
    for agent in grid.learned_agents() {
        let spec = TrainingSpec::new(
            scenario,
            &scenario.layout(layout)?,
            &grid.schedule(agent, scenario),
        )?;
        let dir = policy_dir(models, layout, agent);
        let statuses = SeedStatuses::read(&dir, &spec, 0..grid.seeds);
        let seeds = select(&statuses);
        let refused = statuses
            .damaged()
            .into_iter()
            .chain(statuses.foreign())
            .filter(|(seed, _)| seeds.contains(seed))
            .map(|(seed, why)| (seed, why.to_string()))
            .collect();
        if !seeds.is_empty() {
            found.push(PolicySeeds {
                layout: layout.to_string(),
                agent,
                dir,
                seeds,
                refused,
            });
        }
    }
    Ok(found)
}

/// Every input the grid needs that is missing; per layout, the seeds of
/// each learned agent, then the collision model.
pub fn missing_inputs(
    scenario: &Scenario,
    grid: &Grid,
    models: &Path,
) -> anyhow::Result<Vec<MissingInput>> {
    let mut missing = Vec::new();
    for (layout, _) in &grid.layouts {
        let policies = policy_seeds(scenario, grid, models, layout, SeedStatuses::unusable)?;
        missing.extend(policies.into_iter().map(MissingInput::Policies));
        let path = collision_model_path(models, layout);
        if grid.uses_override() {
            let refused = if path.is_file() {
                let facility = scenario.facility(&scenario.layout(layout)?);
                match CollisionModel::load_for(&path, &facility) {
                    Ok(_) => continue,
                    Err(why) => Some(format!("{why:#}")),
                }
            } else {
                None
            };
            missing.push(MissingInput::CollisionModel {
                layout: layout.clone(),
                path,
                refused,
            });
        }
    }
    Ok(missing)
}

/// The finished seeds the grid uses that were trained with other settings
/// or another schedule than `scenario`'s default: a sweep can use them,
/// but they are not the scenario's models.
pub fn stale_policies(
    scenario: &Scenario,
    grid: &Grid,
    models: &Path,
) -> anyhow::Result<Vec<PolicySeeds>> {
    let mut stale = Vec::new();
    for (layout, _) in &grid.layouts {
        stale.extend(policy_seeds(
            scenario,
            grid,
            models,
            layout,
            SeedStatuses::stale,
        )?);
    }
    Ok(stale)
}

/// The loaded inputs of one layout.
struct LayoutInputs {
    layout: Arc<Layout>,
    policies: BTreeMap<(LearnedAgent, u64), PpoPolicy>,
    collision: Option<Arc<CollisionModel>>,
}

/// The inputs of every layout, and how the training of its policies ended.
fn load_inputs(
    grid: &Grid,
    scenario: &Scenario,
    models: &Path,
) -> anyhow::Result<(BTreeMap<String, LayoutInputs>, Vec<TrainingConvergence>)> {
    let mut inputs = BTreeMap::new();
    let mut training = Vec::new();
    for (name, _) in &grid.layouts {
        let layout = Arc::new(scenario.layout(name)?);
        let facility = scenario.facility(&layout);
        let mut policies = BTreeMap::new();
        for agent in grid.learned_agents() {
            let dir = policy_dir(models, name, agent);
            let mut metas = Vec::new();
            for seed in 0..grid.seeds {
                let files = SeedFiles::new(&dir, seed);
                let (policy, meta) =
                    load_policy_and_meta(&files.weights, &layout, &facility, false)?;
                policies.insert((agent, seed), policy);
                metas.push(meta);
            }
            training.push(TrainingConvergence::of(name, agent, &metas));
        }
        let collision = if grid.uses_override() {
            Some(Arc::new(CollisionModel::load_for(
                &collision_model_path(models, name),
                &facility,
            )?))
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
    Ok((inputs, training))
}

/// The records of a sweep so far, by group.
type RecordsByGroup = BTreeMap<GroupKey, Vec<EpisodeRecord>>;

/// Runs `groups` to completion: their tuning cells, then their sequential
/// evaluation batch by batch, committing each cell to the store as it
/// finishes; with `growing`, then the groups the range grows by, making
/// their inputs as it allows. The inputs of `groups` must be there: see
/// [`missing_inputs`].
pub fn run_sweep(
    scenario: &Scenario,
    grid: &Grid,
    groups: Vec<GroupKey>,
    options: &SweepOptions,
    growing: Option<&GrowthInputs>,
) -> anyhow::Result<SweepOutcome> {
    let path = store_path(&options.out_dir);
    let mut store = open_store(&path, scenario, grid, options)?;
    let mut records = RecordsByGroup::new();
    add_records(&mut records, store.contents()?.episodes);
    // Every committed cell has its shifts, so the records name every one.
    let skipped = records
        .values()
        .flatten()
        .map(|r| r.cell.id())
        .collect::<BTreeSet<_>>()
        .len();
    let (inputs, mut training) = load_inputs(grid, scenario, &options.models_dir)?;
    store.record_training(&training)?;
    let mut cells = Cells {
        scenario,
        grid,
        options,
        inputs,
        configs: variant_configs(scenario, grid)?,
        largest: grid
            .layouts
            .iter()
            .max_by_key(|(_, n)| *n)
            .map(|(name, _)| name.clone()),
        store: Mutex::new(&mut store),
        committed: AtomicUsize::new(0),
    };
    let mut ran = 0;
    let mut statuses = BTreeMap::new();
    let mut missing = Vec::new();
    // A group with nothing left to run stays so: its records do not change.
    let mut open: Vec<OpenGroup> = groups.into_iter().map(|g| (g, None)).collect();
    for round in 0.. {
        let (still_open, mut pending) = next_round(scenario, grid, open, &records, &mut statuses);
        open = still_open;
        // An agent grows as soon as its own groups are decided, so that
        // its new layouts run beside the other agents' last batches.
        if let Some(growing) = growing {
            let grown = grown_groups(grid, &statuses, &missing);
            if !grown.is_empty() {
                let (ready, lacking) = cells.add_inputs(grown, growing, &mut training)?;
                missing.extend(lacking);
                let fresh = ready.into_iter().map(|g| (g, None)).collect();
                let (new_open, new_pending) =
                    next_round(scenario, grid, fresh, &records, &mut statuses);
                open.extend(new_open);
                pending.extend(new_pending);
            }
        }
        let (searched, searched_pending) =
            open_headroom_groups(scenario, grid, &records, &mut statuses);
        open.extend(searched);
        pending.extend(searched_pending);
        if pending.is_empty() {
            break;
        }
        add_records(
            &mut records,
            cells.run_round(&round_label(round, &pending), &pending)?,
        );
        ran += pending.len();
    }
    let studied = cells.run_theta_by_hour(&statuses)?;
    drop(cells);
    if growing.is_some() {
        store.record_training(&training)?;
        store.record_growth_missing(&missing)?;
    }
    Ok(SweepOutcome {
        skipped,
        ran,
        studied,
        store: path,
        statuses,
    })
}

/// The store at `path`: created, replaced when `options.fresh`, or else
/// resumed.
fn open_store(
    path: &Path,
    scenario: &Scenario,
    grid: &Grid,
    options: &SweepOptions,
) -> anyhow::Result<Store> {
    if !path.exists() {
        Store::create(path, scenario, grid)
    } else if options.fresh {
        Store::remove(path)?;
        Store::create(path, scenario, grid)
    } else {
        if options.progress {
            eprintln!(
                "{} exists: resuming it, finished cells are kept (--fresh starts over)",
                path.display()
            );
        }
        Store::resume(path, scenario, grid)
    }
}

fn add_records(records: &mut RecordsByGroup, new: Vec<EpisodeRecord>) {
    for record in new {
        records.entry(record.cell.group()).or_default().push(record);
    }
}

/// The episode rules of every variant of the grid, and of each at every
/// inflow multiplier of its headroom search.
fn variant_configs(
    scenario: &Scenario,
    grid: &Grid,
) -> anyhow::Result<BTreeMap<String, Arc<EnvConfig>>> {
    let mut configs = BTreeMap::new();
    for name in &grid.variants {
        let variant = scenario.variant(Some(name))?;
        let searched = grid.headroom.iter().flat_map(|h| {
            h.multipliers()
                .into_iter()
                .filter(|&k| k != 1.0)
                .map(|k| h.variant_at(&variant, k))
        });
        for at_k in searched {
            configs.insert(at_k.name.clone(), Arc::new(scenario.env_config(&at_k)));
        }
        configs.insert(name.clone(), Arc::new(scenario.env_config(&variant)));
    }
    Ok(configs)
}

/// The headroom groups the searches open after `statuses` (every status
/// written to it), until none opens: a group whose shifts are all stored
/// is decided at once and the search moves on. Those with cells to run,
/// and the cells.
fn open_headroom_groups(
    scenario: &Scenario,
    grid: &Grid,
    records: &RecordsByGroup,
    statuses: &mut BTreeMap<GroupKey, GroupStatus>,
) -> (Vec<OpenGroup>, Vec<CellKey>) {
    let (mut open, mut pending) = (Vec::new(), Vec::new());
    loop {
        let searched: Vec<OpenGroup> = headroom_groups(grid, statuses)
            .into_iter()
            .map(|(group, choice)| (group, Some(choice)))
            .collect();
        if searched.is_empty() {
            return (open, pending);
        }
        let (still_open, cells) = next_round(scenario, grid, searched, records, statuses);
        open.extend(still_open);
        pending.extend(cells);
    }
}

/// A group with cells still to run, and its choice once made.
type OpenGroup = (GroupKey, Option<Choice>);

/// The groups of `open` (each with its choice, once made) that have cells
/// left to run after `records`, and those cells; every status of `open`
/// is written to `statuses`.
fn next_round(
    scenario: &Scenario,
    grid: &Grid,
    open: Vec<OpenGroup>,
    records: &RecordsByGroup,
    statuses: &mut BTreeMap<GroupKey, GroupStatus>,
) -> (Vec<OpenGroup>, Vec<CellKey>) {
    let next: Vec<(GroupKey, GroupStatus)> = open
        .into_par_iter()
        .map(|(group, chosen)| {
            let stored: Vec<&EpisodeRecord> = records
                .get(&group)
                .map_or(Vec::new(), |r| r.iter().collect());
            let status = GroupStatus::after(scenario, grid, &group, &stored, chosen.as_ref());
            (group, status)
        })
        .collect();
    let mut still_open = Vec::new();
    let mut pending = Vec::new();
    for (group, status) in next {
        if !status.next_cells().is_empty() {
            pending.extend_from_slice(status.next_cells());
            still_open.push((group.clone(), status.choice().cloned()));
        }
        statuses.insert(group, status);
    }
    (still_open, pending)
}

/// The progress label of a round: the tuning round, or the evaluation's
/// look it runs.
fn round_label(round: usize, pending: &[CellKey]) -> String {
    let has = |f: fn(Stage) -> bool| pending.iter().any(|c| f(c.stage));
    let parts: Vec<&str> = [
        (has(|s| s == Stage::Tuning), "tuning"),
        (has(|s| matches!(s, Stage::Race(_))), "race"),
        (has(|s| Answer::of(s).is_some()), "evaluation"),
    ]
    .into_iter()
    .filter_map(|(present, part)| present.then_some(part))
    .collect();
    format!("round {}: {}", round + 1, parts.join(", "))
}

/// What every cell of a sweep runs with and commits to.
struct Cells<'a> {
    scenario: &'a Scenario,
    grid: &'a Grid,
    options: &'a SweepOptions,
    inputs: BTreeMap<String, LayoutInputs>,
    configs: BTreeMap<String, Arc<EnvConfig>>,
    /// The layout of the traced shift: the largest.
    largest: Option<String>,
    store: Mutex<&'a mut Store>,
    committed: AtomicUsize,
}

impl<'a> Cells<'a> {
    /// Makes and loads the inputs of `grown` groups as `growing` allows;
    /// those ready to run, and what the others lack. The loaded policies'
    /// training is added to `training`.
    fn add_inputs(
        &mut self,
        grown: Vec<GroupKey>,
        growing: &GrowthInputs,
        training: &mut Vec<TrainingConvergence>,
    ) -> anyhow::Result<(Vec<GroupKey>, Vec<MissingForGrowth>)> {
        let mut by_layout: BTreeMap<(String, usize), Vec<SweepAgent>> = BTreeMap::new();
        for group in &grown {
            let agents = by_layout
                .entry((group.layout.clone(), group.containers))
                .or_default();
            if !agents.contains(&group.agent) {
                agents.push(group.agent);
            }
        }
        let models = &self.options.models_dir;
        let mut missing = Vec::new();
        for (layout, agents) in by_layout {
            let narrowed = self.grid.narrowed(layout, agents);
            let lacking = make_growth_inputs(self.scenario, &narrowed, models, growing)?;
            let ready: Vec<SweepAgent> = narrowed
                .agents
                .iter()
                .copied()
                .filter(|a| !lacking.iter().any(|m| m.agent == *a))
                .collect();
            missing.extend(lacking);
            let (loaded, convergence) = load_inputs(
                &Grid {
                    agents: ready,
                    ..narrowed
                },
                self.scenario,
                models,
            )?;
            training.extend(convergence);
            for (name, input) in loaded {
                match self.inputs.get_mut(&name) {
                    Some(known) => {
                        known.policies.extend(input.policies);
                        known.collision = known.collision.take().or(input.collision);
                    }
                    None => {
                        self.inputs.insert(name, input);
                    }
                }
            }
        }
        let ready = grown
            .into_iter()
            .filter(|g| {
                !missing
                    .iter()
                    .any(|m| m.layout == g.layout && m.agent == g.agent)
            })
            .collect();
        Ok((ready, missing))
    }

    /// Runs the θ-by-hour studies of `[sweep.theta_by_hour]` that the store
    /// does not hold yet, one after the other (each runs its shifts in
    /// parallel), recording each as it finishes; how many it ran.
    fn run_theta_by_hour(
        &self,
        statuses: &BTreeMap<GroupKey, GroupStatus>,
    ) -> anyhow::Result<usize> {
        let Some(settings) = StudySettings::of_sweep(&self.scenario.file) else {
            return Ok(0);
        };
        let mut studies = self.locked_store().theta_by_hour()?;
        let todo: Vec<(GroupKey, u64)> = sweep_studies(self.scenario, statuses)
            .into_iter()
            .filter(|(group, _)| !studies.iter().any(|s| s.is_of(group)))
            .collect();
        let grid = self.scenario.file.collision.theta_grid.len();
        let (mut variants, mut total) = (Vec::new(), 0);
        for (group, _) in &todo {
            let variant = self.scenario.variant(Some(&group.variant))?;
            total += planned_shifts(&settings, self.scenario.theta_blocks(&variant).len(), grid);
            variants.push(variant);
        }
        let bars = Bars::new(self.options.progress);
        let overall = bars.overall(
            total,
            "{prefix} [{bar:30}] {pos}/{len} shifts, ETA {eta}",
            "θ by hour",
        );
        for ((group, seed), variant) in todo.iter().zip(&variants) {
            let input = &self.inputs[&group.layout];
            let inputs = StudyInputs {
                layout: input.layout.clone(),
                agent: group.agent,
                model: input
                    .collision
                    .clone()
                    .context("override agent without a collision model")?,
                trained: group
                    .agent
                    .without_override()
                    .learned()
                    .map(|learned| (input.policies[&(learned, *seed)].clone(), *seed)),
            };
            let study = theta_hour_study(self.scenario, variant, &inputs, settings, &overall)
                .with_context(|| format!("θ by hour of {} on {}", group.agent, group.layout))?;
            studies.push(study);
            self.locked_store().record_theta_by_hour(&studies)?;
        }
        overall.finish_and_clear();
        Ok(todo.len())
    }

    fn locked_store(&self) -> std::sync::MutexGuard<'_, &'a mut Store> {
        self.store.lock().expect("no panic while holding the store")
    }

    /// Runs `pending` in parallel under a progress bar labelled `label`,
    /// committing each cell as it finishes; the records of them all.
    fn run_round(&self, label: &str, pending: &[CellKey]) -> anyhow::Result<Vec<EpisodeRecord>> {
        let bars = Progress::new(self.options.progress, label, pending);
        let results = Mutex::new(Vec::new());
        pending
            .par_iter()
            .try_for_each(|cell| -> anyhow::Result<()> {
                let episodes = self.run_and_commit(cell, &bars)?;
                results
                    .lock()
                    .expect("no panic while holding the results")
                    .extend(episodes);
                Ok(())
            })?;
        bars.finish();
        Ok(results.into_inner().expect("workers are done"))
    }

    /// Runs `cell` and commits it; aborts the process after
    /// `options.fail_after` committed cells, as a crash would.
    fn run_and_commit(
        &self,
        cell: &CellKey,
        bars: &Progress,
    ) -> anyhow::Result<Vec<EpisodeRecord>> {
        let (episodes, trace) = self.run_cell(cell)?;
        self.locked_store()
            .commit_cell(cell, &episodes, trace.as_ref())?;
        bars.finish_cell(cell);
        let done = self.committed.fetch_add(1, Ordering::SeqCst) + 1;
        if self.options.fail_after == Some(done) {
            eprintln!("fault injection: aborting after {done} committed cells");
            std::process::abort();
        }
        Ok(episodes)
    }

    /// Runs a cell's shifts ([`cell_shifts`]) from its stage's stream: every
    /// agent meets the same facility randomness in the same shift, and tuning
    /// and evaluation streams are disjoint. The first evaluation shift of a
    /// deployed policy on the largest layout is traced.
    fn run_cell(
        &self,
        cell: &CellKey,
    ) -> anyhow::Result<(Vec<EpisodeRecord>, Option<TraceRecord>)> {
        let (scenario, input) = (self.scenario, &self.inputs[&cell.layout]);
        let config = self.configs[&cell.variant].clone();
        let trace_layout = self.largest.as_deref() == Some(&cell.layout);
        let policy = cell_policy(cell, input, scenario)?;
        let evaluation = Evaluation {
            layout: input.layout.clone(),
            config: config.clone(),
            root_seed: stage_root_seed(scenario, cell.stage, &cell.variant),
            safety_margin: scenario.file.evaluation.safety_margin,
        };
        let shifts = cell_shifts(scenario, self.grid.seeds, cell);
        // A late evaluation batch is one cell of many shifts: they run in parallel.
        let runs = evaluation.run(policy.as_ref(), shifts.clone());
        let trace = (trace_layout
            && cell.stage == Stage::Deployed(0)
            && parse_headroom_variant(&cell.variant).is_none()
            && shifts.first() == Some(&0))
        .then(|| {
            // Shift 0 once more, recording its volumes: the same seed gives
            // the same shift.
            let mut env = Env::new(input.layout.clone(), config);
            let mut volumes = Vec::new();
            evaluation.run_episode(&mut env, policy.clone_box().as_mut(), 0, |env, _, _| {
                volumes.push(env.volumes().to_vec())
            });
            TraceRecord {
                cell: cell.clone(),
                containers: input
                    .layout
                    .containers
                    .iter()
                    .map(TraceContainer::from)
                    .collect(),
                volumes,
            }
        });
        let episodes = shifts
            .iter()
            .zip(runs)
            .enumerate()
            .map(|(rollout, (&index, metrics))| EpisodeRecord {
                cell: cell.clone(),
                rollout,
                episode: index,
                shift_seed: evaluation.episode_seed(index),
                metrics: Metric::ALL.iter().map(|&m| metrics.value(m)).collect(),
                valid_per_container: metrics.valid_per_container,
                invalid_per_container: metrics.invalid_per_container,
                busy_seconds_per_press: metrics.busy_seconds_per_press,
            })
            .collect();
        Ok((episodes, trace))
    }
}

/// The policy of a cell: its agent over the layout's trained seed and
/// collision model, with the cell's θ.
fn cell_policy(
    cell: &CellKey,
    input: &LayoutInputs,
    scenario: &Scenario,
) -> anyhow::Result<Box<dyn Policy>> {
    // A run without the override builds the policy the override wraps.
    let agent = match cell.stage {
        Stage::WithoutOverride(_) => cell.agent.without_override(),
        _ => cell.agent,
    };
    let spec = PolicySpec::of_agent(
        agent,
        |learned| input.policies[&(learned, cell.seed)].clone(),
        || {
            let model = input
                .collision
                .clone()
                .context("override agent without a collision model")?;
            let settings = OverrideSettings::new(
                cell.theta.context("override cell without θ")?,
                scenario.file.collision.delta,
                scenario.file.collision.risk,
            )?;
            Ok(Override::constant(model, settings))
        },
    )?;
    agent::build(spec, scenario)
}

/// An overall bar with ETA and a bar per layout.
struct Progress {
    overall: ProgressBar,
    layouts: BTreeMap<String, ProgressBar>,
    _bars: Bars,
}

impl Progress {
    fn new(visible: bool, label: &str, pending: &[CellKey]) -> Self {
        let bars = Bars::new(visible);
        let overall = bars.overall(
            pending.len() as u64,
            "{prefix}  [{bar:30}] {pos}/{len} cells, {per_sec}, ETA {eta}",
            label.to_string(),
        );
        let mut counts: BTreeMap<String, u64> = BTreeMap::new();
        for cell in pending {
            *counts.entry(cell.layout.clone()).or_default() += 1;
        }
        let layouts = counts
            .into_iter()
            .map(|(layout, count)| {
                let bar = bars.item(
                    count,
                    "  {prefix:>6} [{bar:30}] {pos}/{len}",
                    layout.clone(),
                );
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
