//! The collision model: labels, features, classifier quality, the override.

use std::sync::{Arc, OnceLock};

use crate::common::*;
use bunkerlab::agent::{pair_features, Baseline, CollisionOverride, OverrideSettings, Policy};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::collision::data::{
    self, BackgroundLoad, GenerationSettings, PairSimulator, PairState,
};
use bunkerlab::collision::features::{FeatureSet, MAX_FEATURES};
use bunkerlab::collision::model::{fit_with_holdout, gbt_params, FitReport};
use bunkerlab::collision::{CollisionModel, PairRisk};
use bunkerlab::evaluate::Evaluation;
use bunkerlab::facility::{ContainerSpec, Layout};
use bunkerlab::metrics::EpisodeMetrics;
use bunkerlab::rng::seeded;
use bunkerlab::scenario::{RiskScore, Scenario};
use bunkerlab::sim::Press;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

fn settings(repetitions: u64) -> (Layout, GenerationSettings) {
    settings_of("12b1p", repetitions)
}

/// The pair data settings of `layout`; with several presses, with the
/// background load measured on 40 greedy-high shifts.
fn settings_of(layout: &str, repetitions: u64) -> (Layout, GenerationSettings) {
    let s = Scenario::embedded();
    let layout = s.layout(layout).unwrap();
    let mut model = s.file.collision.model.clone();
    model.repetitions = repetitions;
    let mut settings = GenerationSettings::new(&s, &layout, &model);
    if layout.presses > 1 {
        settings.background = Some(greedy_high_load(&layout));
    }
    (layout, settings)
}

fn greedy_high_load(layout: &Layout) -> BackgroundLoad {
    let mut env = bunkerlab::sim::Env::new(Arc::new(layout.clone()), Arc::new(paper_config()));
    let mut policy = Baseline::new(BaselineKind::GreedyHigh);
    BackgroundLoad::measure(&mut env, "greedy-high", 40, 7, |e| policy.act(e)).unwrap()
}

/// One model for the tests that need a real one: 200k repetitions of 12b1p.
fn fitted() -> &'static (Arc<CollisionModel>, FitReport) {
    static MODEL: OnceLock<(Arc<CollisionModel>, FitReport)> = OnceLock::new();
    MODEL.get_or_init(|| {
        let (layout, settings) = settings(200_000);
        let data = data::generate(&layout, &settings, |_| {}).unwrap();
        let s = Scenario::embedded();
        let (model, report) =
            fit_with_holdout(&data, &gbt_params(&s.file.collision.model, 1), 0.1).unwrap();
        (Arc::new(model), report)
    })
}

/// A pair simulation at the containers' own rates, δ = 1, steps of 60 s,
/// no background load.
fn nominal_pair<'a>(pair: [&'a ContainerSpec; 2]) -> PairSimulator<'a> {
    PairSimulator {
        pair,
        mu: pair.map(|k| k.mu),
        sigma: pair.map(|k| k.sigma),
        delta: 1.0,
        dt: 60.0,
        background: None,
    }
}

#[test]
fn labels_of_hand_built_pair_trajectories() {
    // Noise-free pair: a (hi 20) is 0.5 past its hi − δ and is emptied at
    // once, holding the press 100 + 100·19.5/10 = 295 s (4.9 steps of 60 s).
    // b fills 0.05/s = 3 per step.
    let (a, b) = (container("a", 0.0, 0.0), container("b", 0.05, 0.0));
    let sim = nominal_pair([&a, &b]);
    let start = |vb: f64| PairState::new([19.5, vb], [19.5, vb], &[Press::default()]);
    // Noise-free containers: the normals drawn from it change nothing.
    let quiet = &mut seeded(0);
    // b at 10: after step 1 it is at 13, 16, 19 after step 3 while the
    // press (295 s) is still busy with a: a collision within 3 steps.
    assert_eq!(sim.label(&start(10.0), 3, quiet), 1);
    // Two steps are not enough to get b to 19 (= hi − δ).
    assert_eq!(sim.label(&start(10.0), 2, quiet), 0);
    // b far below: 1 → 19 takes 6 steps, the press is free after 5.
    assert_eq!(sim.label(&start(1.0), 20, quiet), 0);
    // The press busy for an outside container counts too: both wait.
    let busy = PairState::new([19.5, 1.0], [19.5, 1.0], &[Press::busy(600.0, None)]);
    assert!(busy.in_collision([&a, &b], 1.0));
    assert_eq!(sim.label(&busy, 1, quiet), 1);
}

