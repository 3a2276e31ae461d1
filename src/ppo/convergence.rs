//! Whether training has levelled off: the checkpoint curves of an agent's
//! seeds, as a Markdown table and a chart.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::artifacts::PolicyMeta;
use crate::agent_kind::LearnedAgent;
use crate::render::chart::{lines, LineSeries};
use crate::render::markdown::{table, Align, Rule};
use crate::stats::{summarize, t_interval, ConfidenceInterval};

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
    pub verdict: ConvergenceVerdict,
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
                verdict: ConvergenceVerdict::of(GainFigures::of(metas)),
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

/// Each seed's gain in checkpoint task return from 75% of its budget to
/// the end; `NaN` when the checkpoint nearest 75% is the last one (too few
/// checkpoints to tell).
fn seed_gains(metas: &[PolicyMeta]) -> Vec<f64> {
    metas
        .iter()
        .map(|m| {
            let steps: Vec<f64> = m.checkpoints.iter().map(|c| c.env_steps as f64).collect();
            match nearest_checkpoint(&steps, 0.75) {
                Some(k) if k + 1 < steps.len() => {
                    m.checkpoints[steps.len() - 1].task_return - m.checkpoints[k].task_return
                }
                _ => f64::NAN,
            }
        })
        .collect()
}

/// Mean and standard error over seeds of each seed's gain in checkpoint
/// task return from 75% of its budget to the end.
pub fn last_quarter_gain(metas: &[PolicyMeta]) -> (f64, f64) {
    let s = summarize(seed_gains(metas));
    (s.mean, s.se)
}

/// A gain over the last quarter within this share of the final return
/// (either way) is too small to matter: the run has levelled off.
pub const LEVELLED_OFF_SHARE: f64 = 0.05;

/// Whether a set of seeds' returns had stopped changing by the end of
/// training, judged on the 95% interval of their last-quarter gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConvergenceVerdict {
    /// The whole interval within ±[`LEVELLED_OFF_SHARE`] of the final return.
    LevelledOff,
    /// The whole interval above 0 (and not levelled off): more training
    /// would likely help.
    StillRising,
    /// The whole interval below 0 (and not levelled off).
    Falling,
    /// The interval is too wide to tell.
    Undecided,
    /// A seed has no checkpoint curve (trained before curves existed), or
    /// there are fewer than two seeds.
    NoCurve,
}

impl ConvergenceVerdict {
    /// The verdict of a set of seeds' figures, if they have any.
    pub fn of(figures: Option<GainFigures>) -> Self {
        figures.map_or(ConvergenceVerdict::NoCurve, |f| f.verdict())
    }

    pub fn text(self) -> &'static str {
        match self {
            ConvergenceVerdict::LevelledOff => "levelled off",
            ConvergenceVerdict::StillRising => "still rising",
            ConvergenceVerdict::Falling => "falling",
            ConvergenceVerdict::Undecided => "not settled",
            ConvergenceVerdict::NoCurve => "no curve",
        }
    }
}

/// How the seeds of one agent on one layout ended their training: what a
/// sweep records of the policies it evaluates, for its report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingConvergence {
    pub layout: String,
    pub agent: LearnedAgent,
    pub seeds: usize,
    /// Env steps per seed (the most of any seed), as the seeds record them.
    pub env_steps: u64,
    /// The fewest of any seed (absent in stores recorded before it was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fewest_env_steps: Option<u64>,
    /// `None` with [`ConvergenceVerdict::NoCurve`].
    pub figures: Option<GainFigures>,
    pub verdict: ConvergenceVerdict,
}

/// The checkpoint task returns behind a [`ConvergenceVerdict`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainFigures {
    /// Mean and standard error over seeds of the last checkpoint's return.
    pub final_return: f64,
    pub final_return_se: f64,
    /// Mean over seeds of the last-quarter gain, and its 95% interval.
    pub gain: f64,
    pub gain_lo: f64,
    pub gain_hi: f64,
}

