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
    /// Seconds pressed within the shift, summed over presses.
    pub busy_seconds: f64,
    /// Seconds each press pressed within the shift, by press index: they
    /// add up to `busy_seconds`, and show whether one press does the work.
    pub busy_seconds_per_press: Vec<f64>,
    pub presses: usize,
    /// Seconds per step, which turns step counts into hours.
    pub step_seconds: f64,
    /// Steps that began in the collision state.
    pub collisions: usize,
    pub empties: usize,
    pub volume: f64,
    /// The volume of the empties counted in `hits_hi` and in `hits_lo`:
    /// bales of the two ideal sizes, which a plant may sell at their own
    /// prices (docs/costs.md).
    pub volume_hi: f64,
    pub volume_lo: f64,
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
    /// Press-steps a press was down (docs/model.md, "Outages").
    pub down_press_steps: usize,
    /// Collision steps that began with a press down.
    pub down_collisions: usize,
    /// The shift overflowed in a step with a press down.
    pub down_overflow: bool,
}

impl EpisodeMetrics {
    pub fn new(containers: usize, presses: usize, step_seconds: f64) -> Self {
        Self {
            steps: 0,
            idle_press_steps: 0,
            busy_seconds: 0.0,
            busy_seconds_per_press: vec![0.0; presses],
            presses,
            step_seconds,
            collisions: 0,
            empties: 0,
            volume: 0.0,
            volume_hi: 0.0,
            volume_lo: 0.0,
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
            down_press_steps: 0,
            down_collisions: 0,
            down_overflow: false,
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
        self.busy_seconds += events.busy_seconds();
        for (total, busy) in self
            .busy_seconds_per_press
            .iter_mut()
            .zip(&events.press_busy_seconds)
        {
            *total += busy;
        }
        self.collisions += usize::from(events.collision);
        let down = events.down_presses();
        self.down_press_steps += down;
        self.down_collisions += usize::from(events.collision && down > 0);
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
                self.volume_hi += e;
            } else if (e - k.lo).abs() <= tolerance {
                self.hits_lo += 1;
                self.volume_lo += e;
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
            self.down_overflow = down > 0;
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
        let presses = self.presses as f64;
        match metric {
            Metric::Steps => self.steps as f64,
            Metric::Idle => self.idle_press_steps as f64 / self.presses as f64,
            Metric::BusyHours => self.busy_seconds / SECONDS_PER_HOUR / presses,
            Metric::FreeHours => {
                step_hours(self.steps) - self.busy_seconds / SECONDS_PER_HOUR / presses
            }
            Metric::Utilisation => {
                100.0
                    * ratio(
                        self.busy_seconds,
                        presses * self.steps as f64 * self.step_seconds,
                    )
            }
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
            Metric::VolumeHi => self.volume_hi,
            Metric::VolumeLo => self.volume_lo,
            Metric::HigherPeakPct => 100.0 * ratio(self.hits_hi as f64, empties),
            Metric::SafetyViolations => self.safety_violations as f64,
            Metric::SafetyPct => 100.0 * ratio(self.safety_violations as f64, empties),
            Metric::Overflow => f64::from(u8::from(self.overflow_step.is_some())),
            Metric::RewardPerEmpty => ratio(self.request_reward, empties),
            Metric::InvalidRequests => self.invalid_requests as f64,
            Metric::Overrides => self.overrides as f64,
            Metric::DownHours => step_hours(self.down_press_steps),
            Metric::DownOverflow => f64::from(u8::from(self.down_overflow)),
            Metric::DownCollisions => self.down_collisions as f64,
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

/// The metrics every report and `simulate --json` name. Each one's name,
/// label, unit, precision, pooling and direction are its [`MetricInfo`]
/// ([`Metric::info`]); that is the one place a metric is described.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    Steps,
    Idle,
    BusyHours,
    FreeHours,
    Utilisation,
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
    VolumeHi,
    VolumeLo,
    HigherPeakPct,
    SafetyViolations,
    SafetyPct,
    Overflow,
    /// The published method's "reward per action"; it divides by valid
    /// empties, not by actions (docs/model.md, "Metrics").
    RewardPerEmpty,
    InvalidRequests,
    Overrides,
    /// Press outages (docs/model.md, "Outages"): hours down summed over
    /// presses, whether the overflow came with a press down, and collision
    /// steps with a press down.
    DownHours,
    DownOverflow,
    DownCollisions,
}

/// Everything the store, the reports, `simulate` and `bunkerlab models`
/// know of a metric besides how [`EpisodeMetrics::value`] computes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricInfo {
    /// The machine name, as in JSON, CSV and the result store's columns.
    pub name: &'static str,
    /// What the metric measures, without its unit: [`MetricInfo::label_in`]
    /// adds that.
    pub label: &'static str,
    pub unit: Unit,
    /// Decimals in tables: enough to tell agents apart, no more.
    pub decimals: usize,
    pub aggregation: Aggregation,
    pub direction: Direction,
}

/// The unit a metric's label ends with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// The label's words already say what is counted ("collision steps",
    /// "bales per press-hour").
    InWords,
    /// Shown in parentheses after the label: "hours", "%".
    Fixed(&'static str),
    /// The roster's `volume_unit` and then these words (" per press-hour"),
    /// in parentheses after the label (docs/model.md: volumes are in the
    /// roster's unit, which the reports name).
    Volume(&'static str),
}

/// How a metric's per-shift values combine over shifts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aggregation {
    /// The mean of the per-shift values (for the 0/1 `overflow`, the rate of
    /// shifts that overflowed).
    Mean,
    /// Σ numerator / Σ denominator × scale, pooled over shifts rather than
    /// averaged per shift: a shift with few empties or press-hours then
    /// weighs as little as it counts (docs/sweep.md, "Intervals right for each
    /// kind of figure").
    PooledRatio {
        numerator: Metric,
        denominator: Metric,
        scale: f64,
    },
}

/// Which way a metric is better for the plant. The sizing targets fix it
/// for their metrics (docs/sweep.md: overflow, safety, collisions and
/// deviation are capped, throughput and higher-peak bales have a floor);
/// the other metrics follow the target they count towards, or are neutral
/// when more is neither better nor worse (idle and press time, empties,
/// lower-peak hits, overrides).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    HigherIsBetter,
    LowerIsBetter,
    Neutral,
}

impl MetricInfo {
    /// The label with its unit, for tables and plots; volumes are in
    /// `volume_unit` (the roster's `volume_unit`).
    pub fn label_in(&self, volume_unit: &str) -> String {
        match self.unit {
            Unit::InWords => self.label.to_string(),
            Unit::Fixed(unit) => format!("{} ({unit})", self.label),
            Unit::Volume(rest) => format!("{} ({volume_unit}{rest})", self.label),
        }
    }
}

impl Metric {
    /// In declaration order, which is the order of the store's columns and
    /// of the CSV files.
    pub const ALL: [Metric; 30] = [
        Metric::Steps,
        Metric::Idle,
        Metric::BusyHours,
        Metric::FreeHours,
        Metric::Utilisation,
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
        Metric::VolumeHi,
        Metric::VolumeLo,
        Metric::HigherPeakPct,
        Metric::SafetyViolations,
        Metric::SafetyPct,
        Metric::Overflow,
        Metric::RewardPerEmpty,
        Metric::InvalidRequests,
        Metric::Overrides,
        Metric::DownHours,
        Metric::DownOverflow,
        Metric::DownCollisions,
    ];

