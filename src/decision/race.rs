//! The race that chooses the deployed policy (docs/sweep.md, "The race"):
//! every candidate (a trained seed, or a θ of a rule under the override)
//! runs the same tuning shifts, round after round of more of them, and
//! leaves when paired comparisons on those shifts show it worse. Risk
//! (overflow, safety, collision steps) decides before volume, which only
//! breaks ties among candidates that meet every target with margin.

use std::cmp::Ordering;

use serde::Serialize;

use crate::metrics::{Metric, ShiftMetrics};
use crate::rng::derive_seed;
use crate::scenario::SizingSettings;
use crate::stats::{nan_last, ConfidenceInterval, CONFIDENCE_LEVEL};

use super::{difference, Assessment, Figure, Looks, Pairing, Target, Verdict};

/// The figures a candidate's risk is judged by, in the order they rank a
/// leader.
pub const RISK: [Metric; 3] = [Metric::Overflow, Metric::SafetyPct, Metric::Collisions];

/// What a race runs on.
#[derive(Debug, Clone)]
pub struct RaceSettings<'a> {
    /// Common shifts every candidate still in the race has run after each
    /// round; the last is the budget.
    pub rounds: Looks,
    pub targets: &'a SizingSettings,
    pub resamples: usize,
    /// The root of the race's bootstrap streams.
    pub seed: u64,
}

/// Why a candidate left the race.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exit {
    /// Its interval lies beyond the target's limit while another candidate's does not.
    FailsTarget { target: Target },
    /// The leader is lower on `metric` (paired interval of the difference
    /// above 0), no lower on any risk figure, and the candidate does not
    /// meet `metric`'s target with margin.
    Riskier { than: usize, metric: Metric },
    /// Both meet every target with margin and the other processes more
    /// volume (paired interval below 0).
    LessVolume { than: usize },
}

/// A candidate that left, at which round.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Departure {
    pub candidate: usize,
    pub round: usize,
    pub exit: Exit,
}

/// Why a race ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Finish {
    /// Every other candidate left.
    OneLeft,
    /// Every candidate left is shown to fail a target: no more shifts can
    /// make one pass, the least bad is chosen.
    AllFail,
    /// The budget of common shifts was reached with several left.
    Budget,
}

impl Finish {
    pub fn describe(self) -> &'static str {
        match self {
            Finish::OneLeft => "one candidate left",
            Finish::AllFail => "every candidate left fails a target",
            Finish::Budget => "budget of common shifts reached",
        }
    }
}

/// The end of a race.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub winner: usize,
    pub finish: Finish,
    /// Rounds run and the common shifts of the last.
    pub rounds: usize,
    pub shifts: usize,
    /// Candidates still in the race at its end (the winner among them).
    pub left: Vec<usize>,
    pub departures: Vec<Departure>,
}

/// A finished race as the report lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RaceSummary {
    pub entrants: usize,
    pub left: usize,
    /// Common tuning shifts of the last round.
    pub shifts: usize,
    pub finish: Finish,
}

impl Outcome {
    pub fn summary(&self, entrants: usize) -> RaceSummary {
        RaceSummary {
            entrants,
            left: self.left.len(),
            shifts: self.shifts,
            finish: self.finish,
        }
    }
}

/// Where a race stands.
#[derive(Debug, Clone, PartialEq)]
pub enum Race {
    /// The candidates in `left` need the shifts of round `round`.
    Run {
        round: usize,
        left: Vec<usize>,
    },
    Done(Outcome),
}

