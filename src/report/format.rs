//! Fixed-precision number formatting shared by every report exporter, so
//! that a value reads the same in the Markdown, the PDF and the CSV files.

use crate::metrics::Metric;
use crate::stats::{ConfidenceInterval, Summary};

/// What a table shows for an undefined value.
pub(crate) const MISSING: &str = "n/a";

/// `value` with `decimals` decimals, `None` when it is not finite. Never
/// writes "-0.0": a rounded-away sign reads as a sign error.
pub(crate) fn fixed(value: f64, decimals: usize) -> Option<String> {
    if !value.is_finite() {
        return None;
    }
    let text = format!("{value:.decimals$}");
    let is_zero = text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.');
    Some(if is_zero {
        text.trim_start_matches('-').to_string()
    } else {
        text
    })
}

/// [`fixed`], with [`MISSING`] for an undefined value.
pub(crate) fn number(value: f64, decimals: usize) -> String {
    fixed(value, decimals).unwrap_or_else(|| MISSING.to_string())
}

/// A metric's value at the precision of its descriptor ([`Metric::info`]).
pub(crate) fn metric_value(metric: Metric, value: f64) -> String {
    number(value, metric.info().decimals)
}

/// `mean ± std`, as the seed tables show a seed's rollouts.
pub(crate) fn mean_std(metric: Metric, summary: &Summary) -> String {
    match fixed(summary.mean, metric.info().decimals) {
        Some(mean) => format!("{mean} ± {}", metric_value(metric, summary.std)),
        None => MISSING.to_string(),
    }
}

/// `mean [lo, hi]` with the 95% confidence interval, the interval on a line
/// of its own so that PDF tables stay narrow (Markdown joins the lines).
pub(crate) fn mean_ci(metric: Metric, mean: f64, ci: &ConfidenceInterval) -> String {
    match fixed(mean, metric.info().decimals) {
        Some(mean) => format!(
            "{mean}\n[{}, {}]",
            metric_value(metric, ci.lo),
            metric_value(metric, ci.hi)
        ),
        None => MISSING.to_string(),
    }
}

/// θ with as few decimals (at least two) as represent it, so that grid
/// points such as 0.05 and 0.15 stay distinct and aligned.
pub(crate) fn theta(theta: f64) -> String {
    (2..=6)
        .filter_map(|d| fixed(theta, d))
        .find(|text| {
            text.parse::<f64>()
                .is_ok_and(|parsed| (parsed - theta).abs() <= 1e-9)
        })
        .unwrap_or_else(|| number(theta, 6))
}

/// A CSV field for a float: six decimals, empty when undefined.
pub(crate) fn csv_float(value: f64) -> String {
    fixed(value, 6).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_drops_negative_zero_and_undefined_values() {
        assert_eq!(fixed(-0.0001, 1).as_deref(), Some("0.0"));
        assert_eq!(fixed(-1.25, 1).as_deref(), Some("-1.2"));
        assert_eq!(fixed(f64::NAN, 1), None);
        assert_eq!(number(f64::INFINITY, 2), MISSING);
    }

    #[test]
    fn theta_keeps_grid_points_distinct() {
        assert_eq!(theta(0.05), "0.05");
        assert_eq!(theta(0.1), "0.10");
        assert_eq!(theta(0.125), "0.125");
        assert_eq!(theta(1.0 / 3.0), "0.333333");
    }

    #[test]
    fn intervals_and_spreads_use_the_metric_precision() {
        let ci = ConfidenceInterval {
            lo: 0.01,
            hi: 0.0449,
        };
        assert_eq!(
            mean_ci(Metric::Overflow, 0.02, &ci),
            "0.020\n[0.010, 0.045]"
        );
        let summary = crate::stats::summarize([1.0, 2.0, 3.0]);
        assert_eq!(mean_std(Metric::Collisions, &summary), "2.0 ± 1.0");
    }
}
