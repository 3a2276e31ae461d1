//! The choices made on tuning shifts (docs/sweep.md, "Tuning and
//! evaluation"): the sweep's θ\* and deployed seed by `sweep.theta_star`,
//! and the published protocol's best and median seeds.

use std::cmp::Ordering;

use crate::metrics::{Metric, ShiftMetrics};
use crate::scenario::{SizingSettings, ThetaCriterion};
use crate::stats::{mean, nan_last, sample_variance};

use super::figure::values;
use super::Target;

/// A candidate of a tuning choice (a θ, a seed, or both) with its figures
/// over its tuning shifts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub theta: Option<f64>,
    pub seed: u64,
    /// Targets whose estimate misses its limit (undefined counts as a miss).
    pub misses: usize,
    pub volume: f64,
    pub mean_collisions: f64,
    /// CV% of collision steps per shift; `NaN` when their mean is 0.
    pub cv_pct: f64,
}

impl Candidate {
    pub fn new<S: ShiftMetrics>(
        theta: Option<f64>,
        seed: u64,
        shifts: &[S],
        targets: &SizingSettings,
    ) -> Candidate {
        let misses = Target::ALL
            .iter()
            .filter(|t| !t.met_by(t.estimate(shifts), t.limit(targets)))
            .count();
        let collisions = values(shifts, Metric::Collisions);
        let mean_collisions = mean(&collisions);
        let cv_pct = if mean_collisions > 0.0 {
            100.0 * sample_variance(&collisions).sqrt() / mean_collisions
        } else {
            f64::NAN
        };
        Candidate {
            theta,
            seed,
            misses,
            volume: mean(&values(shifts, Metric::Volume)),
            mean_collisions,
            cv_pct,
        }
    }
}

/// The best candidate by `criterion` (docs/sweep.md, "Tuning and
/// evaluation"); ties go to the smaller θ, then the smaller seed.
/// `targets`: fewest misses; among those meeting every target the most
/// volume, else the fewest collision steps. `min_cv` / `min_collisions`:
/// the lowest CV% / mean of collision steps, undefined figures last.
pub fn select(candidates: &[Candidate], criterion: ThetaCriterion) -> Option<Candidate> {
    let order = |a: &Candidate, b: &Candidate| -> Ordering {
        let primary = match criterion {
            ThetaCriterion::Targets => a.misses.cmp(&b.misses).then_with(|| {
                if a.misses == 0 {
                    nan_last(-a.volume, -b.volume)
                        .then(nan_last(a.mean_collisions, b.mean_collisions))
                } else {
                    nan_last(a.mean_collisions, b.mean_collisions)
                }
            }),
            ThetaCriterion::MinCv => nan_last(a.cv_pct, b.cv_pct),
            ThetaCriterion::MinCollisions => nan_last(a.mean_collisions, b.mean_collisions),
        };
        primary
            .then_with(|| {
                let theta = |c: &Candidate| c.theta.unwrap_or(f64::NEG_INFINITY);
                theta(a).total_cmp(&theta(b))
            })
            .then(a.seed.cmp(&b.seed))
    };
    candidates.iter().copied().min_by(order)
}

/// A policy seed scored by its mean collision steps over its rollouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedScore {
    pub seed: u64,
    pub mean_collisions: f64,
}

/// The seeds the published protocol's tables report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeedChoice {
    pub best: u64,
    /// `None` with a single seed.
    pub median: Option<u64>,
}

/// Best seed (fewest collisions, ties to the smaller seed) and the median
/// of the remaining seeds (lower middle for an even count).
pub fn select_seeds(scores: &[SeedScore]) -> Option<SeedChoice> {
    let mut ranked = scores.to_vec();
    ranked.sort_by(|a, b| nan_last(a.mean_collisions, b.mean_collisions).then(a.seed.cmp(&b.seed)));
    let (best, rest) = ranked.split_first()?;
    Some(SeedChoice {
        best: best.seed,
        median: (!rest.is_empty()).then(|| rest[(rest.len() - 1) / 2].seed),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(theta: f64, misses: usize, volume: f64, collisions: f64) -> Candidate {
        Candidate {
            theta: Some(theta),
            seed: 0,
            misses,
            volume,
            mean_collisions: collisions,
            cv_pct: 100.0 / collisions,
        }
    }

    #[test]
    fn the_targets_rule_prefers_volume_among_passing_candidates_and_misses_otherwise() {
        let passing_low = candidate(0.05, 0, 900.0, 10.0);
        let passing_high = candidate(0.5, 0, 950.0, 40.0);
        let failing = candidate(0.9, 1, 990.0, 5.0);
        let pick = |c: &[Candidate]| select(c, ThetaCriterion::Targets).unwrap().theta;
        assert_eq!(pick(&[passing_low, passing_high, failing]), Some(0.5));
        // None passes: fewest misses, then fewest collisions (not volume).
        let two_misses = candidate(0.1, 2, 2000.0, 1.0);
        let one_miss_many = candidate(0.2, 1, 100.0, 50.0);
        assert_eq!(pick(&[two_misses, one_miss_many, failing]), Some(0.9));
        // The paper's rule: the lowest CV, here the most collisions.
        let cv = select(&[passing_low, passing_high], ThetaCriterion::MinCv).unwrap();
        assert_eq!(cv.theta, Some(0.5));
    }
}
