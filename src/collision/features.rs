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

/// Feature names with the press-time feature, in order.
pub const FEATURE_NAMES: [&str; 11] = [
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
];

/// The most features a row can have.
pub const MAX_FEATURES: usize = FEATURE_NAMES.len();

/// The feature names in use.
pub fn feature_names(use_press_time: bool) -> Vec<String> {
    let n = feature_count(use_press_time);
    FEATURE_NAMES[..n].iter().map(|s| s.to_string()).collect()
}

pub fn feature_count(use_press_time: bool) -> usize {
    if use_press_time {
        MAX_FEATURES
    } else {
        MAX_FEATURES - 1
    }
}

/// Writes the features of pair `(i, j)` into `out[..feature_count]`.
pub fn write_features(
    i: &PairSide,
    j: &PairSide,
    press_remaining: f64,
    use_press_time: bool,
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
    if use_press_time {
        out[10] = press_remaining as f32;
    }
}