#[test]
fn pair_simulator_and_a_two_container_env_share_one_physics() {
    // The Env takes the action the pair operator picks and, from a copy of
    // its random stream, the pair simulator gets the normals the Env draws:
    // then both must agree bit for bit, step after step.
    let s = Scenario::embedded();
    let pair = [s.roster[2].clone(), s.roster[7].clone()];
    let mut config = paper_config();
    config.collision_min_waiting = 1;
    let sim = PairSimulator {
        pair: [&pair[0], &pair[1]],
        mu: [pair[0].mu, pair[1].mu],
        sigma: [pair[0].sigma, pair[1].sigma],
        delta: config.delta,
        dt: config.dt,
        background: None,
    };
    let mut env = env_with(pair.to_vec(), config);
    let (mut empties, mut collisions) = (0, 0);
    for seed in 0..20 {
        env.reset(seed);
        let mut rng = seeded(seed);
        // What reset drew: one initial volume per container (nominal rates).
        rng.gen::<[f64; 2]>();
        let volumes = [env.volumes()[0], env.volumes()[1]];
        let mut state = PairState::new(volumes, volumes, &[Press::default()]);
        // One press: the pair simulation draws nothing for a background.
        let unused = &mut seeded(u64::MAX);
        loop {
            let emptied = sim.greedy_choice(&state);
            let mut noise = [0.0; 2];
            for (k, z) in noise.iter_mut().enumerate() {
                if Some(k) != emptied {
                    *z = StandardNormal.sample(&mut rng);
                }
            }
            let step = env.step(emptied.map_or(0, |k| k + 1));
            sim.step(&mut state, noise, unused);
            assert_eq!(step.events.emptied.map(|(k, _)| k), emptied);
            assert_eq!(env.volumes(), &state.volumes[..]);
            assert_eq!(env.presses(), state.presses());
            assert_eq!(env.in_collision(), state.in_collision(sim.pair, sim.delta));
            empties += usize::from(emptied.is_some());
            collisions += usize::from(env.in_collision());
            if step.done() {
                break;
            }
        }
    }
    assert!(
        empties > 100 && collisions > 100,
        "{empties} empties, {collisions} collision states"
    );
}

/// The features of pair `(i, j)` of `env`'s state as the pair data compute
/// them (a pair simulation with the roster's rates and the env's press
/// timers) and as the override does.
fn training_and_inference_features(
    env: &bunkerlab::sim::Env,
    i: usize,
    j: usize,
    set: FeatureSet,
) -> ([f32; MAX_FEATURES], [f32; MAX_FEATURES]) {
    let containers = &env.layout().containers;
    let sim = nominal_pair([&containers[i], &containers[j]]);
    let presses: Vec<Press> = env
        .presses()
        .iter()
        .map(|p| Press::busy(p.remaining, None))
        .collect();
    let state = PairState::new(
        [env.volumes()[i], env.volumes()[j]],
        [env.previous_volumes()[i], env.previous_volumes()[j]],
        &presses,
    );
    let (mut training, mut inference) = ([0.0f32; MAX_FEATURES], [0.0f32; MAX_FEATURES]);
    sim.features(&state, set, &mut training);
    pair_features(env, i, j, set, &mut inference);
    (training, inference)
}

