//! The trained seeds of a layout against the rule-based agents, with their
//! convergence: what `bunkerlab models` prints.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::artifacts::{policy_dir, PolicyMeta, TrainingSpec};
use super::convergence::{convergence_svg, convergence_table, Convergence};
use super::job::{checkpoint_evaluation, final_evaluation};
use super::seeds::{rank_by_operation, SeedStatuses};
use crate::agent::Baseline;
use crate::agent_kind::{BaselineKind, LearnedAgent};
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::metrics::{EpisodeMetrics, Metric};
use crate::render::markdown::{table, Align, Rule};
use crate::scenario::Scenario;
use crate::sim::EnvConfig;
use crate::stats::summarize;

/// The columns of the table, as (metric, header); each metric is shown at
/// its descriptor's decimals ([`Metric::info`]), as in the reports.
const COLUMNS: [(Metric, &str); 6] = [
    (Metric::Overflow, "overflow rate"),
    (Metric::Volume, "volume"),
    (Metric::Collisions, "collisions"),
    (Metric::SafetyPct, "safety %"),
    (Metric::HitsHi, "higher-peak hits"),
    (Metric::HitsLo, "lower-peak hits"),
];

const BASELINES: [BaselineKind; 2] = [BaselineKind::GreedyHigh, BaselineKind::GreedyDual];

/// A row of the table: an agent, or one seed of a learned agent, with the
/// means of the [`COLUMNS`].
struct Row {
    name: String,
    values: Vec<f64>,
}

/// One layout: the rule-based agents, then the best, median and worst seed
/// of each learned agent ([`rank_by_operation`]), all on the evaluation
/// episodes the seeds were scored on; and the learned agents' convergence.
pub struct LayoutComparison {
    layout: String,
    containers: usize,
    episodes: u64,
    rows: Vec<Row>,
    /// Learned agents whose seeds were trained with other settings than the
    /// scenario's, one sentence each.
    pub notes: Vec<String>,
    /// The learned agents with no finished seed, and where they were
    /// looked for: they are not in the table.
    pub without_seeds: Vec<(LearnedAgent, PathBuf)>,
    curves: Vec<Convergence>,
    /// The rule-based agents' task return on the checkpoint episodes.
    references: Vec<(String, f64)>,
}

impl LayoutComparison {
    /// Evaluates the rule-based agents and reads the finished seeds 0, 1, …
    /// of each learned agent under `models`; an agent without seeds is left out.
    pub fn compute(
        scenario: &Scenario,
        config: Arc<EnvConfig>,
        layout: &Layout,
        models: &Path,
    ) -> anyhow::Result<Self> {
        let episodes = scenario.file.ppo.eval_episodes;
        let layout_arc = Arc::new(layout.clone());
        let evaluation = final_evaluation(scenario, layout_arc.clone(), config.clone());
        let mut rows: Vec<Row> = BASELINES
            .iter()
            .map(|&kind| Row {
                name: kind.name().to_string(),
                values: means(&evaluation.run(&Baseline::new(kind), 0..episodes)),
            })
            .collect();
        let mut curves = Vec::new();
        let mut notes = Vec::new();
        let mut without_seeds = Vec::new();
        for agent in LearnedAgent::ALL {
            let spec = TrainingSpec::new(scenario, layout, &agent.schedule(scenario))?;
            let dir = policy_dir(models, &layout.name, agent);
            let statuses = SeedStatuses::read_finished(&dir, &spec);
            let stale = statuses.stale();
            for (seed, why) in statuses.damaged() {
                notes.push(format!(
                    "{} seed {seed} is left out, its files are damaged: {why}; retrain it with `bunkerlab train{} --layout {} --agent {} --seeds {seed}`.",
                    agent.name(),
                    scenario.scenario_flag(),
                    layout.name,
                    agent.name()
                ));
            }
            for (seed, why) in statuses.foreign() {
                notes.push(format!("{} seed {seed} is left out: {why}.", agent.name()));
            }
            let metas = statuses.into_finished();
            let Some(range) = rank_by_operation(&metas) else {
                without_seeds.push((agent, dir));
                continue;
            };
            if !stale.is_empty() {
                notes.push(format!(
                    "{} seeds {stale:?} were trained with other settings than {}.",
                    agent.name(),
                    scenario.source
                ));
            }
            let n = metas.len();
            for (label, meta) in [
                ("best", range.best),
                ("median", range.median),
                ("worst", range.worst),
            ] {
                rows.push(Row {
                    name: format!("{} {label} (seed {} of {n})", agent.name(), meta.seed),
                    values: seed_values(meta),
                });
            }
            curves.extend(Convergence::of(agent, &metas));
        }
        let references = if curves.is_empty() {
            Vec::new()
        } else {
            let checkpoints = checkpoint_evaluation(scenario, layout_arc, config);
            let n = scenario.file.ppo.checkpoint_episodes;
            BASELINES
                .iter()
                .map(|&kind| {
                    let r = task_return(&checkpoints, &Baseline::new(kind), n);
                    (kind.name().to_string(), r)
                })
                .collect()
        };
        Ok(Self {
            layout: layout.name.clone(),
            containers: layout.len(),
            episodes,
            rows,
            notes,
            without_seeds,
            curves,
            references,
        })
    }

    /// The table in Markdown under a heading, the notes as warnings, and
    /// the convergence table when there are curves.
    pub fn markdown(&self) -> anyhow::Result<String> {
        let mut out = String::new();
        writeln!(
            out,
            "\n### {} ({} containers), {} evaluation episodes\n",
            self.layout, self.containers, self.episodes
        )?;
        let header: Vec<&str> = ["agent"]
            .into_iter()
            .chain(COLUMNS.map(|(_, header)| header))
            .collect();
        let aligns: Vec<Align> = [Align::Default]
            .into_iter()
            .chain(COLUMNS.map(|_| Align::Right))
            .collect();
        let rows: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|Row { name, values }| {
                let cells = values.iter().zip(COLUMNS).map(|(v, (metric, _))| {
                    let decimals = metric.info().decimals;
                    format!("{v:.decimals$}")
                });
                std::iter::once(name.clone()).chain(cells).collect()
            })
            .collect();
        writeln!(out, "{}", table(&header, &rows, Rule::Aligned(&aligns)))?;
        for note in &self.notes {
            writeln!(out, "\nWarning: {note}")?;
        }
        if !self.curves.is_empty() {
            out.push_str(&convergence_table(&self.curves, &self.references)?);
        }
        Ok(out)
    }

    /// The convergence chart, when there are curves.
    pub fn convergence_svg(&self) -> anyhow::Result<Option<String>> {
        if self.curves.is_empty() {
            return Ok(None);
        }
        convergence_svg(&self.layout, &self.curves, &self.references).map(Some)
    }
}

fn seed_values(meta: &PolicyMeta) -> Vec<f64> {
    COLUMNS
        .iter()
        .map(|&(metric, _)| meta.evaluation.mean(metric))
        .collect()
}

fn means(episodes: &[EpisodeMetrics]) -> Vec<f64> {
    COLUMNS
        .iter()
        .map(|(m, _)| summarize(episodes.iter().map(|e| e.value(*m))).mean)
        .collect()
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
