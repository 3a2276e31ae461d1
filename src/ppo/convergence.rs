//! Whether training has levelled off: the checkpoint curves of an agent's
//! seeds, as a Markdown table and a chart.

use std::fmt::Write as _;

use super::artifacts::PolicyMeta;
use crate::agent_kind::LearnedAgent;
use crate::render::chart::{lines, LineSeries};
use crate::stats::summarize;

/// Shares of the budget at which the convergence table reads the
/// checkpoint curve; the last quarter is where a converged run is flat.
pub const CONVERGENCE_AT: [f64; 5] = [0.25, 0.5, 0.75, 0.875, 1.0];

/// The mean over seeds of the checkpoint task return at one checkpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    pub env_steps: f64,
    pub mean: f64,
    /// Standard error of the mean over seeds.
    pub se: f64,
}

/// One agent's checkpoint curve over its seeds.
pub struct Convergence {
    pub agent: LearnedAgent,
    pub seeds: usize,
    pub curve: Vec<CurvePoint>,
    /// Mean and standard error over seeds of each seed's own gain from the
    /// checkpoint at 75% of the budget to the last: paired, so it is far
    /// less noisy than the difference of the two columns.
    pub last_quarter_gain: (f64, f64),
}

impl Convergence {
    /// The curve of `agent`'s seeds; `None` unless every seed recorded
    /// checkpoints (seeds trained before they existed did not).
    pub fn of(agent: LearnedAgent, metas: &[PolicyMeta]) -> Option<Self> {
        metas
            .iter()
            .all(|m| !m.checkpoints.is_empty())
            .then(|| Self {
                agent,
                seeds: metas.len(),
                curve: mean_curve(metas),
                last_quarter_gain: last_quarter_gain(metas),
            })
    }
}

/// The index of the checkpoint nearest `share` of the budget (the last checkpoint is at 100%).
pub fn nearest_checkpoint(steps: &[f64], share: f64) -> Option<usize> {
    let end = *steps.last()?;
    (0..steps.len()).min_by(|&a, &b| {
        (steps[a] - share * end)
            .abs()
            .total_cmp(&(steps[b] - share * end).abs())
    })
}

/// Mean and standard error over seeds of each seed's gain in checkpoint
/// task return from 75% of its budget to the end.
pub fn last_quarter_gain(metas: &[PolicyMeta]) -> (f64, f64) {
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
pub fn mean_curve(metas: &[PolicyMeta]) -> Vec<CurvePoint> {
    let points = metas.iter().map(|m| m.checkpoints.len()).min().unwrap_or(0);
    (0..points)
        .map(|k| {
            let s = summarize(metas.iter().map(|m| m.checkpoints[k].task_return));
            CurvePoint {
                env_steps: metas[0].checkpoints[k].env_steps as f64,
                mean: s.mean,
                se: s.se,
            }
        })
        .collect()
}

/// The convergence table in Markdown (with a blank line before it): per
/// agent its curve at [`CONVERGENCE_AT`] and its last-quarter gain, then
/// the `references` (rule-based agents, one task return each).
pub fn convergence_table(
    curves: &[Convergence],
    references: &[(String, f64)],
) -> anyhow::Result<String> {
    let mut out = String::new();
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
        let steps: Vec<f64> = curve.iter().map(|p| p.env_steps).collect();
        let cells: Vec<String> = CONVERGENCE_AT
            .iter()
            .map(|&share| {
                let (mean, se) = nearest_checkpoint(&steps, share)
                    .map_or((f64::NAN, f64::NAN), |k| (curve[k].mean, curve[k].se));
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
    Ok(out)
}

/// The curves as an SVG chart, mean ± SE bands, with the `references` as
/// horizontal lines.
pub fn convergence_svg(
    layout: &str,
    curves: &[Convergence],
    references: &[(String, f64)],
) -> anyhow::Result<String> {
    let series: Vec<LineSeries> = curves
        .iter()
        .map(|c| LineSeries {
            name: format!("{} (mean ± SE of {} seeds)", c.agent.name(), c.seeds),
            points: c.curve.iter().map(|p| (p.env_steps, p.mean)).collect(),
            err: Some(
                c.curve
                    .iter()
                    .map(|p| (p.mean - p.se, p.mean + p.se))
                    .collect(),
            ),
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
