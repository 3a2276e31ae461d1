//! The blocks of hours of a shift that a θ schedule gives one override
//! threshold each (docs/theta-by-hour.md): `collision.theta_blocks_hours`
//! when the scenario lists them, else derived from the variant's daily
//! inflow profile by grouping consecutive hours of similar inflow. The
//! checker and the override share these rules.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::agent_kind::SweepAgent;
use crate::limits;
use crate::sim::{hour_of_step, hours};

/// `[sweep.theta_by_hour]`: after the sizing, a θ schedule tuned and judged
/// against the best constant θ for each override agent's controller to
/// install, on every layout, under every variant whose day makes more than
/// one block of hours (docs/theta-by-hour.md, "In a sweep").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThetaByHourSettings {
    /// Override agents of `sweep.agents` to study; empty = every one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub agents: Vec<SweepAgent>,
    /// Common tuning shifts; absent = `sweep.race_budget`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tuning_shifts: Option<usize>,
    /// Evaluation shifts of the study's own stream; absent =
    /// `sizing.max_episodes`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluation_shifts: Option<usize>,
    /// Passes of the coordinate descent over the blocks.
    #[serde(default = "default_theta_hour_passes")]
    pub passes: usize,
}

/// The coordinate descent's passes when none are given, also
/// `theta-by-hour --passes`'s default.
pub const DEFAULT_THETA_HOUR_PASSES: usize = 3;

fn default_theta_hour_passes() -> usize {
    DEFAULT_THETA_HOUR_PASSES
}

/// Consecutive blocks of whole hours covering a shift: block `k` holds the
/// hours `bounds[k] ..< bounds[k + 1]`. A step belongs to the block of the
/// hour it begins in (as [`crate::sim::FillVariant::drift_scale`]); a run
/// longer than the last bound starts the blocks again.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ThetaBlocks {
    bounds: Vec<usize>,
}

/// The whole hours a shift of `steps` steps of `dt` seconds touches.
pub fn shift_hours(steps: usize, dt: f64) -> usize {
    hours(steps as f64, dt).ceil() as usize
}

impl ThetaBlocks {
    /// One block over the whole shift (a constant θ).
    pub fn whole(shift_hours: usize) -> Self {
        Self {
            bounds: vec![0, shift_hours.max(1)],
        }
    }

    /// Blocks from their bounds in hours, refusing bounds that do not start
    /// at 0, do not strictly increase, are not whole hours, do not end at
    /// the shift's last hour, or make more than
    /// [`limits::MAX_THETA_BLOCKS`] blocks. The error says what is allowed.
    pub fn new(bounds: &[f64], shift_hours: usize) -> Result<Self, String> {
        if bounds.len() < 2 {
            return Err(format!(
                "at least two bounds in hours, from 0 to the shift's end at {shift_hours}"
            ));
        }
        if let Some(b) = bounds
            .iter()
            .find(|b| !(b.is_finite() && **b >= 0.0 && b.fract() == 0.0))
        {
            return Err(format!("whole hours >= 0, not {b}"));
        }
        if bounds.windows(2).any(|w| w[1] <= w[0]) {
            return Err("bounds in strictly increasing order".to_string());
        }
        if bounds[0] != 0.0 {
            return Err(format!("the first bound at hour 0, not {}", bounds[0]));
        }
        let last = bounds[bounds.len() - 1];
        if last != shift_hours as f64 {
            return Err(format!(
                "the last bound at the shift's end, hour {shift_hours} (episode.steps × episode.dt), not {last}"
            ));
        }
        if bounds.len() - 1 > limits::MAX_THETA_BLOCKS {
            return Err(format!(
                "at most {} blocks, not {}",
                limits::MAX_THETA_BLOCKS,
                bounds.len() - 1
            ));
        }
        Ok(Self {
            bounds: bounds.iter().map(|&b| b as usize).collect(),
        })
    }

    /// Blocks of consecutive hours of similar inflow: a block grows while
    /// the next hour's multiplier is within `tolerance` of the block's first
    /// hour's. Only the shift's hours of `profile` count; a flat variant
    /// (no profile) is one block. At most [`limits::MAX_THETA_BLOCKS`]
    /// blocks: past that the last block takes the remaining hours.
    pub fn from_profile(profile: &[f64], tolerance: f64, shift_hours: usize) -> Self {
        let shift_hours = shift_hours.max(1);
        if profile.is_empty() {
            return Self::whole(shift_hours);
        }
        let scale = |h: usize| profile[h % profile.len()];
        let mut bounds = vec![0];
        let mut first = scale(0);
        for h in 1..shift_hours {
            let full = bounds.len() == limits::MAX_THETA_BLOCKS;
            if !full && (scale(h) - first).abs() > tolerance {
                bounds.push(h);
                first = scale(h);
            }
        }
        bounds.push(shift_hours);
        Self { bounds }
    }

