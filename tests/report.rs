//! The report generator on synthetic sweeps: statistics with known answers,
//! byte-identical regeneration and the shape of every output file.

use std::collections::BTreeMap;
use std::path::Path;

use rand::Rng;
use rand_distr::{Distribution, Exp, Normal};

use bunkerlab::agent_kind::SweepAgent;
use bunkerlab::metrics::Metric;
use bunkerlab::render::pdf::page_count;
use bunkerlab::report::analysis::{
    recommend_size, select_seeds, select_theta_star, Analysis, SeedChoice, SeedScore, SizingPoint,
    SizingTarget, ThetaCandidate,
};
use bunkerlab::report::{write_report, SweepResults};
use bunkerlab::rng::{derive_seed, seeded};
use bunkerlab::scenario::{Scenario, SizingSettings, ThetaCriterion};
use bunkerlab::stats::bootstrap_mean_ci;
use bunkerlab::sweep::{CellKey, EpisodeRecord, TraceContainer, TraceRecord};

const AGENTS: [SweepAgent; 7] = SweepAgent::ALL;
const LAYOUTS: [(&str, usize); 3] = [("7b1p", 7), ("9b1p", 9), ("12b1p", 12)];
const THETAS: [f64; 2] = [0.1, 0.3];
const SEEDS: u64 = 3;
const ROLLOUTS: usize = 2;
const STEPS: usize = 600;

fn scenario() -> Scenario {
    let mut scenario = Scenario::embedded();
    scenario.file.collision.theta_grid = THETAS.to_vec();
    scenario.file.evaluation.policy_seeds = SEEDS as usize;
    scenario.file.evaluation.rollouts = ROLLOUTS;
    scenario.file.sweep.bootstrap_resamples = 400;
    scenario
}

fn key(
    layout: (&str, usize),
    variant: &str,
    agent: SweepAgent,
    theta: Option<f64>,
    seed: u64,
) -> CellKey {
    CellKey {
        layout: layout.0.into(),
        containers: layout.1,
        variant: variant.into(),
        agent,
        theta,
        seed,
    }
}

/// An episode with every metric given by `value`.
fn episode(cell: CellKey, rollout: usize, value: impl Fn(Metric) -> f64) -> EpisodeRecord {
    let containers = cell.containers;
    let empties = value(Metric::Empties) as usize;
    EpisodeRecord {
        rollout,
        episode: rollout as u64,
        metrics: Metric::ALL.iter().map(|&m| value(m)).collect(),
        valid_per_container: (0..containers)
            .map(|i| empties / containers + usize::from(i < empties % containers))
            .collect(),
        invalid_per_container: vec![1; containers],
        cell,
    }
}

/// Plausible metrics: more containers mean more collisions and volume and
/// less idle time; the override lowers collisions, more at θ = 0.3.
fn synthetic_metrics(cell: &CellKey, rng: &mut impl Rng) -> impl Fn(Metric) -> f64 {
    let n = cell.containers as f64;
    let agent_skill = AGENTS.iter().position(|a| *a == cell.agent).unwrap_or(0) as f64;
    let override_gain = match cell.theta {
        Some(theta) => 10.0 * theta,
        None => 0.0,
    };
    let collisions = (12.0 * (n - 5.0) - 3.0 * agent_skill - override_gain
        + rng.gen_range(-6.0..6.0))
    .max(0.0)
    .round();
    let empties = (6.0 * n + rng.gen_range(-3.0..3.0)).round();
    let volume = empties * (19.0 + rng.gen_range(-1.0..1.0));
    let overflow = f64::from(u8::from(rng.gen_bool(((n - 9.0) / 8.0).clamp(0.0, 1.0))));
    let hits_hi = (empties * 0.6).round();
    let hits_lo = if cell.agent == SweepAgent::NaivePpo {
        0.0
    } else {
        (empties * 0.2).round()
    };
    let safety_pct = (0.5 * (n - 6.0) + rng.gen_range(0.0..2.0)).max(0.0);
    let idle = (300.0 - 20.0 * n + rng.gen_range(-10.0..10.0)).max(0.0);
    let dev_pct = 5.0 + rng.gen_range(0.0..3.0);
    let reward = 0.6 + rng.gen_range(-0.1..0.1);
    let overrides = cell.theta.map_or(0.0, |theta| 20.0 * (1.0 - theta));
    move |metric| match metric {
        Metric::Steps => STEPS as f64,
        Metric::Idle => idle,
        Metric::Collisions => collisions,
        Metric::CollisionsPer100 => 100.0 * collisions / STEPS as f64,
        Metric::Empties => empties,
        Metric::Volume => volume,
        Metric::DevPct => dev_pct,
        Metric::HitsHi => hits_hi,
        Metric::HitsLo => hits_lo,
        Metric::SafetyPct => safety_pct,
        Metric::Overflow => overflow,
        Metric::RewardPerAction => reward,
        Metric::InvalidRequests => n,
        Metric::Overrides => overrides,
    }
}

