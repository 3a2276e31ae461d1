use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use crate::agent::Baseline;
use crate::agent_kind::BaselineKind;
use crate::agent_kind::LearnedAgent;
use crate::evaluate::Evaluation;
use crate::metrics::{EpisodeMetrics, Metric};
use crate::ppo::artifacts::{read_meta, PolicyMeta, SeedFiles, TrainingSpec};
use crate::ppo::job::{checkpoint_evaluation, final_evaluation};
use crate::render::chart::{lines, LineSeries};
use crate::stats::summarize;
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

const BASELINES: [BaselineKind; 2] = [BaselineKind::GreedyHigh, BaselineKind::GreedyDual];

/// Shares of the budget at which the convergence table reads the
/// checkpoint curve; the last quarter is where a converged run is flat.
const CONVERGENCE_AT: [f64; 5] = [0.25, 0.5, 0.75, 0.875, 1.0];

/// Prints, per layout, the best, median and worst seed of each learned
/// agent (ranked by overflow rate, then volume) next to the rule-based
/// agents on the same evaluation episodes the seeds were scored on; then
/// the convergence table, and writes `<models>/<layout>/convergence.svg`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let episodes = scenario.file.ppo.eval_episodes;
    let mut out = String::new();
    for layout in &scenario.layouts {
        let layout_arc = Arc::new(layout.clone());
        let evaluation = final_evaluation(&scenario, layout_arc.clone(), config.clone());
        let checkpoints = checkpoint_evaluation(&scenario, layout_arc, config.clone());
        let mut rows: Vec<(String, Vec<f64>)> = BASELINES
            .iter()
            .map(|&kind| {
                let metrics = evaluation.run(&Baseline::new(kind), 0..episodes);
                (kind.name().to_string(), means(&metrics))
            })
            .collect();
        let mut curves: Vec<Convergence> = Vec::new();
        let mut notes: Vec<String> = Vec::new();
        for agent in LearnedAgent::ALL {
            let metas = finished_seeds(&policy_dir(&args.models, &layout.name, agent))?;
            if metas.is_empty() {
                continue;
            }
            let spec = TrainingSpec::new(&scenario, &agent.schedule(&scenario))?;
            let stale: Vec<u64> = metas
                .iter()
                .filter(|meta| !spec.matches(meta))
                .map(|meta| meta.seed)
                .collect();
            if !stale.is_empty() {
                notes.push(format!(
                    "{} seeds {stale:?} were trained with other settings than {}.",
                    agent.name(),
                    scenario.source
                ));
            }
            rows.extend(best_median_worst(agent, &metas));
            if metas.iter().all(|m| !m.checkpoints.is_empty()) {
                curves.push(Convergence {
                    agent,
                    seeds: metas.len(),
                    curve: mean_curve(&metas),
                    last_quarter_gain: last_quarter_gain(&metas),
                });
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
        for note in &notes {
            writeln!(out, "\nWarning: {note}")?;
            eprintln!("warning: {}: {note}", layout.name);
        }
        if !curves.is_empty() {
            let references: Vec<(String, f64)> = BASELINES
                .iter()
                .map(|&kind| {
                    let n = scenario.file.ppo.checkpoint_episodes;
                    let r = task_return(&checkpoints, &Baseline::new(kind), n);
                    (kind.name().to_string(), r)
                })
                .collect();
            write_convergence_table(&mut out, &curves, &references)?;
            let svg = convergence_svg(&layout.name, &curves, &references)?;
            let path = args.models.join(&layout.name).join("convergence.svg");
            crate::io::write_atomic(&path, svg.as_bytes())?;
            writeln!(out, "\nChart: `{}`.", path.display())?;
        }
    }
    print!("{out}");
    Ok(())
}

/// The finished seeds 0, 1, … of one agent, up to the first missing one.
fn finished_seeds(dir: &std::path::Path) -> anyhow::Result<Vec<PolicyMeta>> {
    let mut metas = Vec::new();
    for seed in 0.. {
        let files = SeedFiles::new(dir, seed);
        if !files.is_complete() {
            break;
        }
        metas.push(read_meta(&files.meta)?);
    }
    Ok(metas)
}

fn best_median_worst(agent: LearnedAgent, metas: &[PolicyMeta]) -> Vec<(String, Vec<f64>)> {
    let mut seeds: Vec<(u64, Vec<f64>)> = metas
        .iter()
        .map(|meta| {
            let values = COLUMNS
                .iter()
                .map(|(m, _, _)| {
                    meta.evaluation[m.name()]["mean"]
                        .as_f64()
                        .unwrap_or(f64::NAN)
                })
                .collect();
            (meta.seed, values)
        })
        .collect();
    seeds.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]).then(b.1[1].total_cmp(&a.1[1])));
    let n = seeds.len();
    [("best", 0), ("median", (n - 1) / 2), ("worst", n - 1)]
        .into_iter()
        .map(|(label, index)| {
            let (seed, values) = &seeds[index];
            (
                format!("{} {label} (seed {seed} of {n})", agent.name()),
                values.clone(),
            )
        })
        .collect()
}

