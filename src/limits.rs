//! Every bound a count, a size or a name must keep, in one place. Each is
//! checked before any work starts, so a value that would exhaust memory,
//! start thousands of threads or run for years is refused with its key and
//! its limit instead of crashing later; `docs/limits.md` lists them with
//! the test that covers each. The bounds are far above any study the tool
//! was built for (the paper's values are in brackets) and small enough that
//! every product of them fits in memory and in 64 bits.

/// Characters of a unit's name: the roster's `volume_unit`, a `[costs]`
/// `currency`.
pub const MAX_UNIT_NAME_CHARS: usize = 16;
/// Containers in the roster and in a layout [12]: the observation has
/// 3n + M entries and the override asks the model about n² pairs a step.
pub const MAX_CONTAINERS: usize = 64;
/// Presses of a layout [1, 2]: at most one per container.
pub const MAX_PRESSES: usize = 16;
/// Layouts of a scenario [6].
pub const MAX_LAYOUTS: usize = 256;
/// Fill-rate variants of a scenario [4].
pub const MAX_VARIANTS: usize = 64;
/// Hours of a variant's daily inflow profile, `drift_by_hour` [none; 10 in
/// the example plant].
pub const MAX_PROFILE_HOURS: usize = 10_000;
/// Maintenance windows of a variant, `[[variant.maintenance]]` [none; 1 in
/// `scenarios/two-presses.toml`].
pub const MAX_MAINTENANCE_WINDOWS: usize = 256;
/// The least mean time between a press's failures, in hours, of
/// `[[variant.breakdown]]` `between_failures` [none]: it bounds the
/// breakdowns drawn per shift (0.01 h = 36 s).
pub const MIN_MEAN_HOURS_BETWEEN_FAILURES: f64 = 0.01;
/// Thresholds in `collision.theta_grid` [9].
pub const MAX_THETAS: usize = 64;
/// Blocks of hours of a θ schedule, `collision.theta_blocks_hours` and
/// `simulate --theta-by-hour` [5 for the example plant's day]: the tuning
/// runs every block × θ of the grid per pass.
pub const MAX_THETA_BLOCKS: usize = 24;
/// Passes of θ by hour's coordinate descent over the blocks [3]
/// (`sweep.theta_by_hour.passes`, `theta-by-hour --passes`).
pub const MAX_THETA_HOUR_PASSES: usize = 10;
/// Steps of a shift, `episode.steps` [600]: a trace holds steps × containers.
pub const MAX_STEPS: usize = 100_000;
/// Trained seeds per layout and agent, `evaluation.policy_seeds` [15] and `train --seeds`.
pub const MAX_POLICY_SEEDS: usize = 1_000;
/// Common tuning shifts, `evaluation.rollouts` [10] and `sweep.race_budget` [640].
pub const MAX_ROLLOUTS: usize = 10_000;
/// Rollouts per candidate action of the Monte Carlo planner, `planner.rollouts` [16].
pub const MAX_PLANNER_ROLLOUTS: usize = 4_096;
/// Steps per planner rollout, `planner.horizon` [30].
pub const MAX_PLANNER_HORIZON: usize = 10_000;
/// Shifts a sweep may hold in memory at once: every tuning shift plus
/// every group's evaluation cap, grown layouts up to the cap counted, and
/// the most multipliers a headroom search evaluates [the paper's grid:
/// about 0.85 million, 3.4 million grown to its cap, 7.1 million with its
/// headroom search].
pub const MAX_SWEEP_SHIFTS: u64 = 8_000_000;
/// Hours of a leap year, which bound `costs.shifts_per_year` by the
/// shift's length [500 shifts of 10 hours in the example plant]: more would
/// be a typo, and would shrink every yearly cost per shift.
pub const HOURS_PER_YEAR: f64 = 8_784.0;
/// Evaluation shifts per answer, `sizing.max_episodes` [2000].
pub const MAX_SIZING_EPISODES: usize = 100_000;
/// The largest inflow multiplier a headroom search tries,
/// `sizing.headroom.to` [2]: ten times the roster's drift is far past any
/// layout's limit.
pub const MAX_HEADROOM: f64 = 10.0;
/// Multipliers a headroom search may try, from `sizing.headroom.from` to
/// `to` by `step` [31]: the search tries about log2 of them per layout.
pub const MAX_HEADROOM_MULTIPLIERS: usize = 1_000;
/// Bootstrap resamples, `sweep.bootstrap_resamples` [2000].
pub const MAX_BOOTSTRAP_RESAMPLES: usize = 100_000;
/// Shifts of one `simulate` run [400]: each keeps its metrics.
pub const MAX_EPISODES: u64 = 100_000;
/// Monte Carlo repetitions of the collision data [2,000,000]: one row of
/// features each, held in memory while the model is fitted.
pub const MAX_REPETITIONS: u64 = 10_000_000;
/// Boosting rounds (trees) of the collision model [40].
pub const MAX_TREES: usize = 10_000;
/// Depth of a collision-model tree [5].
pub const MAX_TREE_DEPTH: usize = 32;
/// Parallel environments of PPO, `ppo.num_envs` [16].
pub const MAX_NUM_ENVS: usize = 1_024;
/// PPO's batch, `ppo.num_envs` × `ppo.num_steps` [2048]: the rollout buffer
/// holds batch × observation floats.
pub const MAX_BATCH: usize = 1 << 20;
/// Epochs per PPO update, `ppo.update_epochs` [4].
pub const MAX_UPDATE_EPOCHS: usize = 1_000;
/// Width of a hidden layer, `ppo.hidden` [64, 64].
pub const MAX_HIDDEN_WIDTH: usize = 4_096;
/// Hidden layers, `ppo.hidden` [2].
pub const MAX_HIDDEN_LAYERS: usize = 8;
/// Episodes of a policy evaluation or checkpoint, `ppo.eval_episodes` [50].
pub const MAX_EVAL_EPISODES: u64 = 100_000;
/// Environment steps of one training run, the curriculum's total budget
/// and `train --budget` [12,000,000].
pub const MAX_TRAINING_STEPS: u64 = 10_000_000_000;
/// Environment steps per thread of `bench` [5,000,000].
pub const MAX_BENCH_STEPS: u64 = 10_000_000_000;
/// Measurements per figure of `bench`, `--repeat` [5].
pub const MAX_BENCH_REPEAT: u64 = 1_000;
/// Worker threads, `--jobs` (0 is refused: leave the flag out for all cores).
pub const MAX_JOBS: usize = 256;
/// Bytes of a model file (policy weights, collision model) read into memory.
pub const MAX_MODEL_BYTES: u64 = 256 << 20;
/// Bytes of a plant log (`fit-roster --fill`, `--press`) read into memory.
pub const MAX_LOG_BYTES: u64 = 1 << 30;
/// Seconds of a plant log's numeric timestamp from its origin, either way
/// (about 3,170 years): a day from the start or from 1970 is far inside, a
/// count of milliseconds since 1970 (1.7e12) is outside, and so are values
/// so large that adding a minute no longer changes them (docs/fit.md).
pub const MAX_TIMESTAMP_S: f64 = 1e11;
/// Characters of a name that becomes part of a path.
pub const MAX_NAME_CHARS: usize = 64;