impl TrainingConvergence {
    pub fn of(layout: &str, agent: LearnedAgent, metas: &[PolicyMeta]) -> Self {
        let figures = GainFigures::of(metas);
        Self {
            layout: layout.to_string(),
            agent,
            seeds: metas.len(),
            env_steps: metas.iter().map(|m| m.env_steps).max().unwrap_or(0),
            fewest_env_steps: metas.iter().map(|m| m.env_steps).min(),
            figures,
            verdict: ConvergenceVerdict::of(figures),
        }
    }
}

impl TrainingConvergence {
    /// The fewest env steps any of the seeds was trained for.
    pub fn fewest(&self) -> u64 {
        self.fewest_env_steps.unwrap_or(self.env_steps)
    }

    /// The env steps per seed: one number, or the fewest to the most.
    pub fn steps_text(&self) -> String {
        match self.fewest() {
            fewest if fewest == self.env_steps => fewest.to_string(),
            fewest => format!("{fewest} to {}", self.env_steps),
        }
    }
}

impl GainFigures {
    /// `None` unless there are two seeds or more, each with a curve.
    pub fn of(metas: &[PolicyMeta]) -> Option<Self> {
        let curved = metas.len() >= 2 && metas.iter().all(|m| !m.checkpoints.is_empty());
        let last = summarize(
            metas
                .iter()
                .filter_map(|m| m.checkpoints.last().map(|c| c.task_return)),
        );
        let gains = seed_gains(metas);
        let ConfidenceInterval { lo, hi } = t_interval(&gains, 0.95);
        (curved && lo.is_finite() && hi.is_finite()).then(|| GainFigures {
            final_return: last.mean,
            final_return_se: last.se,
            gain: summarize(gains).mean,
            gain_lo: lo,
            gain_hi: hi,
        })
    }