/// Replays the race over the shifts stored so far (`candidates[i]`: the
/// common shifts candidate `i` ran, in shift order): deterministic, so a
/// resumed sweep continues the same race.
pub fn race<S: ShiftMetrics>(candidates: &[&[S]], settings: &RaceSettings) -> Race {
    let sizes = &settings.rounds.sizes;
    // Bonferroni over the rounds and over the comparisons with the leader
    // in each, so the best candidate rarely leaves by chance.
    let comparisons = (sizes.len() * candidates.len().saturating_sub(1)).max(1);
    let level = 1.0 - (1.0 - CONFIDENCE_LEVEL) / comparisons as f64;
    let mut left: Vec<usize> = (0..candidates.len()).collect();
    let mut departures = Vec::new();
    for (round, &size) in sizes.iter().enumerate() {
        if left.iter().any(|&i| candidates[i].len() < size) {
            return Race::Run { round, left };
        }
        let prefix: Vec<&[S]> = candidates.iter().map(|c| &c[..size.min(c.len())]).collect();
        let mut standing = Standing::new(&prefix, &left, settings, level, round);
        let pairs = Pairs {
            prefix: &prefix,
            settings,
            level,
            round,
        };
        for departure in standing.departures(&pairs) {
            left.retain(|&i| i != departure.candidate);
            departures.push(departure);
        }
        standing.judged.retain(|j| left.contains(&j.candidate));
        let finish = if left.len() == 1 {
            Some(Finish::OneLeft)
        } else if standing.every_one_fails() {
            Some(Finish::AllFail)
        } else if round + 1 == sizes.len() {
            Some(Finish::Budget)
        } else {
            None
        };
        if let Some(finish) = finish {
            return Race::Done(Outcome {
                winner: standing.best(&pairs),
                finish,
                rounds: round + 1,
                shifts: size,
                left,
                departures,
            });
        }
    }
    unreachable!("the last round ends the race")
}

/// A candidate left at a round, judged against the targets.
struct Judged {
    candidate: usize,
    assessment: Assessment,
    volume: f64,
}

impl Judged {
    fn estimate(&self, metric: Metric) -> f64 {
        if metric == Metric::Volume {
            return self.volume;
        }
        self.assessment
            .checks
            .iter()
            .find(|c| c.target.metric() == metric)
            .map_or(f64::NAN, |c| c.estimate)
    }

    /// Targets whose estimate misses its limit.
    fn misses(&self) -> usize {
        self.assessment
            .checks
            .iter()
            .filter(|c| !c.target.met_by(c.estimate, c.limit))
            .count()
    }

    fn passes(&self) -> bool {
        self.assessment.verdict == Verdict::Pass
    }

    /// Whether the target on `metric` is met by the whole interval.
    fn meets_with_margin(&self, metric: Metric) -> bool {
        self.assessment
            .checks
            .iter()
            .any(|c| c.target.metric() == metric && c.verdict == Verdict::Pass)
    }

    /// Lower first: the lower overflow, then safety, then collision estimate.
    fn risk_order(&self, other: &Judged) -> Ordering {
        RISK.iter()
            .map(|&m| nan_last(self.estimate(m), other.estimate(m)))
            .find(|o| o.is_ne())
            .unwrap_or(Ordering::Equal)
    }
}

/// The candidates left at a round.
struct Standing {
    judged: Vec<Judged>,
}

impl Standing {
    fn new<S: ShiftMetrics>(
        prefix: &[&[S]],
        left: &[usize],
        settings: &RaceSettings,
        level: f64,
        round: usize,
    ) -> Standing {
        let judged = left
            .iter()
            .map(|&candidate| {
                let stream = format!("race/targets/{candidate}");
                let seed = derive_seed(settings.seed, &stream, round as u64);
                let shifts = prefix[candidate];
                Judged {
                    candidate,
                    assessment: Assessment::new(
                        shifts,
                        settings.targets,
                        level,
                        settings.resamples,
                        seed,
                    ),
                    volume: Figure::of(Metric::Volume).estimate(shifts),
                }
            })
            .collect();
        Standing { judged }
    }

    fn every_one_fails(&self) -> bool {
        self.judged
            .iter()
            .all(|j| j.assessment.verdict == Verdict::Fail)
    }

    /// The risk leader: the best verdict, then the lowest risk estimates,
    /// then the first candidate.
    fn leader(&self) -> usize {
        self.first_by(|a, b| {
            a.assessment
                .verdict
                .cmp(&b.assessment.verdict)
                .then_with(|| a.risk_order(b))
        })
    }

