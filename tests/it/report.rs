//! The report generator on synthetic sweeps: statistics with known answers,
//! byte-identical regeneration and the shape of every output file.

use std::collections::BTreeMap;
use std::path::Path;

use rand::Rng;

use bunkerlab::agent_kind::{LearnedAgent, SweepAgent};
use bunkerlab::decision::{
    figure, recommend_size, select_seeds, Assessment, EvaluationState, LayoutEvaluation,
    SeedChoice, SeedScore, Target, TargetCheck, Verdict,
};
use bunkerlab::metrics::Metric;
use bunkerlab::ppo::convergence::{ConvergenceVerdict, GainFigures, TrainingConvergence};
use bunkerlab::render::pdf::page_count;
use bunkerlab::report::analysis::Analysis;
use bunkerlab::report::{
    write_report, BesideStudy, IncompleteStore, ReportOptions, SizingAnswer, SweepResults,
    VerdictWording,
};
use bunkerlab::rng::{derive_seed, seeded};
use bunkerlab::scenario::Scenario;
use bunkerlab::stats::ConfidenceInterval;
use bunkerlab::sweep::plan::cell_shifts;
use bunkerlab::sweep::{
    Answer, CellKey, EpisodeRecord, Grid, GroupKey, GroupStatus, Stage, TraceContainer, TraceRecord,
};

const AGENTS: [SweepAgent; 9] = SweepAgent::ALL;

fn marked() -> ReportOptions<'static> {
    ReportOptions {
        incomplete: IncompleteStore::Mark,
        ..ReportOptions::default()
    }
}
const LAYOUTS: [(&str, usize); 3] = [("7b1p", 7), ("9b1p", 9), ("12b1p", 12)];
/// The same containers per press as [`LAYOUTS`], with two presses.
const TWO_PRESS_LAYOUTS: [(&str, usize); 3] = [("14b2p", 14), ("18b2p", 18), ("24b2p", 24)];
const THETAS: [f64; 2] = [0.1, 0.3];
const SEEDS: u64 = 3;
const ROLLOUTS: usize = 2;
const STEPS: usize = 600;
/// The paper's `episode.dt`.
const STEP_SECONDS: f64 = 60.0;
const BALE_SIZE: f64 = 27.0;

fn scenario() -> Scenario {
    let mut scenario = Scenario::embedded();
    scenario.file.collision.theta_grid = THETAS.to_vec();
    scenario.file.evaluation.policy_seeds = SEEDS as usize;
    scenario.file.evaluation.rollouts = ROLLOUTS;
    scenario.file.sweep.bootstrap_resamples = 400;
    scenario.file.sizing.first_look = 20;
    scenario.file.sizing.max_episodes = 80;
    scenario
}

fn grid_on(layouts: &[(&str, usize)], variants: &[&str]) -> Grid {
    Grid {
        layouts: layouts.iter().map(|(l, n)| (l.to_string(), *n)).collect(),
        variants: variants.iter().map(|v| v.to_string()).collect(),
        agents: AGENTS.to_vec(),
        thetas: THETAS.to_vec(),
        seeds: SEEDS,
        training_budget: None,
        growth: None,
        headroom: None,
    }
}

fn tuning_key(layout: (&str, usize), agent: SweepAgent, theta: Option<f64>, seed: u64) -> CellKey {
    CellKey {
        stage: Stage::Tuning,
        layout: layout.0.into(),
        containers: layout.1,
        variant: "nominal".into(),
        agent,
        theta,
        seed,
    }
}

