//! Growth headroom (docs/sweep.md, "Growth headroom"): the search over the
//! inflow multiplier k brackets a synthetic agent's known limit with the
//! sizing statistics; a sweep runs it on common shifts, resumes it, and
//! reports what it stored; a subset of containers is scaled alone; bad
//! settings are refused naming their keys.

use std::collections::BTreeMap;

use bunkerlab::decision::Verdict;
use bunkerlab::metrics::Metric;
use bunkerlab::rng::{derive_seed, seeded};
use bunkerlab::scenario::{parse_headroom_variant, HeadroomSettings, SizingSettings};
use bunkerlab::sim::{ContainerScale, Env};
use bunkerlab::sweep::headroom::search;
use bunkerlab::sweep::{store_path, Answer, Stage, Store};
use rand::Rng;

use crate::common::{
    bunkerlab_in as bunkerlab, container, env_with, ok, paper_config, refused, rule_study_edits,
    scenario_dir, sequential_assessment, SyntheticShift,
};

/// The synthetic agent's overflow rate at inflow multiplier `k`: 2% today,
/// growing with the cube of k, so its limit (5%) is at 2.5^(1/3) ≈ 1.357.
fn overflow_rate(k: f64) -> f64 {
    (0.02 * k.powi(3)).min(1.0)
}

/// The sequential verdict at `k` on common shifts: shift j overflows when
/// its uniform draw `u[j]` (the same at every k) is below the rate.
fn verdict_at(k: f64, draws: &[f64], targets: &SizingSettings, agent: u64) -> Verdict {
    let rate = overflow_rate(k);
    let shift = |j: usize| SyntheticShift {
        overflow: draws[j] < rate,
        collisions: 60.0,
    };
    sequential_assessment(targets, agent, shift).verdict
}

#[test]
fn a_search_over_k_on_a_synthetic_agent_with_a_known_limit_brackets_it() {
    let targets = SizingSettings::default();
    let settings: HeadroomSettings = toml::from_str("").unwrap();
    let multipliers = settings.multipliers();
    assert_eq!((multipliers[0], *multipliers.last().unwrap()), (1.0, 2.0));
    let limit = 2.5_f64.powf(1.0 / 3.0);
    let start = multipliers.iter().position(|&k| k == 1.0).unwrap();
    // A sequential test errs with a small probability: one of these
    // agents meets a run of overflows (16 in its first 150 shifts at a
    // 3.5% rate) that fails it below the limit, as any test would.
    const AGENTS: u64 = 12;
    let mut bracketed = 0;
    for agent in 0..AGENTS {
        let mut rng = seeded(derive_seed(5, "headroom-agent", agent));
        let draws: Vec<f64> = (0..targets.max_episodes).map(|_| rng.gen()).collect();
        let mut verdicts = BTreeMap::from([(
            start,
            verdict_at(multipliers[start], &draws, &targets, agent),
        )]);
        let state = loop {
            let state = search(&verdicts, multipliers.len());
            if state.next.is_empty() {
                break state;
            }
            for i in state.next {
                verdicts.insert(i, verdict_at(multipliers[i], &draws, &targets, agent));
            }
        };
        assert!(verdicts.len() <= 10, "agent {agent}: {verdicts:?}");
        let holds = multipliers[state.passes.expect("today's inflow passes")];
        let fails = multipliers[state.fails.expect("twice the inflow fails")];
        // Between them only multipliers the cap could not decide.
        for (&i, &verdict) in &verdicts {
            let k = multipliers[i];
            if holds < k && k < fails {
                assert_eq!(verdict, Verdict::Undecided, "agent {agent} at ×{k}");
            }
        }
        if holds < limit && limit < fails {
            bracketed += 1;
            // The bracket ends where 2000 shifts tell the rate from 5%.
            assert!(
                overflow_rate(holds) > 0.025 && overflow_rate(fails) < 0.09,
                "agent {agent}: ×{holds}–×{fails} is wider than the statistics need"
            );
        }
    }
    assert!(
        bracketed >= AGENTS - 1,
        "{bracketed} of {AGENTS} searches bracket the limit {limit:.3}"
    );
}

