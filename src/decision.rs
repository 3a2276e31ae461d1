//! The decisions the tool prints (docs/sweep.md): the sizing targets and
//! the interval each is judged by, the rule that picks θ\* and the deployed
//! seed on tuning shifts, and the sequential rule that decides a layout on
//! fresh evaluation shifts.
//!
//! Selection compares *estimates* (it picks the best candidate); the
//! verdict compares *interval bounds* on shifts the selection never saw (it
//! says whether the chosen candidate is good enough, or that the data
//! cannot tell yet).

use std::cmp::Ordering;
use std::ops::Range;

use serde::Serialize;

use crate::metrics::{Metric, ShiftMetrics};
use crate::scenario::{RateInterval, SizingSettings, ThetaCriterion};
use crate::stats::{
    clopper_pearson_interval, mean, nan_last, newcombe_interval, newcombe_paired_interval,
    pooled_count_ratio_ci, pooled_count_ratio_difference_ci, pooled_ratio_ci,
    pooled_ratio_difference_ci, sample_variance, t_interval, welch_interval, wilson_interval,
    ConfidenceInterval, CONFIDENCE_LEVEL,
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

    /// The figure over a set of shifts: a rate of shifts (overflow), a ratio
    /// pooled over shifts (safety, deviation, throughput) or a mean per
    /// shift (collisions). `NaN` where undefined.
    pub fn estimate<S: ShiftMetrics>(self, shifts: &[S]) -> f64 {
        match self.pooled() {
            Some(pooled) => pooled_estimate(shifts, pooled),
            None => mean(&values(shifts, self.metric())),
        }
    }

    /// The interval right for the figure's kind (docs/sweep.md,
    /// "Intervals"): `rate` (Wilson or Clopper–Pearson) for the overflow
    /// rate, a bootstrap over whole shifts for pooled ratios, Student's t
    /// for collision steps per shift.
    pub fn interval<S: ShiftMetrics>(
        self,
        shifts: &[S],
        level: f64,
        rate: RateInterval,
        resamples: usize,
        seed: u64,
    ) -> ConfidenceInterval {
        match (self, self.pooled()) {
            (Target::Overflow, _) => {
                let events = shifts
                    .iter()
                    .filter(|s| s.metric(Metric::Overflow) > 0.0)
                    .count() as u64;
                let trials = shifts.len() as u64;
                match rate {
                    RateInterval::Wilson => wilson_interval(events, trials, level),
                    RateInterval::ClopperPearson => clopper_pearson_interval(events, trials, level),
                }
            }
            (_, Some(pooled)) => {
                pooled_interval(shifts, pooled, self.counts_events(), level, resamples, seed)
            }
            (_, None) => t_interval(&values(shifts, self.metric()), level),
        }
    }

    /// Numerator, denominator and scale of a pooled ratio.
    fn pooled(self) -> Option<(Metric, Metric, f64)> {
        self.metric().pooled_ratio()
    }

    /// A pooled ratio of event counts (safety violations or higher-peak
    /// bales per empty), whose interval must not collapse at zero events.
    fn counts_events(self) -> bool {
        matches!(self, Target::Safety | Target::HigherPeak)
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

/// How two sets of shifts are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// Shift `i` of both sets ran on the same facility seed: the interval
    /// is of the per-shift differences, so the shared fill noise cancels.
    Paired,
    /// Independent sets of shifts.
    Unpaired,
}

impl Pairing {
    pub fn name(self) -> &'static str {
        match self {
            Pairing::Paired => "paired",
            Pairing::Unpaired => "unpaired",
        }
    }
}