/// M of an `NbMp` layout.
fn presses_of(layout: &str) -> usize {
    layout
        .trim_end_matches('p')
        .rsplit('b')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// An episode (shift `index` of its stage) with every metric given by
/// `value`; every press as busy as the mean press.
fn episode(
    cell: CellKey,
    rollout: usize,
    index: u64,
    value: impl Fn(Metric) -> f64,
) -> EpisodeRecord {
    let containers = cell.containers;
    let empties = value(Metric::Empties) as usize;
    let stage = u64::from(cell.stage != Stage::Tuning);
    EpisodeRecord {
        rollout,
        episode: index,
        shift_seed: derive_seed(stage, "shift", index),
        metrics: Metric::ALL.iter().map(|&m| value(m)).collect(),
        valid_per_container: (0..containers)
            .map(|i| empties / containers + usize::from(i < empties % containers))
            .collect(),
        invalid_per_container: vec![1; containers],
        busy_seconds_per_press: vec![value(Metric::BusyHours) * 3600.0; presses_of(&cell.layout)],
        cell,
    }
}

/// Plausible, self-consistent metrics: more containers mean more
/// collisions, overflow and volume and less idle time; the override lowers
/// collisions, more at θ = 0.3; naive PPO makes no higher-peak bales.
/// Figures that worsen with the containers per press.
fn synthetic_metrics(cell: &CellKey, rng: &mut impl Rng) -> impl Fn(Metric) -> f64 {
    let n = cell.containers as f64 / presses_of(&cell.layout) as f64;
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
    let throughput = 160.0 + 5.0 * agent_skill + rng.gen_range(-5.0..5.0);
    let overflow = f64::from(u8::from(rng.gen_bool(((n - 8.0) / 8.0).clamp(0.0, 1.0))));
    let naive = cell.agent == SweepAgent::NaivePpo;
    let hits_hi = if naive { 0.0 } else { (empties * 0.6).round() };
    let hits_lo = if naive { 0.0 } else { (empties * 0.2).round() };
    let violations = (empties * (0.005 * (n - 6.0) + rng.gen_range(0.0..0.02)).max(0.0)).round();
    let idle = (300.0 - 20.0 * n + rng.gen_range(-10.0..10.0)).max(0.0);
    let dev_pct = 5.0 + rng.gen_range(0.0..3.0);
    let reward = 0.6 + rng.gen_range(-0.1..0.1);
    let overrides = cell.theta.map_or(0.0, |theta| 20.0 * (1.0 - theta));
    move |metric| match metric {
        Metric::Steps => STEPS as f64,
        Metric::Idle => idle,
        Metric::BusyHours => (STEPS as f64 - idle) * STEP_SECONDS / 3600.0,
        Metric::FreeHours => idle * STEP_SECONDS / 3600.0,
        Metric::Utilisation => 100.0 * (STEPS as f64 - idle) / STEPS as f64,
        Metric::Collisions => collisions,
        Metric::QueueHours => collisions * STEP_SECONDS / 3600.0,
        Metric::CollisionsPer100 => 100.0 * collisions / STEPS as f64,
        Metric::Empties => empties,
        Metric::Volume => volume,
        Metric::Throughput => throughput,
        Metric::Bales => volume / BALE_SIZE,
        Metric::BaleThroughput => throughput / BALE_SIZE,
        Metric::PressHours => volume / throughput,
        Metric::Deviation => volume * dev_pct / 100.0,
        Metric::DevPct => dev_pct,
        Metric::HitsHi => hits_hi,
        Metric::HitsLo => hits_lo,
        Metric::VolumeHi => volume * hits_hi / empties,
        Metric::VolumeLo => volume * hits_lo / empties,
        Metric::HigherPeakPct => 100.0 * hits_hi / empties,
        Metric::SafetyViolations => violations,
        Metric::SafetyPct => 100.0 * violations / empties,
        Metric::Overflow => overflow,
        Metric::RewardPerEmpty => reward,
        Metric::InvalidRequests => n,
        Metric::Overrides => overrides,
        // The synthetic study has no outages.
        Metric::DownHours | Metric::DownOverflow | Metric::DownCollisions => 0.0,
    }
}

/// Container volumes rising from staggered starts and emptied at their
/// higher peak, so the traces are sawtooth curves.
fn trace(cell: CellKey, scenario: &Scenario) -> TraceRecord {
    let containers: Vec<TraceContainer> = scenario
        .layout(&cell.layout)
        .unwrap()
        .containers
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

/// A whole sweep over `grid(variants)` as the sweep runs it, the simulator
/// replaced by [`synthetic_metrics`]: the tuning cells, then the sequential
/// evaluation batches the plan asks for until every answer is done; a
/// trace of each deployed policy's first evaluation shift on 12b1p.
fn synthetic_results(variants: &[&str]) -> SweepResults {
    synthetic_results_on(scenario(), &LAYOUTS, variants)
}

fn synthetic_results_on(
    scenario: Scenario,
    layouts: &[(&str, usize)],
    variants: &[&str],
) -> SweepResults {
    let grid = grid_on(layouts, variants);
    let mut records: BTreeMap<GroupKey, Vec<EpisodeRecord>> = BTreeMap::new();
    let mut traces = Vec::new();
    loop {
        let mut pending = Vec::new();
        for group in grid.groups() {
            let stored: Vec<&EpisodeRecord> = records
                .get(&group)
                .map_or(Vec::new(), |r| r.iter().collect());
            let status = GroupStatus::new(&scenario, &grid, &group, &stored);
            pending.extend(status.next_cells().iter().cloned());
        }
        if pending.is_empty() {
            break;
        }
        for cell in pending {
            for (rollout, index) in cell_shifts(&scenario, SEEDS, &cell).into_iter().enumerate() {
                let mut rng = seeded(derive_seed(7, &cell.id(), index));
                let metrics = synthetic_metrics(&cell, &mut rng);
                let record = episode(cell.clone(), rollout, index, metrics);
                records.entry(cell.group()).or_default().push(record);
            }
            if cell.layout == layouts[layouts.len() - 1].0 && cell.stage == Stage::Deployed(0) {
                traces.push(trace(cell.clone(), &scenario));
            }
        }
    }
    SweepResults {
        scenario,
        grid,
        episodes: records.into_values().flatten().collect(),
        traces,
        training: synthetic_training(),
        growth_missing: Vec::new(),
        theta_by_hour: Vec::new(),
    }
}

/// One agent whose returns levelled off, one trained without checkpoints.
fn synthetic_training() -> Vec<TrainingConvergence> {
    let figures = GainFigures {
        final_return: 40.0,
        final_return_se: 1.5,
        gain: 0.3,
        gain_lo: -1.0,
        gain_hi: 1.5,
    };
    vec![
        TrainingConvergence {
            layout: "7b1p".into(),
            agent: LearnedAgent::PpoCl,
            seeds: SEEDS as usize,
            env_steps: 12_000_000,
            fewest_env_steps: Some(12_000_000),
            figures: Some(figures),
            verdict: figures.verdict(),
        },
        TrainingConvergence {
            layout: "7b1p".into(),
            agent: LearnedAgent::NaivePpo,
            seeds: SEEDS as usize,
            env_steps: 12_000_000,
            fewest_env_steps: None,
            figures: None,
            verdict: ConvergenceVerdict::NoCurve,
        },
    ]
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

/// A chart's title: its first text elements, of the title's size, which
/// a long title takes several of.
fn svg_title(svg: &str) -> String {
    let document = roxmltree::Document::parse(svg).expect("an SVG is well-formed XML");
    let texts: Vec<roxmltree::Node> = document
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .collect();
    let size = texts[0].attribute("font-size");
    let lines: Vec<&str> = texts
        .iter()
        .take_while(|n| n.attribute("font-size") == size)
        .map(|n| n.text().unwrap_or("").trim())
        .collect();
    lines.join(" ")
}

fn layout_evaluation(
    layout: &str,
    containers: usize,
    checks: &[(Target, f64, f64, f64)],
) -> LayoutEvaluation {
    let targets = scenario().file.sizing;
    let checks: Vec<TargetCheck> = checks
        .iter()
        .map(|&(target, estimate, lo, hi)| {
            let interval = ConfidenceInterval { lo, hi };
            let limit = target.limit(&targets);
            TargetCheck {
                target,
                limit,
                estimate,
                interval,
                verdict: target.judge(&interval, limit),
            }
        })
        .collect();
    let verdict = Verdict::of_layout(&checks);
    LayoutEvaluation {
        layout: layout.into(),
        containers,
        seed: Some(0),
        theta: None,
        race: None,
        shifts: 2000,
        state: EvaluationState::Finished {
            assessment: Assessment {
                shifts: 2000,
                level: 0.99,
                checks,
                verdict,
            },
        },
    }
}

#[test]
fn sizing_walks_up_until_a_layout_fails_or_stays_undecided_and_says_which() {
    let pass = |layout, n| layout_evaluation(layout, n, &[(Target::Overflow, 0.01, 0.005, 0.02)]);
    let all_pass = [pass("7b1p", 7), pass("9b1p", 9), pass("12b1p", 12)];
    let verdict = recommend_size(&all_pass.iter().collect::<Vec<_>>());
    assert_eq!(
        verdict.largest_text(),
        "at least 12 (every studied layout passes)"
    );
    assert_eq!(verdict.stop_text(), "none within the studied layouts");
    // The binding target at N = 12: overflow, estimate 1%, upper bound 2% of 5%.
    assert_eq!(
        verdict.margin_text(),
        "overflow in 1.0% of shifts (at most 2.0% at 99.0% confidence; limit 5.0%)"
    );

    let undecided = layout_evaluation("11b1p", 11, &[(Target::Overflow, 0.048, 0.031, 0.068)]);
    let stops = [pass("7b1p", 7), undecided, pass("12b1p", 12)];
    let verdict = recommend_size(&stops.iter().collect::<Vec<_>>());
    assert_eq!(verdict.largest, Some(7));
    assert_eq!(verdict.largest_text(), "7 (7b1p)");
    assert_eq!(
        verdict.stop_text(),
        "too close to call at 11 (11b1p): overflow 0.031–0.068 around 0.050 after 2000 shifts"
    );

    let fails = layout_evaluation(
        "7b1p",
        7,
        &[
            (Target::Overflow, 0.2, 0.1, 0.3),
            (Target::Throughput, 120.0, 110.0, 130.0),
        ],
    );
    let verdict = recommend_size(&[&fails]);
    assert_eq!(verdict.largest_text(), "none (fails at 7)");
    assert_eq!(
        verdict.stop_text(),
        "fails at 7 (7b1p): overflow 0.100–0.300 above limit 0.050, throughput 110.0–130.0 below limit 140.0 after 2000 shifts"
    );
    assert_eq!(recommend_size(&[]).largest_text(), "no data");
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
fn the_published_protocol_picks_the_lowest_cv_and_best_and_median_seeds() {
    // ppo-cl+cm on one layout: θ = 0.1 has collisions 10, 30 / 11, 29 /
    // 12, 31 (CV ≈ 53%), θ = 0.3 has 20, 22 / 18, 20 / 40, 42 (CV ≈ 42%);
    // seed means at θ = 0.3: 21, 19, 41.
    let layout = ("8b1p", 8);
    let mut episodes = Vec::new();
    let mut add = |theta: f64, seed: u64, collisions: [f64; 2]| {
        for (rollout, c) in collisions.into_iter().enumerate() {
            let cell = tuning_key(layout, SweepAgent::PpoClCm, Some(theta), seed);
            let index = seed * 2 + rollout as u64;
            episodes.push(episode(cell, rollout, index, |m| match m {
                Metric::Collisions => c,
                Metric::Empties | Metric::Volume | Metric::PressHours => 1.0,
                _ => 0.0,
            }));
        }
    };
    add(0.1, 0, [10.0, 30.0]);
    add(0.1, 1, [11.0, 29.0]);
    add(0.1, 2, [12.0, 31.0]);
    add(0.3, 0, [20.0, 22.0]);
    add(0.3, 1, [18.0, 20.0]);
    add(0.3, 2, [40.0, 42.0]);
    let grid = Grid {
        layouts: vec![("8b1p".into(), 8)],
        variants: vec!["nominal".into()],
        agents: vec![SweepAgent::PpoClCm],
        thetas: THETAS.to_vec(),
        seeds: SEEDS,
        training_budget: None,
        growth: None,
        headroom: None,
    };
    let analysis = Analysis::new(&scenario(), &grid, &episodes, &[], None);
    let variant = &analysis.variants[0];
    assert_eq!(variant.configs.len(), 2);
    let star = variant
        .protocol("8b1p", SweepAgent::PpoClCm)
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
    assert_eq!((analysis.cells, analysis.episodes), (6, 12));
    // Tuning is complete; no evaluation shift is stored yet.
    assert_eq!(analysis.completeness.tuning_cells, 6);
    assert!(!analysis.completeness.is_complete());
    assert!(variant.reported("8b1p", SweepAgent::PpoClCm).is_none());
}

/// The reference lines' colour and the charts' average character width
/// in em (`render::chart`), to find the limit labels and their extent.
const REFERENCE_STROKE: &str = "#646464";
const AVG_CHAR_EM: f64 = 0.62;

/// A text element's horizontal extent, from its anchor and an estimate of
/// its width; `None` for rotated text.
fn text_extent(node: &roxmltree::Node) -> Option<(f64, f64)> {
    if node.attribute("transform").is_some() {
        return None;
    }
    let number = |name: &str| node.attribute(name)?.parse::<f64>().ok();
    let (x, px) = (number("x")?, number("font-size")?);
    let width = node.text().unwrap_or("").trim().chars().count() as f64 * px * AVG_CHAR_EM;
    Some(match node.attribute("text-anchor") {
        Some("middle") => (x - width / 2.0, x + width / 2.0),
        Some("end") => (x - width, x),
        _ => (x, x + width),
    })
}

#[test]
fn charts_draw_each_targets_limit_with_its_label_in_the_margin_and_no_text_is_cut() {
    let results = synthetic_results(&["nominal"]);
    let dir = tempfile::tempdir().unwrap();
    write_report(&results, dir.path(), &ReportOptions::default()).unwrap();
    let limits = [
        ("safety.svg", "safety-limit violations (%) ≤ 5.00"),
        (
            "collisions.svg",
            "collision steps ≤ 120.0 (2.000 h of queueing)",
        ),
        ("sizing.svg", "≤ 0.050 ≤ 5.00 ≤ 120.0"),
        ("threshold-12b1p.svg", "≤ 120.0 ≤ 0.050 ≤ 5.00"),
    ];
    for (name, label) in limits {
        let svg = std::fs::read_to_string(dir.path().join(name)).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let dashes: Vec<(f64, f64)> = doc
            .descendants()
            .filter(|n| {
                n.has_tag_name("polyline") && n.attribute("stroke") == Some(REFERENCE_STROKE)
            })
            .flat_map(|n| {
                n.attribute("points")
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse::<f64>().unwrap(), y.parse::<f64>().unwrap())
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        assert!(dashes.len() > 10, "{name} draws no dashed limit line");
        let labels: Vec<roxmltree::Node> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text") && n.attribute("fill") == Some(REFERENCE_STROKE))
            .collect();
        let words: Vec<&str> = labels.iter().map(|n| n.text().unwrap().trim()).collect();
        assert!(words.join(" ").contains(label), "{name}: {words:?}");
        for node in &labels {
            let (left, _) = text_extent(node).unwrap();
            let line_end = dashes
                .iter()
                .map(|p| p.0)
                .filter(|&x| x < left)
                .fold(f64::MIN, f64::max);
            assert!(
                left - line_end <= 12.0,
                "{name}: a label starts at {left}, not just right of a line's end ({line_end})"
            );
        }
    }
    for entry in std::fs::read_dir(dir.path()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "svg") {
            continue;
        }
        let svg = std::fs::read_to_string(&path).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let width: f64 = doc
            .root_element()
            .attribute("width")
            .unwrap()
            .parse()
            .unwrap();
        for node in doc.descendants().filter(|n| n.has_tag_name("text")) {
            if let Some((left, right)) = text_extent(&node) {
                assert!(
                    left >= -1.0 && right <= width + 1.0,
                    "{}: {:?} spans {left:.0}-{right:.0} of 0-{width}",
                    path.display(),
                    node.text()
                );
            }
        }
    }
}

/// The pages the synthetic two-variant report takes: 35 checked by eye with
/// seven agents, 42 once the two planner agents joined, 49 with the
/// override's paired effect, 47 with the press's busy and free hours in one
/// table (the idle-hours chart gave way to utilisation).
const SYNTHETIC_PDF_PAGES: usize = 48;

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
    let summary = write_report(&results, first.path(), &ReportOptions::default()).unwrap();
    write_report(&results, second.path(), &ReportOptions::default()).unwrap();
    write_report(&shuffled, third.path(), &ReportOptions::default()).unwrap();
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
fn traces_cover_the_whole_shift_or_the_steps_asked_for() {
    let results = synthetic_results(&["nominal"]);
    let dir = tempfile::tempdir().unwrap();
    let trace_ticks = |options: &ReportOptions| {
        write_report(&results, dir.path(), options).unwrap();
        let svg = std::fs::read_to_string(dir.path().join("trace-greedy-high.svg")).unwrap();
        let texts = svg_texts(&svg);
        let title = svg_title(&svg);
        assert!(title.starts_with("Volume trace"), "{title}");
        // The x axis: the tick labels below the plot are the step numbers.
        let ticks: Vec<f64> = texts.iter().filter_map(|t| t.parse().ok()).collect();
        (title, ticks)
    };
    let (title, ticks) = trace_ticks(&ReportOptions::default());
    assert!(!title.contains("steps"), "{title}");
    let last = ticks.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        last >= 500.0,
        "the whole shift of {STEPS} steps: ticks {ticks:?}"
    );
    let window = ReportOptions {
        trace_steps: Some((101, 220)),
        ..ReportOptions::default()
    };
    let (title, ticks) = trace_ticks(&window);
    assert!(
        title.ends_with("steps 101-220 (variant nominal)"),
        "{title}"
    );
    assert!(ticks
        .iter()
        .any(|t| (100.0..=220.0).contains(t) && *t > 100.0));
    assert!(!ticks.contains(&500.0), "{ticks:?}");
    for steps in [(0, 10), (20, 10), (1, STEPS + 1)] {
        let options = ReportOptions {
            trace_steps: Some(steps),
            ..ReportOptions::default()
        };
        let err = write_report(&results, dir.path(), &options)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("must lie within 1-{STEPS}")), "{err}");
    }
}

#[test]
fn every_output_file_has_its_expected_content() {
    let results = synthetic_results(&["nominal", "mu-x1.2"]);
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&results, dir.path(), &ReportOptions::default()).unwrap();
    let files = read_dir(dir.path());
    let text = |name: &str| String::from_utf8(files[name].clone()).unwrap();

    let expected_svgs: [(&str, &[&str]); 8] = [
        (
            "utilisation.svg",
            &[
                "press busy (% of the shift)",
                "layout (NbMp: N containers, M presses)",
                "greedy-high",
                "ppo-cl+cm",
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
                "override threshold θ (collision probability)",
                "CV of collision steps (%)",
                "ppo-cl+cm",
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
                "≤ 0.050",
                "≤ 5.00",
                "≤ 120.0",
                "≤ 50.00",
                "≥ 140.0",
                "≥ 10.0",
                "ppo-cl",
            ],
        ),
        (
            "threshold-12b1p.svg",
            &[
                "override threshold θ (collision probability)",
                "θ* of ppo-cl+cm",
                "≤ 0.050",
                "empties",
            ],
        ),
        (
            "trace-ppo-cl+cm.svg",
            &[
                "higher peak",
                "critical limit",
                "volume − higher peak (volume units)",
                "decision step (60 s each)",
                "other containers, further from capacity",
            ],
        ),
    ];
    // Every axis title names its unit (the needles above include each
    // chart's axis titles).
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
    for (layout, _) in LAYOUTS {
        assert!(files.contains_key(&format!("threshold-{layout}.svg")));
    }
    let analysis = Analysis::of(&results, None);
    let deployed = analysis.variants[0]
        .reported("12b1p", SweepAgent::PpoClCm)
        .unwrap();
    let trace_title = format!(
        "θ* = {:.2}, seed {}, first evaluation shift (variant nominal)",
        deployed.theta.unwrap(),
        deployed.deployed_seed().unwrap()
    );
    assert!(
        svg_title(&text("trace-ppo-cl+cm.svg")).ends_with(&trace_title),
        "the trace of the deployed policy: {trace_title}"
    );
    // 12 containers: the four that came closest to capacity in colour, each
    // named with how close.
    let picked = svg_texts(&text("trace-ppo-cl+cm.svg"))
        .into_iter()
        .filter(|t| t.ends_with("of capacity") || t.ends_with(": overflowed"))
        .count();
    assert_eq!(picked, 4);

    let pdf = &files["report.pdf"];
    assert!(pdf.starts_with(b"%PDF"));
    assert_eq!(page_count(pdf), SYNTHETIC_PDF_PAGES);

    let markdown = text("report.md");
    for heading in [
        "# Sweep report: paper",
        "## Summary: how many containers the presses serve",
        "## Sizing recommendation",
        "## Variant nominal (main)",
        "## Variant mu-x1.2",
        "### Controllers to install on evaluation shifts",
        "### Throughput and press time",
        "### Threshold study on tuning shifts",
        "### Sample volume traces",
        "## Appendix: variant nominal in full",
        "## Appendix: variant mu-x1.2 in full",
        "### Sizing evaluations per layout",
        "### Typical trained controller on evaluation shifts",
        "### Peak hits and actions per container",
        "### Throughput and press time: every layout",
        "### Threshold study: every θ",
        "### Published protocol: best and median seed",
    ] {
        assert!(
            markdown.lines().any(|l| l == heading),
            "report.md lacks {heading:?}"
        );
    }
    // The body (every variant's charts and deployed policies) comes before
    // the appendix, which holds the per-layout, per-θ and per-seed tables.
    let appendix_at = markdown.find("## Appendix").unwrap();
    assert!(markdown.find("## Variant mu-x1.2").unwrap() < appendix_at);
    for detail in [
        "### Sizing evaluations per layout",
        "### Threshold study: every θ",
        "### Published protocol: best and median seed",
    ] {
        assert!(
            markdown.find(detail).unwrap() > appendix_at,
            "{detail} in the body"
        );
    }
    // Page 1 answers the question before anything else.
    let summary_at = markdown.find("## Summary").unwrap();
    assert!(summary_at < markdown.find("## Sizing recommendation").unwrap());
    assert!(!markdown.contains("Warning: incomplete"));
    for answer in &summary.sizing {
        let row = format!(
            "| {} | {} | {} | {} | {} | {} | {} |",
            answer.variant,
            answer.agent,
            answer.answer.label(),
            answer.verdict.largest_text(),
            answer.verdict.kind_text(),
            answer.verdict.margin_text(),
            answer.verdict.stop_text()
        );
        assert!(markdown.contains(&row), "sizing row {row}");
    }
    // Per variant: 4 rules and 2 planners with one answer, 3 learned agents with two.
    assert_eq!(summary.sizing.len(), 2 * (4 + 2 + 3 * 2));
    let naive = summary
        .sizing
        .iter()
        .find(|a| a.agent == SweepAgent::NaivePpo)
        .unwrap();
    assert_eq!(
        naive.verdict.largest_text(),
        "none (fails at 7)",
        "no higher-peak bale fails the bale-quality target"
    );
    assert!(markdown.contains("![") && markdown.contains("(utilisation.svg)"));
    // Units a plant engineer reads: hours, the volume unit, bales.
    for text in [
        "Evaluation: fresh shifts of 10.00 h (600 steps of 60 s)",
        "volumes in volume units",
        "target: collision steps ≤ 120.0 (2.000 h of queueing)",
        "| press busy (hours per press) |",
        "| press free (hours per press) |",
        "| collision queueing (hours) |",
        "| volume per shift (volume units) |",
        "| throughput (volume units per press-hour) |",
        "| bales per shift |",
        "| bales per press-hour |",
    ] {
        assert!(
            markdown.contains(text) || markdown.replace("\n", " ").contains(text),
            "report.md lacks {text:?}"
        );
    }
    // Whether the policies' returns had converged, before the sizing answer.
    let training_at = markdown.find("### Training of the policies").unwrap();
    assert!(training_at < markdown.find("## Sizing recommendation").unwrap());
    assert!(markdown.contains(
        "| 7b1p | ppo-cl | 3 | 12000000 | 40.0 ± 1.5 | 0.3 [-1.0, 1.5] | levelled off |"
    ));
    assert!(markdown.contains("| 7b1p | naive-ppo | 3 | 12000000 | n/a | n/a | no curve |"));

    let cells = text("cells.csv");
    assert!(
        cells.starts_with("variant,stage,layout,containers,agent,theta,seed,rollouts,steps,idle,")
    );
    // Tuning per variant: 3 layouts × (2 learned agents × 3 seeds, ppo-cl+cm
    // at 2 θ × 3 seeds, 3 rules once, 3 rules under the override at 2 θ).
    assert_eq!(
        cells.lines().filter(|l| l.contains(",tuning,")).count(),
        2 * 3 * (2 * 3 + 2 * 3 + 3 + 3 * 2)
    );
    let summary_csv = text("summary.csv");
    // Per variant: 39 tuning configurations, and per layout 12 answers.
    assert_eq!(summary_csv.lines().count(), 1 + 2 * (39 + 3 * 12));
    assert!(summary_csv
        .lines()
        .next()
        .unwrap()
        .contains(",collisions_estimate,collisions_mean,"));

    let json: serde_json::Value = serde_json::from_str(&text("summary.json")).unwrap();
    // No [costs] table: no costs anywhere, and one press has no table of its own.
    assert!(json.get("costs").is_none() && !files.contains_key("costs.csv"));
    assert!(!markdown.contains("### Costs") && !markdown.contains("### Press time per press"));
    assert_eq!(json["summary"].as_array().unwrap().len(), 2 * 75);
    assert_eq!(json["theta_star"].as_array().unwrap().len(), 2 * 3 * 4);
    let mut ranges = 0;
    for entry in json["theta_star"].as_array().unwrap() {
        let Some(alike) = entry["alike"].as_array() else {
            continue;
        };
        ranges += 1;
        let theta = entry["theta"].as_f64().unwrap();
        let (lo, hi) = (alike[0].as_f64().unwrap(), alike[1].as_f64().unwrap());
        assert!(
            lo <= theta && theta <= hi,
            "θ* inside its alike run: {entry}"
        );
        assert!(THETAS.contains(&lo) && THETAS.contains(&hi), "{entry}");
        assert!(entry["alike_shifts"].as_u64().unwrap() > 0, "{entry}");
    }
    assert!(ranges > 0, "no θ* has its alike run");
    assert_eq!(json["sizing"].as_array().unwrap().len(), 2 * 12);
    assert_eq!(json["completeness"]["evaluations_expected"], 2 * 36);
}

