//! The fill increments follow N(mu·dt, sigma²·dt) (docs/model.md, "The facility").

use crate::common::*;
use bunkerlab::facility::ContainerSpec;
use bunkerlab::sim::Press;

#[test]
fn fill_increments_have_the_specified_mean_and_variance() {
    let mut config = paper_config();
    config.steps = 200_000;
    let dt = config.dt;
    // C1-80's rates; far from 0 and from capacity so no clipping touches the law.
    let (mu, sigma) = (0.008142898729319127, 0.1227266060811535);
    let spec = ContainerSpec {
        capacity: 1e9,
        ..container("C1-80", mu, sigma)
    };
    let mut env = env_with(vec![spec], config);
    env.set_state(&[1e4], &[Press::default()]);
    let n = 150_000usize;
    let mut increments = Vec::with_capacity(n);
    for _ in 0..n {
        let before = env.volumes()[0];
        assert!(!env.step(0).done());
        increments.push(env.volumes()[0] - before);
    }
    let mean = increments.iter().sum::<f64>() / n as f64;
    let var = increments.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let (true_mean, true_var) = (mu * dt, sigma * sigma * dt);
    // Tolerance: 4 standard errors. SE(mean) = sqrt(var/n); for a normal law
    // SE(variance) = var·sqrt(2/(n−1)).
    let se_mean = (true_var / n as f64).sqrt();
    let se_var = true_var * (2.0 / (n - 1) as f64).sqrt();
    assert!(
        (mean - true_mean).abs() < 4.0 * se_mean,
        "mean {mean} vs {true_mean} ± {se_mean}"
    );
    assert!(
        (var - true_var).abs() < 4.0 * se_var,
        "var {var} vs {true_var} ± {se_var}"
    );
}

#[test]
fn a_mu_scale_variant_scales_the_drift() {
    let mut config = paper_config();
    config.steps = 100_000;
    config.fill.mu_scale = 1.2;
    let dt = config.dt;
    let mut env = env_with(vec![container("a", 0.01, 0.0)], config);
    env.reset(5);
    let before = env.volumes()[0];
    env.step(0);
    assert!((env.volumes()[0] - before - 1.2 * 0.01 * dt).abs() < 1e-12);
}

#[test]
fn an_inflow_profile_scales_the_drift_hour_by_hour_and_starts_again() {
    let mut config = paper_config();
    // Ten-minute steps: six a hour; a two-hour profile over a four-hour run.
    config.dt = 600.0;
    config.steps = 24;
    config.fill.drift_by_hour = vec![1.5, 0.25];
    let mu = 0.01;
    let mut env = env_with(vec![container("a", mu, 0.0)], config);
    env.set_state(&[0.0], &[Press::default()]);
    let mut increments = Vec::new();
    for _ in 0..24 {
        let before = env.volumes()[0];
        env.step(0);
        increments.push(env.volumes()[0] - before);
    }
    for (step, increment) in increments.iter().enumerate() {
        let hour_scale = [1.5, 0.25][(step / 6) % 2];
        assert!(
            (increment - hour_scale * mu * 600.0).abs() < 1e-9,
            "step {step}: {increment}"
        );
    }
}

#[test]
fn a_lognormal_variant_draws_rates_per_episode_with_the_stated_cv() {
    let mut config = paper_config();
    config.fill.mu_cv = 0.15;
    let dt = config.dt;
    let mu = 0.01;
    let mut env = env_with(vec![container("a", mu, 0.0)], config);
    let episodes = 4000;
    let drifts: Vec<f64> = (0..episodes)
        .map(|seed| {
            env.reset(seed);
            env.set_state(&[10.0], &[Press::default()]);
            env.step(0);
            (env.volumes()[0] - 10.0) / dt
        })
        .collect();
    let mean = drifts.iter().sum::<f64>() / episodes as f64;
    let sd =
        (drifts.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (episodes - 1) as f64).sqrt();
    // Mean: SE = 0.15·mu/sqrt(4000) ≈ 2.4e-5; 4 SE ≈ 1e-4. CV: SE ≈ 0.15/sqrt(2·4000) ≈ 0.0017.
    assert!((mean - mu).abs() < 1e-4, "mean drift {mean}");
    assert!((sd / mean - 0.15).abs() < 0.008, "cv {}", sd / mean);
}