/// The figure of `metric` over `b` minus the same figure over `a`, with the
/// interval right for the figure's kind (docs/compare.md): Newcombe's score
/// interval for the overflow rate, a bootstrap over whole shifts for a
/// pooled ratio (widened to Newcombe's interval of the pooled counts for a
/// ratio of event counts), Student's t of the paired differences or
/// Welch's interval for a mean per shift. With [`Pairing::Paired`], `a[i]`
/// and `b[i]` are the same shift (so `a` and `b` are as long).
pub fn difference<S: ShiftMetrics>(
    metric: Metric,
    a: &[S],
    b: &[S],
    pairing: Pairing,
    level: f64,
    resamples: usize,
    seed: u64,
) -> (f64, ConfidenceInterval) {
    let paired = pairing == Pairing::Paired;
    assert!(
        !paired || a.len() == b.len(),
        "paired sets of shifts have one shift each per facility seed: {} and {}",
        a.len(),
        b.len()
    );
    let target = Target::ALL.iter().copied().find(|t| t.metric() == metric);
    let ci = match (target, metric.pooled_ratio()) {
        (Some(Target::Overflow), _) => {
            let overflowed = |s: &S| s.metric(Metric::Overflow) > 0.0;
            if paired {
                let outcomes: Vec<(bool, bool)> = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| (overflowed(x), overflowed(y)))
                    .collect();
                newcombe_paired_interval(&outcomes, level)
            } else {
                let count = |s: &[S]| {
                    (
                        s.iter().filter(|x| overflowed(x)).count() as u64,
                        s.len() as u64,
                    )
                };
                newcombe_interval(count(a), count(b), level)
            }
        }
        (_, Some((num, den, scale))) => {
            let parts = |s: &[S]| -> Vec<(f64, f64)> {
                s.iter().map(|x| (x.metric(num), x.metric(den))).collect()
            };
            let (pa, pb) = (parts(a), parts(b));
            let ci = if target.is_some_and(Target::counts_events) {
                pooled_count_ratio_difference_ci(&pa, &pb, paired, resamples, seed, level)
            } else {
                pooled_ratio_difference_ci(&pa, &pb, paired, resamples, seed, level)
            };
            ConfidenceInterval {
                lo: scale * ci.lo,
                hi: scale * ci.hi,
            }
        }
        _ if paired => {
            let differences: Vec<f64> = a
                .iter()
                .zip(b)
                .map(|(x, y)| y.metric(metric) - x.metric(metric))
                .collect();
            t_interval(&differences, level)
        }
        _ => welch_interval(&values(a, metric), &values(b, metric), level),
    };
    let figure = |s: &[S]| match (target, metric.pooled_ratio()) {
        (Some(target), _) => target.estimate(s),
        (None, Some(pooled)) => pooled_estimate(s, pooled),
        (None, None) => mean(
            &values(s, metric)
                .into_iter()
                .filter(|v| v.is_finite())
                .collect::<Vec<_>>(),
        ),
    };
    (figure(b) - figure(a), ci)
}

/// `scale` × Σ numerator / Σ denominator over `shifts` (a
/// [`Metric::pooled_ratio`]); `NaN` when the denominator sums to 0.
pub fn pooled_estimate<S: ShiftMetrics>(
    shifts: &[S],
    (num, den, scale): (Metric, Metric, f64),
) -> f64 {
    let (n, d) = shifts.iter().fold((0.0, 0.0), |(n, d), s| {
        (n + s.metric(num), d + s.metric(den))
    });
    if d > 0.0 {
        scale * n / d
    } else {
        f64::NAN
    }
}

/// The bootstrap interval over whole shifts of a pooled ratio; one of
/// event counts (`counts_events`) is widened so that it never collapses at
/// zero events.
pub fn pooled_interval<S: ShiftMetrics>(
    shifts: &[S],
    (num, den, scale): (Metric, Metric, f64),
    counts_events: bool,
    level: f64,
    resamples: usize,
    seed: u64,
) -> ConfidenceInterval {
    let pairs: Vec<(f64, f64)> = shifts
        .iter()
        .map(|s| (s.metric(num), s.metric(den)))
        .collect();
    let ci = if counts_events {
        pooled_count_ratio_ci(&pairs, resamples, seed, level)
    } else {
        pooled_ratio_ci(&pairs, resamples, seed, level)
    };
    ConfidenceInterval {
        lo: scale * ci.lo,
        hi: scale * ci.hi,
    }
}

fn values<S: ShiftMetrics>(shifts: &[S], metric: Metric) -> Vec<f64> {
    shifts.iter().map(|s| s.metric(metric)).collect()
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

/// When the sequential sizing looks at the evaluation shifts: after
/// `first_look` shifts, then after twice as many each time, and last at
/// `max_episodes`. Each look uses a wider interval so that, over all looks,
/// the chance of a wrong verdict stays within 1 − [`CONFIDENCE_LEVEL`]
/// (Bonferroni over the looks).
#[derive(Debug, Clone, PartialEq)]
pub struct Looks {
    /// Shifts seen at each look, ascending; the last is the cap.
    pub sizes: Vec<usize>,
}

impl Looks {
    pub fn new(targets: &SizingSettings) -> Looks {
        let cap = targets.max_episodes.max(1);
        let mut sizes = Vec::new();
        let mut size = targets.first_look.clamp(1, cap);
        loop {
            sizes.push(size);
            if size >= cap {
                break;
            }
            size = (2 * size).min(cap);
        }
        Looks { sizes }
    }

    /// The confidence level of each look's intervals.
    pub fn level(&self) -> f64 {
        1.0 - (1.0 - CONFIDENCE_LEVEL) / self.sizes.len() as f64
    }

    /// The shift indices of batch `k`: those between look `k − 1` and look `k`.
    pub fn batch(&self, k: usize) -> Range<usize> {
        let start = if k == 0 { 0 } else { self.sizes[k - 1] };
        start..self.sizes[k]
    }

    pub fn cap(&self) -> usize {
        *self.sizes.last().expect("at least one look")
    }
}

/// Where a sequential evaluation stands.
#[derive(Debug, Clone, PartialEq)]
pub enum Sequential {
    /// Run batch `k` (some of its shifts may be stored already).
    Run(usize),
    /// Decided at a look, or undecided at the cap.
    Done(Assessment),
}

/// The next step of a sequential evaluation, given the shifts stored so
/// far in shift order: judge the latest complete look; stop when it
/// decides or is the cap, else run the next batch. `assess` judges a
/// prefix of the shifts at the looks' level.
pub fn sequential<S: ShiftMetrics>(
    looks: &Looks,
    shifts: &[S],
    mut assess: impl FnMut(&[S], usize) -> Assessment,
) -> Sequential {
    let complete = looks.sizes.iter().rposition(|&size| size <= shifts.len());
    let Some(look) = complete else {
        return Sequential::Run(0);
    };
    let assessment = assess(&shifts[..looks.sizes[look]], look);
    if assessment.verdict != Verdict::Undecided || look + 1 == looks.sizes.len() {
        Sequential::Done(assessment)
    } else {
        Sequential::Run(look + 1)
    }
}

/// A candidate of a tuning choice (a θ, a seed, or both) with its figures
/// over its tuning shifts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub theta: Option<f64>,
    pub seed: u64,
    /// Targets whose estimate misses its limit (undefined counts as a miss).
    pub misses: usize,
    pub volume: f64,
    pub mean_collisions: f64,
    /// CV% of collision steps per shift; `NaN` when their mean is 0.
    pub cv_pct: f64,
}

