//! Bad scenario and roster files: each is refused with a message that names
//! the key (and, for parse errors, the line).

use bunkerlab::scenario::{Scenario, ScenarioError, EMBEDDED_ROSTER, EMBEDDED_SCENARIO};

fn load(scenario: &str, roster: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_texts("bad.toml", scenario, "roster.toml", roster)
}

/// The paper scenario with `from` replaced by `to` (which must occur).
fn scenario_with(from: &str, to: &str) -> String {
    assert!(
        EMBEDDED_SCENARIO.contains(from),
        "fixture: `{from}` not in paper.toml"
    );
    EMBEDDED_SCENARIO.replacen(from, to, 1)
}

fn roster_with(from: &str, to: &str) -> String {
    assert!(
        EMBEDDED_ROSTER.contains(from),
        "fixture: `{from}` not in roster.toml"
    );
    EMBEDDED_ROSTER.replacen(from, to, 1)
}

fn message(result: Result<Scenario, ScenarioError>) -> String {
    match result {
        Ok(_) => panic!("a bad scenario was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn invalid_scenario_settings_name_file_key_value_and_rule() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "dt = 60.0",
            "dt = 0.0",
            &["bad.toml", "episode.dt", "= 0", "> 0"],
        ),
        ("dt = 60.0", "dt = -5.0", &["episode.dt", "-5"]),
        (
            "steps = 600",
            "steps = 0",
            &["episode.steps", "from 1 to 100000"],
        ),
        ("max = 30.0", "max = -1.0", &["init.max", ">= 0"]),
        ("w = 2.0", "w = 0.0", &["reward.phase1.w", "> 0"]),
        ("w_lo = 1.0", "w_lo = -1.0", &["reward.phase2.w_lo"]),
        (
            "tolerance = 1.0",
            "tolerance = -0.5",
            &["reward.phase3.tolerance"],
        ),
        ("delta = 1.0", "delta = -1.0", &["collision.delta"]),
        (
            "min_waiting = 1",
            "min_waiting = 0",
            &["collision.min_waiting", "from 1 to 64"],
        ),
        (
            "0.05, 0.1,",
            "1.5, 0.1,",
            &["collision.theta_grid[0]", "1.5", "[0, 1]"],
        ),
        (
            "policy_seeds = 15",
            "policy_seeds = 0",
            &["evaluation.policy_seeds"],
        ),
        ("rollouts = 10", "rollouts = 0", &["evaluation.rollouts"]),
        (
            "race_budget = 640",
            "race_budget = 5",
            &["sweep.race_budget"],
        ),
        (
            "max_per_press = 30",
            "max_per_press = 0",
            &["sizing.max_per_press", "from 1 to 64"],
        ),
        (
            "rollouts = 16 ",
            "rollouts = 0 ",
            &["planner.rollouts", "from 1 to 4096"],
        ),
        (
            "base = \"greedy-dual\"",
            "base = \"ppo-cl\"",
            &["planner.base", "\"ppo-cl\"", "must be a rule-based agent"],
        ),
        (
            "reward_phase = 1 ",
            "reward_phase = 4 ",
            &["planner.reward_phase", "from 1 to 3"],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = -0.1",
            &["planner.collision_penalty", ">= 0"],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = 0.1\nterminal_value = \"far-future\"",
            &[
                "planner.terminal_value",
                "\"far-future\"",
                "must be one of none, next-empty, content",
            ],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = 0.1\nterminal_weight = -1.0",
            &["planner.terminal_weight", "-1", ">= 0"],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = 0.1\nterminal_discount = 1.5",
            &["planner.terminal_discount", "1.5", "(0, 1]"],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = 0.1\nterminal_discount = 0.0",
            &["planner.terminal_discount", "= 0", "(0, 1]"],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = 0.1\ndeviation_margin = -0.05",
            &["planner.deviation_margin", "-0.05", ">= 0"],
        ),
        (
            "collision_penalty = 0.1",
            "collision_penalty = 0.1\ndeviation_margin = inf",
            &["planner.deviation_margin", "inf", "finite"],
        ),
        (
            "\"12b1p\"]",
            "\"65b1p\"]",
            &["layouts[5]", "65b1p", "1 ..= 64"],
        ),
        (
            "\"12b1p\"]",
            "\"12b13p\"]",
            &["layouts[5]", "13 presses", "at most one per container"],
        ),
        (
            "\"12b1p\"]",
            "\"12b02p\"]",
            &["layouts[5]", "must be written \"12b2p\""],
        ),
        ("\"7b1p\",", "\"seven\",", &["layouts[0]", "NbMp"]),
        ("\"8b1p\",", "\"7b1p\",", &["layouts[1]", "unique"]),
        (
            "mu_scale = 1.2",
            "mu_scale = 0.0",
            &["variant[1].mu_scale", "> 0"],
        ),
        (
            "mu_cv = 0.15",
            "mu_cv = -0.15",
            &["variant[2].mu_cv", ">= 0"],
        ),
        (
            "name = \"mu-x1.2\"",
            "name = \"nominal\"",
            &["variant[1].name", "unique"],
        ),
        (
            "name = \"paper\"",
            "name = \"a/b\"",
            &["`name`", "it becomes part of file paths"],
        ),
        (
            "layouts = [",
            "layouts = [{ name = \"mix\", containers = [\"C1-20\", \"C9-99\"] }, ",
            &["layouts[0].containers", "C9-99", "roster containers"],
        ),
        (
            "layouts = [",
            "layouts = [{ name = \"two\", containers = [\"C1-20\", \"C1-20\"], presses = 3 }, ",
            &["layouts[0].presses", "from 1 to 2"],
        ),
    ];
    for (from, to, needles) in cases {
        let text = message(load(&scenario_with(from, to), EMBEDDED_ROSTER));
        for needle in *needles {
            assert!(
                text.contains(needle),
                "`{to}`: message lacks `{needle}`:\n{text}"
            );
        }
    }
}