#[test]
fn an_incomplete_store_is_flagged_and_its_gaps_are_undecided() {
    let mut results = synthetic_results(&["nominal"]);
    // A killed run: ppo-cl's evaluation on 12b1p never ran, and one tuning
    // cell of greedy-dual on 9b1p is missing.
    results.episodes.retain(|e| {
        let cell = &e.cell;
        let ppo_cl_evaluation = cell.layout == "12b1p"
            && cell.agent == SweepAgent::PpoCl
            && Answer::of(cell.stage).is_some();
        let greedy_tuning = cell.layout == "9b1p"
            && cell.agent == SweepAgent::GreedyDual
            && cell.stage == Stage::Tuning
            && cell.seed == 0;
        !(ppo_cl_evaluation || greedy_tuning)
    });
    let dir = tempfile::tempdir().unwrap();
    let flag = "incomplete: 62 of 63 tuning cells; 33 of 36 sizing evaluations finished";
    let refusal = write_report(&results, dir.path(), &ReportOptions::default()).unwrap_err();
    assert!(refusal.to_string().contains(flag), "{refusal}");
    assert!(refusal.to_string().contains("--incomplete"), "{refusal}");
    assert!(
        read_dir(dir.path()).is_empty(),
        "a refused report writes nothing"
    );
    let summary = write_report(&results, dir.path(), &marked()).unwrap();
    assert_eq!(summary.completeness.text(), flag);
    let markdown = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        markdown.contains(&format!("## Warning: {flag}")),
        "{markdown}"
    );
    assert!(markdown.contains("tuning incomplete (1 cells missing)"));
    assert!(markdown.contains("evaluation unfinished"));
    let analysis = Analysis::of(&results, None);
    let variant = &analysis.variants[0];
    for answer in [Answer::Deployed, Answer::Population] {
        let sizing = variant.sizing_of(SweepAgent::PpoCl, answer).unwrap();
        let at_12 = sizing
            .evaluations
            .iter()
            .find(|e| e.layout == "12b1p")
            .unwrap();
        assert_eq!(at_12.state, EvaluationState::Unfinished { shifts: 0 });
        assert!(sizing.verdict.largest.is_none_or(|n| n < 12));
    }
    let greedy = variant
        .sizing_of(SweepAgent::GreedyDual, Answer::Deployed)
        .unwrap();
    let at_9 = greedy
        .evaluations
        .iter()
        .find(|e| e.layout == "9b1p")
        .unwrap();
    assert_eq!(at_9.state, EvaluationState::Untuned { missing_cells: 1 });
    assert!(greedy.verdict.largest.is_none_or(|n| n < 9));
}

