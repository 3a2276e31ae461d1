//! `cargo bench --bench env_step`: single-core environment steps per second
//! on every layout of the paper study, random and greedy-high actions.
//! (`bunkerlab bench` prints the same figures and the all-cores ones.)

use std::sync::Arc;

use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::cli::steps_per_second;
use bunkerlab::scenario::Scenario;

fn main() {
    let scenario = Scenario::embedded();
    let config = Arc::new(scenario.env_config(&scenario.variant(None).unwrap()));
    for layout in &scenario.layouts {
        let layout = Arc::new(layout.clone());
        for kind in [BaselineKind::Random, BaselineKind::GreedyHigh] {
            // Best of three, to keep a scheduler hiccup out of the figure.
            let best = (0..3)
                .map(|_| steps_per_second(&layout, &config, kind, 5_000_000, 1))
                .fold(0.0, f64::max);
            println!(
                "{:<6} {:<12} {:>12.0} steps/s (1 core)",
                layout.name,
                kind.name(),
                best
            );
        }
    }
}
