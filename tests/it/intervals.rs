//! Coverage of the report's 95% intervals, measured on synthetic samples
//! with a known truth: each kind of figure gets an interval that covers the
//! truth about 95% of the time, also for rare events.

use bunkerlab::rng::{derive_seed, seeded};
use bunkerlab::stats::{
    clopper_pearson_interval, newcombe_interval, newcombe_paired_interval, pooled_count_ratio_ci,
    pooled_ratio_ci, pooled_ratio_difference_ci, t_interval, welch_interval, wilson_interval,
    ConfidenceInterval, CONFIDENCE_LEVEL,
};
use rand::Rng;
use rand_distr::{Beta, Binomial, Distribution, Normal, Poisson};

const RATES: [f64; 4] = [0.0, 0.01, 0.05, 0.2];
const SIZES: [u64; 2] = [75, 1000];

fn covers(ci: &ConfidenceInterval, truth: f64) -> bool {
    ci.lo <= truth && truth <= ci.hi
}

/// Share of `samples` synthetic studies whose interval covers the truth.
fn coverage(samples: u64, mut covered: impl FnMut(u64) -> bool) -> f64 {
    (0..samples).filter(|&s| covered(s)).count() as f64 / samples as f64
}

#[test]
fn wilson_covers_shift_rates_near_the_nominal_level() {
    for n in SIZES {
        for p in RATES {
            let mut rng = seeded(derive_seed(1, &format!("wilson/{n}/{p}"), 0));
            let draws = Binomial::new(n, p).unwrap();
            let share = coverage(20_000, |_| {
                covers(
                    &wilson_interval(draws.sample(&mut rng), n, CONFIDENCE_LEVEL),
                    p,
                )
            });
            // With no event possible every interval that starts at 0 covers.
            let band = if p == 0.0 { 0.95..=1.0 } else { 0.935..=0.965 };
            assert!(band.contains(&share), "Wilson at n = {n}, p = {p}: {share}");
        }
    }
}

#[test]
fn clopper_pearson_never_under_covers() {
    // Exact coverage: the binomial probability of every event count whose
    // interval covers p (no sampling noise for a ≥ 95% bound to trip on).
    for n in SIZES {
        for p in RATES {
            let pmf = |k: u64| {
                let ln_choose = ln_gamma(n as f64 + 1.0)
                    - ln_gamma(k as f64 + 1.0)
                    - ln_gamma((n - k) as f64 + 1.0);
                let ln_p = if p == 0.0 {
                    if k == 0 {
                        0.0
                    } else {
                        f64::NEG_INFINITY
                    }
                } else {
                    k as f64 * p.ln() + (n - k) as f64 * (1.0 - p).ln()
                };
                (ln_choose + ln_p).exp()
            };
            let share: f64 = (0..=n)
                .filter(|&k| covers(&clopper_pearson_interval(k, n, CONFIDENCE_LEVEL), p))
                .map(pmf)
                .sum();
            assert!(
                share >= 0.95,
                "Clopper–Pearson at n = {n}, p = {p}: {share}"
            );
        }
    }
}

fn ln_gamma(x: f64) -> f64 {
    statrs::function::gamma::ln_gamma(x)
}

#[test]
fn t_interval_covers_mean_collision_steps() {
    // Collision steps per shift: a gamma–Poisson mixture (overdispersed,
    // skewed), mean 60.
    for n in SIZES {
        let mut rng = seeded(derive_seed(2, &format!("t/{n}"), 0));
        let rate = rand_distr::Gamma::new(4.0, 15.0).unwrap();
        let share = coverage(4_000, |_| {
            let values: Vec<f64> = (0..n)
                .map(|_| {
                    Poisson::new(rate.sample(&mut rng))
                        .unwrap()
                        .sample(&mut rng)
                })
                .collect();
            covers(&t_interval(&values, CONFIDENCE_LEVEL), 60.0)
        });
        assert!(
            (0.935..=0.965).contains(&share),
            "t interval at n = {n}: {share}"
        );
    }
}