#[test]
fn a_partial_sweep_still_makes_a_report() {
    // One layout, one rule-based agent, one tuning seed of one rollout.
    let scenario = scenario();
    let cell = tuning_key(("7b1p", 7), SweepAgent::GreedyHigh, None, 0);
    let mut rng = seeded(1);
    let metrics = synthetic_metrics(&cell, &mut rng);
    let grid = Grid {
        layouts: vec![("7b1p".into(), 7)],
        variants: vec!["nominal".into()],
        agents: vec![SweepAgent::GreedyHigh],
        thetas: THETAS.to_vec(),
        seeds: 1,
        training_budget: None,
        growth: None,
        headroom: None,
    };
    let results = SweepResults {
        scenario,
        grid: grid.clone(),
        episodes: vec![episode(cell, 0, 0, metrics)],
        traces: Vec::new(),
        training: Vec::new(),
        growth_missing: Vec::new(),
        theta_by_hour: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&results, dir.path(), &marked()).unwrap();
    let files = read_dir(dir.path());
    assert!(!files.contains_key("cv_theta.svg"));
    let markdown = String::from_utf8(files["report.md"].clone()).unwrap();
    assert!(markdown.contains("No results for ppo-cl, ppo-cl+cm in this variant."));
    assert!(markdown.contains("No override agent in this variant."));
    assert!(markdown.contains("No trace was stored for this variant."));
    assert_eq!(summary.sizing.len(), 1);
    assert_eq!(
        summary.sizing[0].verdict.largest_text(),
        "too close to call at 7"
    );
    assert!(page_count(&files["report.pdf"]) >= 1);

    let empty = SweepResults {
        scenario: results.scenario.clone(),
        grid,
        episodes: Vec::new(),
        traces: Vec::new(),
        training: Vec::new(),
        growth_missing: Vec::new(),
        theta_by_hour: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&empty, dir.path(), &marked()).unwrap();
    assert!(summary
        .completeness
        .text()
        .starts_with("incomplete: 0 of 1 tuning cells"));
    let markdown = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(markdown.contains("nothing to report"));
    assert!(markdown.contains("## Warning: incomplete"));
}