fn cell_keys(variants: &[&str]) -> Vec<CellKey> {
    let mut keys = Vec::new();
    for variant in variants {
        for layout in LAYOUTS {
            for agent in AGENTS {
                let thetas: Vec<Option<f64>> = if agent.uses_override() {
                    THETAS.iter().copied().map(Some).collect()
                } else {
                    vec![None]
                };
                for theta in thetas {
                    for seed in 0..SEEDS {
                        keys.push(key(layout, variant, agent, theta, seed));
                    }
                }
            }
        }
    }
    keys
}

/// Container volumes rising from staggered starts and emptied at their
/// higher peak, so the traces are sawtooth curves.
fn trace(cell: CellKey, scenario: &Scenario) -> TraceRecord {
    let containers: Vec<TraceContainer> = scenario.roster[..cell.containers]
        .iter()
        .map(TraceContainer::from)
        .collect();
    let volumes = (0..STEPS)
        .map(|t| {
            containers
                .iter()
                .enumerate()
                .map(|(i, c)| (c.lo + (t as f64 + 7.0 * i as f64) * 0.4) % (c.hi + 2.0))
                .collect()
        })
        .collect();
    TraceRecord {
        cell,
        containers,
        volumes,
    }
}

/// 3 layouts × all agents (2 θ for override agents) × 3 seeds × 2 rollouts
/// in each of `variants`, plus traces of seeds 0 and 1 on the largest layout.
fn synthetic_results(variants: &[&str]) -> SweepResults {
    let scenario = scenario();
    let mut episodes = Vec::new();
    let mut traces = Vec::new();
    for (index, cell) in cell_keys(variants).into_iter().enumerate() {
        let mut rng = seeded(derive_seed(7, "synthetic", index as u64));
        for rollout in 0..ROLLOUTS {
            let metrics = synthetic_metrics(&cell, &mut rng);
            episodes.push(episode(cell.clone(), rollout, metrics));
        }
        if cell.containers == 12 && cell.seed < 2 {
            traces.push(trace(cell, &scenario));
        }
    }
    SweepResults {
        scenario,
        episodes,
        traces,
    }
}

fn read_dir(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| {
            let entry = entry.unwrap();
            (
                entry.file_name().to_string_lossy().into_owned(),
                std::fs::read(entry.path()).unwrap(),
            )
        })
        .collect()
}

