use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use rayon::prelude::*;

use crate::agent_kind::LearnedAgent;
use crate::facility::Layout;
use crate::limits;
use crate::metrics::Metric;
use crate::ppo::artifacts::{policy_dir, TrainingSpec};
use crate::ppo::job::TrainJob;
use crate::ppo::seeds::SeedStatuses;
use crate::ppo::{Schedule, Trainer};
use crate::progress::Bars;
use crate::scenario::Scenario;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    #[arg(long)]
    layout: String,
    /// naive-ppo or ppo-cl.
    #[arg(long)]
    agent: String,
    /// Training seeds: a range `A..B` (B excluded) or a list `1,4,7`.
    #[arg(long, default_value = "0..15")]
    seeds: String,
    /// Total environment steps per seed (default: the schedule's); the
    /// phases keep their proportions.
    #[arg(long)]
    budget: Option<u64>,
    /// Output folder (default: <models>/<layout>/<agent>, where <models> is
    /// models/ for a study of the shipped roster and models/<scenario
    /// name>/ for any other).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace seeds that exist but were trained with other settings, are
    /// damaged, or were made for another facility.
    #[arg(long)]
    force: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let layout = scenario.layout(&args.layout)?;
    let agent = LearnedAgent::from_name(&args.agent)
        .with_context(|| format!("unknown agent `{}`: use naive-ppo or ppo-cl", args.agent))?;
    let seeds = parse_seeds(&args.seeds)?;
    let mut schedule = agent.schedule(&scenario);
    if let Some(budget) = args.budget {
        schedule = schedule
            .shortened(budget, &scenario)
            .map_err(|why| anyhow::anyhow!("--budget {budget}: {why}"))?;
    }
    let dir = args
        .out
        .unwrap_or_else(|| policy_dir(&scenario.default_models_dir(), &layout.name, agent));
    crate::io::check_writable(&dir.join("seed.json"))
        .with_context(|| format!("--out {}", dir.display()))?;
    // A finished seed counts only if it was trained on this facility with
    // these settings and this schedule; any other is replaced only when
    // asked, never silently kept or overwritten.
    let spec = TrainingSpec::new(&scenario, &layout, &schedule)?;
    let statuses = SeedStatuses::read(&dir, &spec, seeds);
    let done = statuses.done();
    if !done.is_empty() {
        eprintln!(
            "{}: seeds {done:?} are complete, skipping them",
            dir.display()
        );
    }
    let replaced = statuses.to_overwrite();
    if !replaced.is_empty() {
        let mut why: Vec<String> = statuses
            .stale()
            .iter()
            .map(|seed| format!("  seed {seed}: trained with other settings or another budget"))
            .collect();
        for (seed, reason) in statuses.damaged().into_iter().chain(statuses.foreign()) {
            why.push(format!("  seed {seed}: {reason}"));
        }
        anyhow::ensure!(
            args.force,
            "{}: seeds {replaced:?} exist and are not the model asked for; add --force to replace them, or give another --out:\n{}",
            dir.display(),
            why.join("\n")
        );
        eprintln!("{}: replacing seeds {replaced:?} (--force)", dir.display());
    }
    train_seeds(
        &scenario,
        &layout,
        agent,
        &schedule,
        &statuses.to_train(),
        &dir,
    )
}

