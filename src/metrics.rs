//! Per-episode metrics (docs/model.md, "Metrics") and their aggregation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::facility::Layout;
use crate::reward::{RewardParams, RewardPhase};
use crate::sim::{hours, EnvConfig, Step, SECONDS_PER_HOUR};
use crate::stats::{summarize, Summary};

/// Counts of one evaluation episode, fed step by step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeMetrics {
    pub steps: usize,
    /// Press-steps that began with the press free; the `idle` metric divides
    /// them by `presses` (docs/model.md, "Metrics"), so layouts with
    /// different M compare.
    pub idle_press_steps: usize,
    pub presses: usize,
    /// Seconds per step, which turns step counts into hours.
    pub step_seconds: f64,
    /// Steps that began in the collision state.
    pub collisions: usize,
    pub empties: usize,
    pub volume: f64,
    /// Σ e / bale size over empties.
    pub bales: f64,
    /// Σ |e − nearest peak| over empties.
    pub deviation: f64,
    /// Σ press seconds of the empties (docs/model.md, "Facility").
    pub press_seconds: f64,
    pub hits_hi: usize,
    pub hits_lo: usize,
    /// Empties above the critical limit `hi + safety_margin`.
    pub safety_violations: usize,
    /// The step index (1-based) at which the episode overflowed.
    pub overflow_step: Option<usize>,
    /// Σ of the phase-3 reward of every request (valid empties and lost
    /// requests), whatever phase the run trained on.
    pub request_reward: f64,
    pub invalid_requests: usize,
    pub valid_per_container: Vec<usize>,
    pub invalid_per_container: Vec<usize>,
    /// Decisions an override wrapper changed.
    pub overrides: usize,
}

impl EpisodeMetrics {
    pub fn new(containers: usize, presses: usize, step_seconds: f64) -> Self {
        Self {
            steps: 0,
            idle_press_steps: 0,
            presses,
            step_seconds,
            collisions: 0,
            empties: 0,
            volume: 0.0,
            bales: 0.0,
            deviation: 0.0,
            press_seconds: 0.0,
            hits_hi: 0,
            hits_lo: 0,
            safety_violations: 0,
            overflow_step: None,
            request_reward: 0.0,
            invalid_requests: 0,
            valid_per_container: vec![0; containers],
            invalid_per_container: vec![0; containers],
            overrides: 0,
        }
    }

    /// Adds one step: the action taken and what [`crate::sim::Env::step`] returned.
    pub fn record(
        &mut self,
        layout: &Layout,
        config: &EnvConfig,
        safety_margin: f64,
        action: usize,
        step: &Step,
    ) {
        let events = &step.events;
        self.steps += 1;
        self.idle_press_steps += events.idle_presses;
        self.collisions += usize::from(events.collision);
        if let Some((i, e)) = events.emptied {
            let k = &layout.containers[i];
            let tolerance = config.reward.tolerance;
            self.empties += 1;
            self.volume += e;
            self.bales += e / k.bale_size;
            self.deviation += (e - k.hi).abs().min((e - k.lo).abs());
            self.press_seconds += k.press_time(e);
            if (e - k.hi).abs() <= tolerance {
                self.hits_hi += 1;
            } else if (e - k.lo).abs() <= tolerance {
                self.hits_lo += 1;
            }
            self.safety_violations += usize::from(e > k.hi + safety_margin);
            self.valid_per_container[i] += 1;
            self.request_reward += config
                .reward
                .empty_reward(RewardPhase::Three, e, k.hi, k.lo);
        }
        if events.invalid_request {
            self.invalid_requests += 1;
            self.invalid_per_container[action - 1] += 1;
            self.request_reward += config.reward.r_pen;
        }
        if events.overflow.is_some() {
            self.overflow_step = Some(self.steps);
        }
    }

    /// The episode's return under the phase-3 (task) reward: every
    /// request's reward plus the overflow penalty if it overflowed.
    pub fn task_return(&self, reward: &RewardParams) -> f64 {
        let overflow = if self.overflow_step.is_some() {
            reward.r_overflow
        } else {
            0.0
        };
        self.request_reward + overflow
    }

