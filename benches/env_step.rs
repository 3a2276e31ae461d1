//! `cargo bench --bench env_step`: single-core environment steps per second
//! on every layout of the paper study and on the two-press layouts at both
//! ends of its range, random and greedy-high actions, best and median of
//! five. (`bunkerlab bench` prints the same figures and the all-cores ones.)

use std::sync::Arc;

use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::cli::{steps_per_second, BestAndMedian};
use bunkerlab::scenario::Scenario;

const TWO_PRESS_LAYOUTS: [&str; 2] = ["12b2p", "24b2p"];

fn main() {
    let scenario = Scenario::embedded();
    let config = Arc::new(scenario.env_config(&scenario.variant(None).unwrap()));
    let two_press = TWO_PRESS_LAYOUTS.map(|name| scenario.layout(name).unwrap());
    for layout in scenario.layouts.iter().chain(&two_press) {
        let layout = Arc::new(layout.clone());
        for kind in [BaselineKind::Random, BaselineKind::GreedyHigh] {
            let rates = (0..5)
                .map(|_| steps_per_second(&layout, &config, kind, 5_000_000, 1))
                .collect();
            let figure = BestAndMedian::of(rates);
            println!(
                "{:<6} {:<12} {:>12.0} steps/s best, {:>12.0} median (1 core)",
                layout.name,
                kind.name(),
                figure.best,
                figure.median
            );
        }
    }
}
