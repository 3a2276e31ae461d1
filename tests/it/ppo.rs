//! The PPO engine: frozen phases, target-KL stop, determinism and real learning.

use std::sync::Arc;

use bunkerlab::agent::{Baseline, Policy, PpoPolicy};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::agent_kind::LearnedAgent;
use bunkerlab::evaluate::Evaluation;
use bunkerlab::facility::Layout;
use bunkerlab::ppo::{Phase, Schedule, Trainer};
use bunkerlab::reward::RewardPhase;
use bunkerlab::scenario::{PpoSettings, Scenario};
use bunkerlab::sim::EnvConfig;

fn small_settings() -> PpoSettings {
    PpoSettings {
        num_envs: 4,
        num_steps: 64,
        num_minibatches: 4,
        update_epochs: 3,
        ..PpoSettings::default()
    }
}

fn setup(layout: &str) -> (Arc<Layout>, Arc<EnvConfig>) {
    let s = Scenario::embedded();
    let config = s.env_config(&s.variant(None).unwrap());
    (Arc::new(s.layout(layout).unwrap()), Arc::new(config))
}

fn phase(reward: RewardPhase, budget: u64, frozen_fraction: f64, target_kl: Option<f64>) -> Phase {
    Phase {
        reward,
        budget,
        frozen_fraction,
        learning_rate: 3e-4,
        clip_coef: 0.2,
        target_kl,
    }
}

#[test]
fn a_frozen_phase_changes_only_the_value_network() {
    let (layout, config) = setup("3b1p");
    let settings = small_settings();
    let batch = (settings.num_envs * settings.num_steps) as u64;
    let trainer = Trainer::new(layout, config, &settings, 1);
    let (policy0, value0) = (
        trainer.policy().params().to_vec(),
        trainer.value().params().to_vec(),
    );
    // Two updates, both inside the frozen 75% of a 3-update phase.
    let frozen = Schedule {
        phases: vec![phase(RewardPhase::Two, 2 * batch, 0.99, None)],
    };
    let trained = trainer.train(&frozen, |_| {});
    assert!(trained.log.iter().all(|r| r.policy_frozen));
    assert_eq!(
        trained.policy.params(),
        &policy0[..],
        "policy weights must be bit-identical"
    );
    assert_ne!(
        trained.value.params(),
        &value0[..],
        "the value network must learn"
    );

    let (layout, config) = setup("3b1p");
    let trainer = Trainer::new(layout, config, &settings, 1);
    let unfrozen = Schedule {
        phases: vec![phase(RewardPhase::Two, batch, 0.0, None)],
    };
    let trained = trainer.train(&unfrozen, |_| {});
    assert_ne!(trained.policy.params(), &policy0[..]);
}

#[test]
fn target_kl_stops_the_epochs_early() {
    let settings = small_settings();
    let batch = (settings.num_envs * settings.num_steps) as u64;
    let run = |target_kl| {
        let (layout, config) = setup("3b1p");
        let schedule = Schedule {
            phases: vec![phase(RewardPhase::Three, 4 * batch, 0.0, target_kl)],
        };
        Trainer::new(layout, config, &settings, 2)
            .train(&schedule, |_| {})
            .log
    };
    // Any policy change has a positive approximate KL, so a bound of 1e-12 stops after the first epoch.
    let strict = run(Some(1e-12));
    assert!(
        strict.iter().all(|r| r.epochs == 1 && r.approx_kl > 1e-12),
        "{strict:?}"
    );
    let loose = run(None);
    assert!(loose.iter().all(|r| r.epochs == settings.update_epochs));
    assert!(bunkerlab::ppo::trainer::exceeds_target_kl(Some(0.01), 0.02));
    assert!(!bunkerlab::ppo::trainer::exceeds_target_kl(
        Some(0.01),
        0.005
    ));
    assert!(!bunkerlab::ppo::trainer::exceeds_target_kl(None, 9.0));
}

