//! The sequential sizing rule on synthetic agents whose overflow rate is
//! known: a clearly good agent passes, a clearly bad one fails, and one at
//! the limit stays undecided at the cap, never a pass.

use bunkerlab::decision::{Assessment, Target, Verdict};
use bunkerlab::rng::{derive_seed, seeded};
use bunkerlab::scenario::SizingSettings;
use rand::Rng;

use crate::common::{sequential_assessment, SyntheticShift as Shift};

/// Runs the rule as the sweep does, on an agent overflowing at `rate`.
fn evaluate(rate: f64, agent: u64, targets: &SizingSettings) -> Assessment {
    let mut rng = seeded(derive_seed(11, "synthetic-agent", agent));
    sequential_assessment(targets, agent, |_| Shift {
        overflow: rng.gen_bool(rate),
        collisions: 60.0 + rng.gen_range(-20.0..20.0),
    })
}

#[test]
fn a_2_percent_agent_passes_an_8_percent_agent_fails_and_a_5_percent_agent_is_undecided_at_the_cap()
{
    let targets = SizingSettings::default();
    assert_eq!(targets.max_overflow_rate, 0.05);
    const AGENTS: u64 = 20;
    let verdicts = |rate: f64| -> Vec<Assessment> {
        (0..AGENTS)
            .map(|agent| evaluate(rate, agent, &targets))
            .collect()
    };
    let count = |assessments: &[Assessment], verdict: Verdict| {
        assessments.iter().filter(|a| a.verdict == verdict).count()
    };

    let good = verdicts(0.02);
    assert!(count(&good, Verdict::Pass) >= 19, "{:?}", summary(&good));
    assert_eq!(count(&good, Verdict::Fail), 0);

    let bad = verdicts(0.08);
    assert!(count(&bad, Verdict::Fail) >= 19, "{:?}", summary(&bad));
    assert_eq!(count(&bad, Verdict::Pass), 0);
    for assessment in &bad {
        if assessment.verdict == Verdict::Fail {
            assert_eq!(assessment.binding().unwrap().target, Target::Overflow);
        }
    }

    let borderline = verdicts(0.05);
    let undecided: Vec<&Assessment> = borderline
        .iter()
        .filter(|a| a.verdict == Verdict::Undecided)
        .collect();
    assert!(undecided.len() >= 18, "{:?}", summary(&borderline));
    for assessment in undecided {
        assert_eq!(assessment.shifts, 2000, "undecided only at the cap");
        let overflow = assessment.check(Target::Overflow);
        assert!(overflow.interval.lo <= 0.05 && 0.05 <= overflow.interval.hi);
    }
    // Fewer shifts decide a clear case than a close one.
    let mean_shifts = |a: &[Assessment]| a.iter().map(|a| a.shifts).sum::<usize>() / a.len();
    assert!(mean_shifts(&bad) < 1200 && mean_shifts(&good) < 2000);
}

fn summary(assessments: &[Assessment]) -> Vec<(Verdict, usize)> {
    assessments.iter().map(|a| (a.verdict, a.shifts)).collect()
}

#[test]
fn an_agent_without_any_overflow_needs_enough_shifts_to_pass() {
    // Zero overflows in 75 shifts cannot show a rate below 5% at the looks'
    // level: the rule goes on to the next look instead of passing.
    let targets = SizingSettings::default();
    let assessment = evaluate(0.0, 1, &targets);
    assert_eq!(assessment.verdict, Verdict::Pass);
    assert!(assessment.shifts > 75, "{}", assessment.shifts);
    let overflow = assessment.check(Target::Overflow);
    assert!(overflow.interval.hi > 0.0, "never a zero-width interval");
}