#[test]
fn invalid_roster_data_names_the_container_key() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "capacity = 40.0",
            "capacity = 0.0",
            &["roster.toml", "`capacity`", "> 0"],
        ),
        (
            "fill_sigma = 0.055559018416836935",
            "fill_sigma = -0.1",
            &["container[0].fill_sigma", ">= 0"],
        ),
        (
            "fill_mu = 0.005767754387396311",
            "fill_mu = -1.0",
            &["container[0].fill_mu"],
        ),
        (
            "bale_size = 27.0",
            "bale_size = 0.0",
            &["container[0].bale_size", "> 0"],
        ),
        (
            "peaks = [26.71, 13.36]",
            "peaks = [13.36, 26.71]",
            &["container[0].peaks", "0 < lower < higher <= capacity"],
        ),
        (
            "peaks = [26.71, 13.36]",
            "peaks = [41.0, 13.36]",
            &["container[0].peaks", "capacity (40)"],
        ),
        (
            "name = \"C1-30\"",
            "name = \"C1-20\"",
            &["container[1].name", "unique"],
        ),
        (
            "name = \"C1-30\"",
            "name = \"C1-20#2\"",
            &["container[1].name", "without commas or `#`"],
        ),
    ];
    for (from, to, needles) in cases {
        let text = message(load(EMBEDDED_SCENARIO, &roster_with(from, to)));
        for needle in *needles {
            assert!(
                text.contains(needle),
                "`{to}`: message lacks `{needle}`:\n{text}"
            );
        }
    }
}

#[test]
fn every_violation_is_reported_at_once() {
    let text = scenario_with("dt = 60.0", "dt = 0.0").replacen("steps = 600", "steps = 0", 1);
    let msg = message(load(&text, EMBEDDED_ROSTER));
    assert!(msg.contains("2 invalid setting(s)"), "{msg}");
    assert!(
        msg.contains("episode.dt") && msg.contains("episode.steps"),
        "{msg}"
    );
}

#[test]
fn unknown_keys_are_parse_errors_with_line_numbers() {
    let text = scenario_with("dt = 60.0", "dt_s = 60.0");
    let msg = message(load(&text, EMBEDDED_ROSTER));
    let line = EMBEDDED_SCENARIO
        .lines()
        .position(|l| l.starts_with("dt = 60.0"))
        .unwrap()
        + 1;
    assert!(msg.contains("dt_s"), "{msg}");
    assert!(msg.starts_with(&format!("bad.toml:{line}:")), "{msg}");
}

#[test]
fn malformed_toml_and_wrong_types_give_the_line() {
    let msg = message(load(
        &scenario_with("steps = 600", "steps = \"many\""),
        EMBEDDED_ROSTER,
    ));
    let line = EMBEDDED_SCENARIO
        .lines()
        .position(|l| l.starts_with("steps = 600"))
        .unwrap()
        + 1;
    assert!(msg.starts_with(&format!("bad.toml:{line}:")), "{msg}");
    let msg = message(load(
        &scenario_with("seed = ", "seed = = "),
        EMBEDDED_ROSTER,
    ));
    assert!(msg.starts_with("bad.toml:"), "{msg}");
    let msg = message(load(
        EMBEDDED_SCENARIO,
        &roster_with("bale_size = 27.0", "bale_sise = 27.0"),
    ));
    assert!(
        msg.starts_with("roster.toml:") && msg.contains("bale_sise"),
        "{msg}"
    );
}

#[test]
fn a_missing_file_names_the_path() {
    let err = Scenario::load(std::path::Path::new("no/such/scenario.toml")).unwrap_err();
    assert!(err.to_string().contains("no/such/scenario.toml"), "{err}");
}