/// `n` shifts of (events, empties): Poisson empties per shift, each an event
/// with a probability drawn per shift from `q`, so events within a shift
/// are correlated and only shifts are independent.
fn clustered_shifts(
    rng: &mut bunkerlab::rng::SimRng,
    n: usize,
    empties_per_shift: f64,
    q: &Beta<f64>,
) -> Vec<(f64, f64)> {
    (0..n)
        .map(|_| {
            let empties = Poisson::new(empties_per_shift).unwrap().sample(rng);
            let events = Binomial::new(empties as u64, q.sample(rng))
                .unwrap()
                .sample(rng);
            (events as f64, empties)
        })
        .collect()
}

#[test]
fn cluster_bootstrap_covers_a_pooled_ratio() {
    // Safety %: violations among a shift's empties, with a violation
    // probability that varies from shift to shift (mean 5%), so events
    // within a shift are correlated and only shifts are independent.
    let (empties_per_shift, mean_q) = (20.0, 0.05);
    let q = Beta::new(2.0, 38.0).unwrap();
    for (n, samples, resamples) in [(75usize, 2_000, 1_000), (1000, 600, 400)] {
        let mut rng = seeded(derive_seed(3, &format!("ratio/{n}"), 0));
        let share = coverage(samples, |s| {
            let shifts = clustered_shifts(&mut rng, n, empties_per_shift, &q);
            let ci = pooled_ratio_ci(
                &shifts,
                resamples,
                derive_seed(4, "resample", s),
                CONFIDENCE_LEVEL,
            );
            covers(&ci, mean_q)
        });
        assert!(
            (0.92..=0.97).contains(&share),
            "pooled-ratio bootstrap at n = {n}: {share} over {samples} samples"
        );
    }
}

#[test]
fn count_ratio_intervals_never_collapse_at_zero_events_and_still_cover() {
    // No violation at all: the bootstrap alone gives [0, 0]; the count
    // interval keeps the Wilson upper bound of 0 events in 75 × 20 empties.
    let none = vec![(0.0, 20.0); 75];
    assert_eq!(pooled_ratio_ci(&none, 500, 1, CONFIDENCE_LEVEL).hi, 0.0);
    let ci = pooled_count_ratio_ci(&none, 500, 1, CONFIDENCE_LEVEL);
    let wilson = wilson_interval(0, 1500, CONFIDENCE_LEVEL);
    assert_eq!((ci.lo, ci.hi), (0.0, wilson.hi));
    assert!(ci.hi > 0.0);

    // Rare clustered events (mean 0.5%): the widened interval covers at
    // least as often as the nominal level, within sampling error.
    let q = Beta::new(1.0, 199.0).unwrap();
    let mut rng = seeded(derive_seed(5, "count-ratio", 0));
    let share = coverage(1_000, |s| {
        let shifts = clustered_shifts(&mut rng, 75, 20.0, &q);
        let ci = pooled_count_ratio_ci(
            &shifts,
            400,
            derive_seed(6, "resample", s),
            CONFIDENCE_LEVEL,
        );
        covers(&ci, 0.005)
    });
    assert!(share >= 0.935, "count-ratio interval coverage {share}");
}

