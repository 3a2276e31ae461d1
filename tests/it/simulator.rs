//! Invariants of the facility dynamics (docs/model.md, "The facility").

use crate::common::*;
use bunkerlab::agent::{Baseline, Policy};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::sim::Press;

#[test]
fn volumes_never_go_negative_and_emptied_containers_read_zero() {
    let mut env = paper_env("12b1p");
    let mut policy = Baseline::new(BaselineKind::Random);
    let mut empties = 0;
    for episode in 0..200 {
        env.reset(episode);
        policy.begin_episode(episode);
        loop {
            let step = env.step(policy.act(&env));
            assert!(
                env.volumes().iter().all(|v| *v >= 0.0),
                "{:?}",
                env.volumes()
            );
            if let Some((i, e)) = step.events.emptied {
                assert!(e > 0.0);
                assert_eq!(env.volumes()[i], 0.0, "emptied container {i} must read 0");
                empties += 1;
            }
            if step.done() {
                break;
            }
        }
    }
    assert!(
        empties > 1000,
        "the random policy should empty often: {empties}"
    );
}

#[test]
fn press_busy_time_is_offset_plus_slope_times_bales() {
    let mut env = paper_env("12b1p");
    for i in 0..12 {
        env.reset(i as u64);
        let mut volumes = env.volumes().to_vec();
        volumes[i] = 17.3 + i as f64;
        env.set_state(&volumes, &[Press::default()]);
        let step = env.step(i + 1);
        let (emptied, e) = step.events.emptied.expect("a valid empty");
        assert_eq!((emptied, e), (i, volumes[i]));
        let k = &env.layout().containers[i];
        let expected = k.press_offset + k.press_slope * e / k.bale_size;
        // The counter already ran for one step of dt seconds.
        let busy = env.presses()[0].remaining + env.config().dt;
        assert!((busy - expected).abs() < 1e-9, "{busy} vs {expected}");
        assert_eq!(env.presses()[0].pressing, Some(i));
    }
}

#[test]
fn a_request_while_busy_is_lost_and_the_container_keeps_filling() {
    let config = paper_config();
    let (dt, r_pen) = (config.dt, config.reward.r_pen);
    let mut env = env_with(
        vec![container("a", 0.01, 0.0), container("b", 0.02, 0.0)],
        config,
    );
    env.set_state(&[5.0, 21.0], &[Press::busy(500.0, Some(0))]);
    let step = env.step(2);
    assert!(step.events.invalid_request);
    assert_eq!(step.events.emptied, None);
    assert_eq!(step.reward, r_pen);
    assert!((env.volumes()[1] - (21.0 + 0.02 * dt)).abs() < 1e-12);
    assert!((env.presses()[0].remaining - (500.0 - dt)).abs() < 1e-12);
    // Requesting an empty container is lost too.
    env.set_state(&[0.0, 1.0], &[Press::default()]);
    let step = env.step(1);
    assert!(step.events.invalid_request);
    assert_eq!(step.reward, r_pen);
}

#[test]
fn overflow_ends_the_episode_with_its_penalty() {
    let config = paper_config();
    let r_overflow = config.reward.r_overflow;
    let mut env = env_with(
        vec![container("a", 0.1, 0.0), container("b", 0.0, 0.0)],
        config,
    );
    env.set_state(&[39.0, 1.0], &[Press::default()]);
    let step = env.step(0);
    assert!(step.terminated && !step.truncated);
    assert_eq!(step.events.overflow, Some(0));
    assert_eq!(step.reward, r_overflow);
}

#[test]
fn episodes_are_truncated_at_the_step_limit() {
    let config = paper_config();
    assert_eq!(config.steps, 600);
    let mut env = env_with(vec![container("still", 0.0, 0.0)], config);
    env.reset(3);
    for t in 1..=600 {
        let step = env.step(0);
        assert!(!step.terminated);
        assert_eq!(step.truncated, t == 600, "step {t}");
    }
}

#[test]
fn same_seed_same_episode_and_different_seed_different_episode() {
    let run = |seed: u64| {
        let mut env = paper_env("12b1p");
        env.reset(seed);
        let mut policy = Baseline::new(BaselineKind::GreedyHigh);
        let mut trace = Vec::new();
        for _ in 0..300 {
            let step = env.step(policy.act(&env));
            trace.extend_from_slice(env.volumes());
            if step.done() {
                break;
            }
        }
        trace
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn observation_is_normalised_as_specified() {
    let mut env = paper_env("2b1p");
    let layout = env.layout().clone();
    env.set_state(
        &[20.0, 10.0],
        &[Press::busy(layout.max_press_time / 2.0, Some(0))],
    );
    let mut obs = vec![0.0f32; layout.observation_size()];
    env.observe(&mut obs);
    let k = &layout.containers;
    let expected = [
        20.0 / 40.0,
        10.0 / 40.0,
        0.5,
        k[0].hi / 40.0,
        k[1].hi / 40.0,
        k[0].lo / 40.0,
        k[1].lo / 40.0,
    ];
    for (got, want) in obs.iter().zip(expected) {
        assert!((f64::from(*got) - want).abs() < 1e-6, "{obs:?}");
    }
}

/// A job's press time counts from the step it starts in and stops at the
/// shift's end: busy seconds of a job of T seconds are T when it ends in
/// the shift, and only the minutes left when it starts in the last step.
#[test]
fn a_press_is_busy_from_the_step_a_job_starts_until_it_ends_or_the_shift_does() {
    let config = paper_config();
    let dt = config.dt;
    let mut env = env_with(vec![container("still", 0.0, 0.0)], config);
    // Press time 100 + 100 · 25 / 10 = 350 s: five full minutes and 50 s.
    let press_time = 350.0;
    for (start, expected) in [(0, press_time), (599, dt), (596, 4.0 * dt)] {
        env.reset(1);
        let mut busy = 0.0;
        for t in 0..600 {
            if t == start {
                env.set_state(&[25.0], &[Press::default()]);
            }
            let step = env.step(usize::from(t == start));
            if t == start {
                assert_eq!(step.events.emptied, Some((0, 25.0)));
                assert_eq!(
                    step.events.idle_presses, 1,
                    "it began free: the published idle count"
                );
            }
            assert!((0.0..=dt).contains(&step.events.busy_seconds()));
            busy += step.events.busy_seconds();
        }
        assert!(
            (busy - expected).abs() < 1e-9,
            "a job from step {start}: {busy} s vs {expected} s"
        );
    }
}
