//! The studied range grows past the listed layouts while an answer passes
//! them all (docs/sweep.md, "Growing the range").

use std::collections::BTreeSet;
use std::path::Path;

use bunkerlab::sweep::{store_path, Store};

use crate::common::{bunkerlab_in as bunkerlab, ok, small_scenario, study_dir};

/// One listed layout (2b1p), a cap of 4 containers per press, and targets
/// every agent meets, so every answer passes every layout it is studied on.
fn growing_study(dir: &Path) {
    let mut text = small_scenario(11);
    for (from, to) in [
        (r#"layouts = ["2b1p", "3b1p"]"#, r#"layouts = ["2b1p"]"#),
        (
            r#"agents = ["greedy-high", "ppo-cl", "ppo-cl+cm"]"#,
            r#"agents = ["greedy-high", "ppo-cl"]"#,
        ),
        ("grow = false", "grow = true"),
        ("max_per_press = 30", "max_per_press = 4"),
        ("max_overflow_rate = 0.05 ", "max_overflow_rate = 1.0 "),
        ("max_safety_pct = 5.0 ", "max_safety_pct = 100.0 "),
        (
            "max_collisions_per_shift = 120.0",
            "max_collisions_per_shift = 1e6",
        ),
        ("max_dev_pct = 50.0 ", "max_dev_pct = 1e6 "),
        ("min_throughput = 140.0 ", "min_throughput = 0.0 "),
        ("min_higher_peak_pct = 10.0 ", "min_higher_peak_pct = 0.0 "),
        // Long enough for PPO-CL to empty containers (a policy that never
        // does has no bale figures, so its answer stays undecided).
        ("budget = 1024", "budget = 20000"),
        ("budget = 1024", "budget = 20000"),
        ("budget = 2048", "budget = 40000"),
        ("budget = 4096", "budget = 80000"),
    ] {
        assert!(text.contains(from), "fixture: `{from}`");
        text = text.replacen(from, to, 1);
    }
    std::fs::write(dir.join("grow.toml"), text).unwrap();
}

/// Per (agent, answer) of `summary.json`: its recommendation and kind.
fn answers(dir: &Path) -> Vec<(String, String, String, String)> {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    summary["sizing"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let field = |key: &str| s[key].as_str().unwrap().to_string();
            (
                field("agent"),
                field("answer"),
                field("recommendation"),
                field("kind"),
            )
        })
        .collect()
}

/// The (layout, agent) pairs with cells in the store of `dir`.
fn studied(dir: &Path) -> BTreeSet<(String, String)> {
    Store::open(&store_path(dir))
        .unwrap()
        .contents()
        .unwrap()
        .episodes
        .iter()
        .map(|r| (r.cell.layout.clone(), r.cell.agent.name().to_string()))
        .collect()
}

fn pairs(list: &[(&str, &str)]) -> BTreeSet<(String, String)> {
    list.iter()
        .map(|(l, a)| (l.to_string(), a.to_string()))
        .collect()
}