    /// The metric's descriptor. The match has no default arm, so a new
    /// metric does not compile until it has one.
    pub const fn info(self) -> MetricInfo {
        match self {
            Metric::Steps => STEPS,
            Metric::Idle => IDLE,
            Metric::BusyHours => BUSY_HOURS,
            Metric::FreeHours => FREE_HOURS,
            Metric::Utilisation => UTILISATION,
            Metric::Collisions => COLLISIONS,
            Metric::QueueHours => QUEUE_HOURS,
            Metric::CollisionsPer100 => COLLISIONS_PER_100,
            Metric::Empties => EMPTIES,
            Metric::Volume => VOLUME,
            Metric::Throughput => THROUGHPUT,
            Metric::Bales => BALES,
            Metric::BaleThroughput => BALE_THROUGHPUT,
            Metric::PressHours => PRESS_HOURS,
            Metric::Deviation => DEVIATION,
            Metric::DevPct => DEV_PCT,
            Metric::HitsHi => HITS_HI,
            Metric::HitsLo => HITS_LO,
            Metric::VolumeHi => VOLUME_HI,
            Metric::VolumeLo => VOLUME_LO,
            Metric::HigherPeakPct => HIGHER_PEAK_PCT,
            Metric::SafetyViolations => SAFETY_VIOLATIONS,
            Metric::SafetyPct => SAFETY_PCT,
            Metric::Overflow => OVERFLOW,
            Metric::RewardPerEmpty => REWARD_PER_EMPTY,
            Metric::InvalidRequests => INVALID_REQUESTS,
            Metric::Overrides => OVERRIDES,
            Metric::DownHours => DOWN_HOURS,
            Metric::DownOverflow => DOWN_OVERFLOW,
            Metric::DownCollisions => DOWN_COLLISIONS,
        }
    }