#[test]
fn a_headroom_variant_scales_the_named_containers_drift_alone() {
    let (a, b) = (container("A", 0.01, 0.0), container("B", 0.02, 0.0));
    let mut config = paper_config().with_init_max(0.0);
    config.fill.mu_scale_of = Some(ContainerScale {
        names: vec!["B".into()],
        scale: 1.5,
    });
    let mut env: Env = env_with(vec![a, b], config);
    env.reset(3);
    env.step(0);
    let dt = paper_config().dt;
    let volumes = env.volumes();
    assert!((volumes[0] - 0.01 * dt).abs() < 1e-12, "{volumes:?}");
    assert!((volumes[1] - 0.02 * 1.5 * dt).abs() < 1e-12, "{volumes:?}");
}

/// paper.toml's headroom table, which the tests replace.
const HEADROOM: &str = "[sizing.headroom]\nfrom = 1.0\nto = 2.0\nstep = 0.1\n\
                        max_episodes = 300   # a k still open after 300 shifts is too close to call\n";

/// The quick rule study on 7b1p with one look of 80 shifts (enough for a
/// shift-free of overflows to pass) and a coarse headroom search.
fn study() -> tempfile::TempDir {
    let mut edits = rule_study_edits(r#""7b1p""#, 80);
    edits.push((
        HEADROOM,
        "[sizing.headroom]\nfrom = 0.5\nto = 2.5\nstep = 0.25\n".into(),
    ));
    let edits: Vec<(&str, &str)> = edits.iter().map(|(k, v)| (*k, v.as_str())).collect();
    scenario_dir(&edits)
}

#[test]
fn a_sweep_searches_the_headroom_on_common_shifts_resumes_it_and_reports_it() {
    let dir = study();
    let sweep = ["sweep", "s.toml", "--out", "study"];
    ok(bunkerlab(dir.path(), &sweep));
    let results = Store::open(&store_path(&dir.path().join("study")))
        .unwrap()
        .contents()
        .unwrap();
    // Per agent and multiplier: the deployed shifts' facility seeds and overflows.
    let mut tried: BTreeMap<(String, String), Vec<(u64, f64)>> = BTreeMap::new();
    for record in &results.episodes {
        if Answer::of(record.cell.stage) != Some(Answer::Deployed) {
            continue;
        }
        let k = parse_headroom_variant(&record.cell.variant).map_or(1.0, |(base, k)| {
            assert_eq!(base, "nominal");
            k
        });
        assert!(
            record.cell.variant == "nominal" || record.cell.stage == Stage::Deployed(0),
            "a headroom cell outside the one look: {}",
            record.cell.id()
        );
        tried
            .entry((record.cell.agent.to_string(), format!("{k:.2}")))
            .or_default()
            .push((record.shift_seed, record.metric(Metric::Overflow)));
    }
    for shifts in tried.values_mut() {
        shifts.sort_by_key(|s| s.0);
    }
    for agent in ["greedy-high", "greedy-dual"] {
        let of = |k: &str| &tried[&(agent.to_string(), k.to_string())];
        let at_today = of("1.00");
        let ks: Vec<&String> = tried
            .keys()
            .filter(|(a, _)| a == agent)
            .map(|(_, k)| k)
            .collect();
        assert!(ks.len() >= 3, "{agent}: the search tried {ks:?}");
        for k in &ks {
            let seeds: Vec<u64> = of(k).iter().map(|s| s.0).collect();
            let today: Vec<u64> = at_today.iter().map(|s| s.0).collect();
            assert_eq!(seeds, today, "{agent} ×{k}: not today's shifts");
        }
        let overflows = |k: &str| of(k).iter().map(|s| s.1).sum::<f64>();
        let (lowest, highest) = (ks.first().unwrap(), ks.last().unwrap());
        assert!(
            overflows(highest) > overflows(lowest),
            "{agent}: ×{highest} overflows no more often than ×{lowest}"
        );
    }

    let csv = std::fs::read_to_string(dir.path().join("study/headroom.csv")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("study/summary.json")).unwrap(),
    )
    .unwrap();
    for entry in summary["headroom"].as_array().unwrap() {
        let agent = entry["agent"].as_str().unwrap();
        let rows: Vec<Vec<&str>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|r| r[1] == agent)
            .collect();
        assert_eq!(rows.len(), tried.keys().filter(|(a, _)| a == agent).count());
        let verdict_at = |k: f64| {
            rows.iter()
                .find(|r| (r[5].parse::<f64>().unwrap() - k).abs() < 1e-9)
                .map(|r| r[6])
        };
        if let Some(holds) = entry["holds"].as_f64() {
            assert_eq!(verdict_at(holds), Some("pass"), "{agent}");
        }
        if let Some(fails) = entry["fails"].as_f64() {
            assert_eq!(verdict_at(fails), Some("fail"), "{agent}");
            assert!(entry["holds"].as_f64().is_none_or(|h| h < fails));
        }
        assert_eq!(entry["searching"], false, "{agent}");
    }
    let report = std::fs::read_to_string(dir.path().join("study/report.md")).unwrap();
    assert!(
        report.contains("### Growth headroom"),
        "no headroom section"
    );
    assert!(dir.path().join("study/headroom.svg").exists());

    let again = ok(bunkerlab(dir.path(), &sweep));
    assert!(again.contains("ran 0 cells"), "{again}");
}