#[test]
fn an_inflow_profile_must_cover_the_shift() {
    // The paper's shift: 600 steps of 60 s, ten hours.
    let profile =
        |hours: &str| scenario_with("mu_scale = 1.2", &format!("drift_by_hour = {hours}"));
    let ten_hours = "[0.9, 1.1, 1.2, 1.2, 0.4, 1.1, 1.2, 1.1, 1.0, 0.8]";
    let scenario = load(&profile(ten_hours), EMBEDDED_ROSTER).expect("a ten-hour profile");
    let fill = scenario.variant(Some("mu-x1.2")).unwrap().fill();
    assert_eq!(fill.drift_scale(0, 60.0), 0.9);
    assert_eq!(fill.drift_scale(299, 60.0), 0.4);
    assert_eq!(
        fill.drift_scale(600, 60.0),
        0.9,
        "a longer run starts again"
    );

    let cases: &[(&str, &[&str])] = &[
        (
            "[1.0, 1.0]",
            &["variant[1].drift_by_hour", "2 hours", "10 hours"],
        ),
        (
            "[1.0, 1.0, 1.0, 1.0, -0.5, 1.0, 1.0, 1.0, 1.0, 1.0]",
            &["variant[1].drift_by_hour[4]", ">= 0"],
        ),
        (
            "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            &["variant[1].drift_by_hour", "at least one hour"],
        ),
    ];
    for (hours, needles) in cases {
        let text = message(load(&profile(hours), EMBEDDED_ROSTER));
        for needle in *needles {
            assert!(
                text.contains(needle),
                "{hours}: message lacks `{needle}`:\n{text}"
            );
        }
    }
}

/// The paper scenario with a `[costs]` table of `lines`.
fn with_costs(lines: &str) -> String {
    format!("{EMBEDDED_SCENARIO}\n[costs]\n{lines}\n")
}

#[test]
fn a_costs_table_gives_any_subset_and_refuses_bad_amounts() {
    assert!(Scenario::embedded().file.costs.is_none());
    // Whole numbers read as amounts; a value may be below 0.
    let known =
        "currency = \"EUR\"\nshifts_per_year = 500\npress_per_year = 60000\nvalue_other = -2.5";
    let scenario = load(&with_costs(known), EMBEDDED_ROSTER).expect("valid costs");
    let costs = scenario.file.costs.unwrap();
    assert_eq!(
        costs.given(),
        ["press_per_year", "value_other", "shifts_per_year"]
    );
    assert_eq!(
        (costs.press_per_year, costs.value_other),
        (Some(60_000.0), Some(-2.5))
    );
    assert_eq!(costs.container_per_year, None);
    // 2 presses and 24 containers: only the presses cost, 120,000 / 500.
    assert_eq!(costs.fixed_per_shift(2, 24), 240.0);

    // The paper's shift is 10 hours: at most 878 of them in 8,784 hours.
    let cases: &[(&str, &[&str])] = &[
        (
            "press_per_year = -1.0\nshifts_per_year = 500",
            &["bad.toml", "costs.press_per_year", "-1", ">= 0"],
        ),
        ("queue_hour = inf", &["costs.queue_hour", "inf", ">= 0"]),
        (
            "value_higher_peak = nan",
            &["costs.value_higher_peak", "finite"],
        ),
        (
            "overflow_stop = 10.0\nshifts_per_year = 0",
            &["costs.shifts_per_year", "= 0", "from 1 to 878", "10 hours"],
        ),
        (
            "overflow_stop = 10.0\nshifts_per_year = 5000",
            &["costs.shifts_per_year", "5000", "from 1 to 878"],
        ),
        (
            "container_per_year = 2500.0",
            &[
                "costs.shifts_per_year",
                "not given",
                "costs.container_per_year",
            ],
        ),
        (
            "shifts_per_year = 500",
            &["`costs`", "no amount", "at least one of press_per_year"],
        ),
        (
            "currency = \"\"\nqueue_hour = 1.0",
            &["costs.currency", "1 to 16 printable characters"],
        ),
    ];
    for (lines, needles) in cases {
        let text = message(load(&with_costs(lines), EMBEDDED_ROSTER));
        for needle in *needles {
            assert!(
                text.contains(needle),
                "`{lines}`: message lacks `{needle}`:\n{text}"
            );
        }
    }
    // Every broken rule of the table at once.
    let all = message(load(
        &with_costs("press_per_year = -1.0\nvalue_other = nan\ncurrency = \"\""),
        EMBEDDED_ROSTER,
    ));
    assert!(all.contains("4 invalid setting(s)"), "{all}");
    // A misspelt key is refused with its line, never ignored.
    let text = with_costs("press_per_years = 1.0");
    let msg = message(load(&text, EMBEDDED_ROSTER));
    let line = text.lines().count();
    assert!(
        msg.starts_with(&format!("bad.toml:{line}:")) && msg.contains("press_per_years"),
        "{msg}"
    );
}
