//! The online Monte Carlo planner (docs/planner.md): plans every decision
//! with rollouts of the facility model itself, the upper reference for the
//! learned agents.

use super::terminal_value::{terminal_value, Critic, TerminalScratch, TerminalSettings};
use super::{Baseline, Policy};
use crate::agent_kind::BaselineKind;
use crate::reward::RewardPhase;
use crate::rng::derive_seed;
use crate::scenario::Scenario;
use crate::sim::{Env, Step};

/// What a rollout is scored by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanningObjective {
    /// The reward phase whose emptying reward each empty earns.
    pub reward_phase: RewardPhase,
    pub overflow_penalty: f64,
    pub safety_penalty: f64,
    /// An empty above `hi + safety_margin` violates the critical limit.
    pub safety_margin: f64,
    /// Per collision step.
    pub collision_penalty: f64,
}

/// How much the planner plans and what for (the scenario's `[planner]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Rollouts per candidate action (K).
    pub rollouts: usize,
    /// Steps per rollout (H), the candidate's own step included.
    pub horizon: usize,
    /// A container is a candidate from this share of its lower peak on.
    pub min_fill: f64,
    pub objective: PlanningObjective,
    /// What the state a rollout ends in adds to its score.
    pub terminal: TerminalSettings,
    /// The base rule's own action is kept unless another candidate's mean
    /// score is at least this much higher (0: the best mean always wins).
    pub deviation_margin: f64,
}

impl PlannerConfig {
    /// The scenario's `[planner]` settings, its base rule, and the
    /// evaluation's safety margin, all as the scenario checker passed them:
    /// a loaded scenario's planner needs no check of its own.
    pub fn from_scenario(scenario: &Scenario) -> (Self, BaselineKind) {
        let p = scenario.planner;
        let settings = Self {
            rollouts: p.rollouts,
            horizon: p.horizon,
            min_fill: p.min_fill,
            objective: PlanningObjective {
                reward_phase: p.reward_phase,
                overflow_penalty: p.overflow_penalty,
                safety_penalty: p.safety_penalty,
                safety_margin: scenario.file.evaluation.safety_margin,
                collision_penalty: p.collision_penalty,
            },
            terminal: TerminalSettings {
                kind: p.terminal_value,
                weight: p.terminal_weight,
                discount: p.terminal_discount,
            },
            deviation_margin: p.deviation_margin,
        };
        (settings, p.base)
    }

    /// The same settings with `terminal` as the terminal value instead.
    pub fn with_terminal(self, terminal: TerminalSettings) -> Self {
        Self { terminal, ..self }
    }

    /// The same settings with `rollouts` × `horizon` instead (a cost grid).
    pub fn with_budget(self, rollouts: usize, horizon: usize) -> Self {
        Self {
            rollouts,
            horizon,
            ..self
        }
    }
}

/// Plans each decision with a press free: for waiting and for emptying
/// each container from `min_fill` × its lower peak on, `rollouts` rollouts
/// of `horizon` steps from the current state, the first step taking the
/// candidate and later steps the base policy; it takes the candidate with
/// the best mean score (waiting on a tie). With a `deviation_margin` it
/// keeps the base rule's own action instead unless the best beats it by at
/// least the margin (docs/planner.md, "Deviation margin").
///
/// Rollouts run on a planning twin of the facility (nominal rates, its own
/// generator): the k-th rollout of every candidate draws the same noise
/// (common random numbers), seeded by the episode's policy seed, the step
/// and k, so the real episode's future is never read.
#[derive(Clone)]
pub struct McPlanner {
    base: Box<dyn Policy>,
    /// The base rule acting on the real episode, for the deviation margin:
    /// a copy of its own, because the rollouts reseed `base` before each
    /// rollout and a sampling base's draws must not depend on them.
    reference: Box<dyn Policy>,
    settings: PlannerConfig,
    episode_seed: u64,
    twin: Option<Env>,
    candidates: Vec<usize>,
    scores: Vec<f64>,
    terminal: TerminalScratch,
    /// A trained policy's critic valuing the state a rollout ends in,
    /// instead of `settings.terminal`'s model-based value.
    critic: Option<Critic>,
    /// Decisions planned with rollouts so far (the cost benchmark's count).
    planned: u64,
}

