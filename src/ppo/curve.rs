//! The learning-curve SVG written beside each trained seed.

use super::artifacts::PolicyMeta;
use super::trainer::UpdateLog;
use crate::render::chart::{lines, LineSeries};

/// Updates averaged in each point of the curve, to see the trend through
/// the noise of single rollouts.
const SMOOTHING: usize = 10;

/// Mean episode return against environment steps, one series per phase
/// (each phase has its own reward, so their levels differ), and the
/// checkpoints' deterministic task return across all phases.
pub fn learning_curve_svg(meta: &PolicyMeta, log: &[UpdateLog]) -> anyhow::Result<String> {
    let mut series: Vec<LineSeries> = Vec::new();
    for phase in 1..=log.iter().map(|r| r.phase).max().unwrap_or(0) {
        let rows: Vec<&UpdateLog> = log.iter().filter(|r| r.phase == phase).collect();
        let Some(first) = rows.first() else {
            // A phase of no update (a budget too small to reach it) has no curve.
            continue;
        };
        let points = rows
            .chunks(SMOOTHING)
            .filter_map(|chunk| {
                let returns: Vec<f64> = chunk
                    .iter()
                    .map(|r| r.episode_return)
                    .filter(|x| x.is_finite())
                    .collect();
                // Updates in which no episode ended have no return to plot.
                (!returns.is_empty()).then(|| {
                    let mean = returns.iter().sum::<f64>() / returns.len() as f64;
                    (chunk[chunk.len() - 1].env_steps as f64, mean)
                })
            })
            .collect();
        series.push(LineSeries {
            name: format!("phase {phase} (reward {})", first.reward_phase),
            points,
            err: None,
        });
    }
    if !meta.checkpoints.is_empty() {
        series.push(LineSeries {
            name: "argmax policy, task (phase-3) reward, checkpoints".into(),
            points: meta
                .checkpoints
                .iter()
                .map(|c| (c.env_steps as f64, c.task_return))
                .collect(),
            err: None,
        });
    }
    lines(
        &format!(
            "{} {} seed {} on {}: learning curve",
            meta.agent, meta.layout, meta.seed, meta.scenario
        ),
        "environment steps",
        &format!("mean episode return (mean of {SMOOTHING} rollouts)"),
        &series,
        &[],
    )
}
