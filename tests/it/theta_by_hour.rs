//! θ by hour (docs/theta-by-hour.md): a schedule of equal blocks is
//! today's constant θ, byte for byte; each step takes the θ of the hour it
//! begins in; bad keys and flags are refused by name; the study command
//! writes its report and its tuning never ends worse than its start.

use std::sync::Arc;

use bunkerlab::agent::{Baseline, CollisionOverride, OverrideSettings, Policy, ThetaSchedule};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::collision::CollisionModel;
use bunkerlab::evaluate::Evaluation;
use bunkerlab::metrics::EpisodeMetrics;
use bunkerlab::scenario::{RiskScore, Scenario, ThetaBlocks, EMBEDDED_SCENARIO};
use bunkerlab::sim::Env;

use crate::common::{
    bunkerlab_in, ok, paper_evaluation, refused, repo, rule_study_edits, scenario_dir,
};

fn evaluation() -> (Scenario, Evaluation) {
    (Scenario::embedded(), paper_evaluation("7b1p", 11))
}

/// greedy-dual under the committed 7b1p collision model, at one θ or by hour.
fn greedy_dual_cm(
    scenario: &Scenario,
    evaluation: &Evaluation,
    theta: f64,
    schedule: Option<ThetaSchedule>,
) -> CollisionOverride {
    let facility = scenario.facility(&evaluation.layout);
    let model = CollisionModel::load_for(&repo("models/cm-7b1p.json"), &facility).unwrap();
    CollisionOverride::new(
        Box::new(Baseline::new(BaselineKind::GreedyDual)),
        Arc::new(model),
        OverrideSettings::new(theta, 1.0, RiskScore::Max).unwrap(),
    )
    .with_schedule(schedule.map(Arc::new))
}

/// Every step of episode `index`: (step, action, overridden).
fn steps(
    evaluation: &Evaluation,
    policy: &mut dyn Policy,
    index: u64,
) -> Vec<(usize, usize, bool)> {
    let mut env = Env::new(evaluation.layout.clone(), evaluation.config.clone());
    env.reset(evaluation.episode_seed(index));
    policy.begin_episode(evaluation.policy_seed(index));
    let mut out = Vec::new();
    loop {
        let t = env.t();
        let action = policy.act(&env);
        out.push((t, action, policy.last_overridden()));
        if env.step(action).done() {
            return out;
        }
    }
}

fn json(episodes: &[EpisodeMetrics]) -> String {
    serde_json::to_string(episodes).unwrap()
}

#[test]
fn a_schedule_of_equal_blocks_reproduces_the_constant_theta_byte_for_byte() {
    let (scenario, evaluation) = evaluation();
    let blocks = ThetaBlocks::new(&[0.0, 3.0, 5.0, 10.0], 10).unwrap();
    for theta in [0.1, 0.3] {
        let constant = greedy_dual_cm(&scenario, &evaluation, theta, None);
        let uniform = ThetaSchedule::uniform(blocks.clone(), theta).unwrap();
        let scheduled = greedy_dual_cm(&scenario, &evaluation, theta, Some(uniform));
        let a = evaluation.run(&constant, 0..24);
        let b = evaluation.run(&scheduled, 0..24);
        assert_eq!(json(&a), json(&b), "θ = {theta}");
        let overrides: usize = a.iter().map(|m| m.overrides).sum();
        assert!(
            overrides > 24,
            "the override acts at θ = {theta}: {overrides}"
        );
        for index in 0..3 {
            assert_eq!(
                steps(&evaluation, &mut constant.clone(), index),
                steps(&evaluation, &mut scheduled.clone(), index)
            );
        }
    }
}

#[test]
fn each_step_takes_the_theta_of_the_hour_it_begins_in() {
    let (scenario, evaluation) = evaluation();
    // θ = 0.1 for hours 0-3, then 1 (the override never fires) to the end.
    let schedule = ThetaSchedule::parse("0-3:0.1,3-10:1", 10).unwrap();
    assert_eq!(schedule.theta_at(179, 60.0), 0.1);
    assert_eq!(schedule.theta_at(180, 60.0), 1.0);
    assert_eq!(schedule.to_string(), "0-3:0.1,3-10:1");
    let mut scheduled = greedy_dual_cm(&scenario, &evaluation, 0.1, Some(schedule));
    let mut constant = greedy_dual_cm(&scenario, &evaluation, 0.1, None);
    let (mut early, mut late_constant) = (0, 0);
    for index in 0..6 {
        let by_hour = steps(&evaluation, &mut scheduled, index);
        let flat = steps(&evaluation, &mut constant, index);
        // The same decisions up to the block's edge at step 180 (3 h of 60 s)...
        assert_eq!(by_hour[..180], flat[..180], "episode {index}");
        early += by_hour[..180].iter().filter(|s| s.2).count();
        // ... and from there on no override at all.
        assert!(by_hour[180..].iter().all(|s| !s.2), "episode {index}");
        late_constant += flat[180..].iter().filter(|s| s.2).count();
    }
    assert!(early > 0 && late_constant > 0, "{early} {late_constant}");
}

