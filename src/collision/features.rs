//! The pairwise feature function (docs/collision.md): the one place that turns a
//! pair's state into the classifier's input, used both to build training
//! rows and at every override decision, so the two cannot drift apart.

/// One container of a pair, as the features see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairSide {
    pub volume: f64,
    pub previous_volume: f64,
    pub hi: f64,
    /// Fill drift per second.
    pub mu: f64,
    /// Fill noise per sqrt(second).
    pub sigma: f64,
}

/// When the presses take a request again, seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressTimes {
    /// Until the first press is free (0 when one is).
    pub first_free_in: f64,
    /// Until a second press is free (infinite with one press).
    pub second_free_in: f64,
}

/// Every feature name, in order; a model uses a prefix of them.
pub const FEATURE_NAMES: [&str; 12] = [
    "v_i",
    "v_j",
    "hi_i_minus_v_i",
    "hi_j_minus_v_j",
    "mu_i",
    "sigma_i",
    "mu_j",
    "sigma_j",
    "v_i_prev",
    "v_j_prev",
    "press_remaining_s",
    "second_press_free_in_s",
];

/// The most features a row can have.
pub const MAX_FEATURES: usize = FEATURE_NAMES.len();

/// The features without press times.
const BASE_FEATURES: usize = MAX_FEATURES - 2;

/// Which of the optional press-time features a model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeatureSet {
    /// Seconds until the first press is free.
    pub press_time: bool,
    /// Seconds until a second press is free: only with several presses,
    /// where a pair collides only once the other presses are busy too.
    pub second_press_time: bool,
}

impl FeatureSet {
    /// The features of a model of a layout with `presses` presses.
    pub fn new(use_press_time: bool, presses: usize) -> Self {
        Self {
            press_time: use_press_time,
            second_press_time: use_press_time && presses > 1,
        }
    }

    pub fn count(self) -> usize {
        BASE_FEATURES + usize::from(self.press_time) + usize::from(self.second_press_time)
    }

    pub fn names(self) -> Vec<String> {
        FEATURE_NAMES[..self.count()]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
}

/// Writes the features of pair `(i, j)` into `out[..set.count()]`.
pub fn write_features(
    i: &PairSide,
    j: &PairSide,
    presses: PressTimes,
    set: FeatureSet,
    out: &mut [f32],
) {
    out[0] = i.volume as f32;
    out[1] = j.volume as f32;
    out[2] = (i.hi - i.volume) as f32;
    out[3] = (j.hi - j.volume) as f32;
    out[4] = i.mu as f32;
    out[5] = i.sigma as f32;
    out[6] = j.mu as f32;
    out[7] = j.sigma as f32;
    out[8] = i.previous_volume as f32;
    out[9] = j.previous_volume as f32;
    if set.press_time {
        out[10] = presses.first_free_in as f32;
    }
    if set.second_press_time {
        out[11] = presses.second_free_in as f32;
    }
}
