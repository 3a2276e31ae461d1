//! The sizing walk (docs/sweep.md, "Enough shifts to decide"): walking up
//! the studied N, the recommendation is the largest N such that it and
//! every smaller N pass (layouts sharing an N must all pass); the first N
//! that fails or stays undecided stops the walk and is named. A layout
//! without a finished evaluation is undecided.

use serde::Serialize;

use crate::stats::nan_last;

use super::{Assessment, RaceSummary, TargetCheck, Verdict};

/// Where the sequential evaluation of one answer on one layout stands.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum EvaluationState {
    /// Tuning cells are missing: nothing is chosen yet.
    Untuned { missing_cells: usize },
    /// Stopped before a decision (a killed run or a shard): more shifts due.
    Unfinished { shifts: usize },
    /// Decided at a look, or undecided at the cap.
    Finished { assessment: Assessment },
}

impl EvaluationState {
    /// The verdict the sizing counts: an unfinished evaluation is undecided.
    pub fn verdict(&self) -> Verdict {
        match self {
            EvaluationState::Finished { assessment } => assessment.verdict,
            _ => Verdict::Undecided,
        }
    }

    pub fn assessment(&self) -> Option<&Assessment> {
        match self {
            EvaluationState::Finished { assessment } => Some(assessment),
            _ => None,
        }
    }

    pub fn is_finished(&self) -> bool {
        matches!(self, EvaluationState::Finished { .. })
    }
}

/// One answer of one agent on one layout (the answer is the caller's: the
/// sizing of one answer walks over its layouts).
#[derive(Debug, Clone, PartialEq)]
pub struct LayoutEvaluation {
    pub layout: String,
    pub containers: usize,
    /// The deployed seed (learned agents' deployed answer only).
    pub seed: Option<u64>,
    pub theta: Option<f64>,
    /// The race that chose the deployed policy (deployed answer only, when
    /// there was a choice).
    pub race: Option<RaceSummary>,
    /// Evaluation shifts stored.
    pub shifts: usize,
    pub state: EvaluationState,
}

/// The passing target closest to its limit at the recommended N.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Binding {
    pub layout: String,
    pub check: TargetCheck,
    /// The confidence level of its interval.
    pub level: f64,
}

/// The first studied N that does not pass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stop {
    pub containers: usize,
    pub layout: String,
    pub verdict: Verdict,
    /// The failing targets, or the undecided ones (empty when unfinished).
    pub checks: Vec<TargetCheck>,
    pub shifts: usize,
    pub finished: bool,
}

/// The sizing answer of one agent for one answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingVerdict {
    /// Largest recommended N; `None` when the smallest N does not pass.
    pub largest: Option<usize>,
    /// The layouts of that N.
    pub layouts: Vec<String>,
    pub binding: Option<Binding>,
    /// `None` when every studied layout passes.
    pub stop: Option<Stop>,
    /// Why the studied layouts end where they do, when every one passes
    /// (the sweep's growth says; `None` from [`recommend_size`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_end: Option<RangeEnd>,
}

/// Why the studied range of an answer that passes everywhere ends where it
/// does (docs/sweep.md, "Growing the range").
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "end", rename_all = "snake_case")]
pub enum RangeEnd {
    /// The study keeps to its listed layouts (`sizing.grow = false`).
    Listed,
    /// The next layout would pass `sizing.max_per_press`.
    Cap { max_per_press: usize },
    /// The next layout's inputs are missing.
    Missing {
        layout: String,
        /// E.g. `trained policies`.
        inputs: String,
        /// The command that makes them.
        command: String,
    },
}

