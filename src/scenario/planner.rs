//! The `[planner]` table (docs/scenario.md) in the planner's terms: the
//! checker types it while it checks it, so that the planner of a loaded
//! scenario reads a rule and a reward phase, never the file's text.

use super::schema::PlannerSettings;
use super::validate::{Checker, Violation};
use crate::agent_kind::BaselineKind;
use crate::facility::Layout;
use crate::limits;
use crate::reward::RewardPhase;

/// What the state a rollout ends in is worth (docs/planner.md, "The state
/// a rollout ends in"), `planner.terminal_value`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TerminalValue {
    /// Nothing: a rollout scores only what happens within its steps.
    None,
    /// Each container's next empty: its expected reward, less its risks,
    /// discounted by the steps until it comes.
    NextEmpty,
    /// The share of that next empty the container holds now (volume at the
    /// end ÷ volume at the next empty): what came in after the rollout is
    /// not credited to it.
    Content,
}

impl TerminalValue {
    pub const ALL: [TerminalValue; 3] = [Self::None, Self::NextEmpty, Self::Content];

    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::NextEmpty => "next-empty",
            Self::Content => "content",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// A scenario's `[planner]` settings once every rule of the table held
/// (docs/planner.md); a loaded [`Scenario`](super::Scenario) holds the one
/// its checker made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckedPlanner {
    /// Rollouts per candidate action (K).
    pub rollouts: usize,
    /// Steps per rollout (H), the candidate's own step included.
    pub horizon: usize,
    /// The rule a rollout follows after its first step.
    pub base: BaselineKind,
    /// A container is a candidate from this share of its lower peak on.
    pub min_fill: f64,
    /// The reward phase whose emptying reward each empty earns.
    pub reward_phase: RewardPhase,
    pub overflow_penalty: f64,
    pub safety_penalty: f64,
    pub collision_penalty: f64,
    /// What the state a rollout ends in adds to its score.
    pub terminal_value: TerminalValue,
    /// Its weight.
    pub terminal_weight: f64,
    /// Its discount per step, in (0, 1].
    pub terminal_discount: f64,
    /// How much better than the base rule's own action another candidate
    /// must score to be taken instead.
    pub deviation_margin: f64,
}

/// Fails every rule `[planner]` breaks; its typed form when it breaks none.
pub(super) fn check_planner(c: &mut Checker, p: &PlannerSettings) -> Option<CheckedPlanner> {
    let broken_before = c.violations.len();
    c.within(
        "planner.rollouts",
        p.rollouts,
        1,
        limits::MAX_PLANNER_ROLLOUTS,
    );
    c.within("planner.horizon", p.horizon, 1, limits::MAX_PLANNER_HORIZON);
    let base = c.name_among(
        "planner.base",
        &p.base,
        BaselineKind::from_name(&p.base),
        &format!(
            "must be a rule-based agent: {}",
            BaselineKind::ALL.map(BaselineKind::name).join(", ")
        ),
    );
    c.non_negative("planner.min_fill", p.min_fill);
    let reward_phase = RewardPhase::from_number(p.reward_phase);
    if reward_phase.is_none() {
        c.fail(
            "planner.reward_phase",
            p.reward_phase,
            "must be an integer from 1 to 3",
        );
    }
    c.non_negative("planner.overflow_penalty", p.overflow_penalty);
    c.non_negative("planner.safety_penalty", p.safety_penalty);
    c.non_negative("planner.collision_penalty", p.collision_penalty);
    let terminal_value = c.name_among(
        "planner.terminal_value",
        &p.terminal_value,
        TerminalValue::from_name(&p.terminal_value),
        &format!(
            "must be one of {}",
            TerminalValue::ALL.map(TerminalValue::name).join(", ")
        ),
    );
    c.non_negative("planner.terminal_weight", p.terminal_weight);
    if !(p.terminal_discount > 0.0 && p.terminal_discount <= 1.0) {
        c.fail(
            "planner.terminal_discount",
            p.terminal_discount,
            "must be a number in (0, 1]",
        );
    }
    c.non_negative("planner.deviation_margin", p.deviation_margin);
    if c.violations.len() > broken_before {
        return None;
    }
    Some(CheckedPlanner {
        rollouts: p.rollouts,
        horizon: p.horizon,
        base: base?,
        min_fill: p.min_fill,
        reward_phase: reward_phase?,
        overflow_penalty: p.overflow_penalty,
        safety_penalty: p.safety_penalty,
        collision_penalty: p.collision_penalty,
        terminal_value: terminal_value?,
        terminal_weight: p.terminal_weight,
        terminal_discount: p.terminal_discount,
        deviation_margin: p.deviation_margin,
    })
}