    /// The bounds in hours, from 0 to the shift's end.
    pub fn bounds(&self) -> &[usize] {
        &self.bounds
    }

    pub fn len(&self) -> usize {
        self.bounds.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The hours the blocks cover.
    pub fn hours(&self) -> usize {
        self.bounds[self.bounds.len() - 1]
    }

    /// The block of hour `hour` of the shift (counted again from 0 past
    /// the last bound).
    pub fn block_of_hour(&self, hour: usize) -> usize {
        let hour = hour % self.hours();
        self.bounds[1..]
            .iter()
            .position(|&end| hour < end)
            .expect("hour mod the blocks' hours lies in a block")
    }

    /// The block of step `t` of `dt` seconds: that of the hour it begins in.
    pub fn block_of_step(&self, t: usize, dt: f64) -> usize {
        self.block_of_hour(hour_of_step(t, dt))
    }
}

impl fmt::Display for ThetaBlocks {
    /// `0-1, 1-4, 4-5 h`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let blocks: Vec<String> = self
            .bounds
            .windows(2)
            .map(|w| format!("{}-{}", w[0], w[1]))
            .collect();
        write!(f, "{} h", blocks.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DAILY: [f64; 10] = [0.9, 1.1, 1.2, 1.2, 0.4, 1.1, 1.2, 1.1, 1.0, 0.8];

    #[test]
    fn the_example_plants_day_makes_five_blocks_of_similar_inflow() {
        let blocks = ThetaBlocks::from_profile(&DAILY, 0.15, 10);
        assert_eq!(blocks.bounds(), &[0, 1, 4, 5, 9, 10]);
        assert_eq!(blocks.to_string(), "0-1, 1-4, 4-5, 5-9, 9-10 h");
        // Compared with the block's first hour, not the last: at 0.25 the
        // start (0.9) takes hour 1 (1.1) but not hour 2 (1.2).
        let wide = ThetaBlocks::from_profile(&DAILY, 0.25, 10);
        assert_eq!(wide.bounds(), &[0, 2, 4, 5, 9, 10]);
        let wider = ThetaBlocks::from_profile(&DAILY, 0.35, 10);
        assert_eq!(wider.bounds(), &[0, 4, 5, 10]);
        assert_eq!(ThetaBlocks::from_profile(&[], 0.15, 10).bounds(), &[0, 10]);
    }

    #[test]
    fn a_step_belongs_to_the_block_of_the_hour_it_begins_in() {
        let blocks = ThetaBlocks::new(&[0.0, 4.0, 5.0, 10.0], 10).unwrap();
        // dt = 60 s: steps 0..240 are hours 0-3, 240..300 hour 4.
        for (t, block) in [
            (0, 0),
            (239, 0),
            (240, 1),
            (299, 1),
            (300, 2),
            (599, 2),
            (600, 0),
            (840, 1),
        ] {
            assert_eq!(blocks.block_of_step(t, 60.0), block, "step {t}");
        }
        // Steps of 90 s: step 159 begins at 3.975 h, step 160 at 4 h.
        assert_eq!(blocks.block_of_step(159, 90.0), 0);
        assert_eq!(blocks.block_of_step(160, 90.0), 1);
    }

    #[test]
    fn bad_bounds_are_refused_with_what_is_allowed() {
        let refusal = |b: &[f64]| ThetaBlocks::new(b, 10).unwrap_err();
        assert_eq!(
            refusal(&[0.0, 5.0, 4.0, 10.0]),
            "bounds in strictly increasing order"
        );
        assert_eq!(
            refusal(&[1.0, 4.0, 10.0]),
            "the first bound at hour 0, not 1"
        );
        assert_eq!(
            refusal(&[0.0, 4.0, 8.0]),
            "the last bound at the shift's end, hour 10 (episode.steps × episode.dt), not 8"
        );
        assert_eq!(refusal(&[0.0, 4.5, 10.0]), "whole hours >= 0, not 4.5");
        assert_eq!(
            refusal(&[0.0]),
            "at least two bounds in hours, from 0 to the shift's end at 10"
        );
        let many: Vec<f64> = (0..=30).map(f64::from).collect();
        assert_eq!(
            ThetaBlocks::new(&many, 30).unwrap_err(),
            "at most 24 blocks, not 30"
        );
    }
}