    pub fn verdict(&self) -> ConvergenceVerdict {
        let tolerance = LEVELLED_OFF_SHARE * self.final_return.abs();
        if -tolerance <= self.gain_lo && self.gain_hi <= tolerance {
            ConvergenceVerdict::LevelledOff
        } else if self.gain_lo > 0.0 {
            ConvergenceVerdict::StillRising
        } else if self.gain_hi < 0.0 {
            ConvergenceVerdict::Falling
        } else {
            ConvergenceVerdict::Undecided
        }
    }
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
         checkpoint episodes, mean ± SE over seeds, at shares of the budget; then each \
         seed's own gain over the last quarter, mean ± SE, and what its 95% interval says \
         (levelled off: within ±5% of the final return).\n"
    )?;
    let header: Vec<String> = std::iter::once("agent".to_string())
        .chain(CONVERGENCE_AT.iter().map(|f| format!("{}%", f * 100.0)))
        .chain(["gain 75% → 100%".to_string(), "returns".to_string()])
        .collect();
    let aligns: Vec<Align> = std::iter::once(Align::Default)
        .chain([Align::Right; CONVERGENCE_AT.len() + 1])
        .chain([Align::Default])
        .collect();
    let curve_rows = curves.iter().map(|c| {
        let (gain, gain_se) = c.last_quarter_gain;
        let steps: Vec<f64> = c.curve.iter().map(|p| p.env_steps).collect();
        let at_shares = CONVERGENCE_AT.iter().map(|&share| {
            let (mean, se) = nearest_checkpoint(&steps, share)
                .map_or((f64::NAN, f64::NAN), |k| (c.curve[k].mean, c.curve[k].se));
            format!("{mean:.1} ± {se:.1}")
        });
        std::iter::once(format!("{} ({} seeds)", c.agent.name(), c.seeds))
            .chain(at_shares)
            .chain([
                format!("{gain:+.1} ± {gain_se:.1}"),
                c.verdict.text().to_string(),
            ])
            .collect::<Vec<String>>()
    });
    // A rule-based agent has one return and no curve: the same figure at
    // every share, and no gain or verdict.
    let reference_rows = references.iter().map(|(name, value)| {
        std::iter::once(name.clone())
            .chain(CONVERGENCE_AT.map(|_| format!("{value:.1}")))
            .chain([String::new(), String::new()])
            .collect::<Vec<String>>()
    });
    let rows: Vec<Vec<String>> = curve_rows.chain(reference_rows).collect();
    writeln!(out, "{}", table(&header, &rows, Rule::Aligned(&aligns)))?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ppo::trainer::Checkpoint;

    /// A seed whose checkpoints every 1000 env steps score `returns`.
    fn seed(returns: &[f64]) -> PolicyMeta {
        let mut meta: PolicyMeta = serde_json::from_value(serde_json::json!({
            "format": "bunkerlab-policy-v1", "crate_version": "0", "scenario": "test",
            "training_hash": "", "layout": "2b1p", "containers": [], "observation_size": 0,
            "agent": "ppo-cl", "seed": 0, "schedule": null, "hyperparameters": null,
            "env_steps": 1000 * (returns.len() as u64 - 1), "wall_time_s": 0.0, "evaluation": {},
        }))
        .unwrap();
        meta.checkpoints = returns
            .iter()
            .enumerate()
            .map(|(k, &task_return)| Checkpoint {
                env_steps: 1000 * k as u64,
                phase: 1,
                task_return,
                overflow_rate: 0.0,
                hits_hi: 0.0,
                hits_lo: 0.0,
            })
            .collect();
        meta
    }

    fn verdict(seeds: &[&[f64]]) -> ConvergenceVerdict {
        let metas: Vec<PolicyMeta> = seeds.iter().map(|r| seed(r)).collect();
        TrainingConvergence::of("2b1p", LearnedAgent::PpoCl, &metas).verdict
    }

    #[test]
    fn the_last_quarter_gain_decides_whether_returns_levelled_off() {
        // Checkpoints at 0..4000: the gain is the return at 4000 minus that at 3000.
        let flat: [&[f64]; 3] = [
            &[0.0, 20.0, 39.0, 40.0, 40.5],
            &[0.0, 20.0, 39.0, 40.0, 40.0],
            &[0.0, 20.0, 39.0, 40.0, 39.8],
        ];
        assert_eq!(verdict(&flat), ConvergenceVerdict::LevelledOff);
        let rising: [&[f64]; 3] = [
            &[0.0, 10.0, 20.0, 30.0, 40.0],
            &[0.0, 10.0, 20.0, 30.0, 41.0],
            &[0.0, 10.0, 20.0, 30.0, 39.0],
        ];
        assert_eq!(verdict(&rising), ConvergenceVerdict::StillRising);
        let falling: [&[f64]; 3] = [
            &[0.0, 10.0, 20.0, 40.0, 30.0],
            &[0.0, 10.0, 20.0, 40.0, 31.0],
            &[0.0, 10.0, 20.0, 40.0, 29.0],
        ];
        assert_eq!(verdict(&falling), ConvergenceVerdict::Falling);
        let noisy: [&[f64]; 3] = [
            &[0.0, 10.0, 20.0, 40.0, 50.0],
            &[0.0, 10.0, 20.0, 40.0, 30.0],
            &[0.0, 10.0, 20.0, 40.0, 42.0],
        ];
        assert_eq!(verdict(&noisy), ConvergenceVerdict::Undecided);
        // One seed, or checkpoints too sparse for a 75% point before the last.
        assert_eq!(verdict(&flat[..1]), ConvergenceVerdict::NoCurve);
        assert_eq!(
            verdict(&[&[0.0, 40.0], &[0.0, 41.0]]),
            ConvergenceVerdict::NoCurve
        );
        assert_eq!(verdict(&[&[], &[]]), ConvergenceVerdict::NoCurve);
    }

    #[test]
    fn the_figures_are_the_seeds_final_return_and_gain_with_a_t_interval() {
        let metas = [
            seed(&[0.0, 1.0, 2.0, 30.0, 40.0]),
            seed(&[0.0, 1.0, 2.0, 30.0, 44.0]),
        ];
        let figures = TrainingConvergence::of("2b1p", LearnedAgent::PpoCl, &metas)
            .figures
            .unwrap();
        // Gains 10 and 14: mean 12, SE 2, t(0.975, 1) = 12.706.
        assert_eq!((figures.final_return, figures.final_return_se), (42.0, 2.0));
        assert_eq!(figures.gain, 12.0);
        assert!(
            (figures.gain_lo - (12.0 - 12.7062 * 2.0)).abs() < 1e-3,
            "{figures:?}"
        );
        assert!(
            (figures.gain_hi - (12.0 + 12.7062 * 2.0)).abs() < 1e-3,
            "{figures:?}"
        );
    }
}
