//! The sequential evaluation (docs/sweep.md, "Enough shifts to decide"):
//! when the evaluation shifts are looked at and what to do after each look.

use std::ops::Range;

use crate::metrics::ShiftMetrics;
use crate::scenario::SizingSettings;
use crate::stats::CONFIDENCE_LEVEL;

use super::{Assessment, Verdict};

/// When the sequential sizing looks at the evaluation shifts: after
/// `first_look` shifts, then after twice as many each time, and last at
/// `max_episodes`. Each look uses a wider interval so that, over all looks,
/// the chance of a wrong verdict stays within 1 − [`CONFIDENCE_LEVEL`]
/// (Bonferroni over the looks).
#[derive(Debug, Clone, PartialEq)]
pub struct Looks {
    /// Shifts seen at each look, ascending; the last is the cap.
    pub sizes: Vec<usize>,
}

impl Looks {
    pub fn new(targets: &SizingSettings) -> Looks {
        Looks::doubling(targets.first_look, targets.max_episodes)
    }

    /// `first`, then twice as many each time, and last `cap`.
    pub fn doubling(first: usize, cap: usize) -> Looks {
        let cap = cap.max(1);
        let mut sizes = Vec::new();
        let mut size = first.clamp(1, cap);
        loop {
            sizes.push(size);
            if size >= cap {
                break;
            }
            size = (2 * size).min(cap);
        }
        Looks { sizes }
    }

    /// The confidence level of each look's intervals.
    pub fn level(&self) -> f64 {
        1.0 - (1.0 - CONFIDENCE_LEVEL) / self.sizes.len() as f64
    }

    /// The shift indices of batch `k`: those between look `k − 1` and look `k`.
    pub fn batch(&self, k: usize) -> Range<usize> {
        let start = if k == 0 { 0 } else { self.sizes[k - 1] };
        start..self.sizes[k]
    }

    pub fn cap(&self) -> usize {
        *self.sizes.last().expect("at least one look")
    }
}

/// Where a sequential evaluation stands.
#[derive(Debug, Clone, PartialEq)]
pub enum Sequential {
    /// Run batch `k` (some of its shifts may be stored already).
    Run(usize),
    /// Decided at a look, or undecided at the cap.
    Done(Assessment),
}

/// The next step of a sequential evaluation, given the shifts stored so
/// far in shift order: judge the latest complete look; stop when it
/// decides or is the cap, else run the next batch. `assess` judges a
/// prefix of the shifts at the looks' level.
pub fn sequential<S: ShiftMetrics>(
    looks: &Looks,
    shifts: &[S],
    mut assess: impl FnMut(&[S], usize) -> Assessment,
) -> Sequential {
    let complete = looks.sizes.iter().rposition(|&size| size <= shifts.len());
    let Some(look) = complete else {
        return Sequential::Run(0);
    };
    let assessment = assess(&shifts[..looks.sizes[look]], look);
    if assessment.verdict != Verdict::Undecided || look + 1 == looks.sizes.len() {
        Sequential::Done(assessment)
    } else {
        Sequential::Run(look + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_double_up_to_the_cap_and_share_the_error_rate() {
        let looks = Looks::new(&SizingSettings::default());
        assert_eq!(looks.sizes, vec![75, 150, 300, 600, 1200, 2000]);
        assert_eq!(looks.batch(0), 0..75);
        assert_eq!(looks.batch(5), 1200..2000);
        assert!((looks.level() - (1.0 - 0.05 / 6.0)).abs() < 1e-12);
    }
}