fn svg_texts(svg: &str) -> Vec<String> {
    let document = roxmltree::Document::parse(svg).expect("an SVG is well-formed XML");
    document
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

fn coverage(draw: impl Fn(&mut bunkerlab::rng::SimRng) -> f64, true_mean: f64) -> f64 {
    const DATA_SETS: u64 = 400;
    let covered = (0..DATA_SETS)
        .filter(|&set| {
            let mut rng = seeded(derive_seed(3, "coverage-data", set));
            let values: Vec<f64> = (0..60).map(|_| draw(&mut rng)).collect();
            let ci = bootstrap_mean_ci(&values, 1000, derive_seed(3, "coverage-bootstrap", set));
            ci.lo <= true_mean && true_mean <= ci.hi
        })
        .count();
    covered as f64 / DATA_SETS as f64
}

#[test]
fn bootstrap_ci_covers_the_true_mean_about_95_percent_of_the_time() {
    let normal = Normal::new(10.0, 3.0).unwrap();
    let exponential = Exp::new(0.5).unwrap();
    let normal_coverage = coverage(|rng| normal.sample(rng), 10.0);
    let exponential_coverage = coverage(|rng| exponential.sample(rng), 2.0);
    for (name, value) in [
        ("normal", normal_coverage),
        ("exponential", exponential_coverage),
    ] {
        assert!((0.91..=0.99).contains(&value), "{name} coverage {value}");
    }
}

fn point(containers: usize, overflow: f64, safety_pct: f64, collisions: f64) -> SizingPoint {
    SizingPoint {
        layout: format!("{containers}b1p"),
        containers,
        overflow,
        safety_pct,
        collisions,
    }
}

#[test]
fn sizing_takes_the_largest_size_that_passes_with_every_smaller_one() {
    let targets = SizingSettings {
        max_overflow_rate: 0.05,
        max_safety_pct: 5.0,
        max_collisions_per_shift: 120.0,
    };
    let all_pass = [
        point(7, 0.0, 1.0, 50.0),
        point(9, 0.04, 4.0, 90.0),
        point(12, 0.05, 5.0, 120.0),
    ];
    let verdict = recommend_size(&all_pass, &targets);
    assert_eq!(verdict.largest, Some(12));
    assert_eq!(verdict.binding, None);
    assert_eq!(verdict.binding_text(), "none within the studied layouts");

    // 9 fails on safety; 12 passing again does not help.
    let middle_fails = [
        point(12, 0.0, 1.0, 50.0),
        point(7, 0.0, 1.0, 50.0),
        point(9, 0.0, 6.5, 90.0),
    ];
    let verdict = recommend_size(&middle_fails, &targets);
    assert_eq!(verdict.largest, Some(7));
    assert_eq!(verdict.layouts, ["7b1p"]);
    let failure = verdict.binding.clone().expect("9 fails");
    assert_eq!(failure.containers, 9);
    let targets_missed: Vec<SizingTarget> = failure.misses.iter().map(|m| m.target).collect();
    assert_eq!(targets_missed, [SizingTarget::Safety]);
    assert_eq!(verdict.binding_text(), "safety 6.50 > 5.00 at N = 9");

    let smallest_fails = [point(7, 0.2, 1.0, 150.0), point(9, 0.0, 0.0, 0.0)];
    let verdict = recommend_size(&smallest_fails, &targets);
    assert_eq!(verdict.largest, None);
    assert_eq!(verdict.largest_text(), "none");
    let failure = verdict.binding.clone().expect("7 fails");
    assert_eq!(failure.containers, 7);
    let targets_missed: Vec<SizingTarget> = failure.misses.iter().map(|m| m.target).collect();
    assert_eq!(
        targets_missed,
        [SizingTarget::Overflow, SizingTarget::Collisions]
    );
    assert_eq!(
        verdict.binding_text(),
        "overflow 0.200 > 0.050, collisions 150.0 > 120.0 already at the smallest N = 7"
    );

    let undefined_bound = [point(7, 0.0, f64::NAN, 10.0)];
    assert_eq!(recommend_size(&undefined_bound, &targets).largest, None);
    assert_eq!(recommend_size(&[], &targets).binding_text(), "no data");
}

#[test]
fn theta_star_is_the_lowest_cv_with_ties_to_the_smaller_theta() {
    let candidate = |theta, cv_pct| ThetaCandidate {
        theta,
        cv_pct,
        mean_collisions: 100.0 - theta,
    };
    let lowest = [
        candidate(0.1, 30.0),
        candidate(0.3, 12.0),
        candidate(0.5, 20.0),
    ];
    assert_eq!(select_theta_star(&lowest, ThetaCriterion::MinCv), Some(0.3));
    let tie = [
        candidate(0.5, 12.0),
        candidate(0.2, 12.0),
        candidate(0.7, 40.0),
    ];
    assert_eq!(select_theta_star(&tie, ThetaCriterion::MinCv), Some(0.2));
    let undefined = [candidate(0.05, f64::NAN), candidate(0.9, 80.0)];
    assert_eq!(
        select_theta_star(&undefined, ThetaCriterion::MinCv),
        Some(0.9)
    );
    let all_undefined = [candidate(0.4, f64::NAN), candidate(0.2, f64::NAN)];
    assert_eq!(
        select_theta_star(&all_undefined, ThetaCriterion::MinCv),
        Some(0.2)
    );
    assert_eq!(select_theta_star(&[], ThetaCriterion::MinCv), None);
    // The fewest collisions: here the largest θ, whatever the CVs.
    assert_eq!(
        select_theta_star(&lowest, ThetaCriterion::MinCollisions),
        Some(0.5)
    );
}

#[test]
fn best_seed_is_the_fewest_collisions_and_median_is_the_lower_middle_of_the_rest() {
    let score = |seed, mean_collisions| SeedScore {
        seed,
        mean_collisions,
    };
    let even_rest = [
        score(0, 50.0),
        score(1, 10.0),
        score(2, 40.0),
        score(3, 30.0),
        score(4, 20.0),
    ];
    // Rest by score: 4 (20), 3 (30), 2 (40), 0 (50): the lower middle is 3.
    assert_eq!(
        select_seeds(&even_rest),
        Some(SeedChoice {
            best: 1,
            median: Some(3)
        })
    );
    let odd_rest = [score(5, 9.0), score(6, 1.0), score(7, 5.0), score(8, 7.0)];
    // Rest: 7 (5), 8 (7), 5 (9): the middle is 8.
    assert_eq!(
        select_seeds(&odd_rest),
        Some(SeedChoice {
            best: 6,
            median: Some(8)
        })
    );
    let tie = [score(9, 3.0), score(2, 3.0)];
    assert_eq!(
        select_seeds(&tie),
        Some(SeedChoice {
            best: 2,
            median: Some(9)
        })
    );
    assert_eq!(
        select_seeds(&[score(4, 1.0)]),
        Some(SeedChoice {
            best: 4,
            median: None
        })
    );
    assert_eq!(select_seeds(&[]), None);
}

#[test]
fn analysis_selects_theta_star_and_seeds_on_a_hand_made_sweep() {
    // ppo-cl-cm on one layout: θ = 0.1 has collisions 10, 30 (CV 70.7%),
    // θ = 0.3 has 20, 22 / 18, 20 / 40, 42 (CV 40.5%); seed means 21, 19, 41.
    let layout = ("8b1p", 8);
    let mut episodes = Vec::new();
    let mut add = |theta: f64, seed: u64, collisions: [f64; 2]| {
        for (rollout, c) in collisions.into_iter().enumerate() {
            let cell = key(layout, "nominal", SweepAgent::PpoClCm, Some(theta), seed);
            episodes.push(episode(cell, rollout, |m| {
                if m == Metric::Collisions {
                    c
                } else {
                    1.0
                }
            }));
        }
    };
    add(0.1, 0, [10.0, 30.0]);
    add(0.3, 0, [20.0, 22.0]);
    add(0.3, 1, [18.0, 20.0]);
    add(0.3, 2, [40.0, 42.0]);
    let analysis = Analysis::new(&scenario(), &episodes);
    let variant = &analysis.variants[0];
    assert_eq!(variant.configs.len(), 2);
    let star = variant
        .reported("8b1p", SweepAgent::PpoClCm)
        .expect("θ* is chosen");
    assert_eq!(star.theta, Some(0.3));
    assert_eq!(
        star.seeds,
        Some(SeedChoice {
            best: 1,
            median: Some(0)
        })
    );
    let median = star.median_seed().unwrap();
    assert_eq!(median.metric(Metric::Collisions).mean, 21.0);
    assert_eq!(analysis.cells, 4);
    assert_eq!(analysis.episodes, 8);
}

/// The pages the synthetic two-variant report takes, checked by eye once.
const SYNTHETIC_PDF_PAGES: usize = 23;

#[test]
fn the_same_results_give_byte_identical_files_whatever_the_record_order() {
    let results = synthetic_results(&["nominal", "mu-x1.2"]);
    let mut shuffled = results.clone();
    shuffled.episodes.reverse();
    shuffled.traces.reverse();
    let (first, second, third) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let summary = write_report(&results, first.path()).unwrap();
    write_report(&results, second.path()).unwrap();
    write_report(&shuffled, third.path()).unwrap();
    let files = read_dir(first.path());
    assert_eq!(files.len(), summary.files.len());
    assert!(files.len() > 20, "{:?}", files.keys());
    for (name, bytes) in [read_dir(second.path()), read_dir(third.path())]
        .iter()
        .flat_map(|d| d.iter())
    {
        assert!(files.get(name) == Some(bytes), "{name} differs");
    }
    assert_eq!(read_dir(third.path()).len(), files.len());
}

#[test]
fn every_output_file_has_its_expected_content() {
    let results = synthetic_results(&["nominal", "mu-x1.2"]);
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&results, dir.path()).unwrap();
    let files = read_dir(dir.path());
    let text = |name: &str| String::from_utf8(files[name].clone()).unwrap();

    let expected_svgs: [(&str, &[&str]); 7] = [
        (
            "idle.svg",
            &[
                "press idle time (steps per shift)",
                "layout",
                "greedy-high",
                "ppo-cl-cm",
                "12b1p",
            ],
        ),
        (
            "volume.svg",
            &["volume processed per shift (volume units)", "naive-ppo"],
        ),
        (
            "safety.svg",
            &["empties above the critical limit (%)", "greedy-dual+cm"],
        ),
        (
            "cv_theta.svg",
            &[
                "override threshold θ",
                "CV of collision steps (%)",
                "ppo-cl-cm",
                "greedy-high+cm",
                "7b1p",
                "9b1p",
            ],
        ),
        (
            "collisions.svg",
            &[
                "layout size N (containers)",
                "collision steps per shift",
                "greedy-dual",
            ],
        ),
        (
            "sizing.svg",
            &[
                "overflow rate ≤ 0.050",
                "safety-limit violations (%) ≤ 5.00",
                "collision steps ≤ 120.0",
                "ppo-cl",
            ],
        ),
        (
            "trace-ppo-cl-cm.svg",
            &[
                "higher peak",
                "critical limit",
                "volume − higher peak (volume units)",
            ],
        ),
    ];
    for (name, needles) in expected_svgs {
        let texts = svg_texts(&text(name));
        for needle in needles {
            assert!(
                texts.iter().any(|t| t == needle),
                "{name} lacks {needle:?}: {texts:?}"
            );
        }
    }
    for (name, bytes) in &files {
        if name.ends_with(".svg") {
            svg_texts(std::str::from_utf8(bytes).unwrap());
        }
    }
    for agent in AGENTS {
        assert!(
            files.contains_key(&format!("trace-{agent}.svg")),
            "trace of {agent}"
        );
        assert!(
            files.contains_key(&format!("trace-{agent}-mu-x1.2.svg")),
            "trace of {agent}"
        );
    }
    let analysis = Analysis::new(&results.scenario, &results.episodes);
    let theta_star = analysis.variants[0]
        .reported("12b1p", SweepAgent::PpoClCm)
        .unwrap()
        .theta
        .unwrap();
    let trace_title = format!("θ* = {theta_star:.2}, seed 0 (variant nominal)");
    assert!(
        svg_texts(&text("trace-ppo-cl-cm.svg"))
            .iter()
            .any(|t| t.ends_with(&trace_title)),
        "the trace at θ* of the smallest seed"
    );

    let pdf = &files["report.pdf"];
    assert!(pdf.starts_with(b"%PDF"));
    let pages = page_count(pdf);
    assert!(
        pages >= 2 * 6,
        "each variant part has tables and 11 charts: {pages}"
    );
    assert_eq!(pages, SYNTHETIC_PDF_PAGES);

    let markdown = text("report.md");
    for heading in [
        "# Sweep report: paper",
        "## Sizing recommendation",
        "## Variant nominal (main)",
        "## Variant mu-x1.2",
        "### PPO-CL and PPO-CL-CM: best and median seed",
        "### Peak hits and actions per container",
        "### Rule-based baselines",
        "### Throughput and safety",
        "### Override threshold θ",
        "### Sample volume traces",
    ] {
        assert!(
            markdown.lines().any(|l| l == heading),
            "report.md lacks {heading:?}"
        );
    }
    assert!(markdown.contains("| variant | agent | largest N (layout) | binding target |"));
    for answer in &summary.sizing {
        let row = format!(
            "| {} | {} | {} | {} |",
            answer.variant,
            answer.agent,
            answer.verdict.largest_text(),
            answer.verdict.binding_text()
        );
        assert!(markdown.contains(&row), "sizing row {row}");
    }
    assert_eq!(summary.sizing.len(), 2 * AGENTS.len());
    assert!(markdown.contains("![") && markdown.contains("(idle.svg)"));

    let cells = text("cells.csv");
    assert_eq!(
        cells.lines().count(),
        1 + cell_keys(&["nominal", "mu-x1.2"]).len()
    );
    assert!(cells.starts_with("variant,layout,containers,agent,theta,seed,rollouts,steps,idle,"));
    let summary_csv = text("summary.csv");
    // Per variant: 3 layouts × (4 agents + 3 agents × 2 θ).
    assert_eq!(summary_csv.lines().count(), 1 + 2 * 3 * 10);
    assert!(summary_csv
        .lines()
        .next()
        .unwrap()
        .contains(",collisions_ci_hi,"));

    let json: serde_json::Value = serde_json::from_str(&text("summary.json")).unwrap();
    assert_eq!(json["summary"].as_array().unwrap().len(), 2 * 3 * 10);
    assert_eq!(json["theta_star"].as_array().unwrap().len(), 2 * 3 * 3);
    assert_eq!(json["sizing"].as_array().unwrap().len(), 2 * AGENTS.len());
}

