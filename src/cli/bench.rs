use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use rayon::prelude::*;

use crate::agent::{self, Baseline, McPlanner, Override, OverrideSettings, PlannerConfig, Policy};
use crate::agent_kind::{BaselineKind, LearnedAgent};
use crate::collision::CollisionModel;
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::ppo::Trainer;
use crate::rng::derive_seed;
use crate::scenario::Scenario;
use crate::sim::{Env, EnvConfig};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Environment steps per measurement and thread.
    #[arg(long, default_value_t = 5_000_000)]
    steps: u64,
    /// Measurements per figure: the speed of this kind of machine varies
    /// from run to run, so the table gives the best and the median.
    #[arg(long, default_value_t = 5)]
    repeat: u64,
    /// Measure PPO training instead: env steps/s (rollout + update) on
    /// `--layout` with the scenario's hyperparameters, one seed and two in
    /// parallel.
    #[arg(long, conflicts_with = "override_model")]
    train: bool,
    /// Measure the collision override's cost instead: evaluation episodes/s
    /// of `--policy` with and without the override in one run.
    #[arg(long = "override", value_name = "MODEL.json")]
    override_model: Option<PathBuf>,
    /// Layout to measure, any `NbMp` included (default: every layout of
    /// the scenario; 12b1p for `--train` and `--override`).
    #[arg(long)]
    layout: Option<String>,
    /// Measure the online Monte Carlo planner's cost instead: decisions/s
    /// and the real-time factor on one thread, at 7b1p and 12b1p (or
    /// `--layout`), for a grid of rollouts K × horizon H.
    #[arg(long, conflicts_with_all = ["train", "override_model"])]
    planner: bool,
    /// Shifts per measurement of `--planner`.
    #[arg(long, default_value_t = 4)]
    shifts: u64,
    /// Base policy of `--override` (a baseline name or a *.safetensors file).
    #[arg(long, default_value = "greedy-high")]
    policy: String,
    /// Threshold of `--override`.
    #[arg(long, default_value_t = 0.3)]
    theta: f64,
}

/// The layout `--train` and `--override` measure unless told.
const DEFAULT_LAYOUT: &str = "12b1p";

pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    if args.train {
        return bench_training(&scenario, args.layout.as_deref().unwrap_or(DEFAULT_LAYOUT));
    }
    if args.planner {
        return bench_planner(&scenario, args.layout.as_deref(), args.shifts);
    }
    if let Some(model) = &args.override_model {
        return bench_override(&scenario, &args, model);
    }
    crate::limits::check_flag("--steps", args.steps, 1, crate::limits::MAX_BENCH_STEPS)?;
    crate::limits::check_flag("--repeat", args.repeat, 1, crate::limits::MAX_BENCH_REPEAT)?;
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let threads = rayon::current_num_threads();
    println!(
        "environment steps per second ({} steps per thread and measurement; best and median of {}; all cores = {threads} threads)",
        args.steps, args.repeat
    );
    println!(
        "{:<8} {:<12} {:>14} {:>14} {:>14} {:>14}",
        "layout", "policy", "1 thread best", "1 thread med.", "all cores best", "all cores med."
    );
    let layouts = match &args.layout {
        Some(name) => vec![scenario.layout(name)?],
        None => scenario.layouts.clone(),
    };
    for layout in layouts {
        let layout = Arc::new(layout);
        for kind in [BaselineKind::Random, BaselineKind::GreedyHigh] {
            let measure = |threads| {
                BestAndMedian::of(
                    (0..args.repeat)
                        .map(|_| steps_per_second(&layout, &config, kind, args.steps, threads))
                        .collect(),
                )
            };
            let (single, all) = (measure(1), measure(threads));
            println!(
                "{:<8} {:<12} {:>14.0} {:>14.0} {:>14.0} {:>14.0}",
                layout.name,
                kind.name(),
                single.best,
                single.median,
                all.best,
                all.median
            );
        }
    }
    Ok(())
}

/// The best and the median of repeated speed measurements: the best is the
/// figure least disturbed by other work on the machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BestAndMedian {
    pub best: f64,
    pub median: f64,
}

