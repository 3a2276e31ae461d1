//! Coverage of the report's 95% intervals, measured on synthetic samples
//! with a known truth: each kind of figure gets an interval that covers the
//! truth about 95% of the time, also for rare events.

use bunkerlab::rng::{derive_seed, seeded};
use bunkerlab::stats::{
    clopper_pearson_interval, pooled_count_ratio_ci, pooled_ratio_ci, t_interval, wilson_interval,
    ConfidenceInterval, CONFIDENCE_LEVEL,
};
use rand_distr::{Beta, Binomial, Distribution, Poisson};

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