/// The intervals of `bunkerlab compare`: a difference between two studies.
#[test]
fn difference_intervals_cover_the_true_difference() {
    // Unpaired rates (Newcombe), rare and moderate.
    for (pa, pb, n) in [(0.01, 0.01, 300u64), (0.05, 0.10, 150), (0.2, 0.1, 75)] {
        let mut rng = seeded(derive_seed(2, &format!("newcombe/{pa}/{pb}/{n}"), 0));
        let (da, db) = (Binomial::new(n, pa).unwrap(), Binomial::new(n, pb).unwrap());
        let share = coverage(10_000, |_| {
            let ci = newcombe_interval(
                (da.sample(&mut rng), n),
                (db.sample(&mut rng), n),
                CONFIDENCE_LEVEL,
            );
            covers(&ci, pb - pa)
        });
        assert!(
            (0.93..=0.975).contains(&share),
            "Newcombe {pa} vs {pb}, n = {n}: {share}"
        );
    }
    // Paired rates: outcome b shares the shift's uniform draw with a 70% of
    // the time, so both stay at their rates but are correlated.
    for (pa, pb, n) in [(0.05, 0.08, 200usize), (0.1, 0.1, 100)] {
        let mut rng = seeded(derive_seed(2, &format!("paired/{pa}/{pb}/{n}"), 0));
        let share = coverage(10_000, |_| {
            let outcomes: Vec<(bool, bool)> = (0..n)
                .map(|_| {
                    let u: f64 = rng.gen();
                    let v = if rng.gen_bool(0.7) { u } else { rng.gen() };
                    (u < pa, v < pb)
                })
                .collect();
            covers(
                &newcombe_paired_interval(&outcomes, CONFIDENCE_LEVEL),
                pb - pa,
            )
        });
        assert!(
            (0.93..=0.975).contains(&share),
            "paired Newcombe {pa} vs {pb}, n = {n}: {share}"
        );
    }
    // Means of unequal spread and size (Welch).
    let mut rng = seeded(derive_seed(2, "welch", 0));
    let (a, b) = (
        Normal::new(10.0, 1.0).unwrap(),
        Normal::new(12.0, 5.0).unwrap(),
    );
    let share = coverage(10_000, |_| {
        let xa: Vec<f64> = (0..20).map(|_| a.sample(&mut rng)).collect();
        let xb: Vec<f64> = (0..60).map(|_| b.sample(&mut rng)).collect();
        covers(&welch_interval(&xa, &xb, CONFIDENCE_LEVEL), 2.0)
    });
    assert!((0.935..=0.965).contains(&share), "Welch: {share}");
    // Pooled ratios on the same shifts (paired bootstrap): events per trial
    // at rates 0.3 and 0.4, trials per shift shared by both.
    let mut rng = seeded(derive_seed(2, "ratio-difference", 0));
    let share = coverage(1_000, |sample| {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for _ in 0..100 {
            let trials = rng.gen_range(5..30) as f64;
            a.push((Poisson::new(0.3 * trials).unwrap().sample(&mut rng), trials));
            b.push((Poisson::new(0.4 * trials).unwrap().sample(&mut rng), trials));
        }
        let ci = pooled_ratio_difference_ci(&a, &b, true, 400, sample, CONFIDENCE_LEVEL);
        covers(&ci, 0.1)
    });
    assert!(
        (0.92..=0.975).contains(&share),
        "paired ratio bootstrap: {share}"
    );
}

#[test]
fn pairing_narrows_the_interval_of_correlated_shifts() {
    // Study b is study a plus 1 on every shift: paired, the difference is
    // known exactly; unpaired, the shifts' spread hides it.
    let mut rng = seeded(derive_seed(3, "pairing", 0));
    let a: Vec<(f64, f64)> = (0..80).map(|_| (rng.gen_range(0.0..20.0), 10.0)).collect();
    let b: Vec<(f64, f64)> = a.iter().map(|&(n, d)| (n + 1.0, d)).collect();
    let paired = pooled_ratio_difference_ci(&a, &b, true, 500, 1, CONFIDENCE_LEVEL);
    let unpaired = pooled_ratio_difference_ci(&a, &b, false, 500, 1, CONFIDENCE_LEVEL);
    assert!(
        (paired.lo - 0.1).abs() < 1e-9 && (paired.hi - 0.1).abs() < 1e-9,
        "{paired:?}"
    );
    assert!(unpaired.lo < 0.0 && unpaired.hi > 0.2, "{unpaired:?}");
}
