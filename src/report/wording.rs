//! How the report words the decisions of [`crate::decision`]: a target, and
//! a sizing verdict's answer, binding target and next N, the same in every
//! table, the JSON and what `report` prints.

use crate::decision::{RangeEnd, Side, SizingVerdict, Target, TargetCheck, Verdict};
use crate::metrics::Metric;
use crate::report::format;
use crate::scenario::{parse_prefix_layout, Scenario};
use crate::sim::hours;

/// E.g. `overflow rate ≤ 0.050`; the collision target also in hours of
/// queueing, e.g. `collision steps ≤ 5.0 (0.014 h of queueing)`.
pub(crate) fn describe_target(target: Target, scenario: &Scenario) -> String {
    let metric = target.metric();
    let limit = target.limit(&scenario.file.sizing);
    let text = format!(
        "{} {} {}",
        metric.label(&scenario.volume_unit),
        target.relation(),
        format::metric_value(metric, limit)
    );
    match target {
        Target::Collisions => format!(
            "{text} ({} h of queueing)",
            format::metric_value(Metric::QueueHours, hours(limit, scenario.file.episode.dt))
        ),
        _ => text,
    }
}

/// A layout's verdict in the report's words: "too close to call" is what a
/// plant engineer says where the statistics say undecided.
pub(crate) fn verdict_word(verdict: Verdict) -> &'static str {
    match verdict {
        Verdict::Pass => "pass",
        Verdict::Undecided => "too close to call",
        Verdict::Fail => "fail",
    }
}

/// `text` with its first letter upper case.
pub(crate) fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or(String::new(), |first| {
        first.to_uppercase().chain(chars).collect()
    })
}