    /// The race's choice among those left: one meeting every target with
    /// margin (the most volume among them), else, among those with the
    /// fewest estimates missing their limits, the one the paired risk
    /// ranking puts first.
    fn best<S: ShiftMetrics>(&self, pairs: &Pairs<S>) -> usize {
        if self.judged.iter().any(Judged::passes) {
            return self.first_by(|a, b| {
                b.passes()
                    .cmp(&a.passes())
                    .then_with(|| nan_last(-a.volume, -b.volume))
            });
        }
        let fewest = self.judged.iter().map(Judged::misses).min();
        let mut kept: Vec<&Judged> = self
            .judged
            .iter()
            .filter(|j| Some(j.misses()) == fewest)
            .collect();
        kept = paired_risk_ranking(kept, pairs);
        first_of(&kept, |a, b| a.risk_order(b))
    }

    /// The first candidate by `order`; ties to the lower index.
    fn first_by(&self, order: impl Fn(&Judged, &Judged) -> Ordering) -> usize {
        let all: Vec<&Judged> = self.judged.iter().collect();
        first_of(&all, order)
    }

    /// Who leaves at this round: those shown to fail a target (unless every
    /// one does), those riskier than the leader, and, among those meeting
    /// every target with margin, those with less volume than the one with
    /// the most.
    fn departures<S: ShiftMetrics>(&self, pairs: &Pairs<S>) -> Vec<Departure> {
        let compare = |metric, base, other| pairs.interval(metric, base, other);
        let round = pairs.round;
        let mut exits: Vec<(usize, Exit)> = Vec::new();
        if !self.every_one_fails() {
            for j in &self.judged {
                let failing = j
                    .assessment
                    .checks
                    .iter()
                    .find(|c| c.verdict == Verdict::Fail);
                if let Some(check) = failing {
                    exits.push((
                        j.candidate,
                        Exit::FailsTarget {
                            target: check.target,
                        },
                    ));
                }
            }
        }
        let gone = |exits: &[(usize, Exit)], i: usize| exits.iter().any(|(c, _)| *c == i);
        let leader = self.leader();
        for j in &self.judged {
            if j.candidate == leader || gone(&exits, j.candidate) {
                continue;
            }
            let intervals = RISK.map(|m| (m, compare(m, leader, j.candidate)));
            let lower_somewhere = intervals.iter().any(|(_, ci)| ci.hi < 0.0);
            // More risk counts only where the candidate does not already
            // meet that figure's target with margin: a few more collision
            // steps far under their limit is no reason to leave.
            let higher = intervals
                .iter()
                .find(|(m, ci)| ci.lo > 0.0 && !j.meets_with_margin(*m));
            if let (Some(&(metric, _)), false) = (higher, lower_somewhere) {
                exits.push((
                    j.candidate,
                    Exit::Riskier {
                        than: leader,
                        metric,
                    },
                ));
            }
        }
        let passing: Vec<&Judged> = self
            .judged
            .iter()
            .filter(|j| j.passes() && !gone(&exits, j.candidate))
            .collect();
        let most = passing
            .iter()
            .min_by(|a, b| nan_last(-a.volume, -b.volume).then(a.candidate.cmp(&b.candidate)));
        if let Some(most) = most {
            for j in &passing {
                if j.candidate != most.candidate
                    && compare(Metric::Volume, most.candidate, j.candidate).hi < 0.0
                {
                    exits.push((
                        j.candidate,
                        Exit::LessVolume {
                            than: most.candidate,
                        },
                    ));
                }
            }
        }
        exits
            .into_iter()
            .map(|(candidate, exit)| Departure {
                candidate,
                round,
                exit,
            })
            .collect()
    }
}

/// The paired comparisons of one round: every candidate's first `size`
/// common shifts.
struct Pairs<'a, S> {
    prefix: &'a [&'a [S]],
    settings: &'a RaceSettings<'a>,
    level: f64,
    round: usize,
}