    /// The value of one named metric; `NaN` where it is undefined (a ratio
    /// over no empties).
    pub fn value(&self, metric: Metric) -> f64 {
        let ratio = |num: f64, den: f64| if den > 0.0 { num / den } else { f64::NAN };
        let empties = self.empties as f64;
        let step_hours = |steps: usize| hours(steps as f64, self.step_seconds);
        let press_hours = self.press_seconds / SECONDS_PER_HOUR;
        match metric {
            Metric::Steps => self.steps as f64,
            Metric::Idle => self.idle_press_steps as f64 / self.presses as f64,
            Metric::IdleHours => step_hours(self.idle_press_steps) / self.presses as f64,
            Metric::Collisions => self.collisions as f64,
            Metric::QueueHours => step_hours(self.collisions),
            Metric::CollisionsPer100 => 100.0 * ratio(self.collisions as f64, self.steps as f64),
            Metric::Empties => empties,
            Metric::Volume => self.volume,
            Metric::Throughput => ratio(self.volume, press_hours),
            Metric::Bales => self.bales,
            Metric::BaleThroughput => ratio(self.bales, press_hours),
            Metric::PressHours => press_hours,
            Metric::Deviation => self.deviation,
            Metric::DevPct => 100.0 * ratio(self.deviation, self.volume),
            Metric::HitsHi => self.hits_hi as f64,
            Metric::HitsLo => self.hits_lo as f64,
            Metric::HigherPeakPct => 100.0 * ratio(self.hits_hi as f64, empties),
            Metric::SafetyViolations => self.safety_violations as f64,
            Metric::SafetyPct => 100.0 * ratio(self.safety_violations as f64, empties),
            Metric::Overflow => f64::from(u8::from(self.overflow_step.is_some())),
            Metric::RewardPerAction => ratio(self.request_reward, empties),
            Metric::InvalidRequests => self.invalid_requests as f64,
            Metric::Overrides => self.overrides as f64,
        }
    }
}

/// Anything that holds one shift's metrics: what the decision rules read.
pub trait ShiftMetrics {
    /// `NaN` where undefined.
    fn metric(&self, metric: Metric) -> f64;
}

impl ShiftMetrics for EpisodeMetrics {
    fn metric(&self, metric: Metric) -> f64 {
        self.value(metric)
    }
}

impl<T: ShiftMetrics + ?Sized> ShiftMetrics for &T {
    fn metric(&self, metric: Metric) -> f64 {
        (**self).metric(metric)
    }
}

/// The metrics every report and `simulate --json` name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    Steps,
    Idle,
    IdleHours,
    Collisions,
    QueueHours,
    CollisionsPer100,
    Empties,
    Volume,
    Throughput,
    Bales,
    BaleThroughput,
    PressHours,
    Deviation,
    DevPct,
    HitsHi,
    HitsLo,
    HigherPeakPct,
    SafetyViolations,
    SafetyPct,
    Overflow,
    RewardPerAction,
    InvalidRequests,
    Overrides,
}

impl Metric {
    pub const ALL: [Metric; 23] = [
        Metric::Steps,
        Metric::Idle,
        Metric::IdleHours,
        Metric::Collisions,
        Metric::QueueHours,
        Metric::CollisionsPer100,
        Metric::Empties,
        Metric::Volume,
        Metric::Throughput,
        Metric::Bales,
        Metric::BaleThroughput,
        Metric::PressHours,
        Metric::Deviation,
        Metric::DevPct,
        Metric::HitsHi,
        Metric::HitsLo,
        Metric::HigherPeakPct,
        Metric::SafetyViolations,
        Metric::SafetyPct,
        Metric::Overflow,
        Metric::RewardPerAction,
        Metric::InvalidRequests,
        Metric::Overrides,
    ];

    /// Numerator, denominator and scale of a ratio that is pooled over
    /// shifts (Σ numerator / Σ denominator) rather than averaged per shift:
    /// a shift with few empties or press-hours then weighs as little as it
    /// counts. `None` for any other metric.
    pub fn pooled_ratio(self) -> Option<(Metric, Metric, f64)> {
        match self {
            Metric::SafetyPct => Some((Metric::SafetyViolations, Metric::Empties, 100.0)),
            Metric::DevPct => Some((Metric::Deviation, Metric::Volume, 100.0)),
            Metric::Throughput => Some((Metric::Volume, Metric::PressHours, 1.0)),
            Metric::BaleThroughput => Some((Metric::Bales, Metric::PressHours, 1.0)),
            Metric::HigherPeakPct => Some((Metric::HitsHi, Metric::Empties, 100.0)),
            _ => None,
        }
    }

    /// The machine name, as in JSON, CSV and the result store.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Steps => "steps",
            Metric::Idle => "idle",
            Metric::IdleHours => "idle_hours",
            Metric::Collisions => "collisions",
            Metric::QueueHours => "queue_hours",
            Metric::CollisionsPer100 => "collisions_per_100",
            Metric::Empties => "empties",
            Metric::Volume => "volume",
            Metric::Throughput => "throughput",
            Metric::Bales => "bales",
            Metric::BaleThroughput => "bale_throughput",
            Metric::PressHours => "press_hours",
            Metric::Deviation => "deviation",
            Metric::DevPct => "dev_pct",
            Metric::HitsHi => "hits_hi",
            Metric::HitsLo => "hits_lo",
            Metric::HigherPeakPct => "higher_peak_pct",
            Metric::SafetyViolations => "safety_violations",
            Metric::SafetyPct => "safety_pct",
            Metric::Overflow => "overflow",
            Metric::RewardPerAction => "reward_per_action",
            Metric::InvalidRequests => "invalid_requests",
            Metric::Overrides => "overrides",
        }
    }

    /// A label with units, for tables and plots; volumes are in
    /// `volume_unit` (the roster's `volume_unit`).
    pub fn label(self, volume_unit: &str) -> String {
        let fixed = match self {
            Metric::Steps => "steps survived",
            Metric::Idle => "press idle (steps per press)",
            Metric::IdleHours => "press idle (hours per press)",
            Metric::Collisions => "collision steps",
            Metric::QueueHours => "collision queueing (hours)",
            Metric::CollisionsPer100 => "collisions per 100 steps",
            Metric::Empties => "empties",
            Metric::Volume => return format!("volume per shift ({volume_unit})"),
            Metric::Throughput => return format!("throughput ({volume_unit} per press-hour)"),
            Metric::Bales => "bales per shift",
            Metric::BaleThroughput => "bales per press-hour",
            Metric::PressHours => "press hours",
            Metric::Deviation => return format!("volume deviation ({volume_unit})"),
            Metric::DevPct => "volume deviation (%)",
            Metric::HitsHi => "higher-peak hits",
            Metric::HitsLo => "lower-peak hits",
            Metric::HigherPeakPct => "higher-peak bales (% of empties)",
            Metric::SafetyViolations => "safety-limit violations",
            Metric::SafetyPct => "safety-limit violations (%)",
            Metric::Overflow => "overflow rate",
            Metric::RewardPerAction => "reward per action",
            Metric::InvalidRequests => "lost requests",
            Metric::Overrides => "overrides",
        };
        fixed.to_string()
    }
}

