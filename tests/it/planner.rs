//! The Monte Carlo planner in whole shifts: reproducible from a seed on
//! any number of threads; the critic route values with a trained critic of
//! its own facility and refuses another's; a model-based terminal value at
//! weight 0 is today's planner.

use bunkerlab::agent::{McPlanner, PlannerConfig, TerminalSettings};
use bunkerlab::scenario::{Scenario, TerminalValue};

use crate::common::{bunkerlab_in, ok, paper_evaluation, refused, repo, scenario_dir};

#[test]
fn a_seed_gives_the_same_shifts_on_any_number_of_threads() {
    let s = Scenario::embedded();
    let evaluation = paper_evaluation("9b1p", 11);
    let (config, base) = PlannerConfig::from_scenario(&s);
    let today = config.with_budget(4, 30);
    // With a terminal value too: its schedule reads only the rollout's state.
    let valued = today.with_terminal(TerminalSettings {
        kind: TerminalValue::Content,
        weight: 1.0,
        discount: 1.0,
    });
    let mut shifts = Vec::new();
    for settings in [today, valued] {
        let planner = McPlanner::over_rule(base, settings).unwrap();
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| evaluation.run(&planner, 0..6))
        };
        let one = on(1);
        assert_eq!(one, on(2));
        assert_eq!(one, on(1));
        // Different shifts do differ: the comparison above could fail.
        assert_ne!(one[0], one[1]);
        shifts.push(one);
    }
    // And the terminal value does change the planner's shifts.
    assert_ne!(shifts[0], shifts[1]);
}

/// `simulate` of mc-planner on `layout` of `scenario`, with `extra` flags.
fn simulate_planner(
    dir: &std::path::Path,
    scenario: &str,
    layout: &str,
    extra: &[&str],
) -> std::process::Output {
    let args = [
        "simulate",
        "--scenario",
        scenario,
        "--layout",
        layout,
        "--policy",
        "mc-planner",
    ];
    bunkerlab_in(dir, &[&args[..], extra].concat())
}

/// `simulate --json` of mc-planner on paper 7b1p for 3 shifts, with `extra` flags.
fn planner_json(dir: &std::path::Path, extra: &[&str]) -> String {
    let flags = [&["--episodes", "3", "--json"][..], extra].concat();
    ok(simulate_planner(dir, "s.toml", "7b1p", &flags))
}

#[test]
fn the_critic_route_values_with_the_trained_critic_and_refuses_one_of_another_facility() {
    let critic = repo("models/7b1p/ppo-cl/seed0.safetensors");
    let critic = critic.to_str().unwrap();
    // Weight 0: the critic adds nothing, and the planner is today's.
    let quiet = scenario_dir(&[(
        "collision_penalty = 0.1",
        "collision_penalty = 0.1\nterminal_weight = 0.0",
    )]);
    let today = planner_json(quiet.path(), &[]);
    assert_eq!(
        planner_json(quiet.path(), &["--planner-critic", critic]),
        today
    );
    // Weight 1: the critic's values change what the planner does.
    let plain = scenario_dir(&[]);
    let valued = planner_json(plain.path(), &["--planner-critic", critic]);
    assert_ne!(valued, planner_json(plain.path(), &[]));
    // A critic of another layout, and of another plant, is refused by name.
    let other_layout = repo("models/12b1p/ppo-cl/seed0.safetensors");
    let other_layout = ["--planner-critic", other_layout.to_str().unwrap()];
    let out = simulate_planner(plain.path(), "s.toml", "7b1p", &other_layout);
    refused(out, "in --planner-critic");
    let plant = repo("scenarios/example-plant/plant-study.toml");
    let plant = plant.to_str().unwrap();
    let out = simulate_planner(plain.path(), plant, "4b1p", &["--planner-critic", critic]);
    refused(out, "is refused as a critic");
    let not_planner = bunkerlab_in(
        plain.path(),
        &[
            "simulate",
            "--layout",
            "7b1p",
            "--policy",
            "greedy-dual",
            "--planner-critic",
            critic,
        ],
    );
    refused(
        not_planner,
        "--planner-critic applies to --policy mc-planner only",
    );
}

#[test]
fn a_model_based_terminal_value_at_weight_0_is_todays_planner_shift_for_shift() {
    let s = Scenario::embedded();
    let evaluation = paper_evaluation("7b1p", 5);
    let (config, base) = PlannerConfig::from_scenario(&s);
    let today = config
        .with_budget(4, 30)
        .with_terminal(TerminalSettings::NONE);
    let run = |settings: PlannerConfig| {
        evaluation.run(&McPlanner::over_rule(base, settings).unwrap(), 0..3)
    };
    let shifts = run(today);
    for kind in [TerminalValue::Content, TerminalValue::NextEmpty] {
        let valued = |weight| {
            today.with_terminal(TerminalSettings {
                kind,
                weight,
                discount: 0.99,
            })
        };
        assert_eq!(run(valued(0.0)), shifts, "{kind:?} at weight 0");
        // At weight 1 it does change the shifts: the comparison can fail.
        assert_ne!(run(valued(1.0)), shifts, "{kind:?} at weight 1");
    }
}
