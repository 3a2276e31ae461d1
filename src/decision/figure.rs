//! A metric's figure over a set of shifts with the interval right for its
//! kind (docs/sweep.md, "Intervals right for each kind of figure"), and the
//! difference of two such figures (docs/compare.md). [`Figure::of`] is the
//! one place that says which kind a metric is, so the report's figures, the
//! sizing verdicts and `compare`'s differences bound a metric the same way.

use serde::Serialize;

use crate::metrics::{Metric, ShiftMetrics};
use crate::scenario::RateInterval;
use crate::stats::{
    clopper_pearson_interval, mean, newcombe_interval, newcombe_paired_interval,
    pooled_count_ratio_ci, pooled_count_ratio_difference_ci, pooled_ratio_ci,
    pooled_ratio_difference_ci, t_interval, welch_interval, wilson_interval, ConfidenceInterval,
    CONFIDENCE_LEVEL,
};

/// How a metric's figure over shifts is estimated and bounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Figure {
    /// The share of shifts in which the metric is above 0 (the overflow
    /// rate): Wilson's or Clopper–Pearson's interval, Newcombe's for a
    /// difference.
    Rate(Metric),
    /// `scale` × Σ `num` / Σ `den` over the shifts
    /// ([`Metric::pooled_ratio`]), bootstrapped over whole shifts. A ratio
    /// of event counts (`counts_events`) is widened so that its interval
    /// does not collapse at zero events.
    Pooled {
        num: Metric,
        den: Metric,
        scale: f64,
        counts_events: bool,
    },
    /// The mean over the shifts where the metric is defined: Student's t,
    /// and for a difference Student's t of the paired differences or
    /// Welch's interval.
    Mean(Metric),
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

impl Figure {
    /// The kind of `metric`'s figure: the overflow rate is a rate, a
    /// [`Metric::pooled_ratio`] is pooled (safety and higher-peak bales per
    /// empty count events), any other metric is a mean per shift.
    pub fn of(metric: Metric) -> Figure {
        match (metric, metric.pooled_ratio()) {
            (Metric::Overflow, _) => Figure::Rate(metric),
            (_, Some((num, den, scale))) => Figure::Pooled {
                num,
                den,
                scale,
                counts_events: matches!(metric, Metric::SafetyPct | Metric::HigherPeakPct),
            },
            (_, None) => Figure::Mean(metric),
        }
    }

    /// The figure over `shifts`; `NaN` where undefined (no shifts, a pooled
    /// denominator of 0).
    pub fn estimate<S: ShiftMetrics>(self, shifts: &[S]) -> f64 {
        match self {
            Figure::Rate(metric) => {
                let (events, trials) = events(shifts, metric);
                events as f64 / trials as f64
            }
            Figure::Pooled {
                num, den, scale, ..
            } => {
                let (n, d) = shifts.iter().fold((0.0, 0.0), |(n, d), s| {
                    (n + s.metric(num), d + s.metric(den))
                });
                if d > 0.0 {
                    scale * n / d
                } else {
                    f64::NAN
                }
            }
            Figure::Mean(metric) => mean(&defined(shifts, metric)),
        }
    }

    /// The figure's interval over `shifts` at `level`; `rate` chooses the
    /// interval of a rate, `resamples` and `seed` drive a bootstrap.
    pub fn interval<S: ShiftMetrics>(
        self,
        shifts: &[S],
        level: f64,
        rate: RateInterval,
        resamples: usize,
        seed: u64,
    ) -> ConfidenceInterval {
        match self {
            Figure::Rate(metric) => {
                let (events, trials) = events(shifts, metric);
                match rate {
                    RateInterval::Wilson => wilson_interval(events, trials, level),
                    RateInterval::ClopperPearson => clopper_pearson_interval(events, trials, level),
                }
            }
            Figure::Pooled {
                num,
                den,
                scale,
                counts_events,
            } => {
                let pairs = parts(shifts, num, den);
                let ci = if counts_events {
                    pooled_count_ratio_ci(&pairs, resamples, seed, level)
                } else {
                    pooled_ratio_ci(&pairs, resamples, seed, level)
                };
                scaled(ci, scale)
            }
            Figure::Mean(metric) => t_interval(&defined(shifts, metric), level),
        }
    }