impl McPlanner {
    /// A planner over `base`, refusing a plan of no rollouts or no steps.
    /// Every planner is made here, so this is the one guard of settings made
    /// or narrowed in code ([`PlannerConfig::with_budget`], tests); a
    /// scenario's own settings already passed its checker.
    pub fn new(base: Box<dyn Policy>, settings: PlannerConfig) -> anyhow::Result<Self> {
        anyhow::ensure!(
            settings.rollouts >= 1,
            "the planner needs at least 1 rollout per candidate (planner.rollouts = 0)"
        );
        anyhow::ensure!(
            settings.horizon >= 1,
            "the planner needs a horizon of at least 1 step (planner.horizon = 0)"
        );
        anyhow::ensure!(
            settings.min_fill.is_finite() && settings.min_fill >= 0.0,
            "planner.min_fill = {}: must be a finite number >= 0",
            settings.min_fill
        );
        let terminal = settings.terminal;
        anyhow::ensure!(
            terminal.weight.is_finite() && terminal.weight >= 0.0,
            "planner.terminal_weight = {}: must be a finite number >= 0",
            terminal.weight
        );
        anyhow::ensure!(
            terminal.discount > 0.0 && terminal.discount <= 1.0,
            "planner.terminal_discount = {}: must be a number in (0, 1]",
            terminal.discount
        );
        anyhow::ensure!(
            settings.deviation_margin.is_finite() && settings.deviation_margin >= 0.0,
            "planner.deviation_margin = {}: must be a finite number >= 0",
            settings.deviation_margin
        );
        Ok(Self {
            reference: base.clone_box(),
            base,
            settings,
            episode_seed: 0,
            twin: None,
            candidates: Vec::new(),
            scores: Vec::new(),
            terminal: TerminalScratch::default(),
            critic: None,
            planned: 0,
        })
    }

    /// The planner with `critic` valuing the state a rollout ends in,
    /// weighted by `planner.terminal_weight` (docs/planner.md, "The critic
    /// of a trained policy").
    pub fn with_critic(self, critic: Option<Critic>) -> Self {
        Self { critic, ..self }
    }

    /// The planner with a rule-based base policy.
    pub fn over_rule(kind: BaselineKind, settings: PlannerConfig) -> anyhow::Result<Self> {
        Self::new(Box::new(Baseline::new(kind)), settings)
    }

    /// Decisions this planner has planned with rollouts: those with a
    /// press free and a container worth emptying.
    pub fn planned_decisions(&self) -> u64 {
        self.planned
    }

    /// The score of one rollout that first takes `action`: its steps'
    /// scores, and the terminal value of the state it stops in at its
    /// horizon (none after an overflow or the shift's end).
    fn rollout(&mut self, env: &Env, action: usize, seed: u64) -> f64 {
        let objective = self.settings.objective;
        let twin = self.twin.as_mut().expect("made before the rollouts");
        twin.continue_from(env, seed);
        self.base.begin_episode(seed);
        let mut score = 0.0;
        for h in 0..self.settings.horizon {
            let choice = if h == 0 { action } else { self.base.act(twin) };
            let step = twin.step(choice);
            score += step_score(twin, &step, &objective);
            if step.done() {
                return score;
            }
        }
        let terminal = &self.settings.terminal;
        score
            + match self.critic.as_mut() {
                Some(critic) => terminal.weight * critic.value(twin),
                None => terminal_value(twin, terminal, &objective, &mut self.terminal),
            }
    }
}

/// What one step of a rollout adds to its score.
fn step_score(env: &Env, step: &Step, objective: &PlanningObjective) -> f64 {
    let events = &step.events;
    let mut score = 0.0;
    if let Some((i, volume)) = events.emptied {
        let k = &env.layout().containers[i];
        score += env
            .config()
            .reward
            .empty_reward(objective.reward_phase, volume, k.hi, k.lo);
        if volume > k.hi + objective.safety_margin {
            score -= objective.safety_penalty;
        }
    }
    if events.collision {
        score -= objective.collision_penalty;
    }
    if events.overflow.is_some() {
        score -= objective.overflow_penalty;
    }
    score
}

/// The index of the candidate taken: the best score (the first on a tie, so
/// waiting wins one), unless the base's own candidate `base` scores less
/// than `margin` below it. With a margin of 0 nothing is less than 0 below
/// the best, so the best is taken as without a margin.
fn choose(scores: &[f64], base: Option<usize>, margin: f64) -> usize {
    let mut best = 0;
    for c in 1..scores.len() {
        if scores[c] > scores[best] {
            best = c;
        }
    }
    match base {
        Some(b) if scores[best] - scores[b] < margin => b,
        _ => best,
    }
}