/// A `min_fill` at which some container of the layouts can never become a
/// candidate (`min_fill` × its lower peak above its capacity): the planner
/// would never empty it, and it would overflow every shift.
pub(super) fn unreachable_min_fill(
    file: &str,
    min_fill: f64,
    layouts: &[Layout],
    unit: &str,
) -> Option<Violation> {
    let containers = || layouts.iter().flat_map(|l| &l.containers);
    let never = containers().find(|k| min_fill * k.lo > k.capacity)?;
    let most = containers()
        .map(|k| k.capacity / k.lo)
        .fold(f64::INFINITY, f64::min);
    Some(Violation {
        file: file.to_string(),
        key: "planner.min_fill".to_string(),
        // 1e308 in full would be 309 digits.
        value: if min_fill < 1e6 {
            min_fill.to_string()
        } else {
            format!("{min_fill:e}")
        },
        allowed: format!(
            "the planner takes a container from min_fill × its lower peak on, and for {} (lower peak {} {unit}) that is past its capacity of {} {unit}: it would never be emptied and would overflow every shift; must be at most {most:.4} (the least capacity ÷ lower peak of the layouts' containers)",
            never.name,
            never.lo,
            never.capacity
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checked(p: &PlannerSettings) -> (Option<CheckedPlanner>, Vec<String>) {
        let mut c = Checker::new("s.toml");
        let planner = check_planner(&mut c, p);
        (
            planner,
            c.violations.iter().map(|v| v.to_string()).collect(),
        )
    }

    #[test]
    fn the_default_table_is_typed_as_it_reads() {
        let (planner, violations) = checked(&PlannerSettings::default());
        assert_eq!(violations, Vec::<String>::new());
        assert_eq!(
            planner,
            Some(CheckedPlanner {
                rollouts: 16,
                horizon: 30,
                base: BaselineKind::GreedyDual,
                min_fill: 0.75,
                reward_phase: RewardPhase::One,
                overflow_penalty: 10.0,
                safety_penalty: 1.0,
                collision_penalty: 0.1,
                terminal_value: TerminalValue::None,
                terminal_weight: 1.0,
                terminal_discount: 0.99,
                deviation_margin: 0.0,
            })
        );
    }

    #[test]
    fn a_broken_rule_gives_no_typed_table_and_every_rule_is_reported() {
        let p = PlannerSettings {
            rollouts: 0,
            base: "ppo-cl".into(),
            reward_phase: 4,
            terminal_value: "far-future".into(),
            terminal_weight: f64::NAN,
            terminal_discount: 0.0,
            deviation_margin: -0.1,
            ..PlannerSettings::default()
        };
        let (planner, violations) = checked(&p);
        assert_eq!(planner, None);
        assert_eq!(
            violations,
            [
                "s.toml: `planner.rollouts` = 0: must be an integer from 1 to 4096",
                "s.toml: `planner.base` = \"ppo-cl\": must be a rule-based agent: random, noop, greedy-high, greedy-dual",
                "s.toml: `planner.reward_phase` = 4: must be an integer from 1 to 3",
                "s.toml: `planner.terminal_value` = \"far-future\": must be one of none, next-empty, content",
                "s.toml: `planner.terminal_weight` = NaN: must be a finite number >= 0",
                "s.toml: `planner.terminal_discount` = 0: must be a number in (0, 1]",
                "s.toml: `planner.deviation_margin` = -0.1: must be a finite number >= 0",
            ]
        );
        // A discount above 1 grows with the wait: refused too.
        let p = PlannerSettings {
            terminal_discount: 1.5,
            ..PlannerSettings::default()
        };
        assert_eq!(checked(&p).0, None);
        // A broken number alone also keeps the table untyped.
        let p = PlannerSettings {
            collision_penalty: -0.1,
            ..PlannerSettings::default()
        };
        assert_eq!(checked(&p).0, None);
    }
}
