//! Statistics shared by the metrics, the learners and the report: means
//! and variances, summaries with standard errors, quantiles and bootstrap
//! confidence intervals. A leaf of the layer order (docs/architecture.md).

use std::cmp::Ordering;
use std::iter::Sum;

use num_traits::Float;
use rand::Rng;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
use statrs::function::beta::inv_beta_reg;

use crate::rng::seeded;

/// The arithmetic mean; `NaN` for no values.
pub fn mean<T: Float + Sum>(values: &[T]) -> T {
    values.iter().copied().sum::<T>() / count(values.len())
}

/// Σ (x − mean)² / max(n − 1, 1): the unbiased variance, 0 for one value.
pub fn sample_variance<T: Float + Sum>(values: &[T]) -> T {
    squared_deviations(values) / count(values.len().saturating_sub(1).max(1))
}

/// Σ (x − mean)² / n: the variance of the values as a whole population.
pub fn population_variance<T: Float + Sum>(values: &[T]) -> T {
    squared_deviations(values) / count(values.len())
}

fn squared_deviations<T: Float + Sum>(values: &[T]) -> T {
    let centre = mean(values);
    values.iter().map(|&v| (v - centre).powi(2)).sum()
}

fn count<T: Float>(n: usize) -> T {
    T::from(n).expect("a count is representable as a float")
}

/// Mean, spread and precision of a metric over episodes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Episodes where the metric was defined.
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for a single value.
    pub std: f64,
    /// Standard error of the mean.
    pub se: f64,
    /// 100 · std / mean; `NaN` when the mean is 0.
    pub cv_pct: f64,
}

/// Summarises the finite values (undefined per-episode ratios are skipped).
pub fn summarize(values: impl IntoIterator<Item = f64>) -> Summary {
    let finite: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    let n = finite.len();
    if n == 0 {
        return Summary {
            n,
            mean: f64::NAN,
            std: f64::NAN,
            se: f64::NAN,
            cv_pct: f64::NAN,
        };
    }
    let mean = mean(&finite);
    let std = sample_variance(&finite).sqrt();
    Summary {
        n,
        mean,
        std,
        se: std / (n as f64).sqrt(),
        cv_pct: if mean != 0.0 {
            100.0 * std / mean.abs()
        } else {
            f64::NAN
        },
    }
}

/// Coverage of every confidence interval of the report.
pub const CONFIDENCE_LEVEL: f64 = 0.95;

/// A two-sided confidence interval; both ends `NaN` when undefined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfidenceInterval {
    pub lo: f64,
    pub hi: f64,
}

impl ConfidenceInterval {
    const UNDEFINED: ConfidenceInterval = ConfidenceInterval {
        lo: f64::NAN,
        hi: f64::NAN,
    };

