//! The order of a report's configurations and cells, so that tables,
//! charts and every bootstrap stream are the same for any record order.

use std::cmp::Ordering;

use crate::scenario::Scenario;
use crate::sweep::{Answer, CellKey};

/// The report's order: variants as in the scenario, layouts by size, agents
/// in [`SweepAgent`] order, tuning before evaluation (deployed, then
/// population), θ ascending; tuning configurations split by θ, evaluation
/// ones by answer only (their θ is fixed).
pub(super) struct Order {
    variants: Vec<String>,
}

impl Order {
    pub(super) fn new(scenario: &Scenario) -> Order {
        Order {
            variants: scenario
                .file
                .variants
                .iter()
                .map(|v| v.name.clone())
                .collect(),
        }
    }

    fn variant(&self, a: &str, b: &str) -> Ordering {
        let rank = |name: &str| {
            self.variants
                .iter()
                .position(|v| v == name)
                .unwrap_or(usize::MAX)
        };
        rank(a).cmp(&rank(b)).then_with(|| a.cmp(b))
    }

    pub(super) fn config(&self, a: &CellKey, b: &CellKey) -> Ordering {
        let theta = |t: Option<f64>, u: Option<f64>| match (t, u) {
            (Some(t), Some(u)) => t.total_cmp(&u),
            (t, u) => t.is_some().cmp(&u.is_some()),
        };
        let (answer_a, answer_b) = (Answer::of(a.stage), Answer::of(b.stage));
        self.variant(&a.variant, &b.variant)
            .then(a.containers.cmp(&b.containers))
            .then_with(|| a.layout.cmp(&b.layout))
            .then(a.agent.cmp(&b.agent))
            .then(answer_a.cmp(&answer_b))
            .then_with(|| {
                if answer_a.is_none() {
                    theta(a.theta, b.theta)
                } else {
                    Ordering::Equal
                }
            })
    }

    pub(super) fn cell(&self, a: &CellKey, b: &CellKey) -> Ordering {
        self.config(a, b)
            .then(a.stage.cmp(&b.stage))
            .then(a.seed.cmp(&b.seed))
    }
}
