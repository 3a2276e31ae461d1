//! The agents by name: the identities that scenario files, the sweep grid,
//! the result store and the report share. What an agent does is the
//! business of the `agent` and `ppo` layers; here it is only a name, a
//! place in the tables' order and the inputs it needs.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A rule-based policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BaselineKind {
    /// Uniform over all actions, including invalid ones.
    Random,
    /// Always wait.
    Noop,
    /// Empty the fullest container (relative to its higher peak) once it is
    /// within 0.5 of that peak and the press is free.
    GreedyHigh,
    /// Greedy-high, plus a lower-peak empty when waiting for the higher peak
    /// would foreseeably collide.
    GreedyDual,
}

impl BaselineKind {
    pub const ALL: [BaselineKind; 4] = [
        BaselineKind::Random,
        BaselineKind::Noop,
        BaselineKind::GreedyHigh,
        BaselineKind::GreedyDual,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BaselineKind::Random => "random",
            BaselineKind::Noop => "noop",
            BaselineKind::GreedyHigh => "greedy-high",
            BaselineKind::GreedyDual => "greedy-dual",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A PPO agent, by its training schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LearnedAgent {
    /// PPO on the phase-3 reward for the whole budget.
    #[serde(rename = "naive-ppo")]
    NaivePpo,
    /// PPO with the three-phase reward curriculum.
    #[serde(rename = "ppo-cl")]
    PpoCl,
}

impl LearnedAgent {
    pub const ALL: [LearnedAgent; 2] = [LearnedAgent::NaivePpo, LearnedAgent::PpoCl];

    pub fn name(self) -> &'static str {
        match self {
            LearnedAgent::NaivePpo => "naive-ppo",
            LearnedAgent::PpoCl => "ppo-cl",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// An agent of the sweep. The declaration order is the order in which
/// tables and legends list agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum SweepAgent {
    GreedyHigh,
    GreedyDual,
    NaivePpo,
    PpoCl,
    /// PPO-CL wrapped in the collision-model override.
    PpoClCm,
    GreedyHighCm,
    GreedyDualCm,
    /// The online Monte Carlo planner over the scenario's `[planner]` base rule.
    McPlanner,
    McPlannerCm,
}

/// What the collision-model override wraps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverrideBase {
    Baseline(BaselineKind),
    PpoCl,
    Planner,
}

/// How a sweep agent is made: a rule, trained seeds, the planner, or any of
/// them wrapped in the collision-model override.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Composition {
    Rule(BaselineKind),
    Learned(LearnedAgent),
    Planner,
    Overridden(OverrideBase),
}

impl SweepAgent {
    pub const ALL: [SweepAgent; 9] = [
        SweepAgent::GreedyHigh,
        SweepAgent::GreedyDual,
        SweepAgent::NaivePpo,
        SweepAgent::PpoCl,
        SweepAgent::PpoClCm,
        SweepAgent::GreedyHighCm,
        SweepAgent::GreedyDualCm,
        SweepAgent::McPlanner,
        SweepAgent::McPlannerCm,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SweepAgent::GreedyHigh => "greedy-high",
            SweepAgent::GreedyDual => "greedy-dual",
            SweepAgent::NaivePpo => "naive-ppo",
            SweepAgent::PpoCl => "ppo-cl",
            SweepAgent::PpoClCm => "ppo-cl+cm",
            SweepAgent::GreedyHighCm => "greedy-high+cm",
            SweepAgent::GreedyDualCm => "greedy-dual+cm",
            SweepAgent::McPlanner => "mc-planner",
            SweepAgent::McPlannerCm => "mc-planner+cm",
        }
    }

    pub fn composition(self) -> Composition {
        use BaselineKind::{GreedyDual, GreedyHigh};
        match self {
            SweepAgent::GreedyHigh => Composition::Rule(GreedyHigh),
            SweepAgent::GreedyDual => Composition::Rule(GreedyDual),
            SweepAgent::NaivePpo => Composition::Learned(LearnedAgent::NaivePpo),
            SweepAgent::PpoCl => Composition::Learned(LearnedAgent::PpoCl),
            SweepAgent::PpoClCm => Composition::Overridden(OverrideBase::PpoCl),
            SweepAgent::GreedyHighCm => Composition::Overridden(OverrideBase::Baseline(GreedyHigh)),
            SweepAgent::GreedyDualCm => Composition::Overridden(OverrideBase::Baseline(GreedyDual)),
            SweepAgent::McPlanner => Composition::Planner,
            SweepAgent::McPlannerCm => Composition::Overridden(OverrideBase::Planner),
        }
    }

    /// The agent an override agent wraps (itself for any other): what
    /// the override's paired measure runs without it.
    pub fn without_override(self) -> SweepAgent {
        match self {
            SweepAgent::PpoClCm => SweepAgent::PpoCl,
            SweepAgent::GreedyHighCm => SweepAgent::GreedyHigh,
            SweepAgent::GreedyDualCm => SweepAgent::GreedyDual,
            SweepAgent::McPlannerCm => SweepAgent::McPlanner,
            other => other,
        }
    }

