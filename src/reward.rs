//! The three reward phases of the curriculum (docs/model.md, "Rewards").

use serde::{Deserialize, Serialize};

/// Which reward an emptying earns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RewardPhase {
    /// Unimodal Gaussian around the higher peak.
    #[serde(rename = "1")]
    One,
    /// Bimodal: Gaussians around both peaks, the lower one smaller.
    #[serde(rename = "2")]
    Two,
    /// Step: 1 within the tolerance of either peak, else 0.
    #[serde(rename = "3")]
    Three,
}

impl RewardPhase {
    /// The phase numbered `n` (1, 2 or 3).
    pub fn from_number(n: u8) -> Option<Self> {
        [RewardPhase::One, RewardPhase::Two, RewardPhase::Three]
            .into_iter()
            .find(|p| p.number() == n)
    }

    pub fn number(self) -> u8 {
        match self {
            RewardPhase::One => 1,
            RewardPhase::Two => 2,
            RewardPhase::Three => 3,
        }
    }
}

/// Reward parameters of all phases.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardParams {
    pub r_pen: f64,
    pub r_overflow: f64,
    pub h: f64,
    pub w: f64,
    pub h_hi: f64,
    pub h_lo: f64,
    pub w_hi: f64,
    pub w_lo: f64,
    pub tolerance: f64,
}

impl RewardParams {
    /// The reward of a valid emptying of volume `e` from a container with
    /// peaks `hi` and `lo`.
    pub fn empty_reward(&self, phase: RewardPhase, e: f64, hi: f64, lo: f64) -> f64 {
        let bump = |height: f64, peak: f64, width: f64| {
            (height - self.r_pen) * (-(e - peak).powi(2) / (2.0 * width * width)).exp()
        };
        match phase {
            RewardPhase::One => bump(self.h, hi, self.w) + self.r_pen,
            RewardPhase::Two => {
                self.r_pen + bump(self.h_hi, hi, self.w_hi) + bump(self.h_lo, lo, self.w_lo)
            }
            RewardPhase::Three => {
                if (e - lo).abs() <= self.tolerance || (e - hi).abs() <= self.tolerance {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scenario file's defaults (docs/scenario.md).
    fn params() -> RewardParams {
        RewardParams {
            r_pen: -0.1,
            r_overflow: -10.0,
            h: 1.0,
            w: 2.0,
            h_hi: 1.0,
            h_lo: 0.5,
            w_hi: 2.0,
            w_lo: 1.0,
            tolerance: 1.0,
        }
    }

    #[test]
    fn phase_one_peaks_at_higher_peak() {
        let p = params();
        assert!((p.empty_reward(RewardPhase::One, 26.0, 26.0, 13.0) - 1.0).abs() < 1e-12);
        // One width away: (1 + 0.1)·exp(-1/2) - 0.1.
        let expected = 1.1 * (-0.5f64).exp() - 0.1;
        assert!((p.empty_reward(RewardPhase::One, 28.0, 26.0, 13.0) - expected).abs() < 1e-12);
        // Far away the reward tends to the penalty.
        assert!((p.empty_reward(RewardPhase::One, 0.5, 26.0, 13.0) + 0.1).abs() < 1e-9);
    }

    #[test]
    fn phase_two_has_two_modes() {
        let p = params();
        let at_hi = p.empty_reward(RewardPhase::Two, 26.0, 26.0, 13.0);
        let at_lo = p.empty_reward(RewardPhase::Two, 13.0, 26.0, 13.0);
        let between = p.empty_reward(RewardPhase::Two, 19.5, 26.0, 13.0);
        assert!((at_hi - 1.0).abs() < 1e-6, "{at_hi}");
        assert!((at_lo - 0.5).abs() < 1e-6, "{at_lo}");
        assert!(between < 0.0 && between > -0.1 - 1e-9, "{between}");
    }

    #[test]
    fn phase_three_is_a_step_at_both_peaks() {
        let p = params();
        for (e, expected) in [
            (26.0, 1.0),
            (25.0, 1.0),
            (27.0, 1.0),
            (27.01, 0.0),
            (12.0, 1.0),
            (11.9, 0.0),
            (20.0, 0.0),
        ] {
            assert_eq!(
                p.empty_reward(RewardPhase::Three, e, 26.0, 13.0),
                expected,
                "e = {e}"
            );
        }
    }
}