impl Policy for McPlanner {
    fn name(&self) -> String {
        "mc-planner".to_string()
    }

    fn begin_episode(&mut self, seed: u64) {
        self.episode_seed = seed;
        self.reference.begin_episode(seed);
    }

    fn act(&mut self, env: &Env) -> usize {
        if !env.a_press_is_free() {
            return 0;
        }
        self.candidates.clear();
        self.candidates.push(0);
        let min_fill = self.settings.min_fill;
        for (i, (v, k)) in env
            .volumes()
            .iter()
            .zip(&env.layout().containers)
            .enumerate()
        {
            if *v > 0.0 && *v >= min_fill * k.lo {
                self.candidates.push(i + 1);
            }
        }
        if self.candidates.len() == 1 {
            return 0;
        }
        if !self
            .twin
            .as_ref()
            .is_some_and(|twin| twin.same_facility(env))
        {
            self.twin = Some(env.planning_twin());
        }
        self.planned += 1;
        // Only a margin asks the base: at 0 the planner is what it was,
        // without the base's call. A base action that is no candidate
        // (below min_fill) leaves the best mean to decide.
        let margin = self.settings.deviation_margin;
        let base_action = if margin > 0.0 {
            let action = self.reference.act(env);
            self.candidates.iter().position(|&c| c == action)
        } else {
            None
        };
        let decision = derive_seed(self.episode_seed, "planner-decision", env.t() as u64);
        self.scores.clear();
        self.scores.resize(self.candidates.len(), 0.0);
        for k in 0..self.settings.rollouts {
            let seed = derive_seed(decision, "planner-rollout", k as u64);
            for c in 0..self.candidates.len() {
                let score = self.rollout(env, self.candidates[c], seed);
                self.scores[c] += score;
            }
        }
        // The scores are sums over the same K rollouts: the margin on the
        // means is K times the margin on the sums.
        let margin_sum = margin * self.settings.rollouts as f64;
        self.candidates[choose(&self.scores, base_action, margin_sum)]
    }

    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::facility::{ContainerSpec, Layout};
    use crate::scenario::TerminalValue;
    use crate::sim::Press;

    fn defaults() -> (PlannerConfig, BaselineKind) {
        PlannerConfig::from_scenario(&Scenario::embedded())
    }

    /// A at its lower peak 10, B at 5, the press free; the planner of the
    /// defaults scoring with phase 2, 4 rollouts of 10 steps, no terminal
    /// value; its base rule.
    fn at_the_lower_peak() -> (Env, PlannerConfig, BaselineKind) {
        let mut env = two_containers(&Scenario::embedded().variant(None).unwrap());
        env.set_state(&[10.0, 5.0], &[Press::default()]);
        let (config, base) = bimodal();
        let today = config
            .with_budget(4, 10)
            .with_terminal(TerminalSettings::NONE);
        (env, today, base)
    }

    /// The defaults scoring with reward phase 2, where a lower-peak empty
    /// earns half a higher-peak one: the figures the tests below reason with.
    fn bimodal() -> (PlannerConfig, BaselineKind) {
        let (config, base) = defaults();
        let objective = PlanningObjective {
            reward_phase: RewardPhase::Two,
            ..config.objective
        };
        (
            PlannerConfig {
                objective,
                ..config
            },
            base,
        )
    }

    fn planner(rollouts: usize, horizon: usize) -> McPlanner {
        let (config, base) = defaults();
        McPlanner::over_rule(base, config.with_budget(rollouts, horizon)).unwrap()
    }

    fn env(layout: &str) -> Env {
        let s = Scenario::embedded();
        let config = s.env_config(&s.variant(None).unwrap());
        Env::new(Arc::new(s.layout(layout).unwrap()), Arc::new(config))
    }

    #[test]
    fn no_rollouts_or_no_horizon_is_refused() {
        let (config, base) = defaults();
        for (k, h, key) in [(0, 60, "planner.rollouts"), (16, 0, "planner.horizon")] {
            let error = McPlanner::over_rule(base, config.with_budget(k, h))
                .err()
                .expect("refused")
                .to_string();
            assert!(
                error.contains(key) && error.contains("at least 1"),
                "{error}"
            );
        }
    }