#[test]
fn inference_features_equal_training_features_on_the_same_state() {
    let mut env = paper_env("12b1p");
    env.reset(4);
    for _ in 0..30 {
        env.step(0);
    }
    let (i, j) = (3, 8);
    for use_press_time in [true, false] {
        let (training, inference) =
            training_and_inference_features(&env, i, j, FeatureSet::new(use_press_time, 1));
        assert_eq!(training, inference);
    }
    assert_ne!(
        env.volumes()[i],
        env.previous_volumes()[i],
        "the lag feature is exercised"
    );
}

#[test]
fn held_out_auc_is_well_above_chance() {
    let (_, report) = fitted();
    let auc = report.holdout.auc.unwrap();
    // 0.5 is chance. 0.75 means a random colliding row outranks a random
    // safe one 3 times in 4; the default 2M-row model measures ≈ 0.87.
    assert!(auc > 0.75, "held-out AUC {auc}");
    assert!(report.holdout.base_rate > 0.05 && report.holdout.base_rate < 0.5);
    assert_eq!(
        report
            .holdout
            .reliability
            .iter()
            .map(|b| b.count)
            .sum::<usize>(),
        report.holdout_rows
    );
}

/// A model with a fixed answer.
struct Constant(f32);

impl PairRisk for Constant {
    fn probability(&self, _: &[f32]) -> f32 {
        self.0
    }
    fn features(&self) -> FeatureSet {
        FeatureSet::new(true, 1)
    }
}

fn wrap(model: Arc<dyn PairRisk>, theta: f64) -> CollisionOverride {
    let settings = OverrideSettings {
        theta,
        delta: 1.0,
        risk: RiskScore::Max,
    };
    CollisionOverride::new(
        Box::new(Baseline::new(BaselineKind::GreedyHigh)),
        model,
        settings,
    )
}

#[test]
fn the_override_never_fires_while_the_press_is_busy() {
    let eval = paper_evaluation("12b1p", 5);
    let mut policy = wrap(Arc::new(Constant(1.0)), 0.05);
    let mut env = bunkerlab::sim::Env::new(eval.layout.clone(), eval.config.clone());
    let (mut fired, mut busy_steps) = (0, 0);
    for k in 0..20 {
        env.reset(eval.episode_seed(k));
        loop {
            let busy = !env.a_press_is_free();
            let action = policy.act(&env);
            if busy {
                busy_steps += 1;
                assert!(!policy.last_overridden(), "fired with the press busy");
                assert_eq!(action, 0);
            }
            fired += usize::from(policy.last_overridden());
            if env.step(action).done() {
                break;
            }
        }
    }
    assert!(
        fired > 50 && busy_steps > 1000,
        "fired {fired}, busy steps {busy_steps}"
    );
}

#[test]
fn the_override_fires_before_an_imminent_collision() {
    let (model, _) = fitted();
    let model: Arc<dyn PairRisk> = model.clone();
    let mut env = paper_env("12b1p");
    let layout = env.layout().clone();
    // Press free; C1-20 (index 0) and C2-20 (index 7, ten minutes of press
    // time per emptying) both sit 0.8 below their higher peaks: inside the
    // override's candidate band (δ = 1), not yet at greedy-high's trigger
    // (0.5). Whichever is emptied second will wait for the press.
    let mut volumes: Vec<f64> = layout.containers.iter().map(|k| k.lo * 0.3).collect();
    volumes[0] = layout.containers[0].hi - 0.8;
    volumes[7] = layout.containers[7].hi - 0.8;
    env.set_state(&volumes, &[Press::default()]);
    assert_eq!(
        Baseline::new(BaselineKind::GreedyHigh).act(&env),
        0,
        "the base policy waits"
    );
    let mut policy = wrap(model.clone(), 0.3);
    let action = policy.act(&env);
    let mut features = [0.0f32; MAX_FEATURES];
    pair_features(&env, 0, 7, FeatureSet::new(true, 1), &mut features);
    let risk = model.probability(&features[..model.feature_count()]);
    assert!(policy.last_overridden(), "risk {risk} was below 0.3");
    assert!(
        action == 1 || action == 8,
        "one of the two waiting containers is emptied, not {action}"
    );
    // All containers low and far from any peak: no candidate, no override.
    let low: Vec<f64> = layout.containers.iter().map(|k| k.lo * 0.3).collect();
    env.set_state(&low, &[Press::default()]);
    assert_eq!(policy.act(&env), 0);
    assert!(!policy.last_overridden());
}

