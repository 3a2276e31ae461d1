//! Models belong to their facility (docs/models.md): a policy or a
//! collision model of another roster is refused under the same layout
//! name, a plant's models live in their own folder, and a set of seeds
//! trained in several folders is checked as one.

use std::path::Path;

use crate::common::{bunkerlab_in, refused, repo, scenario_dir};

/// A plant scenario `s.toml` whose roster is the shipped one but for
/// C1-30's fill drift, named `plant`.
fn plant() -> tempfile::TempDir {
    let dir = scenario_dir(&[("name = \"paper\"", "name = \"plant\"")]);
    let roster = dir.path().join("roster.toml");
    let text = std::fs::read_to_string(&roster).unwrap();
    let from = "fill_mu = 0.003911622673679469";
    assert!(text.contains(from), "fixture: C1-30's drift changed");
    std::fs::write(&roster, text.replacen(from, "fill_mu = 0.0045", 1)).unwrap();
    dir
}

/// The shipped 7b1p ppo-cl seed 0 and collision model copied into
/// `models` under their usual names.
fn copy_shipped_models(models: &Path) {
    let to = models.join("7b1p/ppo-cl");
    std::fs::create_dir_all(&to).unwrap();
    for file in ["seed0.safetensors", "seed0.json"] {
        std::fs::copy(repo(&format!("models/7b1p/ppo-cl/{file}")), to.join(file)).unwrap();
    }
    std::fs::copy(repo("models/cm-7b1p.json"), models.join("cm-7b1p.json")).unwrap();
}

/// `simulate` of one shift of the scenario `s.toml` in `dir` on 7b1p, with
/// the policy arguments `extra`.
fn simulate_7b1p(dir: &Path, extra: &[&str]) -> std::process::Output {
    let args = [
        &[
            "simulate",
            "--scenario",
            "s.toml",
            "--layout",
            "7b1p",
            "--episodes",
            "1",
        ][..],
        extra,
    ]
    .concat();
    bunkerlab_in(dir, &args)
}

#[test]
fn a_model_of_another_roster_with_the_same_layout_name_is_refused() {
    let dir = plant();
    let here = dir.path();
    copy_shipped_models(&here.join("models/plant"));
    let seed = "models/plant/7b1p/ppo-cl/seed0.safetensors";
    let why = "container C1-30 has fill_mu 0.003911622673679469, not 0.0045";
    let simulate = |extra: &[&str]| simulate_7b1p(here, extra);
    refused(simulate(&["--policy", seed]), why);
    refused(
        simulate(&[
            "--policy",
            "greedy-dual",
            "--override",
            "models/plant/cm-7b1p.json",
        ]),
        why,
    );
    // The sweep's default models folder for this scenario is models/plant:
    // it finds both there and refuses both, before running anything.
    let sweep = |agents: &str, extra: &[&str]| {
        let args = [
            &[
                "sweep",
                "s.toml",
                "--layouts",
                "7b1p",
                "--agents",
                agents,
                "--out",
                "out",
            ][..],
            extra,
        ]
        .concat();
        bunkerlab_in(here, &args)
    };
    let out = sweep("ppo-cl+cm", &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("models/plant/7b1p/ppo-cl seeds [0")
            && err.contains("seed 0 is refused: it was trained on another facility")
            && err
                .contains("models/plant/cm-7b1p.json is refused: it was made for another facility")
            && err.contains(why),
        "{err}"
    );
    assert!(!here.join("out/results.sqlite").exists());
    // --train-missing would replace them: not without --force.
    let out = sweep("ppo-cl", &["--train-missing"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(
            "error: --train-missing would replace models that exist but are refused; add --force"
        ) && err.contains(why),
        "{err}"
    );
    let kept = std::fs::read(here.join("models/plant/7b1p/ppo-cl/seed0.json")).unwrap();
    assert_eq!(
        kept,
        std::fs::read(repo("models/7b1p/ppo-cl/seed0.json")).unwrap()
    );
    // `models` leaves the seed out and says why.
    let out = bunkerlab_in(here, &["models", "--scenario", "s.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("ppo-cl seed 0 is left out: it was trained on another facility"),
        "{err}"
    );

    // The same files run the shipped roster's 7b1p.
    let shipped = scenario_dir(&[]);
    copy_shipped_models(&shipped.path().join("mine"));
    let out = simulate_7b1p(
        shipped.path(),
        &[
            "--policy",
            "mine/7b1p/ppo-cl/seed0.safetensors",
            "--override",
            "mine/cm-7b1p.json",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_model_that_records_no_facility_is_refused_until_it_is_recorded() {
    let dir = scenario_dir(&[]);
    let here = dir.path();
    let models = here.join("m");
    copy_shipped_models(&models);
    let meta_path = models.join("7b1p/ppo-cl/seed0.json");
    let mut meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&meta_path).unwrap()).unwrap();
    meta.as_object_mut().unwrap().remove("facility");
    std::fs::write(&meta_path, serde_json::to_string_pretty(&meta).unwrap()).unwrap();
    let run = || simulate_7b1p(here, &["--policy", "m/7b1p/ppo-cl/seed0.safetensors"]);
    refused(run(), "it records no facility");
    let out = bunkerlab_in(
        here,
        &[
            "models",
            "--scenario",
            "s.toml",
            "--models",
            "m",
            "--record-facility",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("recorded the facility of 1 seeds and 0 collision models"),
        "{err}"
    );
    assert!(run().status.success());
    // Recorded, the sidecar is the shipped one again.
    assert_eq!(
        std::fs::read_to_string(&meta_path).unwrap(),
        std::fs::read_to_string(repo("models/7b1p/ppo-cl/seed0.json")).unwrap()
    );
}

#[test]
fn seeds_trained_in_two_folders_are_checked_as_one_set() {
    // As a Slurm array would: each task trains a seed range into its own
    // folder; the folders are then copied into one and `models` checks it.
    let dir = scenario_dir(&[
        ("eval_episodes = 50 ", "eval_episodes = 2 "),
        ("checkpoint_every = 250_000 ", "checkpoint_every = 0 "),
        (
            "layouts = [\"7b1p\", \"8b1p\", \"9b1p\", \"10b1p\", \"11b1p\", \"12b1p\"]",
            "layouts = [\"3b1p\"]",
        ),
    ]);
    let here = dir.path();
    for (seeds, folder) in [("0..2", "task0"), ("2..3", "task1")] {
        let out = bunkerlab_in(
            here,
            &[
                "train",
                "--scenario",
                "s.toml",
                "--layout",
                "3b1p",
                "--agent",
                "ppo-cl",
                "--seeds",
                seeds,
                "--budget",
                "6144",
                "--out",
                folder,
            ],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(
            err.contains("training ppo-cl on 3b1p:") && err.contains("env steps"),
            "{err}"
        );
    }
    let merged = here.join("all/3b1p/ppo-cl");
    std::fs::create_dir_all(&merged).unwrap();
    for folder in ["task0", "task1"] {
        for entry in std::fs::read_dir(here.join(folder)).unwrap() {
            let path = entry.unwrap().path();
            std::fs::copy(&path, merged.join(path.file_name().unwrap())).unwrap();
        }
    }
    let out = bunkerlab_in(here, &["models", "--scenario", "s.toml", "--models", "all"]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        table.contains("(seed") && table.contains("of 3)"),
        "{table}"
    );
}