/// What a name that becomes part of a file path may be: layout, variant
/// and scenario names name folders and files, so `..`, `/` or an empty
/// name would write outside the folder they belong in.
pub const NAME_RULE: &str = "must be 1 to 64 characters of A-Z a-z 0-9 _ - . + starting with a letter or digit (it becomes part of file paths)";

/// Whether `name` keeps [`NAME_RULE`].
pub fn is_path_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphanumeric())
        && name.len() <= MAX_NAME_CHARS
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '+'))
}

/// A count given by a command-line `flag`, refused outside `min ..= max`
/// before the command does any work.
pub fn check_flag<T: PartialOrd + std::fmt::Display>(
    flag: &str,
    value: T,
    min: T,
    max: T,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        min <= value && value <= max,
        "{flag} {value}: must be from {min} to {max}"
    );
    Ok(())
}

/// `--jobs`: a thread count within [`MAX_JOBS`], for clap.
pub fn parse_jobs(text: &str) -> Result<usize, String> {
    let jobs: usize = text
        .parse()
        .map_err(|_| format!("`{text}` is not a whole number"))?;
    if (1..=MAX_JOBS).contains(&jobs) {
        Ok(jobs)
    } else {
        Err(format!(
            "{jobs} threads: use 1 to {MAX_JOBS} (leave --jobs out for one per core)"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_names_exclude_traversal_separators_and_empty_names() {
        for good in ["7b1p", "north-hall", "mu-x1.2", "a_b", "12b1p+spare", "X"] {
            assert!(is_path_name(good), "{good}");
        }
        let long = "a".repeat(MAX_NAME_CHARS + 1);
        for bad in [
            "", ".", "..", "../evil", "a/b", "a\\b", "/abs", ".hidden", "-flag", "a b", "é",
            "a\0b", &long,
        ] {
            assert!(!is_path_name(bad), "{bad:?}");
        }
        assert!(is_path_name(&"a".repeat(MAX_NAME_CHARS)));
    }

    #[test]
    fn flag_counts_are_checked_inclusively_with_their_range_named() {
        assert!(check_flag("--n", 1u64, 1, 5).is_ok() && check_flag("--n", 5u64, 1, 5).is_ok());
        for bad in [0u64, 6, u64::MAX] {
            assert_eq!(
                check_flag("--n", bad, 1, 5).unwrap_err().to_string(),
                format!("--n {bad}: must be from 1 to 5")
            );
        }
    }

    #[test]
    fn jobs_are_bounded_and_never_zero() {
        assert_eq!(parse_jobs("4"), Ok(4));
        assert_eq!(parse_jobs("256"), Ok(256));
        for bad in ["0", "257", "100000", "-1", "x", ""] {
            assert!(parse_jobs(bad).is_err(), "{bad}");
        }
    }
}
