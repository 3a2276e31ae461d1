//! A variant's press outages (docs/scenario.md, `[[variant.maintenance]]`
//! and `[[variant.breakdown]]`): the serde types, their checks and what
//! the simulator makes of them.

use serde::{Deserialize, Serialize};

use super::schema::{ScenarioFile, VariantSettings};
use super::validate::Checker;
use crate::limits;
use crate::sim::{hours, Breakdowns, DurationLaw, MaintenanceWindow, Outages, SECONDS_PER_HOUR};

/// A scheduled maintenance window: press `press` (from 1) is down from
/// `start_hour` for `duration_hours` of every shift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaintenanceSettings {
    pub press: usize,
    pub start_hour: f64,
    pub duration_hours: f64,
}

/// Random breakdowns of press `press` (from 1), or of every press when it
/// is left out, each press on its own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakdownSettings {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub press: Option<usize>,
    /// From the shift's start, or the end of the last repair, to a failure.
    pub between_failures: DurationSettings,
    pub repair: DurationSettings,
}

/// A random duration in hours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "distribution", rename_all = "lowercase", deny_unknown_fields)]
pub enum DurationSettings {
    Exponential { mean_hours: f64 },
    Lognormal { mean_hours: f64, cv: f64 },
    Fixed { hours: f64 },
}

impl DurationSettings {
    fn law(&self) -> DurationLaw {
        match *self {
            DurationSettings::Exponential { mean_hours } => DurationLaw::Exponential {
                mean: mean_hours * SECONDS_PER_HOUR,
            },
            DurationSettings::Lognormal { mean_hours, cv } => DurationLaw::Lognormal {
                mean: mean_hours * SECONDS_PER_HOUR,
                cv,
            },
            DurationSettings::Fixed { hours } => DurationLaw::Fixed {
                seconds: hours * SECONDS_PER_HOUR,
            },
        }
    }

    /// Its mean in hours.
    fn mean_hours(&self) -> f64 {
        match *self {
            DurationSettings::Exponential { mean_hours }
            | DurationSettings::Lognormal { mean_hours, .. } => mean_hours,
            DurationSettings::Fixed { hours } => hours,
        }
    }

    fn describe(&self) -> String {
        match *self {
            DurationSettings::Exponential { mean_hours } => {
                format!("exponential, mean {mean_hours} h")
            }
            DurationSettings::Lognormal { mean_hours, cv } => {
                format!("lognormal, mean {mean_hours} h, CV {cv}")
            }
            DurationSettings::Fixed { hours } => format!("{hours} h"),
        }
    }
}

impl VariantSettings {
    /// The outages the simulator applies (press indices from 0, seconds).
    pub fn outages(&self) -> Outages {
        Outages {
            maintenance: self
                .maintenance
                .iter()
                .map(|w| MaintenanceWindow {
                    press: w.press.saturating_sub(1),
                    start: w.start_hour * SECONDS_PER_HOUR,
                    end: (w.start_hour + w.duration_hours) * SECONDS_PER_HOUR,
                })
                .collect(),
            breakdowns: self
                .breakdown
                .iter()
                .map(|b| Breakdowns {
                    press: b.press.map(|p| p.saturating_sub(1)),
                    between_failures: b.between_failures.law(),
                    repair: b.repair.law(),
                })
                .collect(),
        }
    }

    pub fn has_outages(&self) -> bool {
        !(self.maintenance.is_empty() && self.breakdown.is_empty())
    }

    /// The outages in words, for the report and `validate`; `None` without.
    pub fn outages_text(&self) -> Option<String> {
        if !self.has_outages() {
            return None;
        }
        let windows = self.maintenance.iter().map(|w| {
            format!(
                "press {} in maintenance from hour {} to hour {} of every shift",
                w.press,
                w.start_hour,
                w.start_hour + w.duration_hours
            )
        });
        let breakdowns = self.breakdown.iter().map(|b| {
            let which = b
                .press
                .map_or("every press".to_string(), |p| format!("press {p}"));
            format!(
                "{which} breaking down at random (time between failures {}; repair {})",
                b.between_failures.describe(),
                b.repair.describe()
            )
        });
        Some(windows.chain(breakdowns).collect::<Vec<_>>().join("; "))
    }
}

