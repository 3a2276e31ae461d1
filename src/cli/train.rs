use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Context;
use rayon::prelude::*;

use crate::agent_kind::LearnedAgent;
use crate::limits;
use crate::metrics::Metric;
use crate::ppo::artifacts::{policy_dir, TrainingSpec};
use crate::ppo::job::TrainJob;
use crate::ppo::seeds::SeedStatuses;
use crate::progress::Bars;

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
    /// Output folder (default: models/<layout>/<agent>).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let layout = scenario.layout(&args.layout)?;
    let agent = LearnedAgent::from_name(&args.agent)
        .with_context(|| format!("unknown agent `{}`: use naive-ppo or ppo-cl", args.agent))?;
    let seeds = parse_seeds(&args.seeds)?;
    let mut schedule = agent.schedule(&scenario);
    if let Some(budget) = args.budget {
        // One rollout batch per phase at least, or a phase would see no update.
        let batch = (scenario.file.ppo.num_envs * scenario.file.ppo.num_steps) as u64;
        let least = batch * schedule.phases.len() as u64;
        anyhow::ensure!(
            (least..=limits::MAX_TRAINING_STEPS).contains(&budget),
            "--budget {budget}: must be from {least} (one batch of {batch} steps for each of the {} phases) to {}",
            schedule.phases.len(),
            limits::MAX_TRAINING_STEPS
        );
        schedule = schedule.with_total_budget(budget);
    }
    let dir = args
        .out
        .unwrap_or_else(|| policy_dir(Path::new("models"), &layout.name, agent));
    crate::io::check_writable(&dir.join("seed.json"))
        .with_context(|| format!("--out {}", dir.display()))?;
    // A finished seed counts only if it was trained with these settings and
    // this schedule; one from other settings is retrained, not silently kept.
    let spec = TrainingSpec::new(&scenario, &schedule)?;
    let statuses = SeedStatuses::read(&dir, &spec, seeds);
    let done = statuses.done();
    let stale = statuses.stale();
    let pending = statuses.to_train();
    if !done.is_empty() {
        eprintln!(
            "{}: seeds {done:?} are complete, skipping them",
            dir.display()
        );
    }
    if !stale.is_empty() {
        eprintln!(
            "{}: seeds {stale:?} were trained with other settings or another budget; retraining them",
            dir.display()
        );
    }
    for (seed, why) in statuses.damaged() {
        eprintln!("warning: seed {seed} is damaged, retraining it: {why}");
    }
    let budget = schedule.total_budget();
    let bars = Bars::new(true);
    let overall = bars.overall(
        budget * pending.len() as u64,
        "{prefix} [{bar:30}] {human_pos}/{human_len} steps, {per_sec}, ETA {eta}",
        format!("{} {} ({} seeds)", layout.name, agent.name(), pending.len()),
    );
    let finished = AtomicUsize::new(0);
    pending
        .par_iter()
        .map(|&seed| {
            let bar = bars.item(
                budget,
                "  seed {prefix:>3} [{bar:30}] {percent:>3}% {msg}",
                seed.to_string(),
            );
            let mut last = 0;
            let job = TrainJob {
                scenario: &scenario,
                layout: &layout,
                agent,
                schedule: schedule.clone(),
                seed,
            };
            let meta = job.run(&dir, |steps| {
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