#[test]
fn intervals_of_quantities_that_cannot_be_negative_stop_at_zero() {
    let cell = |seed| CellKey {
        stage: Stage::Deployed(0),
        ..tuning_key(LAYOUTS[0], SweepAgent::GreedyHigh, None, seed)
    };
    // Collision steps 0, 0, 0, 4: the t interval of the mean reaches below 0.
    let records: Vec<EpisodeRecord> = [0.0, 0.0, 0.0, 4.0]
        .iter()
        .enumerate()
        .map(|(i, &collisions)| {
            episode(cell(0), i, i as u64, |m| {
                if m == Metric::Collisions {
                    collisions
                } else {
                    1.0
                }
            })
        })
        .collect();
    let shifts: Vec<&EpisodeRecord> = records.iter().collect();
    let raw = bunkerlab::stats::t_interval(&[0.0, 0.0, 0.0, 4.0], 0.95);
    assert!(raw.lo < 0.0, "{raw:?}");
    let (estimate, ci) = figure(
        Metric::Collisions,
        &shifts,
        bunkerlab::scenario::RateInterval::Wilson,
        100,
        1,
    );
    assert_eq!(estimate, 1.0);
    assert_eq!(ci.lo, 0.0);
    assert_eq!(ci.hi, raw.hi);
}

