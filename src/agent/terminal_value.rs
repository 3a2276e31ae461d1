//! The value of the state a planner rollout ends in (docs/planner.md, "The
//! state a rollout ends in"): per container, its next empty as a rule that
//! empties at the higher peak would make it, from the model alone.
//!
//! From the rollout's last state every container fills at its nominal drift
//! (times the hour's inflow multiplier) until its higher peak, or is due at
//! once if past it. In the order they fall due (the fuller, by volume ÷
//! higher peak, first on a tie) each takes the first press free, as
//! greedy-high would give it, and keeps it for its press time. Its next
//! empty then comes after `s` seconds at the expected volume
//! `e = v + mu·s`, and is worth
//!
//! `γ^(s/dt) · ((1 − p)·(r(e) − safety) − p·overflow_penalty)`
//!
//! with `r` the planner's reward phase, `safety` the safety penalty when
//! `e` is above `hi + safety_margin`, and `p` the chance that the fill walk
//! passes the capacity first (the reflection principle on its noise:
//! `min(1, 2·Q((capacity − e)/(sigma·√s)))`). An empty that would come after
//! the shift's end is worth nothing: the shift does not see it. `content`
//! credits the container with only the share `v/e` of it that it holds
//! now, so that a container emptied within the rollout (and scored there)
//! is worth little again. The rollout's own empties are already scored:
//! this is only for what the containers hold when it stops.

use std::sync::Arc;

use statrs::function::erf::erfc;

use super::planner::PlanningObjective;
use crate::nn::Mlp;
use crate::scenario::TerminalValue;
use crate::sim::{Env, Press};

/// Which terminal value, its weight in a rollout's score, and its discount
/// per step (the scenario's `planner.terminal_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalSettings {
    pub kind: TerminalValue,
    pub weight: f64,
    pub discount: f64,
}

impl TerminalSettings {
    /// Today's planner: a rollout's score ends with its steps.
    pub const NONE: Self = Self {
        kind: TerminalValue::None,
        weight: 1.0,
        discount: 1.0,
    };
}

/// The critic of a trained policy as a terminal value (docs/planner.md,
/// "The critic of a trained policy"): its value network's estimate of the
/// return from the state a rollout ends in, under that policy and the
/// reward of its last training phase. Buffers kept between rollouts.
#[derive(Debug, Clone)]
pub struct Critic {
    network: Arc<Mlp>,
    observation: Vec<f32>,
    scratch: Vec<f32>,
}

impl Critic {
    /// A critic over `network`, a value network of one output that reads
    /// the observation of the layout it was trained for (the loader checks).
    pub fn new(network: Arc<Mlp>) -> Self {
        Self {
            observation: vec![0.0; network.input_size()],
            network,
            scratch: Vec::new(),
        }
    }

    /// The critic's value of `env`'s current state.
    pub fn value(&mut self, env: &Env) -> f64 {
        env.observe(&mut self.observation);
        f64::from(
            self.network
                .forward_one(&self.observation, &mut self.scratch)[0],
        )
    }
}

/// Buffers of the schedule, kept between rollouts (a rollout allocates
/// nothing).
#[derive(Debug, Clone, Default)]
pub struct TerminalScratch {
    /// (seconds until due, − volume ÷ higher peak, container) of every
    /// container that fills.
    due: Vec<(f64, f64, usize)>,
    /// Seconds from the last state until each press is free.
    free_in: Vec<f64>,
}