#[test]
fn theta_one_and_a_zero_model_give_the_base_policy_bit_for_bit() {
    let (model, _) = fitted();
    let eval = paper_evaluation("12b1p", 5);
    let base = eval.run(&Baseline::new(BaselineKind::GreedyHigh), 0..30);
    let real: Arc<dyn PairRisk> = model.clone();
    assert_eq!(eval.run(&wrap(real.clone(), 1.0), 0..30), base);
    assert_eq!(eval.run(&wrap(Arc::new(Constant(0.0)), 0.05), 0..30), base);
    // And the override does change things at a low threshold.
    let overridden = eval.run(&wrap(real, 0.1), 0..30);
    assert_ne!(overridden, base);
    assert!(overridden.iter().map(|m| m.overrides).sum::<usize>() > 0);
}

#[test]
fn corrupted_or_truncated_model_files_are_clear_errors() {
    let (model, _) = fitted();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    model.save(&good).unwrap();
    let reloaded = CollisionModel::load(&good).unwrap();
    let row = [
        10.0f32, 20.0, 1.0, 2.0, 0.005, 0.05, 0.004, 0.03, 9.8, 19.7, 120.0,
    ];
    assert_eq!(
        reloaded.classifier.predict_proba_one(&row),
        model.classifier.predict_proba_one(&row)
    );

    let text = std::fs::read_to_string(&good).unwrap();
    let cases = [
        ("truncated.json", text[..text.len() / 2].to_string()),
        ("garbage.json", "\u{0}\u{1}not json".to_string()),
        ("wrong.json", "{\"format\": \"something-else\"}".to_string()),
        ("features.json", text.replacen("\"v_i\"", "\"volume_i\"", 1)),
    ];
    for (name, content) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, content).unwrap();
        let err = format!("{:#}", CollisionModel::load(&path).unwrap_err());
        assert!(err.contains(name), "{name}: {err}");
    }
}

#[test]
fn generation_is_identical_across_thread_counts_and_survives_a_round_trip() {
    for layout in ["12b1p", "12b2p"] {
        generation_is_reproducible(layout);
    }
}

fn generation_is_reproducible(layout: &str) {
    let (layout, settings) = settings_of(layout, 30_000);
    let with_threads = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| data::generate(&layout, &settings, |_| {}).unwrap())
    };
    let one = with_threads(1);
    assert_eq!(one, with_threads(2));
    assert_eq!(one.rows(), 30_000);
    let rate = one.positive_rate();
    // 0.15 with one press, 0.05 with two (docs/collision.md).
    assert!(rate > 0.02 && rate < 0.5, "positive rate {rate}");

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pairs.bin");
    data::save(&one, &path).unwrap();
    assert_eq!(data::load(&path).unwrap(), one);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
    let err = format!("{:#}", data::load(&path).unwrap_err());
    assert!(err.contains("truncated"), "{err}");
}