    /// A noise-free container of capacity 40 with peaks 20 and 10.
    fn calm(name: &str, mu: f64) -> ContainerSpec {
        ContainerSpec {
            name: name.into(),
            capacity: 40.0,
            mu,
            sigma: 0.0,
            bale_size: 10.0,
            press_slope: 10.0,
            press_offset: 100.0,
            hi: 20.0,
            lo: 10.0,
        }
    }

    fn two_containers(variant: &crate::scenario::VariantSettings) -> Env {
        let s = Scenario::embedded();
        let layout = Layout::new("ab".into(), vec![calm("a", 0.01), calm("b", 0.001)]);
        Env::new(Arc::new(layout), Arc::new(s.env_config(variant)))
    }

    #[test]
    fn it_empties_a_container_that_overflows_if_it_waits_one_more_step() {
        // A fills 0.6 per 60 s step: at 39.5 it passes its capacity of 40
        // in the next step unless emptied now. B is far from both peaks.
        let mut env = two_containers(&Scenario::embedded().variant(None).unwrap());
        env.set_state(&[39.5, 12.0], &[Press::default()]);
        let mut p = planner(4, 30);
        p.begin_episode(1);
        assert_eq!(p.act(&env), 1);
        // With the press busy there is nothing to plan.
        env.set_state(&[39.5, 12.0], &[Press::busy(120.0, Some(1))]);
        assert_eq!(p.act(&env), 0);
    }

    #[test]
    fn with_the_terminal_value_it_waits_for_the_higher_peak() {
        // A is at its lower peak 10 and reaches its higher peak 20 in 16.7
        // steps, past a 10-step horizon: today's planner sees 0.5 for
        // emptying now and nothing for waiting, so it empties at the lower
        // peak. Valuing where the rollouts end (A at 16, 4 from its higher
        // peak, against A at 6 after an empty), it waits.
        let (env, today, base) = at_the_lower_peak();
        let mut p = McPlanner::over_rule(base, today).unwrap();
        p.begin_episode(1);
        assert_eq!(p.act(&env), 1, "today's planner empties at the lower peak");
        // Content, undiscounted: 0.8 of a higher-peak empty for waiting
        // against 0.5 + 0.3 for emptying, a tie at weight 1 (here a lower
        // peak of half the higher one earns half its reward), so weight
        // 1.5. Next empty: 0.99^6.7 against 0.5 + 0.99^23.3, weight 4.
        for (kind, weight, discount) in [
            (TerminalValue::Content, 1.5, 1.0),
            (TerminalValue::NextEmpty, 4.0, 0.99),
        ] {
            let valued = today.with_terminal(TerminalSettings {
                kind,
                weight,
                discount,
            });
            let mut p = McPlanner::over_rule(base, valued).unwrap();
            p.begin_episode(1);
            assert_eq!(p.act(&env), 0, "{kind:?}: it waits for the higher peak");
        }
    }

    #[test]
    fn a_terminal_weight_or_discount_out_of_range_is_refused() {
        let (config, base) = defaults();
        for (weight, discount, key) in [
            (-1.0, 0.99, "planner.terminal_weight"),
            (f64::INFINITY, 0.99, "planner.terminal_weight"),
            (1.0, 0.0, "planner.terminal_discount"),
            (1.0, 1.01, "planner.terminal_discount"),
        ] {
            let terminal = TerminalSettings {
                kind: TerminalValue::NextEmpty,
                weight,
                discount,
            };
            let error = McPlanner::over_rule(base, config.with_terminal(terminal))
                .err()
                .expect("refused")
                .to_string();
            assert!(error.contains(key), "{error}");
        }
    }

    #[test]
    fn at_margin_0_the_best_score_wins_whatever_the_base_would_do() {
        // Ties included: the first best wins, as without a margin.
        for scores in [[1.0, 2.0, 2.0], [2.0, 2.0, 1.0], [3.0, 1.0, 2.0]] {
            let best = choose(&scores, None, 0.0);
            for base in 0..scores.len() {
                assert_eq!(choose(&scores, Some(base), 0.0), best, "{scores:?}");
            }
        }
        // A margin keeps the base's candidate when it is less than the
        // margin below the best, and then only.
        assert_eq!(choose(&[1.0, 2.0, 1.5], Some(2), 0.6), 2);
        assert_eq!(choose(&[1.0, 2.0, 1.5], Some(2), 0.5), 1);
        assert_eq!(choose(&[1.0, 2.0, 1.5], None, 10.0), 1);
    }