    /// The interval of the figure over `b` minus the figure over `a`. With
    /// [`Pairing::Paired`], `a[i]` and `b[i]` are the same shift.
    fn difference_interval<S: ShiftMetrics>(
        self,
        a: &[S],
        b: &[S],
        pairing: Pairing,
        level: f64,
        resamples: usize,
        seed: u64,
    ) -> ConfidenceInterval {
        let paired = pairing == Pairing::Paired;
        match self {
            Figure::Rate(metric) if paired => {
                let happened = |s: &S| s.metric(metric) > 0.0;
                let outcomes: Vec<(bool, bool)> = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| (happened(x), happened(y)))
                    .collect();
                newcombe_paired_interval(&outcomes, level)
            }
            Figure::Rate(metric) => newcombe_interval(events(a, metric), events(b, metric), level),
            Figure::Pooled {
                num,
                den,
                scale,
                counts_events,
            } => {
                let (pa, pb) = (parts(a, num, den), parts(b, num, den));
                let ci = if counts_events {
                    pooled_count_ratio_difference_ci(&pa, &pb, paired, resamples, seed, level)
                } else {
                    pooled_ratio_difference_ci(&pa, &pb, paired, resamples, seed, level)
                };
                scaled(ci, scale)
            }
            Figure::Mean(metric) if paired => {
                // A pair with an undefined side gives an undefined
                // difference, which the t interval leaves out.
                let differences: Vec<f64> = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| y.metric(metric) - x.metric(metric))
                    .collect();
                t_interval(&differences, level)
            }
            Figure::Mean(metric) => welch_interval(&defined(a, metric), &defined(b, metric), level),
        }
    }
}

/// A metric's figure over `shifts` and its 95% interval, as the report
/// shows them (the kind of each by [`Figure::of`]; a rate's interval by
/// `rate`). A metric that no shift has below 0 (a count, a time) gets no
/// interval below 0: the t interval's symmetry would put one there near 0
/// collision steps. The sizing verdicts judge the unclamped interval
/// ([`super::Target::interval`]); the clamp would change none of them, as
/// the only mean-per-shift target, collisions, is decided by its upper end.
pub fn figure<S: ShiftMetrics>(
    metric: Metric,
    shifts: &[S],
    rate: RateInterval,
    resamples: usize,
    seed: u64,
) -> (f64, ConfidenceInterval) {
    let kind = Figure::of(metric);
    let ci = kind.interval(shifts, CONFIDENCE_LEVEL, rate, resamples, seed);
    (
        kind.estimate(shifts),
        at_least_zero(ci, &values(shifts, metric)),
    )
}

/// A mean per shift and its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanFigure {
    pub estimate: f64,
    pub ci: ConfidenceInterval,
}

impl MeanFigure {
    /// The figure of `factor` times each shift's value.
    pub fn times(self, factor: f64) -> MeanFigure {
        let (lo, hi) = (factor * self.ci.lo, factor * self.ci.hi);
        MeanFigure {
            estimate: factor * self.estimate,
            ci: ConfidenceInterval {
                lo: lo.min(hi),
                hi: lo.max(hi),
            },
        }
    }
}

/// The mean of the finite per-shift `values` of a quantity that is no
/// metric (a press's hours, a cost) and its 95% Student-t interval, as
/// [`figure`] gives a metric's mean per shift: no interval below 0 where no
/// value is.
pub fn mean_figure(values: &[f64]) -> MeanFigure {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    MeanFigure {
        estimate: mean(&finite),
        ci: at_least_zero(t_interval(&finite, CONFIDENCE_LEVEL), values),
    }
}

