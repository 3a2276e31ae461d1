//! The rules of a sweep's grid that the scenario checker (sizing the full
//! grid) and `sweep::Grid` (building it) share, so that the two cannot
//! count different grids (docs/sweep.md, "Tuning and evaluation").

use super::schema::ScenarioFile;
use crate::agent_kind::SweepAgent;

impl ScenarioFile {
    /// The names of every `[[variant]]`, in file order.
    pub fn variant_names(&self) -> Vec<&str> {
        self.variants.iter().map(|v| v.name.as_str()).collect()
    }

    /// The variants a sweep covers unless told: those `sweep.variants`
    /// names, or every variant when it names none (docs/scenario.md).
    pub fn sweep_variants(&self) -> Vec<&str> {
        if self.sweep.variants.is_empty() {
            self.variant_names()
        } else {
            self.sweep.variants.iter().map(String::as_str).collect()
        }
    }
}

/// The θ of an agent's tuning cells, each tuned on every policy seed: every
/// θ of the grid for an agent under the collision-model override, and no θ
/// (one cell per seed) for any other.
pub fn tuning_thetas(agent: SweepAgent, thetas: &[f64]) -> Vec<Option<f64>> {
    if agent.uses_override() {
        thetas.iter().copied().map(Some).collect()
    } else {
        vec![None]
    }
}

/// The policy seeds tuned per θ: every trained seed of a learned agent
/// (or of PPO-CL under the override); one for any other agent, which has
/// no seed to choose and runs the same common shifts at every seed.
pub fn tuning_seeds(agent: SweepAgent, policy_seeds: u64) -> u64 {
    if agent.learned().is_some() {
        policy_seeds
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::VariantSettings;

    #[test]
    fn only_override_agents_are_tuned_per_theta() {
        let thetas = [0.1, 0.5];
        assert_eq!(
            tuning_thetas(SweepAgent::GreedyDualCm, &thetas),
            [Some(0.1), Some(0.5)]
        );
        assert_eq!(tuning_thetas(SweepAgent::PpoCl, &thetas), [None]);
        assert_eq!(tuning_thetas(SweepAgent::McPlanner, &thetas), [None]);
    }

    #[test]
    fn an_empty_sweep_variants_list_means_every_variant() {
        let mut file = crate::scenario::Scenario::embedded().file;
        file.variants = ["nominal", "busy"]
            .map(|name| VariantSettings {
                name: name.into(),
                ..VariantSettings::nominal()
            })
            .to_vec();
        file.sweep.variants = vec!["busy".into()];
        assert_eq!(file.sweep_variants(), ["busy"]);
        file.sweep.variants.clear();
        assert_eq!(file.sweep_variants(), ["nominal", "busy"]);
        assert_eq!(file.variant_names(), ["nominal", "busy"]);
    }
}
