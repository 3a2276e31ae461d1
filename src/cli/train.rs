use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::Context;
use indicatif::ProgressBar;

use crate::agent_kind::LearnedAgent;
use crate::limits;
use crate::metrics::Metric;
use crate::ppo::artifacts::{policy_dir, PolicyMeta, TrainingSpec};
use crate::ppo::job::{train_seeds, TrainingPlan, TrainingProgress};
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
    crate::io::refuse_file_as_folder("--out", &dir, "the seeds' files")?;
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
        &TrainingBars::default(),
    )
}

/// Training's progress on stderr: the plan and its expected time in words,
/// then an overall bar with the ETA and a bar per running seed.
#[derive(Default)]
pub(crate) struct TrainingBars {
    drawn: Mutex<Option<DrawnBars>>,
}

/// The bars of one [`train_seeds`] call.
struct DrawnBars {
    group: Bars,
    overall: ProgressBar,
    budget: u64,
    seeds: BTreeMap<u64, ProgressBar>,
}

impl TrainingBars {
    fn with_drawn<T>(&self, draw: impl FnOnce(&mut DrawnBars) -> T) -> T {
        let mut drawn = self.drawn.lock().expect("no panic while drawing");
        draw(drawn.as_mut().expect("a training plan before its seeds"))
    }
}

impl TrainingProgress for TrainingBars {
    fn planned(&self, plan: &TrainingPlan) {
        eprintln!(
            "training {} on {}: {} seed(s) × {} env steps = {} steps; about {} on {} thread(s) here ({:.0} steps/s per seed in a warm-up)",
            plan.agent.name(),
            plan.layout,
            plan.seeds,
            plan.budget,
            plan.total_steps(),
            duration_text(plan.expected_seconds()),
            plan.at_once,
            plan.rate
        );
        let group = Bars::new(true);
        let overall = group.overall(
            plan.total_steps(),
            "{prefix} [{bar:30}] {human_pos}/{human_len} steps, {per_sec}, ETA {eta}",
            format!(
                "{} {} ({} seeds)",
                plan.layout,
                plan.agent.name(),
                plan.seeds
            ),
        );
        *self.drawn.lock().expect("no panic while drawing") = Some(DrawnBars {
            group,
            overall,
            budget: plan.budget,
            seeds: BTreeMap::new(),
        });
    }

    fn seed_started(&self, seed: u64) {
        self.with_drawn(|drawn| {
            let bar = drawn.group.item(
                drawn.budget,
                "  seed {prefix:>3} [{bar:30}] {percent:>3}% {msg}",
                seed.to_string(),
            );
            drawn.seeds.insert(seed, bar);
        });
    }

    fn seed_advanced(&self, seed: u64, steps: u64, new: u64) {
        self.with_drawn(|drawn| {
            drawn.seeds[&seed].set_position(steps);
            drawn.overall.inc(new);
        });
    }

    fn seed_finished(&self, seed: u64, meta: &PolicyMeta) {
        self.with_drawn(|drawn| {
            drawn.seeds[&seed].finish_with_message(format!(
                "overflow {:.2}, volume {:.0}, {:.0} s",
                meta.evaluation.mean(Metric::Overflow),
                meta.evaluation.mean(Metric::Volume),
                meta.wall_time_s
            ));
        });
    }

    fn finished(&self, plan: &TrainingPlan) {
        let drawn = self.drawn.lock().expect("no panic while drawing").take();
        if let Some(drawn) = &drawn {
            drawn.overall.finish();
        }
        eprintln!(
            "{}: trained {} seed(s) of {} on {}",
            plan.dir.display(),
            plan.seeds,
            plan.agent.name(),
            plan.layout
        );
    }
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
