//! The decisions the tool prints (docs/sweep.md): the sizing targets and
//! the interval each is judged by, the rule that picks θ\* and the deployed
//! seed on tuning shifts, the sequential rule that decides a layout on
//! fresh evaluation shifts, and the sizing walk that turns the layouts'
//! verdicts into the recommended number of containers. Every figure of a
//! metric, in a verdict, a report table or a comparison, comes with the
//! interval [`Figure::of`] chooses for its kind.
//!
//! Selection compares *estimates* (it picks the best candidate); the
//! verdict compares *interval bounds* on shifts the selection never saw (it
//! says whether the chosen candidate is good enough, or that the data
//! cannot tell yet).

mod choice;
mod costs;
mod figure;
mod race;
mod sequential;
mod sizing;

use serde::Serialize;

use crate::metrics::{Metric, ShiftMetrics};
use crate::scenario::{RateInterval, SizingSettings};
use crate::stats::{nan_last, ConfidenceInterval};

pub use choice::{select, select_seeds, Candidate, SeedChoice, SeedScore};
pub use costs::{cost_figure, shift_cost, CostFigure};
pub use figure::{difference, figure, mean_figure, Figure, MeanFigure, Pairing};
pub use race::{race, Departure, Exit, Finish, Outcome, Race, RaceSettings, RaceSummary, RISK};
pub use sequential::{sequential, Looks, Sequential};
pub use sizing::{
    recommend_size, Binding, EvaluationState, LayoutEvaluation, RangeEnd, SizingVerdict, Stop,
};

/// A sizing target: a limit on one figure of a layout under an agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    Overflow,
    Safety,
    Collisions,
    Deviation,
    Throughput,
    HigherPeak,
}

/// Which side of its limit a target wants a figure on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    AtMost,
    AtLeast,
}

impl Target {
    pub const ALL: [Target; 6] = [
        Target::Overflow,
        Target::Safety,
        Target::Collisions,
        Target::Deviation,
        Target::Throughput,
        Target::HigherPeak,
    ];

    /// Short name, as the binding target is reported.
    pub fn name(self) -> &'static str {
        match self {
            Target::Overflow => "overflow",
            Target::Safety => "safety",
            Target::Collisions => "collisions",
            Target::Deviation => "deviation",
            Target::Throughput => "throughput",
            Target::HigherPeak => "higher-peak bales",
        }
    }

    /// The metric whose value the target limits (its label and precision).
    pub fn metric(self) -> Metric {
        match self {
            Target::Overflow => Metric::Overflow,
            Target::Safety => Metric::SafetyPct,
            Target::Collisions => Metric::Collisions,
            Target::Deviation => Metric::DevPct,
            Target::Throughput => Metric::Throughput,
            Target::HigherPeak => Metric::HigherPeakPct,
        }
    }

    pub fn side(self) -> Side {
        match self {
            Target::Throughput | Target::HigherPeak => Side::AtLeast,
            _ => Side::AtMost,
        }
    }

    pub fn limit(self, targets: &SizingSettings) -> f64 {
        match self {
            Target::Overflow => targets.max_overflow_rate,
            Target::Safety => targets.max_safety_pct,
            Target::Collisions => targets.max_collisions_per_shift,
            Target::Deviation => targets.max_dev_pct,
            Target::Throughput => targets.min_throughput,
            Target::HigherPeak => targets.min_higher_peak_pct,
        }
    }

    /// `≤` or `≥`.
    pub fn relation(self) -> &'static str {
        match self.side() {
            Side::AtMost => "≤",
            Side::AtLeast => "≥",
        }
    }

    /// The figure over a set of shifts ([`Figure::of`] its metric): a rate
    /// of shifts (overflow), a ratio pooled over shifts (safety, deviation,
    /// throughput, higher-peak bales) or a mean per shift (collisions).
    /// `NaN` where undefined.
    pub fn estimate<S: ShiftMetrics>(self, shifts: &[S]) -> f64 {
        Figure::of(self.metric()).estimate(shifts)
    }

    /// The interval right for the figure's kind ([`Figure::interval`]),
    /// as the verdict judges it.
    pub fn interval<S: ShiftMetrics>(
        self,
        shifts: &[S],
        level: f64,
        rate: RateInterval,
        resamples: usize,
        seed: u64,
    ) -> ConfidenceInterval {
        Figure::of(self.metric()).interval(shifts, level, rate, resamples, seed)
    }

    /// Whether an estimate is on the target's side of its limit; an
    /// undefined estimate is not.
    pub fn met_by(self, estimate: f64, limit: f64) -> bool {
        match self.side() {
            Side::AtMost => estimate <= limit,
            Side::AtLeast => estimate >= limit,
        }
    }

    /// Pass when the whole interval is on the target's side of the limit,
    /// fail when the whole interval is on the other side, else undecided.
    pub fn judge(self, interval: &ConfidenceInterval, limit: f64) -> Verdict {
        let (good, bad) = match self.side() {
            Side::AtMost => (interval.hi <= limit, interval.lo > limit),
            Side::AtLeast => (interval.lo >= limit, interval.hi < limit),
        };
        if good {
            Verdict::Pass
        } else if bad {
            Verdict::Fail
        } else {
            Verdict::Undecided
        }
    }
}

