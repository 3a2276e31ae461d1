//! The Monte Carlo planner in whole shifts: reproducible from a seed on
//! any number of threads.

use std::sync::Arc;

use bunkerlab::agent::{McPlanner, PlannerConfig, TerminalSettings};
use bunkerlab::evaluate::Evaluation;
use bunkerlab::scenario::{Scenario, TerminalValue};

#[test]
fn a_seed_gives_the_same_shifts_on_any_number_of_threads() {
    let s = Scenario::embedded();
    let evaluation = Evaluation {
        layout: Arc::new(s.layout("9b1p").unwrap()),
        config: Arc::new(s.env_config(&s.variant(None).unwrap())),
        root_seed: 11,
        safety_margin: s.file.evaluation.safety_margin,
    };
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