    /// The position in [`Metric::ALL`], where per-metric values are stored.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The machine name, as in JSON, CSV and the result store.
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// A label with units, for tables and plots; volumes are in
    /// `volume_unit` (the roster's `volume_unit`).
    pub fn label(self, volume_unit: &str) -> String {
        self.info().label_in(volume_unit)
    }

    /// Numerator, denominator and scale of a ratio that is pooled over
    /// shifts ([`Aggregation::PooledRatio`]); `None` for a mean.
    pub fn pooled_ratio(self) -> Option<(Metric, Metric, f64)> {
        match self.info().aggregation {
            Aggregation::PooledRatio {
                numerator,
                denominator,
                scale,
            } => Some((numerator, denominator, scale)),
            Aggregation::Mean => None,
        }
    }
}

// The descriptors, in the order of `Metric::ALL`; what each metric counts
// is in docs/model.md, "Metrics".

const STEPS: MetricInfo = MetricInfo {
    name: "steps",
    label: "steps survived",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::HigherIsBetter,
};

const IDLE: MetricInfo = MetricInfo {
    name: "idle",
    label: "press idle",
    unit: Unit::Fixed("steps per press"),
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

// Busy and free add up to the shift (docs/model.md, "Metrics"); `idle`
// counts the published method's steps that began with the press free.
const BUSY_HOURS: MetricInfo = MetricInfo {
    name: "busy_hours",
    label: "press busy",
    unit: Unit::Fixed("hours per press"),
    decimals: 2,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

const FREE_HOURS: MetricInfo = MetricInfo {
    name: "free_hours",
    label: "press free",
    unit: Unit::Fixed("hours per press"),
    decimals: 2,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

const UTILISATION: MetricInfo = MetricInfo {
    name: "utilisation",
    label: "press utilisation",
    unit: Unit::Fixed("%"),
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

const COLLISIONS: MetricInfo = MetricInfo {
    name: "collisions",
    label: "collision steps",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

const QUEUE_HOURS: MetricInfo = MetricInfo {
    name: "queue_hours",
    label: "collision queueing",
    unit: Unit::Fixed("hours"),
    decimals: 3,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

const COLLISIONS_PER_100: MetricInfo = MetricInfo {
    name: "collisions_per_100",
    label: "collisions per 100 steps",
    unit: Unit::InWords,
    decimals: 2,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

// More empties are as often smaller bales as more output (docs/sweep.md,
// `sizing.min_higher_peak_pct`).
const EMPTIES: MetricInfo = MetricInfo {
    name: "empties",
    label: "empties",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

// θ* is the θ with the most volume among those that meet the targets
// (docs/sweep.md, "Tuning and evaluation").
const VOLUME: MetricInfo = MetricInfo {
    name: "volume",
    label: "volume per shift",
    unit: Unit::Volume(""),
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::HigherIsBetter,
};

const THROUGHPUT: MetricInfo = MetricInfo {
    name: "throughput",
    label: "throughput",
    unit: Unit::Volume(" per press-hour"),
    decimals: 1,
    aggregation: Aggregation::PooledRatio {
        numerator: Metric::Volume,
        denominator: Metric::PressHours,
        scale: 1.0,
    },
    direction: Direction::HigherIsBetter,
};

const BALES: MetricInfo = MetricInfo {
    name: "bales",
    label: "bales per shift",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::HigherIsBetter,
};

const BALE_THROUGHPUT: MetricInfo = MetricInfo {
    name: "bale_throughput",
    label: "bales per press-hour",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::PooledRatio {
        numerator: Metric::Bales,
        denominator: Metric::PressHours,
        scale: 1.0,
    },
    direction: Direction::HigherIsBetter,
};

const PRESS_HOURS: MetricInfo = MetricInfo {
    name: "press_hours",
    label: "press hours of the empties",
    unit: Unit::InWords,
    decimals: 2,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

const DEVIATION: MetricInfo = MetricInfo {
    name: "deviation",
    label: "volume deviation",
    unit: Unit::Volume(""),
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

const DEV_PCT: MetricInfo = MetricInfo {
    name: "dev_pct",
    label: "volume deviation",
    unit: Unit::Fixed("%"),
    decimals: 2,
    aggregation: Aggregation::PooledRatio {
        numerator: Metric::Deviation,
        denominator: Metric::Volume,
        scale: 100.0,
    },
    direction: Direction::LowerIsBetter,
};

const HITS_HI: MetricInfo = MetricInfo {
    name: "hits_hi",
    label: "higher-peak hits",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::HigherIsBetter,
};

// A lower-peak bale is better than a stray one and worse than a higher-peak one.
const HITS_LO: MetricInfo = MetricInfo {
    name: "hits_lo",
    label: "lower-peak hits",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

const VOLUME_HI: MetricInfo = MetricInfo {
    name: "volume_hi",
    label: "higher-peak volume",
    unit: Unit::Volume(" per shift"),
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::HigherIsBetter,
};

// Neutral for the reason lower-peak hits are.
const VOLUME_LO: MetricInfo = MetricInfo {
    name: "volume_lo",
    label: "lower-peak volume",
    unit: Unit::Volume(" per shift"),
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

const HIGHER_PEAK_PCT: MetricInfo = MetricInfo {
    name: "higher_peak_pct",
    label: "higher-peak bales",
    unit: Unit::Fixed("% of empties"),
    decimals: 1,
    aggregation: Aggregation::PooledRatio {
        numerator: Metric::HitsHi,
        denominator: Metric::Empties,
        scale: 100.0,
    },
    direction: Direction::HigherIsBetter,
};

const SAFETY_VIOLATIONS: MetricInfo = MetricInfo {
    name: "safety_violations",
    label: "safety-limit violations",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

const SAFETY_PCT: MetricInfo = MetricInfo {
    name: "safety_pct",
    label: "safety-limit violations",
    unit: Unit::Fixed("%"),
    decimals: 2,
    aggregation: Aggregation::PooledRatio {
        numerator: Metric::SafetyViolations,
        denominator: Metric::Empties,
        scale: 100.0,
    },
    direction: Direction::LowerIsBetter,
};

const OVERFLOW: MetricInfo = MetricInfo {
    name: "overflow",
    label: "overflow rate",
    unit: Unit::InWords,
    decimals: 3,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

const REWARD_PER_EMPTY: MetricInfo = MetricInfo {
    name: "reward_per_empty",
    label: "reward per empty",
    unit: Unit::InWords,
    decimals: 3,
    aggregation: Aggregation::Mean,
    direction: Direction::HigherIsBetter,
};

const INVALID_REQUESTS: MetricInfo = MetricInfo {
    name: "invalid_requests",
    label: "lost requests",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

const OVERRIDES: MetricInfo = MetricInfo {
    name: "overrides",
    label: "overrides",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};

// Downtime is the variant's, not the controller's: neutral.
const DOWN_HOURS: MetricInfo = MetricInfo {
    name: "down_hours",
    label: "press downtime",
    unit: Unit::Fixed("press-hours per shift"),
    decimals: 2,
    aggregation: Aggregation::Mean,
    direction: Direction::Neutral,
};
const DOWN_OVERFLOW: MetricInfo = MetricInfo {
    name: "down_overflow",
    label: "overflow rate with a press down",
    unit: Unit::InWords,
    decimals: 3,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};
const DOWN_COLLISIONS: MetricInfo = MetricInfo {
    name: "down_collisions",
    label: "collision steps with a press down",
    unit: Unit::InWords,
    decimals: 1,
    aggregation: Aggregation::Mean,
    direction: Direction::LowerIsBetter,
};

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

    #[test]
    fn all_lists_every_metric_once_in_declaration_order() {
        for (position, metric) in Metric::ALL.iter().enumerate() {
            assert_eq!(metric.index(), position, "{metric:?}");
        }
        let names: std::collections::BTreeSet<&str> =
            Metric::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(names.len(), Metric::ALL.len());
    }

    #[test]
    fn labels_carry_their_unit_and_the_roster_volume_unit() {
        assert_eq!(Metric::Volume.label("m³"), "volume per shift (m³)");
        assert_eq!(
            Metric::Throughput.label("m³"),
            "throughput (m³ per press-hour)"
        );
        assert_eq!(Metric::Deviation.label("l"), "volume deviation (l)");
        assert_eq!(Metric::DevPct.label("l"), "volume deviation (%)");
        assert_eq!(
            Metric::HigherPeakPct.label("l"),
            "higher-peak bales (% of empties)"
        );
        assert_eq!(Metric::QueueHours.label("l"), "collision queueing (hours)");
        assert_eq!(Metric::Collisions.label("l"), "collision steps");
    }

    #[test]
    fn the_table_decimals_are_the_reports() {
        let decimals = |m: Metric| m.info().decimals;
        assert_eq!(decimals(Metric::Overflow), 3);
        assert_eq!(decimals(Metric::RewardPerEmpty), 3);
        assert_eq!(decimals(Metric::QueueHours), 3);
        assert_eq!(decimals(Metric::SafetyPct), 2);
        assert_eq!(decimals(Metric::BusyHours), 2);
        assert_eq!(decimals(Metric::Volume), 1);
        assert_eq!(decimals(Metric::Collisions), 1);
    }

    #[test]
    fn ratios_pool_their_counts_and_the_rest_are_means() {
        assert_eq!(
            Metric::SafetyPct.pooled_ratio(),
            Some((Metric::SafetyViolations, Metric::Empties, 100.0))
        );
        assert_eq!(
            Metric::Throughput.pooled_ratio(),
            Some((Metric::Volume, Metric::PressHours, 1.0))
        );
        let pooled: Vec<Metric> = Metric::ALL
            .into_iter()
            .filter(|m| m.pooled_ratio().is_some())
            .collect();
        assert_eq!(
            pooled,
            [
                Metric::Throughput,
                Metric::BaleThroughput,
                Metric::DevPct,
                Metric::HigherPeakPct,
                Metric::SafetyPct
            ]
        );
        assert_eq!(Metric::Overflow.info().aggregation, Aggregation::Mean);
    }

    #[test]
    fn the_sizing_targets_metrics_point_the_way_their_limits_do() {
        // docs/sweep.md, "The targets and their defaults": maxima and minima.
        for metric in [
            Metric::Overflow,
            Metric::SafetyPct,
            Metric::Collisions,
            Metric::DevPct,
        ] {
            assert_eq!(metric.info().direction, Direction::LowerIsBetter);
        }
        for metric in [Metric::Throughput, Metric::HigherPeakPct] {
            assert_eq!(metric.info().direction, Direction::HigherIsBetter);
        }
        assert_eq!(Metric::FreeHours.info().direction, Direction::Neutral);
    }
}