    /// The smallest interval holding both (an undefined end gives way to a
    /// defined one).
    fn hull(self, other: ConfidenceInterval) -> ConfidenceInterval {
        ConfidenceInterval {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }
}

/// Lower and upper tail probability of a two-sided interval at `level`.
fn tail(level: f64) -> f64 {
    (1.0 - level) / 2.0
}

/// Wilson score interval of a rate of `events` in `trials`: never of zero
/// width at zero events, and close to its nominal coverage even for rates
/// near 0 (docs/sweep.md, "Intervals"). Undefined without trials.
pub fn wilson_interval(events: u64, trials: u64, level: f64) -> ConfidenceInterval {
    if trials == 0 || events > trials {
        return ConfidenceInterval::UNDEFINED;
    }
    let z = Normal::standard().inverse_cdf(1.0 - tail(level));
    let (k, n) = (events as f64, trials as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    ConfidenceInterval {
        // At 0 or n events the exact end is the bound itself, not a rounding of it.
        lo: if events == 0 { 0.0 } else { centre - half },
        hi: if events == trials { 1.0 } else { centre + half },
    }
}

/// Clopper–Pearson ("exact") interval of a rate: at least its nominal
/// coverage for every true rate, so wider than Wilson's.
pub fn clopper_pearson_interval(events: u64, trials: u64, level: f64) -> ConfidenceInterval {
    if trials == 0 || events > trials {
        return ConfidenceInterval::UNDEFINED;
    }
    let (k, n) = (events as f64, trials as f64);
    ConfidenceInterval {
        lo: if events == 0 {
            0.0
        } else {
            inv_beta_reg(k, n - k + 1.0, tail(level))
        },
        hi: if events == trials {
            1.0
        } else {
            inv_beta_reg(k + 1.0, n - k, 1.0 - tail(level))
        },
    }
}

/// Student-t interval of the mean of the finite `values`; undefined with
/// fewer than two.
pub fn t_interval(values: &[f64], level: f64) -> ConfidenceInterval {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.len() < 2 {
        return ConfidenceInterval::UNDEFINED;
    }
    let n = finite.len() as f64;
    let t = StudentsT::new(0.0, 1.0, n - 1.0)
        .expect("positive degrees of freedom")
        .inverse_cdf(1.0 - tail(level));
    let centre = mean(&finite);
    let half = t * (sample_variance(&finite) / n).sqrt();
    ConfidenceInterval {
        lo: centre - half,
        hi: centre + half,
    }
}

/// Percentile-bootstrap interval of a ratio pooled over shifts, Σ numerator
/// / Σ denominator, resampling whole shifts (`(numerator, denominator)`
/// pairs): the shifts are the independent units, the events within one are
/// not. Undefined without a positive denominator or without resamples.
pub fn pooled_ratio_ci(
    shifts: &[(f64, f64)],
    resamples: usize,
    seed: u64,
    level: f64,
) -> ConfidenceInterval {
    let n = shifts.len();
    if n == 0 || resamples == 0 || shifts.iter().all(|&(_, d)| d <= 0.0) {
        return ConfidenceInterval::UNDEFINED;
    }
    let mut rng = seeded(seed);
    let ratios = (0..resamples)
        .map(|_| {
            let (mut num, mut den) = (0.0, 0.0);
            for _ in 0..n {
                let (a, b) = shifts[rng.gen_range(0..n)];
                num += a;
                den += b;
            }
            num / den
        })
        .collect();
    percentile_interval(ratios, level)
}

/// [`pooled_ratio_difference_ci`] of ratios of event counts, widened to
/// cover Newcombe's interval of the pooled counts, as
/// [`pooled_count_ratio_ci`] widens a single ratio to Wilson's: it never
/// collapses to a point at zero events.
pub fn pooled_count_ratio_difference_ci(
    a: &[(f64, f64)],
    b: &[(f64, f64)],
    paired: bool,
    resamples: usize,
    seed: u64,
    level: f64,
) -> ConfidenceInterval {
    pooled_ratio_difference_ci(a, b, paired, resamples, seed, level).hull(newcombe_interval(
        pooled_counts(a),
        pooled_counts(b),
        level,
    ))
}

/// The central `level` interval of bootstrap replicates, from the finite
/// ones; undefined without any.
fn percentile_interval(replicates: Vec<f64>, level: f64) -> ConfidenceInterval {
    let mut finite: Vec<f64> = replicates.into_iter().filter(|r| r.is_finite()).collect();
    if finite.is_empty() {
        return ConfidenceInterval::UNDEFINED;
    }
    finite.sort_by(f64::total_cmp);
    ConfidenceInterval {
        lo: quantile(&finite, tail(level)),
        hi: quantile(&finite, 1.0 - tail(level)),
    }
}

/// [`pooled_ratio_ci`] of a ratio of event counts (events per trial, e.g.
/// safety violations per empty), widened to cover the Wilson interval of
/// the pooled counts: the bootstrap allows for events clustering within
/// shifts, and Wilson keeps the interval from collapsing to one point when
/// no shift (or every trial) has an event.
pub fn pooled_count_ratio_ci(
    shifts: &[(f64, f64)],
    resamples: usize,
    seed: u64,
    level: f64,
) -> ConfidenceInterval {
    let (events, trials) = pooled_counts(shifts);
    pooled_ratio_ci(shifts, resamples, seed, level).hull(wilson_interval(events, trials, level))
}

/// Σ events and Σ trials over `(events, trials)` shifts, as whole counts.
fn pooled_counts(shifts: &[(f64, f64)]) -> (u64, u64) {
    let (events, trials) = shifts
        .iter()
        .fold((0.0, 0.0), |(e, t), &(a, b)| (e + a, t + b));
    (events.round() as u64, trials.round() as u64)
}

/// Welch's interval of mean(`b`) − mean(`a`) for independent samples of
/// unequal variance (finite values only); undefined with fewer than two
/// values in either, or with no spread in both.
pub fn welch_interval(a: &[f64], b: &[f64], level: f64) -> ConfidenceInterval {
    let finite = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect::<Vec<f64>>()
    };
    let (a, b) = (finite(a), finite(b));
    if a.len() < 2 || b.len() < 2 {
        return ConfidenceInterval::UNDEFINED;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (va, vb) = (sample_variance(&a) / na, sample_variance(&b) / nb);
    let centre = mean(&b) - mean(&a);
    if va + vb == 0.0 {
        return ConfidenceInterval {
            lo: centre,
            hi: centre,
        };
    }
    // Welch–Satterthwaite degrees of freedom.
    let df = (va + vb).powi(2) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    let t = StudentsT::new(0.0, 1.0, df)
        .expect("positive degrees of freedom")
        .inverse_cdf(1.0 - tail(level));
    let half = t * (va + vb).sqrt();
    ConfidenceInterval {
        lo: centre - half,
        hi: centre + half,
    }
}

/// Newcombe's hybrid score interval of the difference of two independent
/// rates, `events_b / trials_b − events_a / trials_a`, from the Wilson
/// intervals of each (Newcombe 1998, method 10): it keeps Wilson's
/// coverage near rates of 0 and never collapses to a point.
pub fn newcombe_interval(
    (events_a, trials_a): (u64, u64),
    (events_b, trials_b): (u64, u64),
    level: f64,
) -> ConfidenceInterval {
    if trials_a == 0 || trials_b == 0 {
        return ConfidenceInterval::UNDEFINED;
    }
    let (pa, pb) = (
        events_a as f64 / trials_a as f64,
        events_b as f64 / trials_b as f64,
    );
    let (wa, wb) = (
        wilson_interval(events_a, trials_a, level),
        wilson_interval(events_b, trials_b, level),
    );
    score_difference(pa, &wa, pb, &wb, 0.0)
}

/// Newcombe's interval of the difference of two rates measured on the same
/// trials (paired: one `(a, b)` outcome per trial), `rate(b) − rate(a)`:
/// the Wilson limits of both rates combined with their phi correlation
/// (Newcombe 1998, paired method 10).
pub fn newcombe_paired_interval(outcomes: &[(bool, bool)], level: f64) -> ConfidenceInterval {
    let n = outcomes.len() as u64;
    if n == 0 {
        return ConfidenceInterval::UNDEFINED;
    }
    let count = |f: fn(&(bool, bool)) -> bool| outcomes.iter().filter(|o| f(o)).count() as f64;
    let both = count(|&(a, b)| a && b);
    let only_a = count(|&(a, b)| a && !b);
    let only_b = count(|&(a, b)| !a && b);
    let neither = count(|&(a, b)| !a && !b);
    let (events_a, events_b) = (both + only_a, both + only_b);
    let denominator =
        ((both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)).sqrt();
    let phi = if denominator > 0.0 {
        (both * neither - only_a * only_b) / denominator
    } else {
        0.0
    };
    let (pa, pb) = (events_a / n as f64, events_b / n as f64);
    let (wa, wb) = (
        wilson_interval(events_a as u64, n, level),
        wilson_interval(events_b as u64, n, level),
    );
    score_difference(pa, &wa, pb, &wb, phi)
}

/// The square-and-add step of Newcombe's intervals for `pb − pa`, with the
/// correlation `phi` of the two estimates (0 when independent).
fn score_difference(
    pa: f64,
    wa: &ConfidenceInterval,
    pb: f64,
    wb: &ConfidenceInterval,
    phi: f64,
) -> ConfidenceInterval {
    let spread = |x: f64, y: f64| (x * x - 2.0 * phi * x * y + y * y).max(0.0).sqrt();
    let centre = pb - pa;
    ConfidenceInterval {
        lo: centre - spread(pb - wb.lo, wa.hi - pa),
        hi: centre + spread(wb.hi - pb, pa - wa.lo),
    }
}

/// Percentile-bootstrap interval of the difference of two ratios pooled
/// over shifts, ratio(`b`) − ratio(`a`), each shift a `(numerator,
/// denominator)` pair. `paired` resamples shift indices jointly (`a[i]`
/// and `b[i]` ran on the same shift), otherwise each side on its own.
/// Undefined without a positive denominator on both sides.
pub fn pooled_ratio_difference_ci(
    a: &[(f64, f64)],
    b: &[(f64, f64)],
    paired: bool,
    resamples: usize,
    seed: u64,
    level: f64,
) -> ConfidenceInterval {
    let undefined = |s: &[(f64, f64)]| s.is_empty() || s.iter().all(|&(_, d)| d <= 0.0);
    if undefined(a) || undefined(b) || resamples == 0 || (paired && a.len() != b.len()) {
        return ConfidenceInterval::UNDEFINED;
    }
    let mut rng = seeded(seed);
    let differences = (0..resamples)
        .map(|_| {
            let (mut sum_a, mut sum_b) = ((0.0, 0.0), (0.0, 0.0));
            let add = |sum: &mut (f64, f64), (num, den): (f64, f64)| {
                sum.0 += num;
                sum.1 += den;
            };
            if paired {
                for _ in 0..a.len() {
                    let i = rng.gen_range(0..a.len());
                    add(&mut sum_a, a[i]);
                    add(&mut sum_b, b[i]);
                }
            } else {
                for _ in 0..a.len() {
                    add(&mut sum_a, a[rng.gen_range(0..a.len())]);
                }
                for _ in 0..b.len() {
                    add(&mut sum_b, b[rng.gen_range(0..b.len())]);
                }
            }
            sum_b.0 / sum_b.1 - sum_a.0 / sum_a.1
        })
        .collect();
    percentile_interval(differences, level)
}

/// Linear interpolation between the order statistics of `sorted`.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    let position = p * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    let weight = position - below as f64;
    sorted[below] + weight * (sorted[above] - sorted[below])
}

/// Orders defined values ascending and puts undefined (`NaN`) ones last.
pub fn nan_last(a: f64, b: f64) -> Ordering {
    match (a.is_nan(), b.is_nan()) {
        (false, false) => a.partial_cmp(&b).unwrap_or(Ordering::Equal),
        (true, true) => Ordering::Equal,
        (true, false) => Ordering::Greater,
        (false, true) => Ordering::Less,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variances_divide_by_n_minus_one_and_by_n() {
        let values = [1.0f64, 2.0, 3.0, 6.0];
        assert_eq!(mean(&values), 3.0);
        assert_eq!(sample_variance(&values), 14.0 / 3.0);
        assert_eq!(population_variance(&values), 3.5);
        assert_eq!(sample_variance(&[4.0f32]), 0.0);
        assert!(mean::<f64>(&[]).is_nan());
    }

    #[test]
    fn summaries_skip_undefined_values() {
        let s = summarize([1.0, f64::NAN, 3.0]);
        assert_eq!((s.n, s.mean), (2, 2.0));
        assert_eq!(s.std, 2f64.sqrt());
        assert_eq!(s.se, 1.0);
        assert!(summarize([f64::NAN]).mean.is_nan());
        assert_eq!(summarize([5.0]).std, 0.0);
    }

    #[test]
    fn rate_intervals_match_published_values() {
        // Wilson 95% for 0/75 and 3/75; Clopper–Pearson for 0/75 is
        // 1 − 0.025^(1/75) and for 10/100 [0.0490, 0.1762] (textbook values).
        let w0 = wilson_interval(0, 75, CONFIDENCE_LEVEL);
        assert_eq!(w0.lo, 0.0);
        assert!((w0.hi - 0.048724).abs() < 1e-6, "{w0:?}");
        let w3 = wilson_interval(3, 75, CONFIDENCE_LEVEL);
        assert!(
            (w3.lo - 0.013696).abs() < 1e-6 && (w3.hi - 0.111130).abs() < 1e-6,
            "{w3:?}"
        );
        let c0 = clopper_pearson_interval(0, 75, CONFIDENCE_LEVEL);
        assert!(
            (c0.hi - (1.0 - 0.025f64.powf(1.0 / 75.0))).abs() < 1e-9,
            "{c0:?}"
        );
        let c10 = clopper_pearson_interval(10, 100, CONFIDENCE_LEVEL);
        assert!(
            (c10.lo - 0.0490).abs() < 1e-4 && (c10.hi - 0.1762).abs() < 1e-4,
            "{c10:?}"
        );
        assert_eq!(wilson_interval(75, 75, CONFIDENCE_LEVEL).hi, 1.0);
        assert!(wilson_interval(0, 0, CONFIDENCE_LEVEL).lo.is_nan());
    }

    #[test]
    fn newcombe_and_welch_match_published_values() {
        // Newcombe (1998), Statistics in Medicine 17, table II, example (a):
        // 56/70 against 48/80, method 10 gives 0.0524 to 0.3339.
        let ci = newcombe_interval((48, 80), (56, 70), CONFIDENCE_LEVEL);
        assert!(
            (ci.lo - 0.0524).abs() < 5e-4 && (ci.hi - 0.3339).abs() < 5e-4,
            "{ci:?}"
        );
        // Two identical outcome sequences (phi = 1): the paired interval is
        // narrow around 0, far narrower than the unpaired one.
        let same: Vec<(bool, bool)> = (0..40).map(|i| (i % 4 == 0, i % 4 == 0)).collect();
        let paired = newcombe_paired_interval(&same, CONFIDENCE_LEVEL);
        assert!(paired.lo < 0.0 && paired.hi > 0.0, "{paired:?}");
        let unpaired = newcombe_interval((10, 40), (10, 40), CONFIDENCE_LEVEL);
        assert!(
            paired.hi - paired.lo < 0.5 * (unpaired.hi - unpaired.lo),
            "pairing narrows: {paired:?} vs {unpaired:?}"
        );
        // Welch with equal variances and sizes is the pooled t interval:
        // means 3 and 5, variance 14/3 each, n = 4, df = 6, t = 2.446912.
        let a = [1.0, 2.0, 3.0, 6.0];
        let b = [3.0, 4.0, 5.0, 8.0];
        let w = welch_interval(&a, &b, CONFIDENCE_LEVEL);
        let half = 2.446912 * (2.0 * 14.0 / 3.0 / 4.0f64).sqrt();
        assert!(
            (w.lo - (2.0 - half)).abs() < 1e-5 && (w.hi - (2.0 + half)).abs() < 1e-5,
            "{w:?}"
        );
    }

    #[test]
    fn t_interval_of_a_known_sample() {
        // Mean 3, SE sqrt(14/3/4), t(3; 0.975) = 3.182446.
        let ci = t_interval(&[1.0, 2.0, 3.0, 6.0], CONFIDENCE_LEVEL);
        let half = 3.182446 * (14.0f64 / 3.0 / 4.0).sqrt();
        assert!((ci.lo - (3.0 - half)).abs() < 1e-5 && (ci.hi - (3.0 + half)).abs() < 1e-5);
        assert!(t_interval(&[1.0], CONFIDENCE_LEVEL).lo.is_nan());
    }

    #[test]
    fn pooled_ratio_of_constant_shifts_is_a_point() {
        let ci = pooled_ratio_ci(
            &[(1.0, 10.0), (2.0, 20.0), (0.0, 0.0)],
            300,
            5,
            CONFIDENCE_LEVEL,
        );
        assert!(
            (ci.lo - 0.1).abs() < 1e-12 && (ci.hi - 0.1).abs() < 1e-12,
            "{ci:?}"
        );
        assert!(pooled_ratio_ci(&[(0.0, 0.0)], 300, 5, CONFIDENCE_LEVEL)
            .hi
            .is_nan());
    }

    #[test]
    fn quantile_interpolates_between_order_statistics() {
        let sorted = [0.0, 10.0, 20.0, 30.0, 40.0];
        assert_eq!(quantile(&sorted, 0.0), 0.0);
        assert_eq!(quantile(&sorted, 0.5), 20.0);
        assert_eq!(quantile(&sorted, 0.1), 4.0);
        assert_eq!(quantile(&sorted, 1.0), 40.0);
    }

    #[test]
    fn nan_sorts_after_every_number() {
        let mut values = [f64::NAN, 2.0, -1.0, f64::NAN, 0.5];
        values.sort_by(|a, b| nan_last(*a, *b));
        assert_eq!(&values[..3], &[-1.0, 0.5, 2.0]);
        assert!(values[3].is_nan() && values[4].is_nan());
    }
}
