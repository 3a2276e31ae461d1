//! The charts' value and category axes, with tick positions and labels
//! chosen here rather than by plotters.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// A linear axis with "nice" tick positions (1, 2, 2.5 or 5 × 10ⁿ).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Axis {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) ticks: Vec<f64>,
    decimals: usize,
    /// No finite value was given; the axis shows a placeholder range.
    pub(super) is_empty: bool,
}

/// Whether an axis reaches zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Zero {
    /// Bars grow from zero.
    Always,
    /// A quantity none of whose values is negative (a rate, a count, a
    /// volume) is drawn from zero, so that heights compare.
    IfNonNegative,
    /// Positions (θ, layout size, time): the range of the values, never
    /// padded below zero when none is negative.
    Never,
}

impl Axis {
    /// Ticks at "nice" steps over the finite `values`. Values that are all
    /// whole numbers and spread over at least 2 (container counts, steps)
    /// get whole-number ticks.
    pub(super) fn covering(
        values: impl Iterator<Item = f64>,
        zero: Zero,
        target_ticks: usize,
    ) -> Axis {
        let (mut min, mut max, mut whole) = (f64::INFINITY, f64::NEG_INFINITY, true);
        for v in values.filter(|v| v.is_finite()) {
            min = min.min(v);
            max = max.max(v);
            whole &= v.fract() == 0.0;
        }
        let is_empty = !min.is_finite();
        let counts = !is_empty && whole && max - min >= 2.0;
        let non_negative = !is_empty && min >= 0.0;
        let include_zero = match zero {
            Zero::Always => true,
            Zero::IfNonNegative => non_negative,
            Zero::Never => false,
        };
        let (mut lo, mut hi) = if is_empty { (0.0, 1.0) } else { (min, max) };
        if include_zero {
            lo = lo.min(0.0);
            hi = hi.max(0.0);
        }
        let span = hi - lo;
        if span <= f64::EPSILON * hi.abs().max(lo.abs()).max(1.0) {
            let pad = if hi == 0.0 { 1.0 } else { hi.abs() * 0.1 };
            lo -= pad;
            hi += pad;
        }
        let mut step = nice_step((hi - lo) / target_ticks.max(1) as f64);
        if counts {
            // 2.5 is the one nice step that is not whole: 12..24 gets 2.
            step = step.max(1.0).floor();
        }
        let (data_lo, data_hi) = (lo, hi);
        let mut lo = (data_lo / step).floor() * step;
        let mut hi = (data_hi / step).ceil() * step;
        // Data touching an end gets one more step of room so that extreme
        // markers and whiskers do not sit on the frame; a bar baseline at
        // zero stays flush with the axis.
        let touch = (hi - lo) * 0.01;
        if data_lo - lo < touch && !(include_zero && data_lo == 0.0) {
            lo -= step;
        }
        if hi - data_hi < touch && !(include_zero && data_hi == 0.0) {
            hi += step;
        }
        if non_negative {
            lo = lo.max(0.0);
        }
        let first = (lo / step).round() as i64;
        let last = (hi / step).round() as i64;
        let ticks = (first..=last)
            .map(|k| k as f64 * step)
            .map(|t| if t == 0.0 { 0.0 } else { t })
            .collect();
        Axis {
            lo,
            hi,
            ticks,
            decimals: decimals_for_step(step),
            is_empty,
        }
    }

    /// The axis ending at `ceiling` where it went past it: a quantity that
    /// cannot exceed it gets no room or tick beyond.
    pub(super) fn capped(mut self, ceiling: f64) -> Axis {
        if self.hi > ceiling && self.lo < ceiling {
            self.hi = ceiling;
            self.ticks.retain(|t| *t <= ceiling * (1.0 + 1e-9));
        }
        self
    }

    /// Category `i` is centred on `x = i`, each in a slot one unit wide.
    pub(super) fn categorical(count: usize) -> Axis {
        Axis {
            lo: -0.5,
            hi: count.max(1) as f64 - 0.5,
            ticks: (0..count).map(|i| i as f64).collect(),
            decimals: 0,
            is_empty: count == 0,
        }
    }

    pub(super) fn format(&self, value: f64) -> String {
        let magnitude = self.lo.abs().max(self.hi.abs());
        if magnitude >= 1e6 || self.decimals > 5 {
            if value == 0.0 {
                return "0".to_string();
            }
            let text = format!("{value:.3e}");
            let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
            let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
            return format!("{mantissa}e{exponent}");
        }
        let text = format!("{value:.*}", self.decimals);
        // "-0.0" reads as a sign error; rounding can produce it near zero.
        if text
            .trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            text.trim_start_matches('-').to_string()
        } else {
            text
        }
    }
}

/// plotters draws grid lines and tick labels exactly at `ticks`; its own
/// tick heuristic may miss category centres and ignores our number format.
impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.lo..self.hi).map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn nice_step(raw: f64) -> f64 {
    if !raw.is_finite() || raw <= 0.0 {
        return 1.0;
    }
    let magnitude = 10f64.powf(raw.log10().floor());
    let fraction = raw / magnitude;
    let nice = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|n| fraction <= *n + 1e-9)
        .unwrap_or(10.0);
    nice * magnitude
}

fn decimals_for_step(step: f64) -> usize {
    (0..=12)
        .find(|d| {
            let scaled = step * 10f64.powi(*d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(12)
}

pub(super) fn category_at(categories: &[String], position: f64) -> String {
    let index = position.round();
    if index < 0.0 {
        return String::new();
    }
    categories.get(index as usize).cloned().unwrap_or_default()
}