#[test]
fn bales_per_press_hour_are_pooled_over_shifts_like_throughput() {
    let cell = CellKey {
        stage: Stage::Deployed(0),
        ..tuning_key(LAYOUTS[0], SweepAgent::GreedyHigh, None, 0)
    };
    // 10 bales in 1 press-hour and 30 in 2: pooled 40 / 3, not the mean
    // of the shifts' ratios, (10 + 15) / 2.
    let records: Vec<EpisodeRecord> = [(10.0, 1.0), (30.0, 2.0)]
        .iter()
        .enumerate()
        .map(|(i, &(bales, hours))| {
            episode(cell.clone(), i, i as u64, |m| match m {
                Metric::Bales => bales,
                Metric::PressHours => hours,
                Metric::BaleThroughput => bales / hours,
                _ => 1.0,
            })
        })
        .collect();
    let shifts: Vec<&EpisodeRecord> = records.iter().collect();
    let (estimate, ci) = figure(
        Metric::BaleThroughput,
        &shifts,
        bunkerlab::scenario::RateInterval::Wilson,
        200,
        1,
    );
    assert!((estimate - 40.0 / 3.0).abs() < 1e-12, "{estimate}");
    // A bootstrap over the two shifts: every resample's pooled ratio lies
    // between the shifts' own, 10 and 15.
    assert!(
        10.0 <= ci.lo && ci.lo <= estimate && estimate <= ci.hi && ci.hi <= 15.0,
        "{ci:?}"
    );
}