fn scenario_message(text: &str) -> String {
    match Scenario::from_texts(
        "bad.toml",
        text,
        "roster.toml",
        bunkerlab::scenario::EMBEDDED_ROSTER,
    ) {
        Ok(_) => panic!("a bad scenario was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_theta_block_settings_are_refused_naming_the_key() {
    let with = |lines: &str| {
        EMBEDDED_SCENARIO.replacen("risk = \"max\"", &format!("risk = \"max\"\n{lines}"), 1)
    };
    let message = scenario_message(&with(
        "theta_blocks_hours = [0, 5, 4, 10]\ntheta_block_tolerance = -1.0",
    ));
    for expected in [
        "bad.toml: `collision.theta_blocks_hours` = [0.0, 5.0, 4.0, 10.0]: must list bounds in strictly increasing order",
        "bad.toml: `collision.theta_block_tolerance` = -1: must be a finite number >= 0",
    ] {
        assert!(message.contains(expected), "{expected} not in {message}");
    }
    let short = scenario_message(&with("theta_blocks_hours = [0, 4, 8]"));
    assert!(
        short.contains("must list the last bound at the shift's end, hour 10 (episode.steps × episode.dt), not 8"),
        "{short}"
    );
    let half = scenario_message(&with("theta_blocks_hours = [0, 4.5, 10]"));
    assert!(half.contains("whole hours >= 0, not 4.5"), "{half}");
    // Valid bounds are the blocks of every variant; without them the
    // blocks follow each variant's inflow profile.
    let given = Scenario::from_texts(
        "s.toml",
        &with("theta_blocks_hours = [0, 4, 5, 10]"),
        "roster.toml",
        bunkerlab::scenario::EMBEDDED_ROSTER,
    )
    .unwrap();
    let nominal = given.variant(None).unwrap();
    assert_eq!(given.theta_blocks(&nominal).bounds(), &[0, 4, 5, 10]);
    let plant = Scenario::load(&repo("scenarios/example-plant/plant-study.toml")).unwrap();
    let daily = plant.variant(Some("daily")).unwrap();
    assert_eq!(plant.theta_blocks(&daily).bounds(), &[0, 1, 4, 5, 9, 10]);
    let flat = plant.variant(Some("nominal")).unwrap();
    assert_eq!(plant.theta_blocks(&flat).bounds(), &[0, 10]);
}

#[test]
fn bad_sweep_theta_by_hour_settings_are_refused_naming_the_key() {
    let with =
        |table: &str| EMBEDDED_SCENARIO.replacen("[sizing]", &format!("{table}\n\n[sizing]"), 1);
    let message = scenario_message(&with(
        "[sweep.theta_by_hour]\nagents = [\"greedy-dual\", \"greedy-high+cm\"]\ntuning_shifts = 0\nevaluation_shifts = 100001\npasses = 11",
    ));
    for expected in [
        "bad.toml: `sweep.theta_by_hour.agents[0]` = \"greedy-dual\": must name an override agent (BASE+cm) of sweep.agents",
        "bad.toml: `sweep.theta_by_hour.agents[1]` = \"greedy-high+cm\": must name an override agent (BASE+cm) of sweep.agents",
        "bad.toml: `sweep.theta_by_hour.tuning_shifts` = 0:",
        "bad.toml: `sweep.theta_by_hour.evaluation_shifts` = 100001:",
        "bad.toml: `sweep.theta_by_hour.passes` = 11:",
    ] {
        assert!(message.contains(expected), "{expected} not in {message}");
    }
    let unknown = scenario_message(&with("[sweep.theta_by_hour]\nblocks = 3"));
    assert!(unknown.contains("blocks"), "{unknown}");
}

/// The quick rule study on 7b1p with greedy-dual and greedy-dual+cm, no headroom,
/// a daily profile, and θ by hour on small budgets.
fn daily_study() -> tempfile::TempDir {
    let mut edits = rule_study_edits(r#""7b1p""#, 40);
    edits.extend([
        (
            r#"agents = ["greedy-high", "greedy-dual"]"#,
            r#"agents = ["greedy-dual", "greedy-dual+cm"]"#.to_string(),
        ),
        (
            "[sizing.headroom]\nfrom = 1.0\nto = 2.0\nstep = 0.1\n\
             max_episodes = 300   # a k still open after 300 shifts is too close to call\n",
            String::new(),
        ),
        (
            "name = \"nominal\"\n",
            format!("name = \"nominal\"\ndrift_by_hour = {DAY}\n"),
        ),
        (
            "[sizing]",
            "[sweep.theta_by_hour]\ntuning_shifts = 12\nevaluation_shifts = 30\npasses = 1\n\n[sizing]"
                .to_string(),
        ),
    ]);
    let edits: Vec<(&str, &str)> = edits.iter().map(|(k, v)| (*k, v.as_str())).collect();
    scenario_dir(&edits)
}

const DAY: &str = "[0.9, 1.1, 1.2, 1.2, 0.4, 1.1, 1.2, 1.1, 1.0, 0.8]";

/// `theta-by-hour` on 7b1p of `s.toml` with 12 tuning shifts, 30
/// evaluation shifts and one pass, into `out`.
fn quick_study<'a>(models: &'a str, out: &'a str) -> [&'a str; 15] {
    [
        "theta-by-hour",
        "--scenario",
        "s.toml",
        "--layouts",
        "7b1p",
        "--models",
        models,
        "--tuning-shifts",
        "12",
        "--shifts",
        "30",
        "--passes",
        "1",
        "--out",
        out,
    ]
}

fn json_file(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_sweep_runs_theta_by_hour_as_the_command_does_stores_it_and_reports_it() {
    let dir = daily_study();
    let models = repo("models");
    let models = models.to_str().unwrap();
    let sweep = ["sweep", "s.toml", "--models", models, "--out", "study"];
    let first = ok(bunkerlab_in(dir.path(), &sweep));
    assert!(first.contains("and 1 θ-by-hour studies"), "{first}");
    let study = dir.path().join("study");
    let summary = json_file(&study.join("summary.json"));
    let stored = &summary["theta_by_hour"][0];
    assert_eq!(summary["theta_by_hour"].as_array().unwrap().len(), 1);
    assert_eq!(stored["blocks"], serde_json::json!([0, 1, 4, 5, 9, 10]));
    // The command on the same settings: the sweep's tuning shifts, the
    // same study, figure for figure.
    ok(bunkerlab_in(dir.path(), &quick_study(models, "alone")));
    let alone = json_file(&dir.path().join("alone/summary.json"));
    assert_eq!(stored, &alone["studies"][0]);

    let report = std::fs::read_to_string(study.join("report.md")).unwrap();
    let section = report
        .split("### θ by hour: a threshold that follows the day")
        .nth(1)
        .expect("the report has the θ-by-hour section");
    let verdict = stored["verdict"].as_str().unwrap().replace('_', " ");
    let row = section
        .lines()
        .find(|l| l.starts_with("| 7b1p | greedy-dual+cm |"))
        .expect("a verdict row");
    assert!(
        row.contains(&format!("the schedule {verdict}")) || row.contains("undecided"),
        "{row}"
    );
    assert!(
        report.contains("### θ by hour: every paired figure"),
        "{report}"
    );
    let svg = std::fs::read_to_string(study.join("theta-by-hour.svg")).unwrap();
    assert!(svg.contains("θ schedule"));
    let csv = std::fs::read_to_string(study.join("theta-by-hour.csv")).unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(dir.path().join("alone/differences.csv")).unwrap()
    );

    // A resumed sweep runs no cell and no study again, and reports the same.
    let again = ok(bunkerlab_in(dir.path(), &sweep));
    assert!(again.contains("ran 0 cells, kept"), "{again}");
    assert_eq!(json_file(&study.join("summary.json")), summary);

    // Shards study the groups they run; their merge holds each study once,
    // the one-process run's.
    for k in 0..2 {
        let shard = format!("shard{k}");
        let args = [
            "sweep", "s.toml", "--models", models, "--out", &shard, "--shard",
        ];
        ok(bunkerlab_in(
            dir.path(),
            &[&args[..], &[&format!("{k}/2")]].concat(),
        ));
    }
    ok(bunkerlab_in(
        dir.path(),
        &["merge", "merged", "shard0", "shard1"],
    ));
    let resumed = ok(bunkerlab_in(
        dir.path(),
        &["sweep", "s.toml", "--models", models, "--out", "merged"],
    ));
    assert!(resumed.contains("ran 0 cells, kept"), "{resumed}");
    let merged = json_file(&dir.path().join("merged/summary.json"));
    assert_eq!(merged["theta_by_hour"], summary["theta_by_hour"]);

    // compare puts each study's verdict side by side.
    copy_dir(&study, &dir.path().join("copy"));
    ok(bunkerlab_in(
        dir.path(),
        &["compare", "study", "copy", "--out", "cmp"],
    ));
    let compare = std::fs::read_to_string(dir.path().join("cmp/compare.md")).unwrap();
    let table = compare
        .split("## θ by hour side by side")
        .nth(1)
        .expect("compare has the θ-by-hour table");
    let thetas: Vec<String> = stored["tuning"]["schedule"]["thetas"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| format!("{:.2}", t.as_f64().unwrap()))
        .collect();
    assert!(
        table.contains(&format!("(θ {})", thetas.join(" / "))),
        "{table}"
    );
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        if entry.file_type().unwrap().is_file() {
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    }
}

#[test]
fn bad_theta_by_hour_flags_are_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let model = repo("models/cm-7b1p.json");
    let model = model.to_str().unwrap();
    let simulate = |schedule: &str| {
        bunkerlab_in(
            dir.path(),
            &[
                "simulate",
                "--layout",
                "7b1p",
                "--policy",
                "greedy-dual",
                "--override",
                model,
                "--episodes",
                "1",
                "--theta-by-hour",
                schedule,
            ],
        )
    };
    for (schedule, expected) in [
        (
            "0-4:0.1,5-10:0.2",
            "in --theta-by-hour: `5-10:0.2`: each block starts where the one before ends (hour 4), in order",
        ),
        (
            "4-10:0.1,0-4:0.2",
            "in --theta-by-hour: `0-4:0.2`: each block starts where the one before ends (hour 10), in order",
        ),
        (
            "0-4:1.5,4-10:0.2",
            "in --theta-by-hour: θ = 1.5: each block's threshold must lie in (0, 1]",
        ),
        (
            "0-4:0,4-10:0.2",
            "in --theta-by-hour: θ = 0: each block's threshold must lie in (0, 1]",
        ),
        (
            "0-4:0.1,4-8:0.2",
            "the blocks must have the last bound at the shift's end, hour 10",
        ),
        ("4-10:0.2", "the blocks must have the first bound at hour 0, not 4"),
        ("0-10", "`0-10`: write each block as FROM-TO:θ in whole hours"),
    ] {
        refused(simulate(schedule), expected);
    }
    let table = ok(simulate("0-4:0.1,4-10:0.3"));
    assert!(
        table.starts_with("θ by hour: 0-4:0.1,4-10:0.3\n"),
        "{table}"
    );
    let not_override = bunkerlab_in(dir.path(), &["theta-by-hour", "--agent", "greedy-dual"]);
    refused(
        not_override,
        "--agent greedy-dual: θ by hour needs an override agent (BASE+cm)",
    );
}

#[test]
fn the_study_writes_its_report_and_never_tunes_worse_than_the_constant_theta() {
    let daily = format!("name = \"nominal\"\ndrift_by_hour = {DAY}\n");
    let dir = scenario_dir(&[("name = \"nominal\"\n", &daily)]);
    let models = repo("models");
    let args = quick_study(models.to_str().unwrap(), "out");
    ok(bunkerlab_in(dir.path(), &args));
    let out = dir.path().join("out");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let study = &summary["studies"][0];
    assert_eq!(study["blocks"], serde_json::json!([0, 1, 4, 5, 9, 10]));
    assert_eq!(study["figures"].as_array().unwrap().len(), 6);
    let (start, end) = (&study["tuning"]["constant"], &study["tuning"]["schedule"]);
    let misses = |f: &serde_json::Value| f["misses"].as_u64().unwrap();
    let volume = |f: &serde_json::Value| f["volume"].as_f64().unwrap();
    assert!(misses(end) <= misses(start));
    if misses(end) == 0 && misses(start) == 0 {
        assert!(volume(end) >= volume(start));
    }
    let verdict = study["verdict"].as_str().unwrap();
    assert!(
        ["helps", "does_not_help", "undecided"].contains(&verdict),
        "{verdict}"
    );
    let csv = std::fs::read_to_string(out.join("differences.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "{csv}");
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("nominal,7b1p,7,greedy-dual+cm,collisions,"));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(
        readme.contains("bunkerlab theta-by-hour --scenario s.toml --layouts 7b1p"),
        "{readme}"
    );
    let svg = std::fs::read_to_string(out.join("theta-by-hour.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("θ schedule"));
    // The same command writes the same bytes.
    let first = std::fs::read(out.join("summary.json")).unwrap();
    ok(bunkerlab_in(dir.path(), &args));
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), first);
}
