//! Several presses (docs/model.md, "Several presses"): one-press layouts
//! step exactly as before presses were counted.

use std::path::Path;
use std::sync::Arc;

use crate::common::paper_config;
use bunkerlab::agent::{Baseline, CollisionOverride, OverrideSettings, Policy};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::collision::CollisionModel;
use bunkerlab::ppo::artifacts::load_policy;
use bunkerlab::scenario::{RiskScore, Scenario};
use bunkerlab::sim::{Env, Press};
use sha2::{Digest, Sha256};

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// SHA-256 over every step of `episodes` episodes: the observation, the
/// action, the reward, the events and the state after the step, bit for bit.
fn step_digest(layout: &str, policy: &mut dyn Policy, episodes: u64) -> String {
    let s = Scenario::embedded();
    let layout = Arc::new(s.layout(layout).unwrap());
    let mut env = Env::new(layout.clone(), Arc::new(paper_config()));
    let mut observation = vec![0.0f32; layout.observation_size()];
    let mut hash = Sha256::new();
    for episode in 0..episodes {
        env.reset(1000 + episode);
        policy.begin_episode(episode);
        loop {
            env.observe(&mut observation);
            for x in &observation {
                hash.update(x.to_bits().to_le_bytes());
            }
            let action = policy.act(&env);
            let step = env.step(action);
            let e = step.events;
            hash.update(format!(
                "{action} {} {} {} {:?} {} {} {} {:?}|",
                step.reward.to_bits(),
                step.terminated,
                step.truncated,
                e.emptied.map(|(i, v)| (i, v.to_bits())),
                e.invalid_request,
                e.idle_presses > 0,
                e.collision,
                e.overflow
            ));
            for v in env.volumes() {
                hash.update(v.to_bits().to_le_bytes());
            }
            let [press] = env.presses() else {
                panic!("one press")
            };
            hash.update(press.remaining.to_bits().to_le_bytes());
            hash.update(format!("{:?}", press.pressing));
            if step.done() {
                break;
            }
        }
    }
    hash.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn policies(layout: &str) -> Vec<(String, Box<dyn Policy>)> {
    let s = Scenario::embedded();
    let resolved = s.layout(layout).unwrap();
    let facility = s.facility(&resolved);
    let mut out: Vec<(String, Box<dyn Policy>)> = [
        BaselineKind::Random,
        BaselineKind::GreedyHigh,
        BaselineKind::GreedyDual,
    ]
    .into_iter()
    .map(|kind| {
        (
            kind.name().to_string(),
            Box::new(Baseline::new(kind)) as Box<dyn Policy>,
        )
    })
    .collect();
    let weights = repo(&format!("models/{layout}/ppo-cl/seed0.safetensors"));
    out.push((
        "ppo-cl".into(),
        Box::new(load_policy(&weights, &resolved, &facility, false).unwrap()),
    ));
    let model =
        CollisionModel::load_for(&repo(&format!("models/cm-{layout}.json")), &facility).unwrap();
    out.push((
        "greedy-high+cm".into(),
        Box::new(CollisionOverride::new(
            Box::new(Baseline::new(BaselineKind::GreedyHigh)),
            Arc::new(model),
            OverrideSettings::new(0.1, 1.0, RiskScore::Max).unwrap(),
        )),
    ));
    out
}

/// Step digests of 6 episodes per layout and agent, recorded with the code
/// of commit 5f919e1, the last before presses were counted.
const BEFORE_PRESSES: [(&str, &str, &str); 10] = [
    (
        "7b1p",
        "random",
        "9f35d51c786e28125ca29faa513fa97b110f4e002f3e2d186b0a0ff6830023aa",
    ),
    (
        "7b1p",
        "greedy-high",
        "128fbf2d42fcb45c385cc4b2163abfa01bf2aa8daf2b56129c2d8fffe213099a",
    ),
    (
        "7b1p",
        "greedy-dual",
        "551310ba712f61268b3c871e77002a5a5f62fc45b2548b7f90cacf2c15792d60",
    ),
    (
        "7b1p",
        "ppo-cl",
        "56e0156cbadd240e0a2a8afd163715a1a21415afbab4933cb6f04e0ba7c558c3",
    ),
    (
        "7b1p",
        "greedy-high+cm",
        "606e34de3dfae7d38abc674e98d1340244a5209110045bbfdd27ac8e830bcee9",
    ),
    (
        "12b1p",
        "random",
        "f37ac9125a0d439f43b12f37c9031857e0a3be4a0de3495fced2b0ec3b662148",
    ),
    (
        "12b1p",
        "greedy-high",
        "f6f72f7e0dfc4840c013528197b749a8c57557f15941f441bb1cb4f1fe82748e",
    ),
    (
        "12b1p",
        "greedy-dual",
        "f8c732e877de9d9f24967a84aaef34ebd478849cf229162087b433f85bd14535",
    ),
    (
        "12b1p",
        "ppo-cl",
        "1ebd73671b372f766427db79e51d869fb3ca0a7c2f519d622a60a2be377076ca",
    ),
    (
        "12b1p",
        "greedy-high+cm",
        "71ace9506d0796621a449c94117f22cc3c2ddaeaa0a76c19a9a4d80556f97999",
    ),
];

#[test]
fn one_press_layouts_step_exactly_as_before_presses_were_counted() {
    let mut expected = BEFORE_PRESSES.iter();
    for layout in ["7b1p", "12b1p"] {
        for (name, mut policy) in policies(layout) {
            let (l, n, digest) = expected.next().unwrap();
            assert_eq!((*l, n.to_string()), (layout, name.clone()));
            assert_eq!(
                step_digest(layout, policy.as_mut(), 6),
                *digest,
                "{layout} {name}"
            );
        }
    }
}

fn two_press_env(containers: usize) -> Env {
    let layout = Scenario::embedded()
        .layout(&format!("{containers}b2p"))
        .unwrap();
    Env::new(Arc::new(layout), Arc::new(paper_config()))
}

#[test]
fn a_request_is_lost_only_when_every_press_is_busy() {
    let mut env = two_press_env(3);
    env.set_state(&[20.0, 20.0, 20.0], &[Press::default(), Press::default()]);
    let first = env.step(1).events;
    assert_eq!(
        (first.emptied.map(|(i, _)| i), first.idle_presses),
        (Some(0), 2)
    );
    assert_eq!(
        env.presses()[0].pressing,
        Some(0),
        "the lowest-index free press"
    );
    let second = env.step(2).events;
    assert_eq!(
        (second.emptied.map(|(i, _)| i), second.idle_presses),
        (Some(1), 1)
    );
    assert_eq!(env.presses()[1].pressing, Some(1));
    let third = env.step(3).events;
    assert!(third.invalid_request && third.emptied.is_none());
    assert_eq!(third.idle_presses, 0);
}

#[test]
fn a_collision_step_needs_every_press_busy() {
    let mut env = two_press_env(3);
    let his: Vec<f64> = env.layout().containers.iter().map(|k| k.hi).collect();
    let waiting = [0.0, 0.0, his[2]];
    env.set_state(&waiting, &[Press::busy(600.0, Some(0)), Press::default()]);
    assert!(!env.in_collision(), "one press is free");
    env.set_state(
        &waiting,
        &[Press::busy(600.0, Some(0)), Press::busy(600.0, Some(1))],
    );
    assert!(env.in_collision());
    // A container a press works on does not wait.
    env.set_state(
        &waiting,
        &[Press::busy(600.0, Some(2)), Press::busy(600.0, Some(1))],
    );
    assert!(!env.in_collision());
}

#[test]
fn at_most_m_containers_are_pressed_at_once() {
    for (layout, presses) in [("24b2p", 2), ("12b3p", 3)] {
        let s = Scenario::embedded();
        let layout = Arc::new(s.layout(layout).unwrap());
        assert_eq!(layout.presses, presses);
        let mut env = Env::new(layout, Arc::new(paper_config()));
        let mut policy = Baseline::new(BaselineKind::Random);
        let (mut busiest, mut lost) = (0, 0);
        for episode in 0..50 {
            env.reset(episode);
            policy.begin_episode(episode);
            loop {
                let free_before = env.a_press_is_free();
                let action = policy.act(&env);
                let empty_before = action > 0 && env.volumes()[action - 1] == 0.0;
                let step = env.step(action);
                let busy = env
                    .presses()
                    .iter()
                    .filter(|p| p.pressing.is_some())
                    .count();
                assert!(busy <= presses);
                busiest = busiest.max(busy);
                if step.events.invalid_request {
                    lost += 1;
                    assert!(!free_before || empty_before, "lost with a press free");
                }
                if step.done() {
                    break;
                }
            }
        }
        assert_eq!(
            busiest, presses,
            "the random policy keeps every press busy at times"
        );
        assert!(lost > 100, "the random policy loses requests: {lost}");
    }
}

/// Presses are identical: which press holds which job changes nothing but
/// the press indices.
#[test]
fn the_order_of_the_presses_does_not_change_the_results() {
    let mut runs = Vec::new();
    for order in [[0, 1], [1, 0]] {
        let jobs = [Press::busy(300.0, Some(3)), Press::busy(90.0, Some(5))];
        let mut env = two_press_env(12);
        env.reset(42);
        let volumes = env.volumes().to_vec();
        env.set_state(&volumes, &[jobs[order[0]], jobs[order[1]]]);
        let mut policy = Baseline::new(BaselineKind::Random);
        policy.begin_episode(9);
        let mut observation = vec![0.0f32; env.layout().observation_size()];
        let mut trajectory = Vec::new();
        loop {
            env.observe(&mut observation);
            let mut step = env.step(policy.act(&env));
            // Each press's busy time follows its job.
            step.events.press_busy_seconds.sort_by(f64::total_cmp);
            let mut remaining: Vec<u64> = env
                .presses()
                .iter()
                .map(|p| p.remaining.to_bits())
                .collect();
            remaining.sort_unstable();
            trajectory.push(format!(
                "{observation:?} {step:?} {:?} {remaining:?}",
                env.volumes()
            ));
            if step.done() {
                break;
            }
        }
        runs.push(trajectory);
    }
    assert!(runs[0].len() > 100);
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn the_observation_holds_each_press_timer_sorted() {
    let mut env = two_press_env(3);
    env.set_state(
        &[1.0, 2.0, 3.0],
        &[Press::busy(300.0, Some(0)), Press::busy(60.0, Some(1))],
    );
    let layout = env.layout().clone();
    let mut observation = vec![0.0f32; layout.observation_size()];
    assert_eq!(observation.len(), 3 * 3 + 2);
    env.observe(&mut observation);
    let timer = |s: f64| (s / layout.max_press_time) as f32;
    assert_eq!(&observation[3..5], &[timer(60.0), timer(300.0)]);
    assert_eq!(observation[5], (layout.containers[0].hi / 40.0) as f32);
    assert_eq!(observation[8], (layout.containers[0].lo / 40.0) as f32);
}

#[test]
fn idle_time_is_press_steps_idle_per_press() {
    let s = Scenario::embedded();
    for name in ["12b1p", "12b2p"] {
        let layout = Arc::new(s.layout(name).unwrap());
        let evaluation = bunkerlab::evaluate::Evaluation {
            layout: layout.clone(),
            config: Arc::new(paper_config()),
            root_seed: 5,
            safety_margin: 5.0,
        };
        let mut env = Env::new(layout.clone(), evaluation.config.clone());
        let mut policy = Baseline::new(BaselineKind::GreedyHigh);
        let mut press_steps_idle = 0;
        let metrics = evaluation.run_episode(&mut env, &mut policy, 0, |_, _, step| {
            press_steps_idle += step.events.idle_presses;
        });
        assert_eq!(metrics.idle_press_steps, press_steps_idle);
        let idle = metrics.value(bunkerlab::metrics::Metric::Idle);
        assert_eq!(idle, press_steps_idle as f64 / layout.presses as f64);
        assert!(idle <= metrics.steps as f64);
    }
}

#[test]
fn layouts_past_the_roster_cycle_and_name_the_copies() {
    let s = Scenario::embedded();
    let layout = s.layout("26b2p").unwrap();
    let names: Vec<&str> = layout.containers.iter().map(|k| k.name.as_str()).collect();
    assert_eq!(names.len(), 26);
    assert_eq!(&names[..2], &["C1-20", "C1-30"]);
    assert_eq!(&names[12..14], &["C1-20#2", "C1-30#2"]);
    assert_eq!(&names[24..], &["C1-20#3", "C1-30#3"]);
    assert_eq!(layout.containers[12].mu, layout.containers[0].mu);
    assert_eq!(layout.presses, 2);
    let explicit = Scenario::from_texts(
        "s.toml",
        &bunkerlab::scenario::EMBEDDED_SCENARIO.replace(
            "layouts = [",
            "layouts = [{ name = \"pair\", containers = [\"C2-20\", \"C2-20\"], presses = 2 }, ",
        ),
        "r.toml",
        bunkerlab::scenario::EMBEDDED_ROSTER,
    )
    .unwrap();
    let pair = explicit.layout("pair").unwrap();
    assert_eq!(
        pair.containers
            .iter()
            .map(|k| k.name.as_str())
            .collect::<Vec<_>>(),
        ["C2-20", "C2-20#2"]
    );
    assert_eq!(pair.presses, 2);
    for refused in ["12b0p", "3b4p", "65b1p", "12b2"] {
        assert!(s.layout(refused).is_err(), "{refused}");
    }
}

/// `Scenario::hash` of scenarios/paper.toml and roster.toml at 7141c09.
const HASH_OF_PAPER_AT_7141C09: &str =
    "4116485dbc114c4a63b5de136860a278c0ed7594d246a44a1f375b73f4d42034";

/// SHA-256 of the saved pair data file of 20,000 repetitions of `layout`.
fn pair_data_digest(layout: &str) -> String {
    use bunkerlab::collision::data::{self, GenerationSettings};
    let s = Scenario::embedded();
    let layout = s.layout(layout).unwrap();
    let mut model = s.file.collision.model.clone();
    model.repetitions = 20_000;
    let mut settings = GenerationSettings::new(&s, &layout, &model);
    // The file records the scenario's hash. Since 7141c09 paper.toml gained
    // settings the pair simulation does not read ([planner]), so the hash
    // of its text then stands in: everything else must be as it was.
    settings.scenario_hash = HASH_OF_PAPER_AT_7141C09.to_string();
    let data = data::generate(&layout, &settings, |_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pairs.bin");
    data::save(&data, &path).unwrap();
    format!("{:x}", Sha256::digest(std::fs::read(path).unwrap()))
}

#[test]
fn one_press_pair_data_are_byte_identical_to_before_presses_were_counted() {
    // Recorded with commit 7141c09's `bunkerlab collision generate --layout
    // L --repetitions 20000`, before the pair simulation knew of presses:
    // the committed one-press models stay reproducible.
    assert_eq!(
        pair_data_digest("12b1p"),
        "8f8fa9a1c173585ab84eefc08edda8faca6c0726ca23f43e65d13199421bac78"
    );
    assert_eq!(
        pair_data_digest("7b1p"),
        "9238815b754534c3599bc1066c8acefd69f3a9007b0e27876471e7989a195ef7"
    );
}