impl Candidate {
    pub fn new<S: ShiftMetrics>(
        theta: Option<f64>,
        seed: u64,
        shifts: &[S],
        targets: &SizingSettings,
    ) -> Candidate {
        let misses = Target::ALL
            .iter()
            .filter(|t| !t.met_by(t.estimate(shifts), t.limit(targets)))
            .count();
        let collisions = values(shifts, Metric::Collisions);
        let mean_collisions = mean(&collisions);
        let cv_pct = if mean_collisions > 0.0 {
            100.0 * sample_variance(&collisions).sqrt() / mean_collisions
        } else {
            f64::NAN
        };
        Candidate {
            theta,
            seed,
            misses,
            volume: mean(&values(shifts, Metric::Volume)),
            mean_collisions,
            cv_pct,
        }
    }
}

/// The best candidate by `criterion` (docs/sweep.md, "Tuning and
/// evaluation"); ties go to the smaller θ, then the smaller seed.
/// `targets`: fewest misses; among those meeting every target the most
/// volume, else the fewest collision steps. `min_cv` / `min_collisions`:
/// the lowest CV% / mean of collision steps, undefined figures last.
pub fn select(candidates: &[Candidate], criterion: ThetaCriterion) -> Option<Candidate> {
    let order = |a: &Candidate, b: &Candidate| -> Ordering {
        let primary = match criterion {
            ThetaCriterion::Targets => a.misses.cmp(&b.misses).then_with(|| {
                if a.misses == 0 {
                    nan_last(-a.volume, -b.volume)
                        .then(nan_last(a.mean_collisions, b.mean_collisions))
                } else {
                    nan_last(a.mean_collisions, b.mean_collisions)
                }
            }),
            ThetaCriterion::MinCv => nan_last(a.cv_pct, b.cv_pct),
            ThetaCriterion::MinCollisions => nan_last(a.mean_collisions, b.mean_collisions),
        };
        primary
            .then_with(|| {
                let theta = |c: &Candidate| c.theta.unwrap_or(f64::NEG_INFINITY);
                theta(a).total_cmp(&theta(b))
            })
            .then(a.seed.cmp(&b.seed))
    };
    candidates.iter().copied().min_by(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(theta: f64, misses: usize, volume: f64, collisions: f64) -> Candidate {
        Candidate {
            theta: Some(theta),
            seed: 0,
            misses,
            volume,
            mean_collisions: collisions,
            cv_pct: 100.0 / collisions,
        }
    }

    #[test]
    fn the_targets_rule_prefers_volume_among_passing_candidates_and_misses_otherwise() {
        let passing_low = candidate(0.05, 0, 900.0, 10.0);
        let passing_high = candidate(0.5, 0, 950.0, 40.0);
        let failing = candidate(0.9, 1, 990.0, 5.0);
        let pick = |c: &[Candidate]| select(c, ThetaCriterion::Targets).unwrap().theta;
        assert_eq!(pick(&[passing_low, passing_high, failing]), Some(0.5));
        // None passes: fewest misses, then fewest collisions (not volume).
        let two_misses = candidate(0.1, 2, 2000.0, 1.0);
        let one_miss_many = candidate(0.2, 1, 100.0, 50.0);
        assert_eq!(pick(&[two_misses, one_miss_many, failing]), Some(0.9));
        // The paper's rule: the lowest CV, here the most collisions.
        let cv = select(&[passing_low, passing_high], ThetaCriterion::MinCv).unwrap();
        assert_eq!(cv.theta, Some(0.5));
    }

    #[test]
    fn looks_double_up_to_the_cap_and_share_the_error_rate() {
        let looks = Looks::new(&SizingSettings::default());
        assert_eq!(looks.sizes, vec![75, 150, 300, 600, 1200, 2000]);
        assert_eq!(looks.batch(0), 0..75);
        assert_eq!(looks.batch(5), 1200..2000);
        assert!((looks.level() - (1.0 - 0.05 / 6.0)).abs() < 1e-12);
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