impl<S: ShiftMetrics> Pairs<'_, S> {
    /// The interval of `other`'s `metric` minus `base`'s, shift by shift.
    fn interval(&self, metric: Metric, base: usize, other: usize) -> ConfidenceInterval {
        let stream = format!("race/{}/{base}/{other}", metric.info().name);
        let seed = derive_seed(self.settings.seed, &stream, self.round as u64);
        difference(
            metric,
            self.prefix[base],
            self.prefix[other],
            Pairing::Paired,
            self.level,
            self.settings.resamples,
            seed,
        )
        .1
    }
}

/// Risk figure by risk figure, keeps the candidates the paired interval
/// does not show above the lowest estimate's: a lower overflow estimate
/// that the shifts cannot tell from the others' leaves the choice to the
/// next figure instead of to chance.
fn paired_risk_ranking<'a, S: ShiftMetrics>(
    mut kept: Vec<&'a Judged>,
    pairs: &Pairs<S>,
) -> Vec<&'a Judged> {
    for metric in RISK {
        let lowest = first_of(&kept, |a, b| {
            nan_last(a.estimate(metric), b.estimate(metric))
        });
        kept.retain(|j| {
            j.candidate == lowest || !shown_above(&pairs.interval(metric, lowest, j.candidate))
        });
    }
    kept
}

/// Whether a difference's interval lies above 0 (a figure it cannot
/// compute, NaN, shows nothing).
fn shown_above(ci: &ConfidenceInterval) -> bool {
    ci.lo > 0.0
}

/// The first of `judged` by `order`; ties to the lower index.
fn first_of(judged: &[&Judged], order: impl Fn(&Judged, &Judged) -> Ordering) -> usize {
    judged
        .iter()
        .min_by(|a, b| order(a, b).then(a.candidate.cmp(&b.candidate)))
        .map(|j| j.candidate)
        .expect("a race has a candidate left")
}

#[cfg(test)]
mod tests {
    use rand::Rng;
    use rand_distr::StandardNormal;
    use rayon::prelude::*;

    use super::*;
    use crate::decision::{select, Candidate};
    use crate::rng::seeded;
    use crate::scenario::ThetaCriterion;

    /// A shift of a synthetic candidate: every target but overflow met
    /// with room, so overflow and volume alone tell candidates apart.
    struct Shift {
        overflow: f64,
        volume: f64,
        collisions: f64,
    }

    impl ShiftMetrics for Shift {
        fn metric(&self, metric: Metric) -> f64 {
            match metric {
                Metric::Overflow => self.overflow,
                Metric::Volume => self.volume,
                Metric::PressHours => self.volume / 200.0,
                Metric::Deviation => 0.1 * self.volume,
                Metric::Empties => 20.0,
                Metric::HitsHi => 10.0,
                Metric::SafetyViolations => 0.0,
                Metric::Collisions => self.collisions,
                _ => f64::NAN,
            }
        }
    }

    /// Overflow share and volume factor of the truly best candidate and of
    /// the 14 others.
    #[derive(Clone, Copy)]
    struct Quality {
        best: (f64, f64),
        others: (f64, f64),
    }

