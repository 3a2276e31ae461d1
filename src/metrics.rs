//! Per-episode metrics (docs/model.md, "Metrics") and their aggregation.

use serde::Serialize;

use crate::facility::Layout;
use crate::reward::{RewardParams, RewardPhase};
use crate::sim::{EnvConfig, Step};
use crate::stats::{summarize, Summary};

/// Counts of one evaluation episode, fed step by step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeMetrics {
    pub steps: usize,
    /// Steps that began with the press free.
    pub idle: usize,
    /// Steps that began in the collision state.
    pub collisions: usize,
    pub empties: usize,
    pub volume: f64,
    /// Σ |e − nearest peak| over empties.
    pub deviation: f64,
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
    pub fn new(containers: usize) -> Self {
        Self {
            steps: 0,
            idle: 0,
            collisions: 0,
            empties: 0,
            volume: 0.0,
            deviation: 0.0,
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
        self.idle += usize::from(events.idle);
        self.collisions += usize::from(events.collision);
        if let Some((i, e)) = events.emptied {
            let k = &layout.containers[i];
            let tolerance = config.reward.tolerance;
            self.empties += 1;
            self.volume += e;
            self.deviation += (e - k.hi).abs().min((e - k.lo).abs());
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
        match metric {
            Metric::Steps => self.steps as f64,
            Metric::Idle => self.idle as f64,
            Metric::Collisions => self.collisions as f64,
            Metric::CollisionsPer100 => 100.0 * ratio(self.collisions as f64, self.steps as f64),
            Metric::Empties => empties,
            Metric::Volume => self.volume,
            Metric::DevPct => 100.0 * ratio(self.deviation, self.volume),
            Metric::HitsHi => self.hits_hi as f64,
            Metric::HitsLo => self.hits_lo as f64,
            Metric::SafetyPct => 100.0 * ratio(self.safety_violations as f64, empties),
            Metric::Overflow => f64::from(u8::from(self.overflow_step.is_some())),
            Metric::RewardPerAction => ratio(self.request_reward, empties),
            Metric::InvalidRequests => self.invalid_requests as f64,
            Metric::Overrides => self.overrides as f64,
        }
    }
}

/// The metrics every report and `simulate --json` name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    Steps,
    Idle,
    Collisions,
    CollisionsPer100,
    Empties,
    Volume,
    DevPct,
    HitsHi,
    HitsLo,
    SafetyPct,
    Overflow,
    RewardPerAction,
    InvalidRequests,
    Overrides,
}

impl Metric {
    pub const ALL: [Metric; 14] = [
        Metric::Steps,
        Metric::Idle,
        Metric::Collisions,
        Metric::CollisionsPer100,
        Metric::Empties,
        Metric::Volume,
        Metric::DevPct,
        Metric::HitsHi,
        Metric::HitsLo,
        Metric::SafetyPct,
        Metric::Overflow,
        Metric::RewardPerAction,
        Metric::InvalidRequests,
        Metric::Overrides,
    ];

    /// The machine name, as in JSON, CSV and the result store.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Steps => "steps",
            Metric::Idle => "idle",
            Metric::Collisions => "collisions",
            Metric::CollisionsPer100 => "collisions_per_100",
            Metric::Empties => "empties",
            Metric::Volume => "volume",
            Metric::DevPct => "dev_pct",
            Metric::HitsHi => "hits_hi",
            Metric::HitsLo => "hits_lo",
            Metric::SafetyPct => "safety_pct",
            Metric::Overflow => "overflow",
            Metric::RewardPerAction => "reward_per_action",
            Metric::InvalidRequests => "invalid_requests",
            Metric::Overrides => "overrides",
        }
    }

    /// A label with units, for tables and plots.
    pub fn label(self) -> &'static str {
        match self {
            Metric::Steps => "steps survived",
            Metric::Idle => "press idle (steps)",
            Metric::Collisions => "collision steps",
            Metric::CollisionsPer100 => "collisions per 100 steps",
            Metric::Empties => "empties",
            Metric::Volume => "volume processed",
            Metric::DevPct => "volume deviation (%)",
            Metric::HitsHi => "higher-peak hits",
            Metric::HitsLo => "lower-peak hits",
            Metric::SafetyPct => "safety-limit violations (%)",
            Metric::Overflow => "overflow rate",
            Metric::RewardPerAction => "reward per action",
            Metric::InvalidRequests => "lost requests",
            Metric::Overrides => "overrides",
        }
    }
}

/// Summaries of every metric over a set of episodes.
pub fn summarize_all(episodes: &[EpisodeMetrics]) -> Vec<(Metric, Summary)> {
    Metric::ALL
        .iter()
        .map(|&m| (m, summarize(episodes.iter().map(|e| e.value(m)))))
        .collect()
}

/// A number for JSON; undefined values (NaN) become `null`.
pub fn json_number(value: f64) -> serde_json::Value {
    serde_json::Number::from_f64(value).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// `{NAME: {"mean", "std", "se", "n"}}` for every metric, as `simulate
/// --json` prints and trained seeds record.
pub fn summaries_json(episodes: &[EpisodeMetrics]) -> serde_json::Value {
    let map = summarize_all(episodes)
        .into_iter()
        .map(|(metric, s)| {
            let summary = serde_json::json!({
                "mean": json_number(s.mean),
                "std": json_number(s.std),
                "se": json_number(s.se),
                "n": s.n,
            });
            (metric.name().to_string(), summary)
        })
        .collect();
    serde_json::Value::Object(map)
}
