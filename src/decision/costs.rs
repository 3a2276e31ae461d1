//! What a layout costs a shift under a policy (docs/costs.md): its presses
//! and containers, spread over the year's shifts, plus what its shifts'
//! overflows and queueing cost, minus what their volume earns by bale
//! class.

use crate::metrics::{Metric, ShiftMetrics};
use crate::scenario::CostSettings;

use super::figure::{mean_figure, MeanFigure};

/// A layout's cost over a set of shifts, in the scenario's currency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostFigure {
    /// The presses' and containers' yearly cost per shift.
    pub fixed_per_shift: f64,
    /// The mean cost per shift and its 95% interval.
    pub per_shift: MeanFigure,
    /// The same × `shifts_per_year`; `None` without it.
    pub per_year: Option<MeanFigure>,
}

/// One shift's cost on a layout whose presses and containers cost `fixed`
/// a shift. An amount not given counts 0.
pub fn shift_cost<S: ShiftMetrics>(costs: &CostSettings, fixed: f64, shift: &S) -> f64 {
    let amount = |given: Option<f64>| given.unwrap_or(0.0);
    let volume = |metric: Metric| shift.metric(metric);
    let (higher, lower) = (volume(Metric::VolumeHi), volume(Metric::VolumeLo));
    let other = volume(Metric::Volume) - higher - lower;
    let value = amount(costs.value_higher_peak) * higher
        + amount(costs.value_lower_peak) * lower
        + amount(costs.value_other) * other;
    fixed
        + amount(costs.overflow_stop) * shift.metric(Metric::Overflow)
        + amount(costs.queue_hour) * shift.metric(Metric::QueueHours)
        - value
}

/// The cost per shift of `presses` presses and `containers` containers
/// over `shifts`: a mean per shift, with a Student-t interval as every
/// mean per shift has (docs/sweep.md, "Intervals right for each kind of
/// figure"), and per year.
pub fn cost_figure<S: ShiftMetrics>(
    costs: &CostSettings,
    presses: usize,
    containers: usize,
    shifts: &[S],
) -> CostFigure {
    let fixed = costs.fixed_per_shift(presses, containers);
    let per_shift: Vec<f64> = shifts.iter().map(|s| shift_cost(costs, fixed, s)).collect();
    let per_shift = mean_figure(&per_shift);
    CostFigure {
        fixed_per_shift: fixed,
        per_shift,
        per_year: costs.shifts_per_year.map(|n| per_shift.times(f64::from(n))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shift given by its metrics.
    struct Shift(&'static [(Metric, f64)]);

    impl ShiftMetrics for Shift {
        fn metric(&self, metric: Metric) -> f64 {
            self.0
                .iter()
                .find(|(m, _)| *m == metric)
                .map_or(0.0, |(_, v)| *v)
        }
    }

    fn costs() -> CostSettings {
        CostSettings {
            currency: "EUR".into(),
            shifts_per_year: Some(500),
            press_per_year: Some(60_000.0),
            container_per_year: Some(2_500.0),
            overflow_stop: Some(4_000.0),
            queue_hour: Some(30.0),
            value_higher_peak: Some(12.0),
            value_lower_peak: Some(9.0),
            value_other: Some(5.0),
        }
    }

    #[test]
    fn a_shift_costs_its_share_of_the_year_plus_stops_and_queueing_minus_its_volume() {
        // 1 press and 4 containers: (60,000 + 4 × 2,500) / 500 = 140 a shift.
        let calm = Shift(&[
            (Metric::Volume, 300.0),
            (Metric::VolumeHi, 200.0),
            (Metric::VolumeLo, 60.0),
            (Metric::QueueHours, 0.5),
        ]);
        // 140 + 0.5 × 30 − (200 × 12 + 60 × 9 + 40 × 5 = 3,140) = −2,985.
        let figure = cost_figure(&costs(), 1, 4, &[&calm]);
        assert_eq!(figure.fixed_per_shift, 140.0);
        assert_eq!(figure.per_shift.estimate, -2_985.0);
        // An overflow stops the line: 140 + 4,000 + 2 × 30 − (100 × 12 + 0 + 20 × 5).
        let stopped = Shift(&[
            (Metric::Volume, 120.0),
            (Metric::VolumeHi, 100.0),
            (Metric::Overflow, 1.0),
            (Metric::QueueHours, 2.0),
        ]);
        assert_eq!(shift_cost(&costs(), 140.0, &stopped), 2_900.0);
        let both = cost_figure(&costs(), 1, 4, &[&calm, &stopped]);
        let per_shift = both.per_shift;
        assert_eq!(per_shift.estimate, (-2_985.0 + 2_900.0) / 2.0);
        // Student's t with one degree of freedom: 12.706 × the SE, 2,942.5.
        let half = 12.706_204_736 * 2_942.5;
        assert!((per_shift.ci.hi - per_shift.estimate - half).abs() < 1e-3);
        assert!((per_shift.estimate - per_shift.ci.lo - half).abs() < 1e-3);
        let year = both.per_year.unwrap();
        assert_eq!(year.estimate, 500.0 * per_shift.estimate);
        assert_eq!(year.ci.hi, 500.0 * per_shift.ci.hi);
    }

    #[test]
    fn an_amount_not_given_counts_zero_and_no_shifts_per_year_gives_no_yearly_cost() {
        let only_stops = CostSettings {
            overflow_stop: Some(4_000.0),
            shifts_per_year: None,
            press_per_year: None,
            container_per_year: None,
            queue_hour: None,
            value_higher_peak: None,
            value_lower_peak: None,
            value_other: None,
            ..costs()
        };
        let shifts = [
            Shift(&[(Metric::Overflow, 1.0), (Metric::Volume, 80.0)]),
            Shift(&[(Metric::Volume, 300.0), (Metric::QueueHours, 3.0)]),
        ];
        let figure = cost_figure(&only_stops, 2, 24, &shifts);
        assert_eq!(figure.fixed_per_shift, 0.0);
        assert_eq!(figure.per_shift.estimate, 2_000.0);
        assert_eq!(figure.per_year, None);
        assert_eq!(only_stops.given(), ["overflow_stop"]);
        // No shift costs less than 0: the interval stops at 0.
        assert_eq!(figure.per_shift.ci.lo, 0.0);
    }
}