/// `ci` raised to 0 where none of `values` (`NaN` where undefined) is below 0.
fn at_least_zero(ci: ConfidenceInterval, values: &[f64]) -> ConfidenceInterval {
    let non_negative = values.iter().all(|&v| v >= 0.0 || v.is_nan());
    if non_negative && ci.lo < 0.0 {
        ConfidenceInterval { lo: 0.0, ..ci }
    } else {
        ci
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
    assert!(
        pairing == Pairing::Unpaired || a.len() == b.len(),
        "paired sets of shifts have one shift each per facility seed: {} and {}",
        a.len(),
        b.len()
    );
    let kind = Figure::of(metric);
    (
        kind.estimate(b) - kind.estimate(a),
        kind.difference_interval(a, b, pairing, level, resamples, seed),
    )
}

/// Every shift's value of `metric`, `NaN` where undefined.
pub(super) fn values<S: ShiftMetrics>(shifts: &[S], metric: Metric) -> Vec<f64> {
    shifts.iter().map(|s| s.metric(metric)).collect()
}

/// The values of `metric` on the shifts where it is defined.
fn defined<S: ShiftMetrics>(shifts: &[S], metric: Metric) -> Vec<f64> {
    shifts
        .iter()
        .map(|s| s.metric(metric))
        .filter(|v| v.is_finite())
        .collect()
}

/// (shifts with `metric` above 0, shifts).
fn events<S: ShiftMetrics>(shifts: &[S], metric: Metric) -> (u64, u64) {
    let events = shifts.iter().filter(|s| s.metric(metric) > 0.0).count();
    (events as u64, shifts.len() as u64)
}

/// Each shift's (numerator, denominator) of a pooled ratio.
fn parts<S: ShiftMetrics>(shifts: &[S], num: Metric, den: Metric) -> Vec<(f64, f64)> {
    shifts
        .iter()
        .map(|s| (s.metric(num), s.metric(den)))
        .collect()
}

fn scaled(ci: ConfidenceInterval, scale: f64) -> ConfidenceInterval {
    ConfidenceInterval {
        lo: scale * ci.lo,
        hi: scale * ci.hi,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decision::Target;

    /// A shift with the given metrics; every other metric is 0.
    struct Shift(Vec<(Metric, f64)>);

    impl ShiftMetrics for Shift {
        fn metric(&self, metric: Metric) -> f64 {
            self.0
                .iter()
                .find(|(m, _)| *m == metric)
                .map_or(0.0, |&(_, v)| v)
        }
    }

    fn shifts(metric: Metric, values: &[f64]) -> Vec<Shift> {
        values.iter().map(|&v| Shift(vec![(metric, v)])).collect()
    }

    #[test]
    fn each_metric_has_one_kind_of_figure() {
        assert_eq!(Figure::of(Metric::Overflow), Figure::Rate(Metric::Overflow));
        let pooled = |metric: Metric| match Figure::of(metric) {
            Figure::Pooled { counts_events, .. } => Some(counts_events),
            _ => None,
        };
        assert_eq!(pooled(Metric::SafetyPct), Some(true));
        assert_eq!(pooled(Metric::HigherPeakPct), Some(true));
        assert_eq!(pooled(Metric::DevPct), Some(false));
        assert_eq!(pooled(Metric::Throughput), Some(false));
        assert_eq!(pooled(Metric::BaleThroughput), Some(false));
        assert_eq!(
            Figure::of(Metric::Collisions),
            Figure::Mean(Metric::Collisions)
        );
        assert_eq!(
            Figure::of(Metric::RewardPerEmpty),
            Figure::Mean(Metric::RewardPerEmpty)
        );
    }

    #[test]
    fn a_rate_is_the_share_of_shifts_and_its_difference_is_newcombes() {
        let a = shifts(Metric::Overflow, &[1.0, 0.0, 0.0, 1.0]);
        let b = shifts(Metric::Overflow, &[0.0; 4]);
        let (estimate, ci) = figure(Metric::Overflow, &a, RateInterval::Wilson, 10, 1);
        assert_eq!(estimate, 0.5);
        assert_eq!(ci, wilson_interval(2, 4, CONFIDENCE_LEVEL));
        let (change, ci) = difference(Metric::Overflow, &a, &b, Pairing::Unpaired, 0.95, 10, 1);
        assert_eq!(change, -0.5);
        assert_eq!(ci, newcombe_interval((2, 4), (0, 4), 0.95));
    }

    #[test]
    fn a_pooled_ratio_weighs_each_shift_by_its_denominator() {
        let shift = |violations, empties| {
            Shift(vec![
                (Metric::SafetyViolations, violations),
                (Metric::Empties, empties),
            ])
        };
        let safety = [shift(1.0, 10.0), shift(0.0, 30.0)];
        assert_eq!(Figure::of(Metric::SafetyPct).estimate(&safety), 2.5);
        assert!(Figure::of(Metric::SafetyPct)
            .estimate(&[shift(0.0, 0.0)])
            .is_nan());
    }

    #[test]
    fn a_mean_leaves_out_the_shifts_where_the_metric_is_undefined() {
        // A reward below 0, so that the interval is not clamped at 0.
        let reward = shifts(Metric::RewardPerEmpty, &[-1.0, f64::NAN, 3.0]);
        let (estimate, ci) = figure(Metric::RewardPerEmpty, &reward, RateInterval::Wilson, 10, 1);
        assert_eq!(estimate, 1.0);
        assert_eq!(ci, t_interval(&[-1.0, 3.0], CONFIDENCE_LEVEL));
        let (a, b) = (
            shifts(Metric::Collisions, &[1.0, 2.0, 3.0]),
            shifts(Metric::Collisions, &[2.0, 4.0, 6.0]),
        );
        let (change, ci) = difference(Metric::Collisions, &a, &b, Pairing::Paired, 0.95, 10, 1);
        assert_eq!(change, 2.0);
        assert_eq!(ci, t_interval(&[1.0, 2.0, 3.0], 0.95));
        let (_, ci) = difference(Metric::Collisions, &a, &b, Pairing::Unpaired, 0.95, 10, 1);
        assert_eq!(ci, welch_interval(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0], 0.95));
    }

    #[test]
    fn a_target_is_judged_on_its_metrics_figure_without_the_clamp_at_zero() {
        let collisions = shifts(Metric::Collisions, &[0.0, 0.0, 0.0, 4.0]);
        let judged =
            Target::Collisions.interval(&collisions, CONFIDENCE_LEVEL, RateInterval::Wilson, 10, 1);
        let (estimate, shown) =
            figure(Metric::Collisions, &collisions, RateInterval::Wilson, 10, 1);
        assert_eq!(estimate, Target::Collisions.estimate(&collisions));
        assert!(judged.lo < 0.0, "{judged:?}");
        assert_eq!(
            shown,
            ConfidenceInterval {
                lo: 0.0,
                hi: judged.hi
            }
        );
    }
}