#[test]
fn a_partial_sweep_still_makes_a_report() {
    // One layout, one rule-based agent, one seed, one rollout.
    let scenario = scenario();
    let cell = key(("7b1p", 7), "nominal", SweepAgent::GreedyHigh, None, 0);
    let mut rng = seeded(1);
    let metrics = synthetic_metrics(&cell, &mut rng);
    let results = SweepResults {
        scenario,
        episodes: vec![episode(cell, 0, metrics)],
        traces: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&results, dir.path()).unwrap();
    let files = read_dir(dir.path());
    assert!(!files.contains_key("cv_theta.svg"));
    let markdown = String::from_utf8(files["report.md"].clone()).unwrap();
    assert!(markdown.contains("No results for ppo-cl, ppo-cl-cm in this variant."));
    assert!(markdown.contains("No override agent in this variant."));
    assert!(markdown.contains("No trace was stored for this variant."));
    assert_eq!(summary.sizing.len(), 1);
    assert!(page_count(&files["report.pdf"]) >= 1);

    let empty = SweepResults {
        scenario: results.scenario.clone(),
        episodes: Vec::new(),
        traces: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&empty, dir.path()).unwrap();
    assert!(summary.sizing.is_empty());
    let markdown = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(markdown.contains("nothing to report"));
}
