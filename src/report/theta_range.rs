//! The override thresholds the tuning shifts cannot tell from θ\*
//! (docs/sweep.md, "Thresholds alike θ\*"): θ\* is one point of a choice
//! that is often flat, and a plant that sees 0.05–0.20 perform alike knows
//! the exact value matters little.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::agent_kind::SweepAgent;
use crate::decision::{difference, Pairing, Target};
use crate::report::sizing::AgentSizing;
use crate::rng::derive_seed;
use crate::scenario::Scenario;
use crate::stats::CONFIDENCE_LEVEL;
use crate::sweep::{Answer, EpisodeRecord, Stage};

/// The θ around θ\* whose paired difference from it on the binding target
/// contains 0, for one override agent on one layout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThetaRange {
    pub layout: String,
    pub agent: SweepAgent,
    pub theta_star: f64,
    /// The target the comparison is on: the binding one of the deployed
    /// evaluation at that layout.
    pub target: Target,
    /// The lowest and highest θ of the unbroken run of alike θ around θ\*
    /// in the grid.
    pub alike: (f64, f64),
    /// The fewest common tuning shifts any comparison of the run had.
    pub shifts: usize,
}

impl ThetaRange {
    /// E.g. `0.05–0.20`, or θ\* alone when no other θ is alike.
    pub fn text(&self) -> String {
        if self.alike.0 == self.alike.1 {
            format!("{:.2}", self.alike.0)
        } else {
            format!("{:.2}–{:.2}", self.alike.0, self.alike.1)
        }
    }
}

/// A tuning episode's place among the common shifts: its seed and facility seed.
type ShiftKey = (u64, u64);

/// One θ's tuning and race shifts, by their place.
type ThetaShifts<'a> = BTreeMap<ShiftKey, &'a EpisodeRecord>;

/// Every override agent's θ range per layout of `sizing`'s deployed
/// answers, from `records` (every stage of one variant): the tuning and race
/// shifts, which every θ of a seed ran on the same facility seeds.
pub(crate) fn theta_ranges(
    scenario: &Scenario,
    records: &[&EpisodeRecord],
    sizing: &[AgentSizing],
) -> Vec<ThetaRange> {
    let mut by_theta: BTreeMap<(&str, SweepAgent), BTreeMap<u64, ThetaShifts>> = BTreeMap::new();
    for record in records {
        let cell = &record.cell;
        let Some(theta) = cell.theta else { continue };
        if !matches!(cell.stage, Stage::Tuning | Stage::Race(_)) {
            continue;
        }
        by_theta
            .entry((cell.layout.as_str(), cell.agent))
            .or_default()
            .entry(theta.to_bits())
            .or_default()
            .insert((cell.seed, record.shift_seed), record);
    }
    let mut ranges = Vec::new();
    for answer in sizing.iter().filter(|s| s.answer == Answer::Deployed) {
        for evaluation in &answer.evaluations {
            let (Some(theta_star), Some(thetas)) = (
                evaluation.theta,
                by_theta.get(&(evaluation.layout.as_str(), answer.agent)),
            ) else {
                continue;
            };
            let target = evaluation
                .state
                .assessment()
                .and_then(|a| a.binding())
                .map_or(Target::Overflow, |c| c.target);
            let stream = format!("theta-range/{}/{}", evaluation.layout, answer.agent);
            if let Some(range) = alike_run(scenario, &stream, thetas, theta_star, target) {
                ranges.push(ThetaRange {
                    layout: evaluation.layout.clone(),
                    agent: answer.agent,
                    theta_star,
                    target,
                    alike: range.0,
                    shifts: range.1,
                });
            }
        }
    }
    ranges
}