/// The weighted terminal value of `env`'s current state (0 for
/// [`TerminalValue::None`]).
pub fn terminal_value(
    env: &Env,
    settings: &TerminalSettings,
    objective: &PlanningObjective,
    scratch: &mut TerminalScratch,
) -> f64 {
    if settings.kind == TerminalValue::None || settings.weight == 0.0 {
        return 0.0;
    }
    let config = env.config();
    let dt = config.dt;
    let inflow = config.fill.drift_scale(env.t(), dt);
    let containers = &env.layout().containers;
    let volumes = env.volumes();
    scratch.due.clear();
    for (i, (k, &v)) in containers.iter().zip(volumes).enumerate() {
        let mu = k.mu * inflow;
        let due = if v >= k.hi {
            0.0
        } else if mu > 0.0 {
            (k.hi - v) / mu
        } else {
            continue;
        };
        scratch.due.push((due, -v / k.hi, i));
    }
    scratch
        .due
        .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    scratch.free_in.clear();
    scratch
        .free_in
        .extend(env.presses().iter().map(Press::free_in));
    let steps_left = config.steps.saturating_sub(env.t()) as f64;
    // γ^(s/dt) as one exp per container.
    let log_discount_per_second = settings.discount.ln() / dt;
    let mut value = 0.0;
    for &(due, _, i) in &scratch.due {
        let (j, free_in) = scratch
            .free_in
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a layout has a press");
        let k = &containers[i];
        let wait = due.max(free_in);
        let e = volumes[i] + k.mu * inflow * wait;
        scratch.free_in[j] = wait + k.press_time(e);
        if wait / dt >= steps_left {
            continue;
        }
        let worth = next_empty_worth(env, i, wait, e, objective);
        let share = match settings.kind {
            TerminalValue::Content if e > 0.0 => volumes[i] / e,
            TerminalValue::Content => 0.0,
            _ => 1.0,
        };
        value += (log_discount_per_second * wait).exp() * share * worth;
    }
    settings.weight * value
}