/// Trains `seeds` of `agent` on `layout` into `dir`, in parallel: first
/// says how many seeds and steps and how long they should take here (from
/// a measured warm-up), then shows a bar per running seed and an overall
/// bar with the ETA.
pub(crate) fn train_seeds(
    scenario: &Scenario,
    layout: &Layout,
    agent: LearnedAgent,
    schedule: &Schedule,
    seeds: &[u64],
    dir: &Path,
) -> anyhow::Result<()> {
    if seeds.is_empty() {
        return Ok(());
    }
    let budget = schedule.total_budget();
    let total = budget * seeds.len() as u64;
    let at_once = seeds.len().min(rayon::current_num_threads()).max(1);
    let rate = warm_up_rate(scenario, layout, schedule)?;
    eprintln!(
        "training {} on {}: {} seed(s) × {} env steps = {} steps; about {} on {} thread(s) here ({:.0} steps/s per seed in a warm-up)",
        agent.name(),
        layout.name,
        seeds.len(),
        budget,
        total,
        duration_text(total as f64 / (rate * at_once as f64)),
        at_once,
        rate
    );
    let bars = Bars::new(true);
    let overall = bars.overall(
        total,
        "{prefix} [{bar:30}] {human_pos}/{human_len} steps, {per_sec}, ETA {eta}",
        format!("{} {} ({} seeds)", layout.name, agent.name(), seeds.len()),
    );
    let finished = AtomicUsize::new(0);
    seeds
        .par_iter()
        .map(|&seed| {
            let bar = bars.item(
                budget,
                "  seed {prefix:>3} [{bar:30}] {percent:>3}% {msg}",
                seed.to_string(),
            );
            let mut last = 0;
            let job = TrainJob {
                scenario,
                layout,
                agent,
                schedule: schedule.clone(),
                seed,
            };
            let meta = job.run(dir, |steps| {
                bar.set_position(steps);
                overall.inc(steps - last);
                last = steps;
            })?;
            bar.finish_with_message(format!(
                "overflow {:.2}, volume {:.0}, {:.0} s",
                meta.evaluation.mean(Metric::Overflow),
                meta.evaluation.mean(Metric::Volume),
                meta.wall_time_s
            ));
            finished.fetch_add(1, Ordering::Relaxed);
            Ok(())
        })
        .collect::<anyhow::Result<Vec<()>>>()?;
    overall.finish();
    eprintln!(
        "{}: trained {} seed(s) of {} on {}",
        dir.display(),
        finished.load(Ordering::Relaxed),
        agent.name(),
        layout.name
    );
    Ok(())
}

/// Env steps per second of one seed's training on this machine, from a
/// warm-up of one rollout batch per phase (nothing is written).
fn warm_up_rate(scenario: &Scenario, layout: &Layout, schedule: &Schedule) -> anyhow::Result<f64> {
    let batch = (scenario.file.ppo.num_envs * scenario.file.ppo.num_steps) as u64;
    let steps = (batch * schedule.phases.len() as u64).min(schedule.total_budget());
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let start = Instant::now();
    let trainer = Trainer::new(Arc::new(layout.clone()), config, &scenario.file.ppo, 0);
    trainer.train(&schedule.with_total_budget(steps), |_| {});
    Ok(steps as f64 / start.elapsed().as_secs_f64().max(1e-9))
}

/// `95 s`, `12 min`, `3.4 h`.
fn duration_text(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.0} s")
    } else if seconds < 7200.0 {
        format!("{:.0} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

/// `"0..15"` → 0, 1, …, 14; `"1,4,7"` → 1, 4, 7; at most
/// [`limits::MAX_POLICY_SEEDS`] seeds, none twice.
pub(crate) fn parse_seeds(text: &str) -> anyhow::Result<Vec<u64>> {
    let bad = || format!("--seeds `{text}`: use a range A..B (B excluded) or a list 1,4,7");
    let too_many = || {
        format!(
            "--seeds `{text}`: at most {} seeds at once",
            limits::MAX_POLICY_SEEDS
        )
    };
    let seeds: Vec<u64> = if let Some((a, b)) = text.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().with_context(bad)?,
            b.trim().parse().with_context(bad)?,
        );
        anyhow::ensure!(
            b.saturating_sub(a) <= limits::MAX_POLICY_SEEDS as u64,
            "{}",
            too_many()
        );
        (a..b).collect()
    } else {
        let seeds: Vec<u64> = text
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, _>>()
            .with_context(bad)?;
        anyhow::ensure!(seeds.len() <= limits::MAX_POLICY_SEEDS, "{}", too_many());
        let mut seen = std::collections::BTreeSet::new();
        if let Some(twice) = seeds.iter().find(|s| !seen.insert(**s)) {
            anyhow::bail!("--seeds `{text}`: seed {twice} is named twice");
        }
        seeds
    };
    anyhow::ensure!(!seeds.is_empty(), "{}", bad());
    Ok(seeds)
}

#[cfg(test)]
mod tests {
    use super::parse_seeds;

    #[test]
    fn seeds_parse_as_ranges_and_lists() {
        assert_eq!(parse_seeds("0..3").unwrap(), vec![0, 1, 2]);
        assert_eq!(parse_seeds("4, 9").unwrap(), vec![4, 9]);
        assert!(parse_seeds("3..3").is_err());
        assert!(parse_seeds("x").is_err());
        assert!(parse_seeds("1,1")
            .unwrap_err()
            .to_string()
            .contains("twice"));
        assert!(parse_seeds("0..18446744073709551615")
            .unwrap_err()
            .to_string()
            .contains("at most 1000"));
        assert_eq!(parse_seeds("5..1005").unwrap().len(), 1000);
    }
}