/// One agent's checkpoint curve over its seeds.
struct Convergence {
    agent: LearnedAgent,
    seeds: usize,
    /// `(env steps, mean, standard error)` per checkpoint.
    curve: Vec<(f64, f64, f64)>,
    /// Mean and standard error over seeds of each seed's own gain from the
    /// checkpoint at 75% of the budget to the last: paired, so it is far
    /// less noisy than the difference of the two columns.
    last_quarter_gain: (f64, f64),
}

/// The index of the checkpoint nearest `share` of the budget (the last checkpoint is at 100%).
fn nearest_checkpoint(steps: &[f64], share: f64) -> Option<usize> {
    let end = *steps.last()?;
    (0..steps.len()).min_by(|&a, &b| {
        (steps[a] - share * end)
            .abs()
            .total_cmp(&(steps[b] - share * end).abs())
    })
}

fn last_quarter_gain(metas: &[PolicyMeta]) -> (f64, f64) {
    let s = summarize(metas.iter().map(|m| {
        let steps: Vec<f64> = m.checkpoints.iter().map(|c| c.env_steps as f64).collect();
        let at = |share| {
            nearest_checkpoint(&steps, share).map_or(f64::NAN, |k| m.checkpoints[k].task_return)
        };
        at(1.0) - at(0.75)
    }));
    (s.mean, s.se)
}

/// Mean ± standard error over seeds of the checkpoint task return, per
/// checkpoint (the seeds of one scenario share the checkpoint grid).
fn mean_curve(metas: &[PolicyMeta]) -> Vec<(f64, f64, f64)> {
    let points = metas.iter().map(|m| m.checkpoints.len()).min().unwrap_or(0);
    (0..points)
        .map(|k| {
            let s = summarize(metas.iter().map(|m| m.checkpoints[k].task_return));
            (metas[0].checkpoints[k].env_steps as f64, s.mean, s.se)
        })
        .collect()
}

fn write_convergence_table(
    out: &mut String,
    curves: &[Convergence],
    references: &[(String, f64)],
) -> anyhow::Result<()> {
    writeln!(
        out,
        "\nConvergence: task (phase-3) return per shift of the argmax policy on the \
         checkpoint episodes, mean ± SE over seeds, at shares of the budget; the last \
         column is each seed's own gain over the last quarter, mean ± SE.\n"
    )?;
    let shares: Vec<String> = CONVERGENCE_AT
        .iter()
        .map(|f| format!("{}%", f * 100.0))
        .collect();
    writeln!(out, "| agent | {} | gain 75% → 100% |", shares.join(" | "))?;
    writeln!(out, "|---|{}", "---:|".repeat(CONVERGENCE_AT.len() + 1))?;
    for Convergence {
        agent,
        seeds,
        curve,
        last_quarter_gain: (gain, gain_se),
    } in curves
    {
        let steps: Vec<f64> = curve.iter().map(|p| p.0).collect();
        let cells: Vec<String> = CONVERGENCE_AT
            .iter()
            .map(|&share| {
                let (_, mean, se) = nearest_checkpoint(&steps, share)
                    .map_or((0.0, f64::NAN, f64::NAN), |k| curve[k]);
                format!("{mean:.1} ± {se:.1}")
            })
            .collect();
        writeln!(
            out,
            "| {} ({} seeds) | {} | {gain:+.1} ± {gain_se:.1} |",
            agent.name(),
            seeds,
            cells.join(" | ")
        )?;
    }
    for (name, value) in references {
        let cell = format!("{value:.1}");
        writeln!(
            out,
            "| {name} | {} | |",
            vec![cell; CONVERGENCE_AT.len()].join(" | ")
        )?;
    }
    Ok(())
}

fn convergence_svg(
    layout: &str,
    curves: &[Convergence],
    references: &[(String, f64)],
) -> anyhow::Result<String> {
    let series: Vec<LineSeries> = curves
        .iter()
        .map(|c| LineSeries {
            name: format!("{} (mean ± SE of {} seeds)", c.agent.name(), c.seeds),
            points: c.curve.iter().map(|&(x, y, _)| (x, y)).collect(),
            err: Some(c.curve.iter().map(|&(_, y, se)| (y - se, y + se)).collect()),
        })
        .collect();
    lines(
        &format!("{layout}: argmax policy on the checkpoint episodes during training"),
        "environment steps",
        "task (phase-3) return per shift",
        &series,
        references,
    )
}

fn task_return(evaluation: &Evaluation, baseline: &Baseline, episodes: u64) -> f64 {
    let reward = &evaluation.config.reward;
    summarize(
        evaluation
            .run(baseline, 0..episodes)
            .iter()
            .map(|e| e.task_return(reward)),
    )
    .mean
}

fn means(episodes: &[EpisodeMetrics]) -> Vec<f64> {
    COLUMNS
        .iter()
        .map(|(m, _, _)| summarize(episodes.iter().map(|e| e.value(*m))).mean)
        .collect()
}