#[test]
fn headroom_settings_out_of_range_are_refused_naming_the_key() {
    let dir = scenario_dir(&[(
        HEADROOM,
        "[sizing.headroom]\nfrom = 1.2\nto = 20.0\nstep = 0.07\n\
         containers = [\"C1-20\", \"no-such-container\"]\n",
    )]);
    let out = bunkerlab(dir.path(), &["validate", "s.toml"]);
    for key in [
        "`sizing.headroom.from` = 1.2",
        "`sizing.headroom.to` = 20",
        "`sizing.headroom.containers[1]` = \"no-such-container\"",
    ] {
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(key),
            "{key} not named:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let steps = scenario_dir(&[(
        HEADROOM,
        "[sizing.headroom]\nfrom = 0.5\nto = 2.0\nstep = 0.07\n",
    )]);
    refused(
        bunkerlab(steps.path(), &["validate", "s.toml"]),
        "`sizing.headroom.step` = 0.07: must divide both 1 - from and to - from",
    );
    let unknown = scenario_dir(&[(HEADROOM, "[sizing.headroom]\nlargest = 2.0\n")]);
    refused(
        bunkerlab(unknown.path(), &["validate", "s.toml"]),
        "largest",
    );
}

#[test]
fn simulate_at_an_inflow_multiplier_is_the_variant_of_that_drift() {
    let dir = scenario_dir(&[]);
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "simulate",
            "--scenario",
            "s.toml",
            "--layout",
            "7b1p",
            "--policy",
            "greedy-dual",
            "--episodes",
            "30",
            "--json",
        ];
        args.extend_from_slice(extra);
        let out = bunkerlab(dir.path(), &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let scaled = run(&["--inflow", "1.2"]);
    let variant = run(&["--variant", "mu-x1.2"]);
    let today = run(&[]);
    assert_eq!(scaled["variant"], "nominal@x1.2");
    assert_eq!(
        scaled["metrics"], variant["metrics"],
        "×1.2 is mu-x1.2's drift"
    );
    let mean = |v: &serde_json::Value, m: &str| v["metrics"][m]["mean"].as_f64().unwrap();
    assert!(mean(&scaled, "volume") > mean(&today, "volume"));
    refused(
        bunkerlab(
            dir.path(),
            &[
                "simulate",
                "--layout",
                "7b1p",
                "--policy",
                "greedy-dual",
                "--inflow",
                "0",
            ],
        ),
        "--inflow 0: must be a multiplier > 0",
    );
}