/// The fewest presses of the scenario's listed layouts (grown layouts keep
/// their presses); `None` when no layout parses.
fn fewest_presses(s: &ScenarioFile) -> Option<usize> {
    s.layouts
        .iter()
        .filter_map(|entry| entry.shape().map(|(_, presses)| presses))
        .min()
}

/// Every rule variant `i`'s outages break: presses of every layout,
/// windows inside the shift and apart on one press, positive durations.
pub(crate) fn check_outages(c: &mut Checker, i: usize, v: &VariantSettings, s: &ScenarioFile) {
    let shift_hours = hours(s.episode.steps as f64, s.episode.dt);
    let fewest = fewest_presses(s);
    let check_press = |c: &mut Checker, key: String, press: usize| {
        let top = fewest.unwrap_or(limits::MAX_PRESSES);
        if !(1..=top).contains(&press) {
            c.fail(
                key,
                press,
                &format!(
                    "must be a press of every layout of the scenario: from 1 to {top} (the fewest presses of its layouts)"
                ),
            );
        }
    };
    let key = format!("variant[{i}].maintenance");
    c.at_most_entries(&key, v.maintenance.len(), limits::MAX_MAINTENANCE_WINDOWS);
    for (k, w) in v.maintenance.iter().enumerate() {
        let at = |field: &str| format!("{key}[{k}].{field}");
        check_press(c, at("press"), w.press);
        if !(w.start_hour.is_finite() && (0.0..shift_hours).contains(&w.start_hour)) {
            c.fail(
                at("start_hour"),
                w.start_hour,
                &format!("must be an hour of the shift: at least 0 and below {shift_hours} (episode.steps × episode.dt)"),
            );
        }
        c.positive(at("duration_hours"), w.duration_hours);
        let end = w.start_hour + w.duration_hours;
        if w.duration_hours > 0.0 && end > shift_hours {
            c.fail(
                at("duration_hours"),
                w.duration_hours,
                &format!("the window must end within the shift: start_hour + duration_hours = {end} is past {shift_hours} hours"),
            );
        }
        let overlapping = v.maintenance[..k].iter().find(|o| {
            o.press == w.press
                && o.start_hour < end
                && w.start_hour < o.start_hour + o.duration_hours
        });
        if let Some(o) = overlapping {
            c.fail(
                format!("{key}[{k}]"),
                format!("press {}, hours {} to {end}", w.press, w.start_hour),
                &format!(
                    "must not overlap another window of press {} (hours {} to {})",
                    o.press,
                    o.start_hour,
                    o.start_hour + o.duration_hours
                ),
            );
        }
    }
    let key = format!("variant[{i}].breakdown");
    c.at_most_entries(&key, v.breakdown.len(), limits::MAX_PRESSES);
    for (k, b) in v.breakdown.iter().enumerate() {
        let at = |field: &str| format!("{key}[{k}].{field}");
        if let Some(press) = b.press {
            check_press(c, at("press"), press);
        }
        let covered = v.breakdown[..k]
            .iter()
            .any(|o| o.press.is_none() || b.press.is_none() || o.press == b.press);
        if covered {
            c.fail(
                at("press"),
                b.press.map_or("every press".to_string(), |p| p.to_string()),
                "one [[variant.breakdown]] per press: another entry already covers it (leaving `press` out covers every press)",
            );
        }
        check_duration(
            c,
            &at("between_failures"),
            &b.between_failures,
            limits::MIN_MEAN_HOURS_BETWEEN_FAILURES,
        );
        check_duration(c, &at("repair"), &b.repair, 0.0);
    }
}

/// A duration's mean above 0 (and at least `least` hours), a CV ≥ 0.
fn check_duration(c: &mut Checker, key: &str, d: &DurationSettings, least: f64) {
    let field = match d {
        DurationSettings::Fixed { .. } => "hours",
        _ => "mean_hours",
    };
    let mean = d.mean_hours();
    c.positive(format!("{key}.{field}"), mean);
    if mean.is_finite() && mean > 0.0 && mean < least {
        c.fail(
            format!("{key}.{field}"),
            mean,
            &format!("must be at least {least} hours"),
        );
    }
    if let DurationSettings::Lognormal { cv, .. } = d {
        c.non_negative(format!("{key}.cv"), *cv);
    }
}