/// The unbroken run of θ around `theta_star` (θ ascending) alike it on
/// `target`, and the fewest common shifts of its comparisons.
fn alike_run(
    scenario: &Scenario,
    stream: &str,
    thetas: &BTreeMap<u64, ThetaShifts>,
    theta_star: f64,
    target: Target,
) -> Option<((f64, f64), usize)> {
    let mut grid: Vec<f64> = thetas.keys().map(|&bits| f64::from_bits(bits)).collect();
    grid.sort_by(f64::total_cmp);
    let star = grid.iter().position(|&t| t == theta_star)?;
    let star_shifts = &thetas[&theta_star.to_bits()];
    let mut fewest = usize::MAX;
    let mut alike = |theta: f64| {
        let other = &thetas[&theta.to_bits()];
        let (a, b): (Vec<&EpisodeRecord>, Vec<&EpisodeRecord>) = star_shifts
            .iter()
            .filter_map(|(key, &mine)| Some((mine, *other.get(key)?)))
            .unzip();
        if a.is_empty() {
            return false;
        }
        let stream = format!("{stream}/{}/{theta}", target.name());
        let (_, ci) = difference(
            target.metric(),
            &a,
            &b,
            Pairing::Paired,
            CONFIDENCE_LEVEL,
            scenario.file.sweep.bootstrap_resamples,
            derive_seed(scenario.file.seed, &stream, theta_star.to_bits()),
        );
        let alike = ci.lo <= 0.0 && 0.0 <= ci.hi;
        if alike {
            fewest = fewest.min(a.len());
        }
        alike
    };
    let mut low = star;
    while low > 0 && alike(grid[low - 1]) {
        low -= 1;
    }
    let mut high = star;
    while high + 1 < grid.len() && alike(grid[high + 1]) {
        high += 1;
    }
    let shifts = if fewest == usize::MAX {
        star_shifts.len()
    } else {
        fewest
    };
    Some(((grid[low], grid[high]), shifts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decision::{
        Assessment, EvaluationState, LayoutEvaluation, SizingVerdict, TargetCheck, Verdict,
    };
    use crate::metrics::Metric;
    use crate::stats::ConfidenceInterval;
    use crate::sweep::CellKey;

    /// Two seeds on the same 60 shifts: θ 0.05, 0.20 and 0.50 overflow on
    /// every tenth; θ 0.10 on two more per seed, θ 0.30 on 18 more.
    fn records() -> Vec<EpisodeRecord> {
        let overflows = |theta: f64, shift: u64| {
            let every_tenth = shift.is_multiple_of(10);
            if theta == 0.10 {
                every_tenth || shift < 3
            } else if theta == 0.30 {
                every_tenth || shift % 3 == 1
            } else {
                every_tenth
            }
        };
        let mut records = Vec::new();
        for theta in [0.05, 0.10, 0.20, 0.30, 0.50] {
            for seed in 0..2u64 {
                for shift in 0..60u64 {
                    let overflow = f64::from(u8::from(overflows(theta, shift)));
                    records.push(EpisodeRecord {
                        cell: CellKey {
                            stage: if shift < 10 {
                                Stage::Tuning
                            } else {
                                Stage::Race(0)
                            },
                            layout: "9b1p".into(),
                            containers: 9,
                            variant: "nominal".into(),
                            agent: SweepAgent::PpoClCm,
                            theta: Some(theta),
                            seed,
                        },
                        rollout: shift as usize,
                        episode: shift,
                        shift_seed: 1000 + shift,
                        metrics: Metric::ALL
                            .iter()
                            .map(|&m| if m == Metric::Overflow { overflow } else { 1.0 })
                            .collect(),
                        valid_per_container: vec![1; 9],
                        invalid_per_container: vec![0; 9],
                        busy_seconds_per_press: vec![0.0],
                    });
                }
            }
        }
        records
    }

    /// θ* = `theta` deployed on 9b1p, passing; its binding target the one
    /// check given, overflow when none.
    fn sizing(theta: f64) -> AgentSizing {
        sizing_bound_by(theta, None)
    }

    fn sizing_bound_by(theta: f64, binding: Option<Target>) -> AgentSizing {
        let checks = binding
            .map(|target| TargetCheck {
                target,
                limit: 140.0,
                estimate: 180.0,
                interval: ConfidenceInterval {
                    lo: 170.0,
                    hi: 190.0,
                },
                verdict: Verdict::Pass,
            })
            .into_iter()
            .collect();
        AgentSizing {
            agent: SweepAgent::PpoClCm,
            answer: Answer::Deployed,
            evaluations: vec![LayoutEvaluation {
                layout: "9b1p".into(),
                containers: 9,
                seed: Some(0),
                theta: Some(theta),
                race: None,
                shifts: 0,
                state: EvaluationState::Finished {
                    assessment: Assessment {
                        shifts: 0,
                        level: CONFIDENCE_LEVEL,
                        checks,
                        verdict: Verdict::Pass,
                    },
                },
            }],
            verdict: SizingVerdict {
                largest: Some(9),
                layouts: vec!["9b1p".into()],
                binding: None,
                stop: None,
                range_end: None,
            },
        }
    }

    #[test]
    fn the_run_alike_theta_star_stops_at_the_first_theta_the_paired_shifts_tell_apart() {
        let scenario = Scenario::embedded();
        let records = records();
        let refs: Vec<&EpisodeRecord> = records.iter().collect();
        let ranges = theta_ranges(&scenario, &refs, &[sizing(0.20)]);
        assert_eq!(ranges.len(), 1);
        let range = &ranges[0];
        assert_eq!(
            range.target,
            Target::Overflow,
            "no binding target: overflow"
        );
        // 0.10 differs on 4 of 120 paired shifts, all one way: its interval
        // still holds 0, and 0.05 beyond it is alike too; 0.30 differs on 36
        // of 120 and ends the run upwards.
        assert_eq!(range.alike, (0.05, 0.20), "{range:?}");
        assert_eq!(range.shifts, 120);
        assert_eq!(range.text(), "0.05–0.20");
        // From θ* = 0.50, 0.30 is told apart at once.
        let from_half = theta_ranges(&scenario, &refs, &[sizing(0.50)]);
        assert_eq!(from_half[0].alike, (0.50, 0.50));
        assert_eq!(from_half[0].text(), "0.50");
        assert_eq!(from_half[0].shifts, 120, "θ* alone: its own shifts");
    }

    #[test]
    fn the_run_is_judged_on_the_binding_target_and_counts_the_shifts_it_shares() {
        let scenario = Scenario::embedded();
        let mut records = records();
        // Every θ has the same throughput: on it, the whole grid is alike.
        let refs: Vec<&EpisodeRecord> = records.iter().collect();
        let on_throughput = theta_ranges(
            &scenario,
            &refs,
            &[sizing_bound_by(0.20, Some(Target::Throughput))],
        );
        assert_eq!(on_throughput[0].target, Target::Throughput);
        assert_eq!(on_throughput[0].alike, (0.05, 0.50), "{on_throughput:?}");
        // θ 0.05 left the race at once: it shares only its tuning shifts.
        records.retain(|r| !(r.cell.theta == Some(0.05) && r.cell.stage != Stage::Tuning));
        let refs: Vec<&EpisodeRecord> = records.iter().collect();
        let short = theta_ranges(&scenario, &refs, &[sizing(0.20)]);
        assert_eq!(short[0].alike, (0.05, 0.20));
        assert_eq!(short[0].shifts, 20, "two seeds × 10 tuning shifts");
    }
}