impl BestAndMedian {
    /// Of at least one measurement.
    pub fn of(mut rates: Vec<f64>) -> Self {
        assert!(!rates.is_empty(), "at least one measurement");
        rates.sort_by(f64::total_cmp);
        Self {
            median: crate::stats::quantile(&rates, 0.5),
            best: rates[rates.len() - 1],
        }
    }
}

/// Steps/s of `threads` independent workers, each stepping `steps` times.
pub fn steps_per_second(
    layout: &Arc<Layout>,
    config: &Arc<EnvConfig>,
    kind: BaselineKind,
    steps: u64,
    threads: usize,
) -> f64 {
    let start = Instant::now();
    let checksum: f64 = (0..threads as u64)
        .into_par_iter()
        .map(|worker| {
            let mut env = Env::new(layout.clone(), config.clone());
            let mut policy = Baseline::new(kind);
            let mut episode = 0;
            let reset = |env: &mut Env, policy: &mut Baseline, episode: u64| {
                env.reset(derive_seed(worker, "bench", episode));
                policy.begin_episode(derive_seed(worker, "bench-policy", episode));
            };
            reset(&mut env, &mut policy, episode);
            let mut total = 0.0;
            for _ in 0..steps {
                let step = env.step(policy.act(&env));
                total += step.reward;
                if step.done() {
                    episode += 1;
                    reset(&mut env, &mut policy, episode);
                }
            }
            total
        })
        .sum();
    std::hint::black_box(checksum);
    (threads as u64 * steps) as f64 / start.elapsed().as_secs_f64()
}

/// Training throughput: env steps/s of full PPO updates, for one process
/// and for two seeds trained at once.
fn bench_training(scenario: &Scenario, layout: &str) -> anyhow::Result<()> {
    let layout = Arc::new(scenario.layout(layout)?);
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let settings = &scenario.file.ppo;
    let budget = 40 * (settings.num_envs * settings.num_steps) as u64;
    let schedule = LearnedAgent::PpoCl
        .schedule(scenario)
        .with_total_budget(budget);
    let train = |seed: u64| {
        Trainer::new(layout.clone(), config.clone(), settings, seed).train(&schedule, |_| {});
    };
    println!(
        "PPO-CL training on {} ({budget} env steps per seed, default hyperparameters)",
        layout.name
    );
    for seeds in [1u64, 2] {
        let start = Instant::now();
        (0..seeds).into_par_iter().for_each(train);
        let rate = (seeds * budget) as f64 / start.elapsed().as_secs_f64();
        println!("  {seeds} seed(s) at once: {rate:>10.0} env steps/s in aggregate");
    }
    Ok(())
}

/// Evaluation episodes/s of a policy with and without the override.
fn bench_override(scenario: &Scenario, args: &Args, model: &std::path::Path) -> anyhow::Result<()> {
    let layout = Arc::new(scenario.layout(args.layout.as_deref().unwrap_or(DEFAULT_LAYOUT))?);
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let facility = scenario.facility(&layout);
    let base = super::simulate::policy_spec(&args.policy, &layout, &facility, false)?;
    let settings = OverrideSettings::new(
        args.theta,
        scenario.file.collision.delta,
        scenario.file.collision.risk,
    )
    .context("in --theta")?;
    let model = Arc::new(CollisionModel::load_for(model, &facility)?);
    let unwrapped = agent::build(base.clone(), scenario)?;
    let wrapped = agent::build(
        base.overridden(Override::constant(model, settings)),
        scenario,
    )?;
    let evaluation = Evaluation {
        layout: layout.clone(),
        config,
        root_seed: scenario.file.seed,
        safety_margin: scenario.file.evaluation.safety_margin,
    };
    let episodes = 400;
    let rate = |policy: &dyn Policy| {
        let start = Instant::now();
        let steps: usize = evaluation
            .run(policy, 0..episodes)
            .iter()
            .map(|m| m.steps)
            .sum();
        (
            episodes as f64 / start.elapsed().as_secs_f64(),
            steps as f64 / episodes as f64,
        )
    };
    let (plain, plain_steps) = rate(unwrapped.as_ref());
    let (overridden, overridden_steps) = rate(wrapped.as_ref());
    println!(
        "{} on {}, {episodes} episodes on {} threads:",
        args.policy,
        layout.name,
        rayon::current_num_threads()
    );
    println!("  without override: {plain:>9.1} episodes/s ({plain_steps:.0} steps/episode)");
    println!(
        "  with override θ={}: {overridden:>9.1} episodes/s ({overridden_steps:.0} steps/episode)",
        args.theta
    );
    println!("  ratio: {:.2}x", overridden / plain);
    Ok(())
}