/// The one-press study's answers stand beside the two-press study's, each
/// as its own report gives it, with the ratio of containers per press.
#[test]
fn another_studys_answers_stand_beside_this_ones_with_the_ratio_per_press() {
    // An overflow target the synthetic figures meet at up to 9 containers
    // per press (their overflow rate is (n − 8)/8) and miss at 12.
    let mut lenient = scenario();
    lenient.file.sizing.max_overflow_rate = 0.3;
    let one = synthetic_results_on(lenient.clone(), &LAYOUTS, &["nominal"]);
    let two = synthetic_results_on(lenient, &TWO_PRESS_LAYOUTS, &["nominal"]);
    let (one_dir, two_dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let one_summary = write_report(&one, one_dir.path(), &ReportOptions::default()).unwrap();
    let beside = BesideStudy {
        label: "reports/paper".into(),
        results: one,
    };
    let options = ReportOptions {
        beside: Some(&beside),
        ..ReportOptions::default()
    };
    let two_summary = write_report(&two, two_dir.path(), &options).unwrap();

    let markdown = std::fs::read_to_string(two_dir.path().join("report.md")).unwrap();
    assert!(markdown.contains("How many containers can two presses serve (variant nominal)?"));
    let beside_at = markdown
        .find("### Sizing answers: beside reports/paper")
        .unwrap();
    // After this study's overview (which describes its summary, not the
    // other study), before the training section.
    assert!(markdown.find("- Scenario: ").unwrap() < beside_at);
    assert!(beside_at < markdown.find("### Training of the policies").unwrap());
    let one_markdown = std::fs::read_to_string(one_dir.path().join("report.md")).unwrap();
    assert!(one_markdown.contains("How many containers can one press serve"));
    assert!(
        !one_markdown.contains("beside"),
        "no other study unless asked"
    );

    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(two_dir.path().join("summary.json")).unwrap())
            .unwrap();
    let rows = json["beside"]["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        two_summary.sizing.len(),
        "one row per agent and answer"
    );
    let answer_of = |sizing: &[SizingAnswer], row: &serde_json::Value| {
        sizing
            .iter()
            .find(|s| s.agent.name() == row["agent"] && s.answer.name() == row["answer"])
            .unwrap()
            .verdict
            .clone()
    };
    let mut exact_ratios = 0;
    for row in rows {
        let here = answer_of(&two_summary.sizing, row);
        let there = answer_of(&one_summary.sizing, row);
        assert_eq!(row["here"]["text"], here.largest_text().as_str());
        assert_eq!(row["there"]["text"], there.largest_text().as_str());
        let passes_everywhere =
            |v: &bunkerlab::decision::SizingVerdict| v.largest.is_some() && v.stop.is_none();
        let ratio = &row["per_press_ratio"];
        match (here.largest, there.largest) {
            (Some(n2), Some(n1)) if !(passes_everywhere(&here) && passes_everywhere(&there)) => {
                assert_eq!(row["here"]["presses"], 2);
                assert_eq!(row["there"]["presses"], 1);
                let expected = (n2 as f64 / 2.0) / n1 as f64;
                assert!((ratio["value"].as_f64().unwrap() - expected).abs() < 1e-12);
                let bound = match (passes_everywhere(&here), passes_everywhere(&there)) {
                    (false, false) => "exact",
                    (true, false) => "at_least",
                    _ => "at_most",
                };
                assert_eq!(ratio["bound"], bound, "{row}");
                exact_ratios += usize::from(bound == "exact");
            }
            _ => assert!(ratio.is_null(), "{row}"),
        }
    }
    assert!(
        exact_ratios > 0,
        "the synthetic studies give some exact ratios: {rows:?}"
    );
}