#[test]
fn the_range_grows_to_the_cap_and_stops_where_policies_are_missing_until_they_are_trained() {
    let study = study_dir(11);
    let dir = study.path();
    growing_study(dir);
    ok(bunkerlab(
        dir,
        &[
            "train",
            "--scenario",
            "grow.toml",
            "--layout",
            "2b1p",
            "--agent",
            "ppo-cl",
            "--seeds",
            "0..2",
            "--out",
            "models/2b1p/ppo-cl",
        ],
    ));
    let sweep = ["sweep", "grow.toml", "--out", "out", "--models", "models"];
    let log = ok(bunkerlab(dir, &sweep));
    let out = dir.join("out");
    // The rule grows one container at a time up to the cap; PPO-CL has
    // no policies past its listed layout.
    let rule_to_the_cap = [
        ("2b1p", "greedy-high"),
        ("3b1p", "greedy-high"),
        ("4b1p", "greedy-high"),
    ];
    assert_eq!(
        studied(&out),
        pairs(&[&rule_to_the_cap[..], &[("2b1p", "ppo-cl")]].concat())
    );
    let missing = "lower bound: no trained policies for 3b1p";
    let cap = "lower bound: the cap of 4 containers per press";
    let strings = |list: &[(&str, &str, &str, &str)]| -> Vec<(String, String, String, String)> {
        list.iter()
            .map(|(a, b, c, d)| (a.to_string(), b.to_string(), c.to_string(), d.to_string()))
            .collect()
    };
    assert_eq!(
        answers(&out),
        strings(&[
            (
                "greedy-high",
                "deployed",
                "at least 4 (the cap of 4 containers per press)",
                cap
            ),
            (
                "ppo-cl",
                "deployed",
                "at least 2 (no trained policies for 3b1p)",
                missing
            ),
            (
                "ppo-cl",
                "population",
                "at least 2 (no trained policies for 3b1p)",
                missing
            ),
        ])
    );
    assert!(
        log.contains("bunkerlab train --scenario grow.toml --layout 3b1p --agent ppo-cl --seeds 0..2 --out models/3b1p/ppo-cl"),
        "the summary names the command that makes the missing policies:\n{log}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| 4b1p | greedy-high |"), "{report}");
    // Traces are of the largest listed layout, which grown ones do not hide.
    assert!(out.join("trace-greedy-high.svg").is_file());
    // The verdict recommends the most containers of the summary table.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let verdict = &summary["verdict"];
    assert_eq!(verdict["agent"], "greedy-high");
    assert_eq!(verdict["containers"], 4);
    let text = verdict["text"].as_str().unwrap();
    assert_eq!(
        text,
        "Recommended: the rule-based controller (greedy-high) with one press serves at least 4 \
         containers of this plant's mix within every target. The trained PPO-CL controller \
         serves at least 2 (ppo-cl; lower bound: no trained policies for 3b1p). Beyond 4 with \
         greedy-high: not studied past the cap of 4 containers per press (sizing.max_per_press). \
         On 4b1p it meets every target with 100% more material, the most tried (growth headroom)."
    );
    let summary_at = report.find("## Summary").unwrap();
    assert!(
        report[summary_at..].contains(text),
        "the report opens with it"
    );
    // The decision grid has a cell per agent and studied layout that says
    // what the sizing table says, the recommendation outlined.
    let grid = std::fs::read_to_string(out.join("decision.svg")).unwrap();
    for (agent, layout, mark) in [
        ("greedy-high", "2b1p", "pass"),
        ("greedy-high", "4b1p", "pass"),
        ("ppo-cl", "2b1p", "pass"),
        ("ppo-cl", "3b1p", "—"),
    ] {
        let cell = format!("data-agent=\"{agent}\" data-layout=\"{layout}\" data-mark=\"{mark}\"");
        assert!(grid.contains(&cell), "{cell} in\n{grid}");
    }
    assert_eq!(grid.matches("<g class=\"cell\"").count(), 2 * 3);
    assert_eq!(
        grid.matches("stroke-width=\"4\"").count(),
        1,
        "one recommendation"
    );

    // Resumed with --train-missing, the sweep trains what growth needs and
    // runs only the new cells.
    let log = ok(bunkerlab(dir, &[&sweep[..], &["--train-missing"]].concat()));
    assert!(!log.contains("ran 0 cells"), "{log}");
    assert!(
        dir.join("models/4b1p/ppo-cl").is_dir() && !dir.join("models/5b1p").exists(),
        "policies are trained for the grown layouts up to the cap"
    );
    let learned_to_the_cap = [("2b1p", "ppo-cl"), ("3b1p", "ppo-cl"), ("4b1p", "ppo-cl")];
    assert_eq!(
        studied(&out),
        pairs(&[&rule_to_the_cap[..], &learned_to_the_cap[..]].concat())
    );
    // Trained for every grown layout, each answer is decided within the
    // range (a tiny PPO-CL may stay undecided on 4b1p) or reaches the cap.
    for (agent, answer, recommendation, kind) in answers(&out) {
        assert!(
            kind == cap || kind.starts_with("exact: "),
            "{agent} {answer}: {recommendation} ({kind})"
        );
        assert!(
            !recommendation.contains("no trained policies"),
            "{recommendation}"
        );
    }
    // The report rebuilt from the store alone grows the same range.
    let before = std::fs::read(out.join("summary.json")).unwrap();
    ok(bunkerlab(dir, &["report", "out"]));
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
}
