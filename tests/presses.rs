//! Several presses (docs/model.md, "Several presses"): one-press layouts
//! step exactly as before presses were counted.

mod common;

use std::path::Path;
use std::sync::Arc;

use bunkerlab::agent::{Baseline, CollisionOverride, OverrideSettings, Policy};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::collision::CollisionModel;
use bunkerlab::ppo::artifacts::load_policy;
use bunkerlab::scenario::{RiskScore, Scenario};
use bunkerlab::sim::Env;
use common::paper_config;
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
                e.idle,
                e.collision,
                e.overflow
            ));
            for v in env.volumes() {
                hash.update(v.to_bits().to_le_bytes());
            }
            hash.update(env.press_remaining().to_bits().to_le_bytes());
            hash.update(format!("{:?}", env.pressing()));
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
        Box::new(load_policy(&weights, &resolved, false).unwrap()),
    ));
    let model =
        CollisionModel::load_for(&repo(&format!("models/cm-{layout}.json")), &resolved).unwrap();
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