/// What the data say about a target, or a layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Pass,
    Undecided,
    Fail,
}

impl Verdict {
    /// As machine-readable files spell it (the serde name).
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Undecided => "undecided",
            Verdict::Fail => "fail",
        }
    }

    /// A layout's verdict from its targets': fail if any fails, pass if
    /// every one passes, else undecided.
    pub fn of_layout(checks: &[TargetCheck]) -> Verdict {
        if checks.iter().any(|c| c.verdict == Verdict::Fail) {
            Verdict::Fail
        } else if checks.iter().all(|c| c.verdict == Verdict::Pass) {
            Verdict::Pass
        } else {
            Verdict::Undecided
        }
    }
}

/// One target judged on a set of shifts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TargetCheck {
    pub target: Target,
    pub limit: f64,
    pub estimate: f64,
    #[serde(serialize_with = "serialize_interval")]
    pub interval: ConfidenceInterval,
    pub verdict: Verdict,
}

fn serialize_interval<S: serde::Serializer>(
    ci: &ConfidenceInterval,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    let finite = |v: f64| v.is_finite().then_some(v);
    [finite(ci.lo), finite(ci.hi)].serialize(serializer)
}

impl TargetCheck {
    /// The end of the interval that must meet the limit: the upper end for
    /// an upper limit, the lower end for a lower one.
    pub fn deciding_bound(&self) -> f64 {
        match self.target.side() {
            Side::AtMost => self.interval.hi,
            Side::AtLeast => self.interval.lo,
        }
    }

    /// How far the interval's worse end is inside the limit, as a share of
    /// the limit (negative outside; `NaN` when undefined).
    pub fn margin(&self) -> f64 {
        let room = match self.target.side() {
            Side::AtMost => self.limit - self.deciding_bound(),
            Side::AtLeast => self.deciding_bound() - self.limit,
        };
        if self.limit > 0.0 {
            room / self.limit
        } else {
            room
        }
    }
}

/// Every target judged on the same shifts at one confidence level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assessment {
    pub shifts: usize,
    pub level: f64,
    pub checks: Vec<TargetCheck>,
    /// [`Verdict::of_layout`] of the checks.
    pub verdict: Verdict,
}

impl Assessment {
    pub fn new<S: ShiftMetrics>(
        shifts: &[S],
        targets: &SizingSettings,
        level: f64,
        resamples: usize,
        seed: u64,
    ) -> Assessment {
        let checks: Vec<TargetCheck> = Target::ALL
            .iter()
            .enumerate()
            .map(|(index, &target)| {
                let limit = target.limit(targets);
                let interval = target.interval(
                    shifts,
                    level,
                    targets.rate_interval,
                    resamples,
                    crate::rng::derive_seed(seed, target.name(), index as u64),
                );
                TargetCheck {
                    target,
                    limit,
                    estimate: target.estimate(shifts),
                    interval,
                    verdict: target.judge(&interval, limit),
                }
            })
            .collect();
        Assessment {
            shifts: shifts.len(),
            level,
            verdict: Verdict::of_layout(&checks),
            checks,
        }
    }

    pub fn check(&self, target: Target) -> &TargetCheck {
        self.checks
            .iter()
            .find(|c| c.target == target)
            .expect("an assessment checks every target")
    }

    /// The passing target closest to its limit, or the first failing or
    /// undecided one: what decides the verdict.
    pub fn binding(&self) -> Option<&TargetCheck> {
        let worst = |verdict| self.checks.iter().find(|c| c.verdict == verdict);
        match self.verdict {
            Verdict::Fail => worst(Verdict::Fail),
            Verdict::Undecided => worst(Verdict::Undecided),
            Verdict::Pass => self
                .checks
                .iter()
                .min_by(|a, b| nan_last(a.margin(), b.margin())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_verdicts_name_is_its_json_spelling() {
        for verdict in [Verdict::Pass, Verdict::Undecided, Verdict::Fail] {
            assert_eq!(serde_json::to_value(verdict).unwrap(), verdict.name());
        }
    }

    #[test]
    fn an_interval_straddling_the_limit_is_undecided_and_nan_never_passes() {
        let ci = |lo, hi| ConfidenceInterval { lo, hi };
        assert_eq!(Target::Overflow.judge(&ci(0.0, 0.04), 0.05), Verdict::Pass);
        assert_eq!(
            Target::Overflow.judge(&ci(0.03, 0.07), 0.05),
            Verdict::Undecided
        );
        assert_eq!(Target::Overflow.judge(&ci(0.06, 0.07), 0.05), Verdict::Fail);
        assert_eq!(
            Target::Throughput.judge(&ci(120.0, 130.0), 100.0),
            Verdict::Pass
        );
        assert_eq!(
            Target::Throughput.judge(&ci(80.0, 90.0), 100.0),
            Verdict::Fail
        );
        assert_eq!(
            Target::Safety.judge(&ci(f64::NAN, f64::NAN), 5.0),
            Verdict::Undecided
        );
    }
}