/// The layouts `--planner` measures unless told.
const PLANNER_LAYOUTS: [&str; 2] = ["7b1p", "12b1p"];
/// The rollouts K and horizons H `--planner` measures.
const PLANNER_ROLLOUTS: [usize; 3] = [4, 16, 64];
const PLANNER_HORIZONS: [usize; 3] = [30, 60, 120];

/// The planner's cost on one thread: every decision of `shifts` whole
/// shifts, planned or not (a busy press or nothing worth emptying needs no
/// rollout), and the simulated plant time per wall-clock second.
fn bench_planner(scenario: &Scenario, layout: Option<&str>, shifts: u64) -> anyhow::Result<()> {
    crate::limits::check_flag("--shifts", shifts, 1, crate::limits::MAX_EPISODES)?;
    let (defaults, base) = PlannerConfig::from_scenario(scenario);
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let layouts = match layout {
        Some(name) => vec![name],
        None => PLANNER_LAYOUTS.to_vec(),
    };
    let mut budgets: Vec<(usize, usize)> = PLANNER_ROLLOUTS
        .iter()
        .flat_map(|&k| PLANNER_HORIZONS.iter().map(move |&h| (k, h)))
        .collect();
    if !budgets.contains(&(defaults.rollouts, defaults.horizon)) {
        budgets.push((defaults.rollouts, defaults.horizon));
    }
    let terminal = defaults.terminal;
    println!(
        "mc-planner over {} on one thread, terminal value {} (weight {}, discount {}), {shifts} shift(s) of {} steps per row (* = the scenario's default)",
        base.name(),
        terminal.kind.name(),
        terminal.weight,
        terminal.discount,
        scenario.file.episode.steps
    );
    println!(
        "{:<8} {:>5} {:>5} {:>12} {:>9} {:>16} {:>14}",
        "layout", "K", "H", "decisions/s", "planned", "planned/s", "real-time ×"
    );
    for name in layouts {
        let layout = Arc::new(scenario.layout(name)?);
        let evaluation = Evaluation {
            layout: layout.clone(),
            config: config.clone(),
            root_seed: scenario.file.seed,
            safety_margin: scenario.file.evaluation.safety_margin,
        };
        for &(k, h) in &budgets {
            let mut planner = McPlanner::over_rule(base, defaults.with_budget(k, h))?;
            let mut env = Env::new(layout.clone(), config.clone());
            let start = Instant::now();
            let decisions: usize = (0..shifts)
                .map(|i| {
                    evaluation
                        .run_episode(&mut env, &mut planner, i, |_, _, _| {})
                        .steps
                })
                .sum();
            let seconds = start.elapsed().as_secs_f64();
            let planned = planner.planned_decisions();
            let mark = if (k, h) == (defaults.rollouts, defaults.horizon) {
                "*"
            } else {
                ""
            };
            println!(
                "{:<8} {:>5} {:>5} {:>12.0} {:>8.0}% {:>16.0} {:>13.0}{mark}",
                layout.name,
                k,
                h,
                decisions as f64 / seconds,
                100.0 * planned as f64 / decisions as f64,
                planned as f64 / seconds,
                decisions as f64 * config.dt / seconds,
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::BestAndMedian;

    #[test]
    fn the_best_is_the_fastest_and_the_median_the_middle_measurement() {
        let odd = BestAndMedian::of(vec![3.0, 9.0, 1.0, 4.0, 5.0]);
        assert_eq!((odd.best, odd.median), (9.0, 4.0));
        let even = BestAndMedian::of(vec![2.0, 8.0, 4.0, 6.0]);
        assert_eq!((even.best, even.median), (8.0, 5.0));
    }
}