/// Summaries of every metric over a set of episodes.
pub fn summarize_all(episodes: &[EpisodeMetrics]) -> Vec<(Metric, Summary)> {
    Metric::ALL
        .iter()
        .map(|&m| (m, summarize(episodes.iter().map(|e| e.value(m)))))
        .collect()
}

/// Every metric over a set of episodes, as `simulate --json` prints them
/// and trained seeds record their final evaluation: per metric (by its
/// [`Metric::name`], in the JSON's alphabetical order) a [`MetricSummary`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct EpisodeSummaries {
    summaries: BTreeMap<String, MetricSummary>,
}

impl EpisodeSummaries {
    /// Every metric summarised over `episodes`.
    pub fn of(episodes: &[EpisodeMetrics]) -> Self {
        let summaries = summarize_all(episodes)
            .into_iter()
            .map(|(metric, s)| {
                let summary = MetricSummary {
                    mean: s.mean,
                    n: s.n,
                    se: s.se,
                    std: s.std,
                };
                (metric.name().to_string(), summary)
            })
            .collect();
        Self { summaries }
    }

    pub fn summary(&self, metric: Metric) -> Option<&MetricSummary> {
        self.summaries.get(metric.name())
    }

    /// The mean of `metric`; `NaN` where it is undefined or not recorded.
    pub fn mean(&self, metric: Metric) -> f64 {
        self.summary(metric).map_or(f64::NAN, |s| s.mean)
    }
}

/// One metric over the episodes. An undefined figure (`NaN`) is `null` in
/// the JSON.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    // Fields in the order the seed files have always had: alphabetical.
    #[serde(deserialize_with = "nan_for_null")]
    pub mean: f64,
    /// Episodes where the metric was defined.
    pub n: usize,
    #[serde(deserialize_with = "nan_for_null")]
    pub se: f64,
    #[serde(deserialize_with = "nan_for_null")]
    pub std: f64,
}

/// Reads `null` as `NaN`; serde_json already writes a `NaN` as `null`.
fn nan_for_null<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undefined_metric_is_null_in_the_json_and_nan_when_read() {
        // No empties: the ratio metrics are undefined in every episode.
        let evaluation = EpisodeSummaries::of(&[EpisodeMetrics::new(2, 1, 1.0)]);
        assert!(evaluation.mean(Metric::DevPct).is_nan());
        assert_eq!(evaluation.mean(Metric::Steps), 0.0);
        let json = serde_json::to_value(&evaluation).unwrap();
        assert_eq!(
            json["dev_pct"],
            serde_json::json!({"mean": null, "n": 0, "se": null, "std": null})
        );
        let read: EpisodeSummaries = serde_json::from_value(json).unwrap();
        let MetricSummary { mean, n, se, std } = *read.summary(Metric::DevPct).unwrap();
        assert!(mean.is_nan() && se.is_nan() && std.is_nan() && n == 0);
        assert_eq!(
            read.summary(Metric::Steps),
            evaluation.summary(Metric::Steps)
        );
    }

    #[test]
    fn summaries_are_written_with_mean_n_se_and_std() {
        let mut episode = EpisodeMetrics::new(2, 1, 1.0);
        episode.steps = 600;
        let episodes = [episode.clone(), EpisodeMetrics::new(2, 1, 1.0), episode];
        let json = serde_json::to_value(EpisodeSummaries::of(&episodes)).unwrap();
        // Steps 600, 0, 600: mean 400, std √((200² + 400² + 200²) / 2).
        let std = 120_000f64.sqrt();
        assert_eq!(
            json["steps"],
            serde_json::json!({"mean": 400.0, "n": 3, "se": std / 3f64.sqrt(), "std": std})
        );
        assert_eq!(json.as_object().unwrap().len(), Metric::ALL.len());
    }
}