    #[test]
    fn it_leaves_the_base_rules_action_only_for_a_gain_past_the_margin() {
        // A at its lower peak, B far from both: greedy-dual waits (no
        // collision foreseen); without a terminal value emptying A scores
        // about 0.5 (a lower-peak empty) and waiting 0 within 10 steps.
        let (env, today, base) = at_the_lower_peak();
        assert_eq!(Baseline::new(base).act(&env), 0, "the base waits");
        for (margin, action) in [(0.0, 1), (0.25, 1), (0.75, 0)] {
            let settings = PlannerConfig {
                deviation_margin: margin,
                ..today
            };
            let mut p = McPlanner::over_rule(base, settings).unwrap();
            p.begin_episode(1);
            assert_eq!(p.act(&env), action, "margin {margin}");
        }
    }

    #[test]
    fn with_a_margin_past_any_gain_it_acts_as_its_base_rule() {
        // No mean score of 10 steps differs by 1000: wherever greedy-dual's
        // action is a candidate (waiting always is), the planner takes it.
        let (config, base) = defaults();
        let settings = PlannerConfig {
            deviation_margin: 1000.0,
            ..config.with_budget(4, 10)
        };
        let mut p = McPlanner::over_rule(base, settings).unwrap();
        let mut rule = Baseline::new(base);
        let mut env = env("7b1p");
        env.reset(5);
        p.begin_episode(5);
        let (mut followed, mut emptied) = (0, 0);
        loop {
            let wanted = rule.act(&env);
            let a = p.act(&env);
            let candidate = wanted == 0 || {
                let (v, k) = (
                    env.volumes()[wanted - 1],
                    &env.layout().containers[wanted - 1],
                );
                v >= config.min_fill * k.lo
            };
            if candidate {
                assert_eq!(a, wanted, "step {}", env.t());
                followed += 1;
                emptied += usize::from(a != 0);
            }
            if env.step(a).done() {
                break;
            }
        }
        assert!(
            followed > 500 && emptied > 20,
            "{followed} steps, {emptied} empties"
        );
    }

    #[test]
    fn a_negative_or_infinite_margin_is_refused() {
        let (config, base) = defaults();
        for margin in [-0.1, f64::INFINITY, f64::NAN] {
            let settings = PlannerConfig {
                deviation_margin: margin,
                ..config
            };
            let error = McPlanner::over_rule(base, settings)
                .err()
                .expect("refused")
                .to_string();
            assert!(error.contains("planner.deviation_margin"), "{error}");
        }
    }

    #[test]
    fn rollouts_follow_nominal_rates_not_the_episodes_draw() {
        let mut variant = Scenario::embedded().variant(None).unwrap();
        variant.mu_cv = 0.5;
        let mut real = two_containers(&variant);
        real.reset(3);
        real.set_state(&[5.0, 5.0], &[Press::default()]);
        let mut twin = real.planning_twin();
        twin.continue_from(&real, 9);
        real.step(0);
        twin.step(0);
        let dt = real.config().dt;
        for (i, k) in twin.layout().containers.iter().enumerate() {
            // No noise: a step adds exactly the drift.
            assert!((twin.volumes()[i] - 5.0 - k.mu * dt).abs() < 1e-12);
            // The episode drew rates 50% around the roster's.
            assert!((real.volumes()[i] - 5.0 - k.mu * dt).abs() > 1e-6);
        }
    }

    #[test]
    fn the_first_decision_ignores_the_real_episodes_future_noise() {
        // Two episodes in the same state whose own generators differ: the
        // real episode's future is all that differs, and the planner must
        // decide the same in both.
        let mut decided = 0;
        for seed in 0..40 {
            let mut first = env("7b1p");
            first.reset(seed);
            let mut second = env("7b1p");
            second.reset(seed + 1_000);
            second.set_state(first.volumes(), first.presses());
            let mut p = planner(8, 40);
            p.begin_episode(seed);
            let a = p.act(&first);
            p.begin_episode(seed);
            assert_eq!(p.act(&second), a, "seed {seed}");
            decided += usize::from(p.planned_decisions() > 0);
            // And the two real episodes do go different ways.
            first.step(a);
            second.step(a);
            assert_ne!(first.volumes(), second.volumes(), "seed {seed}");
        }
        // Most starts need a plan: a container is past 0.75 of its lower peak.
        assert!(decided >= 20, "{decided} of 40 starts were planned");
    }
}
