//! Training schedules: a list of phases, each with its reward, budget and
//! optimiser settings (docs/model.md, "Agents").

use serde::Serialize;

use crate::agent_kind::LearnedAgent;
use crate::reward::RewardPhase;
use crate::scenario::{PhaseSettings, Scenario};

impl LearnedAgent {
    /// This agent's schedule in the scenario.
    pub fn schedule(self, scenario: &Scenario) -> Schedule {
        let phases = match self {
            LearnedAgent::NaivePpo => &scenario.file.curriculum.naive_ppo,
            LearnedAgent::PpoCl => &scenario.file.curriculum.ppo_cl,
        };
        Schedule::from_settings(phases)
    }
}

/// One phase, validated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Phase {
    pub reward: RewardPhase,
    pub budget: u64,
    pub frozen_fraction: f64,
    pub learning_rate: f64,
    pub clip_coef: f64,
    pub target_kl: Option<f64>,
}

impl Phase {
    /// Environment steps, from the phase's start, during which the policy is
    /// frozen and only the value network learns.
    pub fn frozen_steps(&self) -> u64 {
        (self.frozen_fraction * self.budget as f64).round() as u64
    }
}

/// Phases in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Schedule {
    pub phases: Vec<Phase>,
}

impl Schedule {
    pub fn from_settings(phases: &[PhaseSettings]) -> Self {
        Self {
            phases: phases
                .iter()
                .map(|p| Phase {
                    // The checker allows 1 to 3 only.
                    reward: RewardPhase::from_number(p.reward).unwrap_or(RewardPhase::Three),
                    budget: p.budget,
                    frozen_fraction: p.frozen_fraction,
                    learning_rate: p.learning_rate,
                    clip_coef: p.clip_coef,
                    target_kl: p.target_kl,
                })
                .collect(),
        }
    }

    pub fn total_budget(&self) -> u64 {
        self.phases.iter().map(|p| p.budget).sum()
    }

    /// This schedule over `budget` env steps instead (see
    /// [`Schedule::with_total_budget`]), refused (why) below one rollout
    /// batch per phase, where a phase would see no update, or above
    /// [`crate::limits::MAX_TRAINING_STEPS`].
    pub fn shortened(&self, budget: u64, scenario: &Scenario) -> Result<Self, String> {
        let batch = (scenario.file.ppo.num_envs * scenario.file.ppo.num_steps) as u64;
        let least = batch * self.phases.len() as u64;
        if !(least..=crate::limits::MAX_TRAINING_STEPS).contains(&budget) {
            return Err(format!(
                "must be from {least} (one batch of {batch} steps for each of the {} phases) to {}",
                self.phases.len(),
                crate::limits::MAX_TRAINING_STEPS
            ));
        }
        Ok(self.with_total_budget(budget))
    }

    /// The same phases with every budget scaled so the total is `budget`
    /// (`--budget`: shorter studies keep the schedule's proportions). Every
    /// phase keeps at least one step, so none is skipped.
    pub fn with_total_budget(&self, budget: u64) -> Self {
        let total = self.total_budget().max(1) as f64;
        let mut phases = self.phases.clone();
        let mut assigned: u64 = 0;
        let last = phases.len() - 1;
        for (i, phase) in phases.iter_mut().enumerate() {
            let share = if i == last {
                budget.saturating_sub(assigned)
            } else {
                (phase.budget as f64 * budget as f64 / total).round() as u64
            };
            phase.budget = share.max(1);
            assigned = assigned.saturating_add(phase.budget);
        }
        Self { phases }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_schedules_have_equal_budgets_and_the_curriculum_shape() {
        let s = Scenario::embedded();
        let cl = LearnedAgent::PpoCl.schedule(&s);
        let naive = LearnedAgent::NaivePpo.schedule(&s);
        assert_eq!(cl.total_budget(), naive.total_budget());
        let rewards: Vec<u8> = cl.phases.iter().map(|p| p.reward.number()).collect();
        assert_eq!(rewards, [1, 2, 3]);
        assert_eq!(cl.phases[1].frozen_fraction, 0.25);
        assert!(cl.phases[2].clip_coef < cl.phases[0].clip_coef);
        assert!(cl.phases[2].target_kl.is_some());
        assert_eq!(naive.phases.len(), 1);
        assert_eq!(naive.phases[0].reward, RewardPhase::Three);
    }

    #[test]
    fn rescaling_keeps_the_total_exact() {
        let s = Scenario::embedded();
        let cl = LearnedAgent::PpoCl.schedule(&s).with_total_budget(100_001);
        assert_eq!(cl.total_budget(), 100_001);
        assert!(cl.phases[0].budget > 0 && cl.phases[1].budget > 0);
    }
}