/// Walks up the studied N (see the module rules).
pub fn recommend_size(evaluations: &[&LayoutEvaluation]) -> SizingVerdict {
    let mut sorted: Vec<&LayoutEvaluation> = evaluations.to_vec();
    sorted.sort_by(|a, b| {
        a.containers
            .cmp(&b.containers)
            .then_with(|| a.layout.cmp(&b.layout))
    });
    let mut verdict = SizingVerdict {
        largest: None,
        layouts: Vec::new(),
        binding: None,
        stop: None,
        range_end: None,
    };
    for group in sorted.chunk_by(|a, b| a.containers == b.containers) {
        let worst = group
            .iter()
            .max_by_key(|e| e.state.verdict())
            .expect("chunks are not empty");
        if worst.state.verdict() != Verdict::Pass {
            let checks = worst.state.assessment().map_or(Vec::new(), |a| {
                a.checks
                    .iter()
                    .filter(|c| c.verdict == a.verdict)
                    .copied()
                    .collect()
            });
            verdict.stop = Some(Stop {
                containers: worst.containers,
                layout: worst.layout.clone(),
                verdict: worst.state.verdict(),
                checks,
                shifts: worst.shifts,
                finished: worst.state.is_finished(),
            });
            break;
        }
        verdict.largest = Some(group[0].containers);
        verdict.layouts = group.iter().map(|e| e.layout.clone()).collect();
        verdict.binding = group
            .iter()
            .filter_map(|e| {
                let assessment = e.state.assessment()?;
                Some(Binding {
                    layout: e.layout.clone(),
                    check: *assessment.binding()?,
                    level: assessment.level,
                })
            })
            .min_by(|a, b| nan_last(a.check.margin(), b.check.margin()));
    }
    verdict
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decision::{Side, Target};
    use crate::stats::ConfidenceInterval;

    /// Collision steps ≤ 120: upper bound 110 passes, 130 does not.
    fn check(verdict: Verdict) -> TargetCheck {
        TargetCheck {
            target: Target::Collisions,
            limit: 120.0,
            estimate: 100.0,
            interval: ConfidenceInterval {
                lo: 90.0,
                hi: if verdict == Verdict::Pass {
                    110.0
                } else {
                    130.0
                },
            },
            verdict,
        }
    }

    fn evaluation(layout: &str, containers: usize, verdict: Verdict) -> LayoutEvaluation {
        assert_eq!(Target::Collisions.side(), Side::AtMost);
        LayoutEvaluation {
            layout: layout.into(),
            containers,
            seed: None,
            theta: None,
            race: None,
            shifts: 75,
            state: EvaluationState::Finished {
                assessment: Assessment {
                    shifts: 75,
                    level: 0.99,
                    checks: vec![check(verdict)],
                    verdict,
                },
            },
        }
    }

    #[test]
    fn a_layout_sharing_its_size_with_an_undecided_one_is_not_recommended() {
        let evaluations = [
            evaluation("7b1p", 7, Verdict::Pass),
            evaluation("8a", 8, Verdict::Pass),
            evaluation("8b", 8, Verdict::Undecided),
        ];
        let verdict = recommend_size(&evaluations.iter().collect::<Vec<_>>());
        assert_eq!(verdict.largest, Some(7));
        let stop = verdict.stop.as_ref().expect("N = 8 does not pass");
        assert_eq!((stop.containers, stop.layout.as_str()), (8, "8b"));
        assert_eq!(stop.verdict, Verdict::Undecided);
        assert_eq!(
            *stop,
            Stop {
                containers: 8,
                layout: "8b".into(),
                verdict: Verdict::Undecided,
                checks: vec![check(Verdict::Undecided)],
                shifts: 75,
                finished: true,
            }
        );
    }

    #[test]
    fn when_every_layout_passes_there_is_no_stop_and_the_binding_target_is_the_largest_ns() {
        let evaluations = [
            evaluation("7b1p", 7, Verdict::Pass),
            evaluation("12b1p", 12, Verdict::Pass),
        ];
        let verdict = recommend_size(&evaluations.iter().collect::<Vec<_>>());
        assert_eq!(
            verdict,
            SizingVerdict {
                largest: Some(12),
                layouts: vec!["12b1p".into()],
                binding: Some(Binding {
                    layout: "12b1p".into(),
                    check: check(Verdict::Pass),
                    level: 0.99,
                }),
                stop: None,
                range_end: None,
            }
        );
        assert_eq!(verdict.binding.as_ref().unwrap().layout, "12b1p");
    }
}