    pub fn uses_override(self) -> bool {
        matches!(self.composition(), Composition::Overridden(_))
    }

    /// Whether the online Monte Carlo planner decides for this agent.
    pub fn plans(self) -> bool {
        matches!(
            self.composition(),
            Composition::Planner | Composition::Overridden(OverrideBase::Planner)
        )
    }

    /// The trained policies this agent needs, if any.
    pub fn learned(self) -> Option<LearnedAgent> {
        match self.composition() {
            Composition::Learned(agent) => Some(agent),
            Composition::Overridden(OverrideBase::PpoCl) => Some(LearnedAgent::PpoCl),
            _ => None,
        }
    }

    /// Every name, as messages list them.
    pub fn names() -> String {
        Self::ALL.map(Self::name).join(", ")
    }
}

impl fmt::Display for SweepAgent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Names that earlier versions used, with the agent they now spell
/// otherwise: every override agent is `BASE+cm` (docs/sweep.md, "Agents").
const RENAMED: [(&str, SweepAgent); 1] = [("ppo-cl-cm", SweepAgent::PpoClCm)];

/// An unknown agent name, with the names that exist.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UnknownAgent {
    #[error("unknown sweep agent `{0}`: use one of {names}", names = SweepAgent::names())]
    Unknown(String),
    #[error("sweep agent `{0}` is now spelled `{1}` (docs/sweep.md, \"Agents\")")]
    Renamed(String, SweepAgent),
}

impl FromStr for SweepAgent {
    type Err = UnknownAgent;

    fn from_str(name: &str) -> Result<Self, UnknownAgent> {
        if let Some(agent) = Self::ALL.into_iter().find(|a| a.name() == name) {
            return Ok(agent);
        }
        Err(match RENAMED.iter().find(|(old, _)| *old == name) {
            Some(&(old, agent)) => UnknownAgent::Renamed(old.to_string(), agent),
            None => UnknownAgent::Unknown(name.to_string()),
        })
    }
}

impl TryFrom<String> for SweepAgent {
    type Error = UnknownAgent;

    fn try_from(name: String) -> Result<Self, UnknownAgent> {
        name.parse()
    }
}

impl From<SweepAgent> for String {
    fn from(agent: SweepAgent) -> String {
        agent.name().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_agent_round_trips_through_its_name() {
        for agent in SweepAgent::ALL {
            assert_eq!(agent.name().parse::<SweepAgent>(), Ok(agent));
            assert_eq!(agent.to_string(), agent.name());
            let json = serde_json::to_string(&agent).unwrap();
            assert_eq!(json, format!("\"{}\"", agent.name()));
            assert_eq!(serde_json::from_str::<SweepAgent>(&json).unwrap(), agent);
        }
        let error = "ppo".parse::<SweepAgent>().unwrap_err().to_string();
        assert!(
            error.contains("`ppo`") && error.contains("greedy-dual+cm"),
            "{error}"
        );
    }

    #[test]
    fn every_override_agent_is_spelled_base_plus_cm_and_the_old_spelling_says_so() {
        for agent in SweepAgent::ALL.into_iter().filter(|a| a.uses_override()) {
            assert!(agent.name().ends_with("+cm"), "{agent}");
        }
        assert_eq!(
            "ppo-cl-cm".parse::<SweepAgent>().unwrap_err().to_string(),
            "sweep agent `ppo-cl-cm` is now spelled `ppo-cl+cm` (docs/sweep.md, \"Agents\")"
        );
    }

    #[test]
    fn the_declaration_order_is_the_table_order() {
        let mut sorted = SweepAgent::ALL;
        sorted.sort();
        assert_eq!(sorted, SweepAgent::ALL);
        assert!(SweepAgent::GreedyHigh < SweepAgent::PpoClCm);
    }

    #[test]
    fn override_agents_name_their_base_and_inputs() {
        assert_eq!(SweepAgent::PpoClCm.learned(), Some(LearnedAgent::PpoCl));
        assert_eq!(
            SweepAgent::GreedyDualCm.composition(),
            Composition::Overridden(OverrideBase::Baseline(BaselineKind::GreedyDual))
        );
        assert!(!SweepAgent::NaivePpo.uses_override());
        assert_eq!(SweepAgent::GreedyHighCm.learned(), None);
        assert!(SweepAgent::McPlannerCm.uses_override() && SweepAgent::McPlannerCm.plans());
        assert!(SweepAgent::McPlanner.plans() && !SweepAgent::McPlanner.uses_override());
        assert_eq!(SweepAgent::McPlanner.learned(), None);
        assert!(!SweepAgent::PpoClCm.plans());
    }
}