#[test]
fn an_incomplete_study_is_not_shown_beside_a_report() {
    let mut partial = synthetic_results(&["nominal"]);
    partial.episodes.retain(|e| e.cell.stage == Stage::Tuning);
    let beside = BesideStudy {
        label: "half-done".into(),
        results: partial,
    };
    let options = ReportOptions {
        beside: Some(&beside),
        ..ReportOptions::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let error = write_report(&synthetic_results(&["nominal"]), dir.path(), &options).unwrap_err();
    let text = format!("{error:#}");
    assert!(
        text.contains("half-done: the store holds part of its grid")
            && text.contains("finish its sweep"),
        "{text}"
    );
}

/// A study of layouts with one press and with two draws a decision grid
/// per press count, each cell as the sizing evaluation says; beside a
/// one-press study, the same containers with two presses stand beside the
/// same containers with one, each with its own study's verdict.
#[test]
fn press_counts_get_their_own_grid_and_the_same_containers_stand_beside_each_other() {
    let mut lenient = scenario();
    lenient.file.sizing.max_overflow_rate = 0.3;
    let one = synthetic_results_on(lenient.clone(), &LAYOUTS, &["nominal"]);
    let mixed_layouts = [("9b1p", 9), ("12b2p", 12), ("24b2p", 24)];
    let mixed = synthetic_results_on(lenient, &mixed_layouts, &["nominal"]);
    let dir = tempfile::tempdir().unwrap();
    let beside = BesideStudy {
        label: "reports/paper".into(),
        results: one.clone(),
    };
    let options = ReportOptions {
        beside: Some(&beside),
        ..ReportOptions::default()
    };
    write_report(&mixed, dir.path(), &options).unwrap();
    let (mixed_analysis, one_analysis) = (Analysis::of(&mixed, None), Analysis::of(&one, None));
    let verdict_on = |analysis: &Analysis, agent: &str, layout: &str| {
        let sizing = analysis.variants[0]
            .sizing
            .iter()
            .find(|s| s.agent.name() == agent && s.answer == Answer::Deployed)
            .unwrap();
        let evaluation = sizing.evaluations.iter().find(|e| e.layout == layout);
        evaluation.unwrap().state.verdict()
    };
    assert!(!dir.path().join("decision.svg").exists());
    for (file, layouts) in [
        ("decision-1p.svg", &mixed_layouts[..1]),
        ("decision-2p.svg", &mixed_layouts[1..]),
    ] {
        let grid = std::fs::read_to_string(dir.path().join(file)).unwrap();
        let agents = &mixed.grid.agents;
        assert_eq!(
            grid.matches("<g class=\"cell\"").count(),
            agents.len() * layouts.len(),
            "{file}"
        );
        for agent in agents {
            for (layout, _) in layouts {
                let mark = match verdict_on(&mixed_analysis, agent.name(), layout) {
                    Verdict::Pass => "pass",
                    Verdict::Fail => "fail",
                    Verdict::Undecided => "too close",
                };
                let cell =
                    format!("data-agent=\"{agent}\" data-layout=\"{layout}\" data-mark=\"{mark}\"");
                assert!(grid.contains(&cell), "{cell} in {file}");
            }
        }
    }

    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    let rows = json["beside"]["same_containers"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        one.grid.agents.len(),
        "12b2p here, 12b1p there: {rows:?}"
    );
    let as_json = |verdict: Verdict| serde_json::to_value(verdict).unwrap();
    for row in rows {
        let agent = row["agent"].as_str().unwrap();
        assert_eq!(row["containers"], 12);
        assert_eq!(row["here"][0], "12b2p");
        assert_eq!(row["there"][0], "12b1p");
        assert_eq!(
            row["here"][1],
            as_json(verdict_on(&mixed_analysis, agent, "12b2p"))
        );
        assert_eq!(
            row["there"][1],
            as_json(verdict_on(&one_analysis, agent, "12b1p"))
        );
    }
    let markdown = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(markdown.contains("#### The same containers here and in reports/paper"));
}
