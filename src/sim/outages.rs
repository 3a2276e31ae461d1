//! Press outages (docs/model.md, "Outages"): scheduled maintenance windows
//! and random breakdowns, turned at each reset into the episode's outages
//! of every press on the step grid.

use rand_distr::{Distribution, Exp};

use crate::rng::{derive_seed, seeded, SimRng};

/// A random duration in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DurationLaw {
    /// Always `seconds`.
    Fixed { seconds: f64 },
    /// Exponential with mean `mean` seconds (memoryless failures).
    Exponential { mean: f64 },
    /// Lognormal with mean `mean` seconds and coefficient of variation `cv`
    /// (`cv` 0 gives `mean` itself).
    Lognormal { mean: f64, cv: f64 },
}

impl DurationLaw {
    /// One draw, in seconds; positive for positive parameters.
    pub fn sample(&self, rng: &mut SimRng) -> f64 {
        match *self {
            DurationLaw::Fixed { seconds } => seconds,
            DurationLaw::Exponential { mean } => Exp::new(1.0 / mean)
                .expect("a positive mean gives a valid exponential")
                .sample(rng),
            DurationLaw::Lognormal { mean, cv } => super::draw_around(mean, cv, rng),
        }
    }
}

/// A scheduled maintenance window of one press, in seconds from the
/// shift's start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaintenanceWindow {
    /// The press's index, from 0.
    pub press: usize,
    pub start: f64,
    pub end: f64,
}

/// Random breakdowns of one press or of every press (each on its own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breakdowns {
    /// The press's index, from 0; `None` for every press of the layout.
    pub press: Option<usize>,
    /// Time from the shift's start, or the end of the last repair, to the
    /// next failure.
    pub between_failures: DurationLaw,
    pub repair: DurationLaw,
}

/// A variant's outages: none by default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outages {
    pub maintenance: Vec<MaintenanceWindow>,
    pub breakdowns: Vec<Breakdowns>,
}

impl Outages {
    pub fn is_empty(&self) -> bool {
        self.maintenance.is_empty() && self.breakdowns.is_empty()
    }

    /// The highest press index (from 0) the outages name, if any.
    pub fn highest_press(&self) -> Option<usize> {
        let windows = self.maintenance.iter().map(|w| w.press);
        let breakdowns = self.breakdowns.iter().filter_map(|b| b.press);
        windows.chain(breakdowns).max()
    }
}

/// The stream of press `j`'s breakdowns in the episode seeded `seed`: apart
/// from the fill noise, so that a shift's fill is the same with and without
/// outages.
pub fn breakdown_seed(seed: u64, press: usize) -> u64 {
    derive_seed(seed, "press-breakdowns", press as u64)
}

/// One episode's outages of every press as step ranges `[start, end)`:
/// a press is down in every step that begins within one of its outages.
#[derive(Debug, Clone, Default)]
pub(super) struct Schedule {
    /// Per press, sorted and disjoint.
    per_press: Vec<Vec<(usize, usize)>>,
    /// Per press, the first range not yet applied.
    next: Vec<usize>,
    /// Whether any range exists: without one, nothing runs per step.
    pub(super) active: bool,
}

impl Schedule {
    /// This episode's outages: the maintenance windows, and when
    /// `with_breakdowns` the breakdowns drawn from `seed`'s own streams
    /// (a planning twin knows the schedule, not the failures to come).
    pub(super) fn draw(
        &mut self,
        outages: &Outages,
        presses: usize,
        (dt, steps): (f64, usize),
        seed: u64,
        with_breakdowns: bool,
    ) {
        self.active = false;
        self.per_press.iter_mut().for_each(Vec::clear);
        if outages.is_empty() {
            return;
        }
        self.per_press.resize_with(presses, Vec::new);
        self.next.clear();
        self.next.resize(presses, 0);
        let step_of = |seconds: f64| (seconds / dt).ceil().max(0.0) as usize;
        for w in &outages.maintenance {
            self.per_press[w.press].push((step_of(w.start), step_of(w.end)));
        }
        let shift = steps as f64 * dt;
        for b in outages.breakdowns.iter().filter(|_| with_breakdowns) {
            let (first, last) = b.press.map_or((0, presses), |j| (j, j + 1));
            for j in first..last {
                let mut rng = seeded(breakdown_seed(seed, j));
                let mut t = 0.0;
                loop {
                    t += b.between_failures.sample(&mut rng);
                    if t >= shift {
                        break;
                    }
                    let repair = b.repair.sample(&mut rng);
                    self.per_press[j].push((step_of(t), step_of(t + repair)));
                    t += repair;
                }
            }
        }
        for ranges in &mut self.per_press {
            merge(ranges);
            self.active |= !ranges.is_empty();
        }
    }

    /// Marks every range starting at or before step `t` as applied, as
    /// [`Schedule::start_due`] would have by then.
    pub(super) fn seek(&mut self, t: usize) {
        for (next, ranges) in self.next.iter_mut().zip(&self.per_press) {
            *next = ranges.partition_point(|&(start, _)| start <= t);
        }
    }

    /// The downtime left, in steps from step `t` on, of each press whose
    /// outage starts at or before `t` and has not been applied yet:
    /// `down(j, steps)` for each.
    pub(super) fn start_due(&mut self, t: usize, mut down: impl FnMut(usize, usize)) {
        for (j, (next, ranges)) in self.next.iter_mut().zip(&self.per_press).enumerate() {
            while let Some(&(_, end)) = ranges.get(*next).filter(|r| r.0 <= t) {
                if end > t {
                    down(j, end - t);
                }
                *next += 1;
            }
        }
    }

    /// The step ranges of press `j` (tests and traces).
    pub(super) fn ranges(&self, j: usize) -> &[(usize, usize)] {
        self.per_press.get(j).map_or(&[], Vec::as_slice)
    }
}

/// Sorts `ranges`, drops empty ones and joins those that overlap or touch.
fn merge(ranges: &mut Vec<(usize, usize)>) {
    ranges.retain(|&(start, end)| end > start);
    ranges.sort_unstable();
    let mut kept = 0;
    for i in 0..ranges.len() {
        if kept > 0 && ranges[i].0 <= ranges[kept - 1].1 {
            ranges[kept - 1].1 = ranges[kept - 1].1.max(ranges[i].1);
        } else {
            ranges[kept] = ranges[i];
            kept += 1;
        }
    }
    ranges.truncate(kept);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_sorted_and_joined() {
        let mut ranges = vec![(5, 9), (1, 3), (3, 4), (8, 12), (20, 20)];
        merge(&mut ranges);
        assert_eq!(ranges, [(1, 4), (5, 12)]);
    }

    #[test]
    fn draws_have_the_asked_mean() {
        let mut rng = seeded(7);
        let n = 20_000;
        for law in [
            DurationLaw::Exponential { mean: 3.0 },
            DurationLaw::Lognormal { mean: 3.0, cv: 0.5 },
        ] {
            let mean = (0..n).map(|_| law.sample(&mut rng)).sum::<f64>() / n as f64;
            assert!((mean - 3.0).abs() < 0.1, "{law:?}: mean {mean}");
        }
        let fixed = DurationLaw::Lognormal { mean: 2.5, cv: 0.0 };
        assert_eq!(fixed.sample(&mut rng), 2.5);
    }
}