/// `n` things, e.g. `1 press`, `2 presses`.
pub(crate) fn counted(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// A layout by its counts, e.g. `12 containers, 2 presses` for `12b2p`;
/// a name not of that form as it is.
pub(crate) fn layout_words(layout: &str) -> String {
    match parse_prefix_layout(layout) {
        Some((n, m)) => format!(
            "{}, {}",
            counted(n, "container", "containers"),
            counted(m, "press", "presses")
        ),
        None => layout.to_string(),
    }
}

/// A target as a plant says it, where a rate reads better as "one in k":
/// the overflow limit 0.05 is one stopped shift in 20, the safety limit 5%
/// one empty in 20 above the critical limit.
pub(crate) fn target_in_plant_terms(target: Target, scenario: &Scenario) -> String {
    let limit = target.limit(&scenario.file.sizing);
    let one_in = |share: f64| (share > 0.0 && share < 1.0).then(|| format::number(1.0 / share, 0));
    let plain = match target {
        Target::Overflow => one_in(limit).map(|k| format!("at most one stopped shift in {k}")),
        Target::Safety => one_in(limit / 100.0)
            .map(|k| format!("at most one empty in {k} above the critical limit")),
        _ => None,
    };
    let text = describe_target(target, scenario);
    match plain {
        Some(plain) => format!("{text} ({plain})"),
        None => text,
    }
}

/// A sizing verdict in words.
pub trait VerdictWording {
    /// E.g. `at least 12 (every studied layout passes)`, `10 (10b1p)`,
    /// `none (fails at 7)` or `too close to call at 7`.
    fn largest_text(&self) -> String;
    /// The binding target at the recommended N and its margin, e.g.
    /// `safety 3.10 ≤ 5.00 (margin 38.0%)`.
    fn margin_text(&self) -> String;
    /// What happens at the next N, e.g. `fails at 11: safety 5.2–7.3 > 5.00`
    /// or `too close to call at 11 (overflow 0.031–0.068 around 0.050
    /// after 2000 shifts)`, or `none within the studied layouts`.
    fn stop_text(&self) -> String;
    /// What kind of answer it is: exact where a studied layout past it
    /// fails or stays undecided, a lower bound where every studied layout
    /// passes (docs/sweep.md, "Two answers").
    fn kind_text(&self) -> String;
}

/// Why the studied range ends, e.g. `no trained policies for 13b1p`.
fn range_end_text(end: Option<&RangeEnd>) -> String {
    match end {
        None | Some(RangeEnd::Listed) => "every studied layout passes".to_string(),
        Some(RangeEnd::Cap { max_per_press }) => {
            format!("the cap of {max_per_press} containers per press")
        }
        Some(RangeEnd::Missing { layout, inputs, .. }) => format!("no {inputs} for {layout}"),
    }
}

impl VerdictWording for SizingVerdict {
    fn largest_text(&self) -> String {
        match (self.largest, &self.stop) {
            (Some(n), None) => {
                format!("at least {n} ({})", range_end_text(self.range_end.as_ref()))
            }
            (Some(n), Some(_)) => format!("{n} ({})", self.layouts.join(", ")),
            (None, Some(stop)) if stop.verdict == Verdict::Fail => {
                format!("none (fails at {})", stop.containers)
            }
            (None, Some(stop)) => format!("too close to call at {}", stop.containers),
            (None, None) => "no data".to_string(),
        }
    }

    fn kind_text(&self) -> String {
        match (self.largest, &self.stop) {
            (Some(_), None) => format!("lower bound: {}", range_end_text(self.range_end.as_ref())),
            (_, Some(stop)) if stop.verdict == Verdict::Fail => {
                "exact: the next layout fails".to_string()
            }
            (_, Some(_)) => "exact: the next layout is too close to call".to_string(),
            (None, None) => "no data".to_string(),
        }
    }

    fn margin_text(&self) -> String {
        let Some(binding) = &self.binding else {
            return "—".to_string();
        };
        let check = &binding.check;
        let target = check.target;
        let show = |value: f64| match target {
            Target::Overflow => format!("{}%", format::number(100.0 * value, 1)),
            Target::Safety | Target::Deviation | Target::HigherPeak => {
                format!("{}%", format::metric_value(target.metric(), value))
            }
            Target::Collisions | Target::Throughput => format::metric_value(target.metric(), value),
        };
        let estimate = show(check.estimate);
        let figure = match target {
            Target::Overflow => format!("overflow in {estimate} of shifts"),
            Target::Safety => format!("{estimate} of empties above the safety limit"),
            Target::Collisions => format!("{estimate} collision steps per shift"),
            Target::Deviation => format!("volume deviation {estimate} of volume"),
            Target::Throughput => format!("throughput {estimate} per press-hour"),
            Target::HigherPeak => format!("{estimate} of empties at the higher peak"),
        };
        let side = match target.side() {
            Side::AtMost => "at most",
            Side::AtLeast => "at least",
        };
        format!(
            "{figure} ({side} {} at {}% confidence; limit {})",
            show(check.deciding_bound()),
            format::number(100.0 * binding.level, 1),
            show(check.limit)
        )
    }

    fn stop_text(&self) -> String {
        let Some(stop) = &self.stop else {
            return match &self.range_end {
                Some(RangeEnd::Missing {
                    layout,
                    inputs,
                    command,
                }) => format!("{layout} not studied: no {inputs} (make them: {command}; then run the sweep again)"),
                Some(RangeEnd::Cap { max_per_press }) => format!(
                    "not studied past the cap of {max_per_press} containers per press (sizing.max_per_press)"
                ),
                _ => "none within the studied layouts".to_string(),
            };
        };
        let interval = |c: &TargetCheck| {
            let metric = c.target.metric();
            format!(
                "{} {}–{}",
                c.target.name(),
                format::metric_value(metric, c.interval.lo),
                format::metric_value(metric, c.interval.hi)
            )
        };
        let listed = |text: &dyn Fn(&TargetCheck) -> String| {
            stop.checks.iter().map(text).collect::<Vec<_>>().join(", ")
        };
        match (stop.verdict, stop.finished) {
            (Verdict::Fail, _) => format!(
                "fails at {} ({}): {} after {} shifts",
                stop.containers,
                stop.layout,
                listed(&|c| format!(
                    "{} {} limit {}",
                    interval(c),
                    if c.target.side() == Side::AtMost {
                        "above"
                    } else {
                        "below"
                    },
                    format::metric_value(c.target.metric(), c.limit)
                )),
                stop.shifts
            ),
            (_, true) => format!(
                "too close to call at {} ({}): {} around {} after {} shifts",
                stop.containers,
                stop.layout,
                listed(&interval),
                listed(&|c| format::metric_value(c.target.metric(), c.limit)),
                stop.shifts
            ),
            (_, false) => format!(
                "too close to call at {} ({}): evaluation unfinished after {} shifts",
                stop.containers, stop.layout, stop.shifts
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decision::{Binding, Stop};
    use crate::stats::ConfidenceInterval;

    /// Collision steps ≤ 120 with the interval 90–`hi`.
    fn collisions(hi: f64, verdict: Verdict) -> TargetCheck {
        TargetCheck {
            target: Target::Collisions,
            limit: 120.0,
            estimate: 100.0,
            interval: ConfidenceInterval { lo: 90.0, hi },
            verdict,
        }
    }

    #[test]
    fn an_undecided_stop_names_its_size_layout_intervals_and_limits() {
        let verdict = SizingVerdict {
            largest: Some(7),
            layouts: vec!["7b1p".into()],
            binding: None,
            stop: Some(Stop {
                containers: 8,
                layout: "8b".into(),
                verdict: Verdict::Undecided,
                checks: vec![collisions(130.0, Verdict::Undecided)],
                shifts: 75,
                finished: true,
            }),
            range_end: None,
        };
        assert!(verdict
            .stop_text()
            .starts_with("too close to call at 8 (8b)"));
        assert_eq!(
            verdict.stop_text(),
            "too close to call at 8 (8b): collisions 90.0–130.0 around 120.0 after 75 shifts"
        );
        assert_eq!(verdict.largest_text(), "7 (7b1p)");
        assert_eq!(verdict.margin_text(), "—");
    }

    #[test]
    fn when_every_layout_passes_the_answer_says_at_least() {
        let verdict = SizingVerdict {
            largest: Some(12),
            layouts: vec!["12b1p".into()],
            binding: Some(Binding {
                layout: "12b1p".into(),
                check: collisions(110.0, Verdict::Pass),
                level: 0.99,
            }),
            stop: None,
            range_end: None,
        };
        assert_eq!(
            verdict.largest_text(),
            "at least 12 (every studied layout passes)"
        );
        // The estimate, then the interval's bound against the limit.
        assert_eq!(
            verdict.margin_text(),
            "100.0 collision steps per shift (at most 110.0 at 99.0% confidence; limit 120.0)"
        );
        assert_eq!(verdict.stop_text(), "none within the studied layouts");
    }

    #[test]
    fn a_lower_bound_says_why_the_range_ends_and_how_to_go_further() {
        let mut verdict = SizingVerdict {
            largest: Some(12),
            layouts: vec!["12b1p".into()],
            binding: None,
            stop: None,
            range_end: Some(RangeEnd::Missing {
                layout: "13b1p".into(),
                inputs: "trained policies".into(),
                command: "bunkerlab train --layout 13b1p".into(),
            }),
        };
        assert_eq!(
            verdict.largest_text(),
            "at least 12 (no trained policies for 13b1p)"
        );
        assert_eq!(
            verdict.kind_text(),
            "lower bound: no trained policies for 13b1p"
        );
        assert_eq!(
            verdict.stop_text(),
            "13b1p not studied: no trained policies (make them: bunkerlab train --layout 13b1p; then run the sweep again)"
        );
        verdict.range_end = Some(RangeEnd::Cap { max_per_press: 30 });
        assert_eq!(
            verdict.largest_text(),
            "at least 12 (the cap of 30 containers per press)"
        );
        assert_eq!(
            verdict.stop_text(),
            "not studied past the cap of 30 containers per press (sizing.max_per_press)"
        );
    }

    #[test]
    fn layouts_are_named_by_their_counts() {
        assert_eq!(layout_words("12b2p"), "12 containers, 2 presses");
        assert_eq!(layout_words("1b1p"), "1 container, 1 press");
        assert_eq!(layout_words("plant-a"), "plant-a");
        assert_eq!(verdict_word(Verdict::Undecided), "too close to call");
    }

    #[test]
    fn rate_targets_are_also_said_as_one_in_k() {
        let scenario = Scenario::embedded();
        assert_eq!(
            target_in_plant_terms(Target::Overflow, &scenario),
            "overflow rate ≤ 0.050 (at most one stopped shift in 20)"
        );
        assert!(target_in_plant_terms(Target::Safety, &scenario)
            .ends_with("(at most one empty in 20 above the critical limit)"));
        assert_eq!(
            target_in_plant_terms(Target::Throughput, &scenario),
            describe_target(Target::Throughput, &scenario)
        );
    }
}
