use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use crate::agent::{Baseline, BaselineKind};
use crate::metrics::{summarize, EpisodeMetrics, Metric};
use crate::ppo::artifacts::{read_meta, SeedFiles};
use crate::ppo::job::final_evaluation;
use crate::ppo::LearnedAgent;
use crate::sim::EnvConfig;
use crate::sweep::run::policy_dir;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Where the trained policies live.
    #[arg(long, default_value = "models")]
    models: PathBuf,
}

/// The columns of the table, as (metric, header, decimals).
const COLUMNS: [(Metric, &str, usize); 6] = [
    (Metric::Overflow, "overflow rate", 2),
    (Metric::Volume, "volume", 0),
    (Metric::Collisions, "collisions", 1),
    (Metric::SafetyPct, "safety %", 2),
    (Metric::HitsHi, "higher-peak hits", 1),
    (Metric::HitsLo, "lower-peak hits", 1),
];

/// Prints, per layout, the best, median and worst seed of each learned
/// agent (ranked by overflow rate, then volume) next to the rule-based
/// agents on the same evaluation episodes the seeds were scored on.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let config = Arc::new(EnvConfig::from_scenario(&scenario, scenario.variant(None)?));
    let episodes = scenario.file.ppo.eval_episodes;
    let mut out = String::new();
    for layout in &scenario.layouts {
        let evaluation = final_evaluation(&scenario, Arc::new(layout.clone()), config.clone());
        let mut rows: Vec<(String, Vec<f64>)> = Vec::new();
        for kind in [BaselineKind::GreedyHigh, BaselineKind::GreedyDual] {
            let metrics = evaluation.run(&Baseline::new(kind), 0..episodes);
            rows.push((kind.name().to_string(), means(&metrics)));
        }
        for agent in LearnedAgent::ALL {
            let dir = policy_dir(&args.models, &layout.name, agent);
            let mut seeds: Vec<(u64, Vec<f64>)> = Vec::new();
            for seed in 0.. {
                let files = SeedFiles::new(&dir, seed);
                if !files.is_complete() {
                    break;
                }
                let meta = read_meta(&files.meta)?;
                let values = COLUMNS
                    .iter()
                    .map(|(m, _, _)| {
                        meta.evaluation[m.name()]["mean"]
                            .as_f64()
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                seeds.push((seed, values));
            }
            if seeds.is_empty() {
                continue;
            }
            seeds.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]).then(b.1[1].total_cmp(&a.1[1])));
            let n = seeds.len();
            for (label, index) in [("best", 0), ("median", (n - 1) / 2), ("worst", n - 1)] {
                let (seed, values) = &seeds[index];
                rows.push((
                    format!("{} {label} (seed {seed} of {n})", agent.name()),
                    values.clone(),
                ));
            }
        }
        writeln!(
            out,
            "\n### {} ({} containers), {episodes} evaluation episodes\n",
            layout.name,
            layout.len()
        )?;
        writeln!(out, "| agent | {} |", COLUMNS.map(|c| c.1).join(" | "))?;
        writeln!(out, "|---|{}", "---:|".repeat(COLUMNS.len()))?;
        for (name, values) in rows {
            let cells: Vec<String> = values
                .iter()
                .zip(COLUMNS)
                .map(|(v, (_, _, d))| format!("{v:.d$}"))
                .collect();
            writeln!(out, "| {name} | {} |", cells.join(" | "))?;
        }
    }
    print!("{out}");
    Ok(())
}

fn means(episodes: &[EpisodeMetrics]) -> Vec<f64> {
    COLUMNS
        .iter()
        .map(|(m, _, _)| summarize(episodes.iter().map(|e| e.value(*m))).mean)
        .collect()
}