#[test]
fn with_two_presses_a_pair_collides_only_while_both_presses_are_busy() {
    let (a, b) = (container("a", 0.0, 0.0), container("b", 0.05, 0.0));
    let sim = nominal_pair([&a, &b]);
    let quiet = &mut seeded(0);
    // b waits at its hi − δ + 0.5 while press 0 presses a: press 1 is free,
    // so this is no collision, and the operator hands b to press 1.
    let one_free = PairState::new(
        [0.0, 19.5],
        [0.0, 19.5],
        &[Press::busy(300.0, Some(0)), Press::default()],
    );
    assert!(!one_free.in_collision(sim.pair, 1.0));
    let mut after = one_free;
    sim.step(&mut after, [0.0; 2], quiet);
    assert_eq!(after.volumes[1], 0.0);
    assert_eq!(after.presses()[1].pressing, Some(1));
    assert_eq!(after.presses()[0].remaining, 240.0);
    // Press 1 busy with an outside job for 2 more steps: b waits, a
    // collision; then it is free before a's press is.
    let both_busy = PairState::new(
        [0.0, 19.5],
        [0.0, 19.5],
        &[Press::busy(300.0, Some(0)), Press::busy(120.0, None)],
    );
    assert!(both_busy.in_collision(sim.pair, 1.0));
    assert_eq!(sim.label(&both_busy, 1, quiet), 1);
    let mut s = both_busy;
    sim.step(&mut s, [0.0; 2], quiet);
    sim.step(&mut s, [0.0; 2], quiet);
    assert!(s.presses()[1].is_free() && !s.presses()[0].is_free());
    assert!(!s.in_collision(sim.pair, 1.0));
}

#[test]
fn background_presses_are_busy_about_as_often_as_the_layouts_presses() {
    let s = Scenario::embedded();
    let layout = s.layout("12b2p").unwrap();
    let load = greedy_high_load(&layout);
    assert!(
        load.occupancy > 0.1 && load.occupancy < 0.9,
        "greedy-high keeps 12b2p's presses busy {}",
        load.occupancy
    );
    assert_eq!(load.job_seconds.len(), data::JOB_QUANTILES);
    assert!(load.job_seconds.windows(2).all(|w| w[0] <= w[1]));
    let press_time =
        |v: fn(&ContainerSpec) -> f64| layout.containers.iter().map(move |k| k.press_time(v(k)));
    let shortest = press_time(|_| 0.0).fold(f64::INFINITY, f64::min);
    let longest = press_time(|k| k.capacity).fold(0.0, f64::max);
    assert!(
        load.job_seconds[0] >= shortest && load.job_seconds[data::JOB_QUANTILES - 1] <= longest
    );
    // A pair that never fills leaves press 1 to the background alone: it
    // must then be busy at the measured share of step starts.
    let idle = container("idle", 0.0, 0.0);
    let sim = PairSimulator {
        background: Some(&load),
        ..nominal_pair([&idle, &idle])
    };
    let mut state = PairState::new([0.0; 2], [0.0; 2], &[Press::default(); 2]);
    let mut rng = seeded(3);
    let steps = 200_000;
    let mut busy = 0;
    for _ in 0..steps {
        busy += usize::from(!state.presses()[1].is_free());
        sim.step(&mut state, [0.0; 2], &mut rng);
        assert!(
            state.presses()[0].is_free(),
            "press 0 carries no background"
        );
    }
    let share = busy as f64 / steps as f64;
    assert!(
        (share - load.occupancy).abs() < 0.02,
        "background press busy {share}, the layout's presses {}",
        load.occupancy
    );
}

#[test]
fn two_press_inference_features_equal_training_features() {
    let mut env = paper_env("12b2p");
    let mut policy = Baseline::new(BaselineKind::GreedyHigh);
    env.reset(11);
    let mut compared = 0;
    let set = FeatureSet::new(true, 2);
    assert_eq!(set.count(), MAX_FEATURES);
    let (i, j) = (2, 9);
    for _ in 0..300 {
        let (training, inference) = training_and_inference_features(&env, i, j, set);
        assert_eq!(training, inference);
        if env.presses().iter().all(|p| !p.is_free()) {
            compared += 1;
            assert!(inference[11] >= inference[10] && inference[10] > 0.0);
        }
        if env.step(policy.act(&env)).done() {
            break;
        }
    }
    assert!(compared > 5, "both presses busy at only {compared} steps");
}