#[test]
fn the_same_seed_gives_identical_weights() {
    let settings = small_settings();
    let batch = (settings.num_envs * settings.num_steps) as u64;
    let schedule = Schedule {
        phases: vec![
            phase(RewardPhase::One, 2 * batch, 0.0, None),
            phase(RewardPhase::Three, 2 * batch, 0.0, Some(0.02)),
        ],
    };
    let train = |seed| {
        let (layout, config) = setup("4b1p");
        let t = Trainer::new(layout, config, &settings, seed).train(&schedule, |_| {});
        (t.policy.params().to_vec(), t.value.params().to_vec())
    };
    assert_eq!(train(7), train(7));
    assert_ne!(train(7).0, train(8).0);
}

/// Mean phase-3 episode return (hits − 0.1·lost requests − 10·overflows).
fn phase3_return(evaluation: &Evaluation, policy: &dyn Policy, episodes: u64) -> f64 {
    let mut env = bunkerlab::sim::Env::new(evaluation.layout.clone(), evaluation.config.clone());
    let mut policy = policy.clone_box();
    let mut total = 0.0;
    for k in 0..episodes {
        evaluation.run_episode(&mut env, policy.as_mut(), k, |_, _, step| {
            total += step.reward
        });
    }
    total / episodes as f64
}

#[test]
fn ppo_cl_learns_a_two_container_layout() {
    let s = Scenario::embedded();
    let (layout, config) = setup("2b1p");
    let schedule = LearnedAgent::PpoCl.schedule(&s).with_total_budget(400_000);
    let evaluation = Evaluation {
        layout: layout.clone(),
        config: config.clone(),
        root_seed: 99,
        safety_margin: 5.0,
    };
    let settings = PpoSettings {
        checkpoint_every: 100_000,
        checkpoint_episodes: 20,
        ..s.file.ppo.clone()
    };
    let trained = Trainer::new(layout.clone(), config.clone(), &settings, 3)
        .with_checkpoints(evaluation.clone())
        .train(&schedule, |_| {});

    // Training return rises: the last tenth of the log against the first.
    let log = &trained.log;
    let tenth = log.len() / 10;
    let mean = |rows: &[bunkerlab::ppo::UpdateLog]| {
        let v: Vec<f64> = rows
            .iter()
            .map(|r| r.episode_return)
            .filter(|x| x.is_finite())
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (early, late) = (mean(&log[..tenth]), mean(&log[log.len() - tenth..]));
    assert!(late > early + 2.0, "training return {early:.2} → {late:.2}");

    let learned = PpoPolicy::new("ppo-cl".into(), Arc::new(trained.policy), false);

    // Checkpoints: before training, after the rollout that crosses every
    // 50k steps (100k would give fewer than 8 over 400k, so an eighth of
    // the budget) and at the end, each scoring the argmax policy's task
    // return on the same episodes.
    let steps: Vec<u64> = trained.checkpoints.iter().map(|c| c.env_steps).collect();
    let end = log.last().unwrap().env_steps;
    let mut expected = vec![0];
    expected.extend((1..=end / 50_000).map(|k| (k * 50_000).div_ceil(2048) * 2048));
    if expected.last() != Some(&end) {
        expected.push(end);
    }
    assert_eq!(steps, expected);
    let last = trained.checkpoints.last().unwrap();
    let final_return = phase3_return(&evaluation, &learned, 20);
    assert!(
        (last.task_return - final_return).abs() < 1e-9,
        "last checkpoint {} against the final policy's {final_return}",
        last.task_return
    );
    assert!(last.task_return > trained.checkpoints[0].task_return + 5.0);

    let episodes = 100;
    let ppo = phase3_return(&evaluation, &learned, episodes);
    let random = phase3_return(&evaluation, &Baseline::new(BaselineKind::Random), episodes);
    let noop = phase3_return(&evaluation, &Baseline::new(BaselineKind::Noop), episodes);
    eprintln!("phase-3 return per shift: ppo {ppo:.2}, random {random:.2}, noop {noop:.2}; training {early:.2} → {late:.2}");
    // Margin: noop always overflows (−10); random loses requests and misses
    // peaks. A learned operator must clear both by at least 5 reward units
    // per shift (a shift at 2 containers has room for ~20 peak hits).
    assert!(
        ppo > random + 5.0 && ppo > noop + 5.0,
        "ppo {ppo:.2}, random {random:.2}, noop {noop:.2}"
    );
}