    /// 15 candidates whose shifts share the facility's luck (a ±20% swing
    /// of volume per shift) shift by shift when `common`.
    fn candidates(
        replication: u64,
        best: usize,
        quality: Quality,
        shifts: usize,
        common: bool,
    ) -> Vec<Vec<Shift>> {
        let mut luck_rng = seeded(replication);
        let luck: Vec<f64> = (0..shifts)
            .map(|_| luck_rng.sample(StandardNormal))
            .collect();
        (0..15)
            .map(|i| {
                let mut rng = seeded(replication * 100 + i as u64 + 1);
                let (overflow, scale) = if i == best {
                    quality.best
                } else {
                    quality.others
                };
                (0..shifts)
                    .map(|j| {
                        let facility: f64 = if common {
                            luck[j]
                        } else {
                            rng.sample(StandardNormal)
                        };
                        let own: f64 = rng.sample(StandardNormal);
                        let noise: f64 = rng.sample(StandardNormal);
                        Shift {
                            overflow: f64::from(u8::from(rng.gen::<f64>() < overflow)),
                            volume: 1000.0 * scale * (1.0 + 0.2 * facility) + 50.0 * own,
                            collisions: 30.0 + 5.0 * noise,
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// The share of 200 replications in which each rule picks the truly
    /// best candidate: the race on common shifts, and the old rule (each
    /// candidate on five shifts of its own, the fewest misses, then the
    /// most volume).
    fn pick_rates(quality: Quality) -> (f64, f64) {
        let targets = SizingSettings::default();
        let settings = RaceSettings {
            rounds: Looks::doubling(20, 640),
            targets: &targets,
            // The bootstrap's precision is not what this test is about.
            resamples: 20,
            seed: 7,
        };
        let picks: Vec<(bool, bool)> = (0..200u64)
            .into_par_iter()
            .map(|r| {
                let best = (r % 15) as usize;
                let common = candidates(r, best, quality, 640, true);
                let slices: Vec<&[Shift]> = common.iter().map(Vec::as_slice).collect();
                let Race::Done(outcome) = race(&slices, &settings) else {
                    panic!("every shift is there")
                };
                let own = candidates(r, best, quality, 5, false);
                let old: Vec<Candidate> = own
                    .iter()
                    .enumerate()
                    .map(|(i, shifts)| Candidate::new(None, i as u64, shifts, &targets))
                    .collect();
                let old = select(&old, ThetaCriterion::Targets).unwrap();
                (outcome.winner == best, old.seed == best as u64)
            })
            .collect();
        let rate = |f: fn(&(bool, bool)) -> bool| {
            picks.iter().filter(|p| f(p)).count() as f64 / picks.len() as f64
        };
        (rate(|p| p.0), rate(|p| p.1))
    }

    #[test]
    fn the_race_picks_the_truly_best_of_15_candidates_in_at_least_90_percent() {
        let (race, old) = pick_rates(Quality {
            best: (0.01, 1.0),
            others: (0.06, 1.0),
        });
        eprintln!("one overflowing 1% against 6%: race {race:.3}, old rule {old:.3}");
        assert!(race >= 0.9, "the race picked the safest in {race}");
        let (race, old) = pick_rates(Quality {
            best: (0.01, 1.02),
            others: (0.01, 1.0),
        });
        eprintln!("2% more volume at equal risk: race {race:.3}, old rule {old:.3}");
        assert!(race >= 0.9, "the race picked the most productive in {race}");
    }

    #[test]
    fn at_the_budget_an_overflow_estimate_the_shifts_cannot_confirm_yields_to_fewer_collisions() {
        // Neither meets the 5% overflow target with margin nor is shown to
        // fail it; candidate 1's lower overflow (3.8% against 4.1%) is
        // chance, its 20 more collision steps per shift are not.
        let shifts = |every: usize, offset: usize, collisions: f64| -> Vec<Shift> {
            (0..640)
                .map(|i| Shift {
                    overflow: f64::from(u8::from(i % every == offset)),
                    volume: 1000.0 + (i % 7) as f64,
                    collisions: collisions + (i % 5) as f64,
                })
                .collect()
        };
        let calm = shifts(25, 0, 90.0);
        let busy = shifts(27, 3, 110.0);
        let targets = SizingSettings::default();
        let settings = RaceSettings {
            rounds: Looks::doubling(20, 640),
            targets: &targets,
            resamples: 200,
            seed: 11,
        };
        let Race::Done(outcome) = race(&[&calm, &busy], &settings) else {
            panic!("every shift is there")
        };
        assert_eq!(outcome.finish, Finish::Budget);
        assert_eq!(outcome.left, vec![0, 1]);
        assert_eq!(outcome.winner, 0, "{outcome:?}");
        // With the candidates swapped the choice follows the shifts, not the index.
        let Race::Done(swapped) = race(&[&busy, &calm], &settings) else {
            panic!("every shift is there")
        };
        assert_eq!(swapped.winner, 1, "{swapped:?}");
    }
}