/// What container `i`'s next empty, after `wait` seconds at the expected
/// volume `e`, is worth to the planner: its reward less its safety penalty
/// if it comes, the overflow penalty if the walk overflows first.
fn next_empty_worth(env: &Env, i: usize, wait: f64, e: f64, objective: &PlanningObjective) -> f64 {
    let k = &env.layout().containers[i];
    let mut reward = env
        .config()
        .reward
        .empty_reward(objective.reward_phase, e, k.hi, k.lo);
    if e > k.hi + objective.safety_margin {
        reward -= objective.safety_penalty;
    }
    let spread = k.sigma * wait.sqrt();
    let overflow = if e > k.capacity {
        1.0
    } else if spread > 0.0 && k.capacity - e < 9.0 * spread {
        // (Beyond 9 spreads the chance is below 1e-18: not worth an erfc.)
        // 2·Q(z) = erfc(z/√2), the chance a driftless walk passes a level
        // z spreads above its end; the drift is in e.
        erfc((k.capacity - e) / (spread * std::f64::consts::SQRT_2)).min(1.0)
    } else {
        0.0
    };
    (1.0 - overflow) * reward - overflow * objective.overflow_penalty
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::facility::{ContainerSpec, Layout};
    use crate::reward::RewardPhase;
    use crate::scenario::Scenario;

    /// A container of capacity 40 with peaks 20 and 10 filling `mu` per
    /// second (0.6 per 60 s step at 0.01), with noise `sigma`.
    fn container(name: &str, mu: f64, sigma: f64) -> ContainerSpec {
        ContainerSpec {
            name: name.into(),
            capacity: 40.0,
            mu,
            sigma,
            bale_size: 10.0,
            press_slope: 10.0,
            press_offset: 100.0,
            hi: 20.0,
            lo: 10.0,
        }
    }

    fn env_of(containers: Vec<ContainerSpec>) -> Env {
        let s = Scenario::embedded();
        let config = s.env_config(&s.variant(None).unwrap());
        Env::new(
            Arc::new(Layout::new("t".into(), containers)),
            Arc::new(config),
        )
    }

    fn objective() -> PlanningObjective {
        PlanningObjective {
            reward_phase: RewardPhase::Two,
            overflow_penalty: 10.0,
            safety_penalty: 1.0,
            safety_margin: 5.0,
            collision_penalty: 0.1,
        }
    }

    fn settings(kind: TerminalValue) -> TerminalSettings {
        TerminalSettings {
            kind,
            weight: 1.0,
            discount: 0.99,
        }
    }

    fn value_at(env: &mut Env, volumes: &[f64], presses: &[Press], kind: TerminalValue) -> f64 {
        env.set_state(volumes, presses);
        terminal_value(
            env,
            &settings(kind),
            &objective(),
            &mut TerminalScratch::default(),
        )
    }

    const FREE: [Press; 1] = [Press {
        remaining: 0.0,
        pressing: None,
        down: 0.0,
    }];

    #[test]
    fn a_container_nearer_its_higher_peak_is_worth_more_than_an_empty_one() {
        let mut env = env_of(vec![container("a", 0.01, 0.05)]);
        for kind in [TerminalValue::NextEmpty, TerminalValue::Content] {
            let empty = value_at(&mut env, &[0.0], &FREE, kind);
            let near = value_at(&mut env, &[18.0], &FREE, kind);
            let at_lower = value_at(&mut env, &[10.0], &FREE, kind);
            assert!(
                near > at_lower && at_lower > empty,
                "{kind:?}: {near} {at_lower} {empty}"
            );
            // And none of the terminal value at all when it is off.
            assert_eq!(value_at(&mut env, &[18.0], &FREE, TerminalValue::None), 0.0);
        }
        // An empty container is worth nothing of what it holds.
        assert_eq!(
            value_at(&mut env, &[0.0], &FREE, TerminalValue::Content),
            0.0
        );
    }

    #[test]
    fn a_container_past_its_critical_limit_is_worth_less() {
        // Higher peak 20, critical limit 25 (safety margin 5), capacity 40.
        let mut env = env_of(vec![container("a", 0.01, 0.05)]);
        let busy = [Press::busy(600.0, Some(0))];
        let at_peak = value_at(&mut env, &[20.0], &FREE, TerminalValue::NextEmpty);
        let past = value_at(&mut env, &[26.0], &FREE, TerminalValue::NextEmpty);
        assert!(past < at_peak - 1.0, "{past} against {at_peak}");
        // Near capacity with the press busy for 10 more minutes: it overflows
        // before it can be emptied (36 + 0.01 × 600 = 42 > 40).
        let doomed = value_at(&mut env, &[36.0], &busy, TerminalValue::NextEmpty);
        assert!(doomed < -5.0, "{doomed}");
    }

    #[test]
    fn values_by_hand_for_noise_free_containers_and_one_press() {
        // a: at 10, due at its higher peak 20 after 1000 s (16.67 steps),
        // emptied there at reward ≈ 1. b: at 20, due now, first (it is
        // fuller), and its press time 100 + 10 × 20/10 = 120 s does not
        // reach a's turn.
        let mut env = env_of(vec![container("a", 0.01, 0.0), container("b", 0.01, 0.0)]);
        let p = objective();
        let r_hi = env
            .config()
            .reward
            .empty_reward(RewardPhase::Two, 20.0, 20.0, 10.0);
        let both = FREE;
        let expected = 0.99f64.powf(1000.0 / 60.0) * r_hi + r_hi;
        let got = value_at(&mut env, &[10.0, 20.0], &both, TerminalValue::NextEmpty);
        assert!((got - expected).abs() < 1e-12, "{got} against {expected}");
        let got = value_at(&mut env, &[10.0, 20.0], &both, TerminalValue::Content);
        let expected = 0.99f64.powf(1000.0 / 60.0) * r_hi * 0.5 + r_hi;
        assert!((got - expected).abs() < 1e-12, "{got} against {expected}");
        // Both due now: the second waits the first's 120 s of pressing and
        // is emptied at 21.2, a little past its peak.
        let got = value_at(&mut env, &[20.0, 20.0], &both, TerminalValue::NextEmpty);
        let late = env
            .config()
            .reward
            .empty_reward(RewardPhase::Two, 21.2, 20.0, 10.0);
        let expected = r_hi + 0.99f64.powf(2.0) * late;
        assert!((got - expected).abs() < 1e-12, "{got} against {expected}");
        // The weight scales it, and an empty due after the shift is nothing.
        let mut twice = settings(TerminalValue::NextEmpty);
        twice.weight = 2.0;
        env.set_state(&[10.0, 20.0], &both);
        let scratch = &mut TerminalScratch::default();
        let weighted = terminal_value(&env, &twice, &p, scratch);
        let once = value_at(&mut env, &[10.0, 20.0], &both, TerminalValue::NextEmpty);
        assert!((weighted - 2.0 * once).abs() < 1e-12);
        let mut late_env = env_of(vec![container("a", 0.0001, 0.0)]);
        assert_eq!(
            value_at(&mut late_env, &[10.0], &FREE, TerminalValue::NextEmpty),
            0.0
        );
    }
}