#[test]
fn two_press_data_without_a_background_load_are_refused() {
    let (layout, mut settings) = settings_of("12b2p", 100);
    settings.background = None;
    let err = format!(
        "{:#}",
        data::generate(&layout, &settings, |_| {}).unwrap_err()
    );
    assert!(err.contains("background load"), "{err}");
    let (one_press, _) = settings_of("12b1p", 100);
    let (_, two_press_settings) = settings_of("12b2p", 100);
    let err = format!(
        "{:#}",
        data::generate(&one_press, &two_press_settings, |_| {}).unwrap_err()
    );
    assert!(err.contains("2 presses"), "{err}");
}

#[test]
fn a_background_load_out_of_its_ranges_is_refused_in_generation_and_in_a_file() {
    let (layout, settings) = settings_of("12b2p", 100);
    let data = data::generate(&layout, &settings, |_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    type Breakage = fn(&mut BackgroundLoad);
    let breakages: [(&str, Breakage); 4] = [
        ("start_probability", |l| l.start_probability = -0.5),
        ("occupancy", |l| l.occupancy = 1.5),
        ("quantiles", |l| l.job_seconds.clear()),
        ("ascending", |l| l.job_seconds[0] = 1e9),
    ];
    for (expected, breakage) in breakages {
        let mut broken = settings.clone();
        breakage(broken.background.as_mut().unwrap());
        let err = format!(
            "{:#}",
            data::generate(&layout, &broken, |_| {}).unwrap_err()
        );
        assert!(err.contains(expected), "{expected}: {err}");
        let mut broken_data = data.clone();
        broken_data.settings = broken;
        let path = dir.path().join("broken.bin");
        data::save(&broken_data, &path).unwrap();
        let err = format!("{:#}", data::load(&path).unwrap_err());
        assert!(err.contains(expected), "{expected} in a file: {err}");
    }
    // JSON holds no NaN, so only generation can meet one.
    let mut broken = settings.clone();
    broken.background.as_mut().unwrap().start_probability = f64::NAN;
    let err = format!(
        "{:#}",
        data::generate(&layout, &broken, |_| {}).unwrap_err()
    );
    assert!(err.contains("start_probability = NaN"), "{err}");
}

#[test]
fn the_override_cuts_collisions_and_overflows_on_a_two_press_layout() {
    let (layout, settings) = settings_of("24b2p", 200_000);
    let data = data::generate(&layout, &settings, |_| {}).unwrap();
    let s = Scenario::embedded();
    let (model, report) =
        fit_with_holdout(&data, &gbt_params(&s.file.collision.model, 1), 0.1).unwrap();
    assert!(
        report.holdout.auc.unwrap() > 0.75,
        "AUC {:?}",
        report.holdout.auc
    );
    let eval = Evaluation {
        layout: Arc::new(layout),
        config: Arc::new(paper_config()),
        root_seed: 5,
        safety_margin: 5.0,
    };
    let base = eval.run(&Baseline::new(BaselineKind::GreedyHigh), 0..40);
    let overridden = eval.run(&wrap(Arc::new(model), 0.1), 0..40);
    let mean = |runs: &[EpisodeMetrics], f: fn(&EpisodeMetrics) -> f64| {
        runs.iter().map(f).sum::<f64>() / runs.len() as f64
    };
    let collisions = |m: &EpisodeMetrics| m.collisions as f64;
    let overflows = |m: &EpisodeMetrics| f64::from(u8::from(m.overflow_step.is_some()));
    // Measured on 200 shifts (docs/collision.md): 138 → 95 collision steps,
    // overflow rate 0.77 → 0.03.
    assert!(
        mean(&overridden, collisions) < 0.85 * mean(&base, collisions),
        "collisions {} with the override, {} without",
        mean(&overridden, collisions),
        mean(&base, collisions)
    );
    assert!(
        mean(&overridden, overflows) + 0.3 < mean(&base, overflows),
        "overflow rate {} with the override, {} without",
        mean(&overridden, overflows),
        mean(&base, overflows)
    );
}
