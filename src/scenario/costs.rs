//! The optional `[costs]` table (docs/costs.md): what a plant pays for a
//! press and a container a year, for a shift an overflow stops and for an
//! hour of queueing, and what a volume unit of each bale class earns. A
//! plant gives the amounts it knows: a missing one counts 0, and the
//! report names the keys given, so that a cost left out is not read as
//! none.

use serde::{Deserialize, Serialize};

use super::schema::ScenarioFile;
use super::validate::Checker;
use crate::limits;
use crate::sim::hours;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSettings {
    /// What the amounts are in, as the report names them.
    #[serde(default = "default_currency")]
    pub currency: String,
    /// Shifts the plant runs a year: spreads the yearly costs over shifts,
    /// and turns a cost per shift into one per year.
    pub shifts_per_year: Option<u32>,
    pub press_per_year: Option<f64>,
    pub container_per_year: Option<f64>,
    /// What a shift stopped by an overflow costs (the line stands).
    pub overflow_stop: Option<f64>,
    /// What an hour of containers queueing for a busy press costs (the
    /// `queue_hours` metric).
    pub queue_hour: Option<f64>,
    /// What a volume unit earns in an empty at the higher peak, at the
    /// lower peak, and in any other empty (the `volume_hi`, `volume_lo`
    /// metrics and the rest of `volume`).
    pub value_higher_peak: Option<f64>,
    pub value_lower_peak: Option<f64>,
    pub value_other: Option<f64>,
}

/// What the report calls the amounts when a scenario names no currency.
pub const DEFAULT_CURRENCY: &str = "currency units";

fn default_currency() -> String {
    DEFAULT_CURRENCY.to_string()
}

impl CostSettings {
    /// What the plant pays, by key, in the order the table documents them.
    pub fn costs(&self) -> [(&'static str, Option<f64>); 4] {
        [
            ("press_per_year", self.press_per_year),
            ("container_per_year", self.container_per_year),
            ("overflow_stop", self.overflow_stop),
            ("queue_hour", self.queue_hour),
        ]
    }

    /// What a volume unit of each bale class earns, by key.
    pub fn values(&self) -> [(&'static str, Option<f64>); 3] {
        [
            ("value_higher_peak", self.value_higher_peak),
            ("value_lower_peak", self.value_lower_peak),
            ("value_other", self.value_other),
        ]
    }

    /// Every key of the table with its value where given: the amounts,
    /// then `shifts_per_year`.
    pub fn entries(&self) -> Vec<(&'static str, Option<f64>)> {
        let shifts = ("shifts_per_year", self.shifts_per_year.map(f64::from));
        self.costs()
            .into_iter()
            .chain(self.values())
            .chain([shifts])
            .collect()
    }

    /// The keys the scenario gives, in [`CostSettings::entries`] order.
    pub fn given(&self) -> Vec<&'static str> {
        self.keys(true)
    }

    /// The keys it leaves out, counted 0 (or no yearly figure).
    pub fn missing(&self) -> Vec<&'static str> {
        self.keys(false)
    }

    fn keys(&self, given: bool) -> Vec<&'static str> {
        self.entries()
            .into_iter()
            .filter(|(_, value)| value.is_some() == given)
            .map(|(key, _)| key)
            .collect()
    }

    /// The yearly cost of `presses` presses and `containers` containers.
    pub fn fixed_per_year(&self, presses: usize, containers: usize) -> f64 {
        presses as f64 * self.press_per_year.unwrap_or(0.0)
            + containers as f64 * self.container_per_year.unwrap_or(0.0)
    }

    /// The yearly cost of the layout spread over the year's shifts; 0
    /// without yearly costs (the checker asks for `shifts_per_year` with
    /// them).
    pub fn fixed_per_shift(&self, presses: usize, containers: usize) -> f64 {
        match self.shifts_per_year {
            Some(shifts) => self.fixed_per_year(presses, containers) / f64::from(shifts),
            None => 0.0,
        }
    }
}

/// Fails every rule `[costs]` breaks.
pub(super) fn check_costs(c: &mut Checker, s: &ScenarioFile) {
    let Some(costs) = &s.costs else {
        return;
    };
    c.unit_name("costs.currency", &costs.currency, "\"EUR\"");
    let (paid, earned) = (costs.costs(), costs.values());
    if paid
        .iter()
        .chain(&earned)
        .all(|(_, amount)| amount.is_none())
    {
        let keys: Vec<&str> = paid.iter().chain(&earned).map(|(key, _)| *key).collect();
        c.fail(
            "costs",
            "no amount",
            &format!(
                "must give at least one of {} (leave the table out for no costs section)",
                keys.join(", ")
            ),
        );
    }
    for (key, cost) in paid {
        if let Some(cost) = cost {
            c.non_negative(format!("costs.{key}"), cost);
        }
    }
    // A value may be below 0: a class of bale the plant pays to be rid of.
    for (key, value) in earned {
        if let Some(value) = value {
            c.finite(format!("costs.{key}"), value);
        }
    }
    let yearly = costs.press_per_year.is_some() || costs.container_per_year.is_some();
    let shift_hours = hours(s.episode.steps as f64, s.episode.dt);
    match costs.shifts_per_year {
        None if yearly => c.fail(
            "costs.shifts_per_year",
            "not given",
            "must be given with costs.press_per_year or costs.container_per_year: a yearly cost is spread over the year's shifts",
        ),
        // A shift the episode checks refuse has no length to bound it by.
        Some(shifts) if shift_hours > 0.0 => {
            let most = (limits::HOURS_PER_YEAR / shift_hours).floor().max(1.0) as u32;
            if !(1..=most).contains(&shifts) {
                c.fail(
                    "costs.shifts_per_year",
                    shifts,
                    &format!(
                        "must be an integer from 1 to {most}: a year of {} hours holds at most {most} shifts of {shift_hours} hours (episode.steps × episode.dt)",
                        limits::HOURS_PER_YEAR
                    ),
                );
            }
        }
        _ => {}
    }
}
