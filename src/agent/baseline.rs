//! Rule-based agents (docs/model.md, "Agents"): the floor every learned agent must beat.

use rand::Rng;

use super::Policy;
use crate::agent_kind::BaselineKind;
use crate::rng::{seeded, SimRng};
use crate::sim::Env;

/// A rule-based policy.
#[derive(Debug, Clone)]
pub struct Baseline {
    kind: BaselineKind,
    rng: SimRng,
}

/// How close to its higher peak a container must be for greedy-high.
const GREEDY_HIGH_MARGIN: f64 = 0.5;
/// How close to its lower peak a container must be for greedy-dual's fallback.
const GREEDY_DUAL_LOWER_BAND: f64 = 1.0;

impl Baseline {
    pub fn new(kind: BaselineKind) -> Self {
        Self {
            kind,
            rng: seeded(0),
        }
    }
}

impl Policy for Baseline {
    fn name(&self) -> String {
        self.kind.name().to_string()
    }

    fn begin_episode(&mut self, seed: u64) {
        self.rng = seeded(seed);
    }

    fn act(&mut self, env: &Env) -> usize {
        match self.kind {
            BaselineKind::Random => self.rng.gen_range(0..=env.layout().len()),
            BaselineKind::Noop => 0,
            BaselineKind::GreedyHigh => greedy_high(env),
            BaselineKind::GreedyDual => greedy_dual(env),
        }
    }

    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

fn greedy_high(env: &Env) -> usize {
    if !env.a_press_is_free() {
        return 0;
    }
    let mut best = 0;
    let mut best_ratio = f64::NEG_INFINITY;
    for (i, (v, k)) in env
        .volumes()
        .iter()
        .zip(&env.layout().containers)
        .enumerate()
    {
        let ratio = v / k.hi;
        if *v >= k.hi - GREEDY_HIGH_MARGIN && ratio > best_ratio {
            best = i + 1;
            best_ratio = ratio;
        }
    }
    best
}

/// Seconds until `v` reaches `target` at the mean fill rate `mu`.
fn time_to(v: f64, target: f64, mu: f64) -> f64 {
    if v >= target {
        0.0
    } else if mu > 0.0 {
        (target - v) / mu
    } else {
        f64::INFINITY
    }
}

fn greedy_dual(env: &Env) -> usize {
    let high = greedy_high(env);
    if high != 0 || !env.a_press_is_free() {
        return high;
    }
    let containers = &env.layout().containers;
    let volumes = env.volumes();
    // The press free now goes to whichever container reaches its higher
    // peak first; a container that gets there while that press is busy
    // collides only if every other press is still busy too.
    let others_busy_for = env.second_press_free_in();
    // Among containers near their lower peak, take the one whose foreseen
    // collision comes soonest.
    let mut best = 0;
    let mut best_time = f64::INFINITY;
    for (c, kc) in containers.iter().enumerate() {
        let vc = volumes[c];
        if (vc - kc.lo).abs() > GREEDY_DUAL_LOWER_BAND {
            continue;
        }
        let reach_c = time_to(vc, kc.hi, kc.mu);
        let collides = containers.iter().enumerate().any(|(j, kj)| {
            if j == c {
                return false;
            }
            let reach_j = time_to(volumes[j], kj.hi - GREEDY_HIGH_MARGIN, kj.mu);
            reach_j < reach_c && reach_c < reach_j + kj.press_time(kj.hi)
        }) && reach_c < others_busy_for;
        if collides && reach_c < best_time {
            best = c + 1;
            best_time = reach_c;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::facility::Layout;
    use crate::scenario::Scenario;
    use crate::sim::Press;

    fn env(layout: &str) -> Env {
        let s = Scenario::embedded();
        let config = s.env_config(&s.variant(None).unwrap());
        Env::new(Arc::new(s.layout(layout).unwrap()), Arc::new(config))
    }

    fn layout_peaks(env: &Env) -> Vec<(f64, f64)> {
        let layout: &Layout = env.layout();
        layout.containers.iter().map(|k| (k.hi, k.lo)).collect()
    }

    #[test]
    fn greedy_high_takes_the_fullest_relative_to_its_peak() {
        let mut e = env("3b1p");
        let peaks = layout_peaks(&e);
        // Container 0 is below its margin; 1 and 2 are past it, 2 relatively more.
        e.set_state(
            &[peaks[0].0 - 1.0, peaks[1].0 - 0.4, peaks[2].0 + 0.5],
            &[Press::default()],
        );
        assert_eq!(Baseline::new(BaselineKind::GreedyHigh).act(&e), 3);
        e.set_state(&[peaks[0].0 - 1.0, 1.0, 1.0], &[Press::default()]);
        assert_eq!(Baseline::new(BaselineKind::GreedyHigh).act(&e), 0);
    }

    #[test]
    fn greedy_waits_while_the_press_is_busy() {
        let mut e = env("2b1p");
        let peaks = layout_peaks(&e);
        e.set_state(&[peaks[0].0 + 1.0, 0.0], &[Press::busy(100.0, Some(1))]);
        assert_eq!(Baseline::new(BaselineKind::GreedyHigh).act(&e), 0);
        assert_eq!(Baseline::new(BaselineKind::GreedyDual).act(&e), 0);
    }

    fn two_container_env(mu_b: f64) -> Env {
        two_container_env_with(mu_b, 1)
    }

    fn two_container_env_with(mu_b: f64, presses: usize) -> Env {
        let spec = |name: &str, mu: f64| crate::facility::ContainerSpec {
            name: name.into(),
            capacity: 40.0,
            mu,
            sigma: 0.0,
            bale_size: 10.0,
            press_slope: 100.0,
            press_offset: 100.0,
            hi: 20.0,
            lo: 10.0,
        };
        let s = Scenario::embedded();
        let config = s.env_config(&s.variant(None).unwrap());
        let layout =
            Layout::new("ab".into(), vec![spec("a", 0.01), spec("b", mu_b)]).with_presses(presses);
        Env::new(Arc::new(layout), Arc::new(config))
    }

    #[test]
    fn greedy_dual_empties_at_the_lower_peak_before_a_foreseen_collision() {
        // A reaches 19.5 (its peak minus the margin) in 10 s and then holds
        // the press for 100 + 100·20/10 = 300 s. B sits 0.5 above its lower
        // peak and needs (20 − 10.5)/mu_b seconds to reach its higher peak.
        let mut fast_b = two_container_env(0.05); // 190 s: inside A's press window
        fast_b.set_state(&[19.4, 10.5], &[Press::default()]);
        assert_eq!(Baseline::new(BaselineKind::GreedyDual).act(&fast_b), 2);
        assert_eq!(Baseline::new(BaselineKind::GreedyHigh).act(&fast_b), 0);

        let mut slow_b = two_container_env(0.01); // 950 s: after A's press window
        slow_b.set_state(&[19.4, 10.5], &[Press::default()]);
        assert_eq!(Baseline::new(BaselineKind::GreedyDual).act(&slow_b), 0);

        // Outside the ±1 band around the lower peak there is no fallback.
        fast_b.set_state(&[19.4, 8.5], &[Press::default()]);
        assert_eq!(Baseline::new(BaselineKind::GreedyDual).act(&fast_b), 0);
    }

    #[test]
    fn greedy_dual_foresees_a_collision_only_if_every_other_press_is_still_busy() {
        // As above, B reaches its higher peak in 190 s, inside A's window.
        let mut env = two_container_env_with(0.05, 2);
        let free = Press::default();
        env.set_state(&[19.4, 10.5], &[free, Press::busy(100.0, None)]);
        assert_eq!(Baseline::new(BaselineKind::GreedyDual).act(&env), 0);
        env.set_state(&[19.4, 10.5], &[Press::busy(1000.0, None), free]);
        assert_eq!(Baseline::new(BaselineKind::GreedyDual).act(&env), 2);
    }

    #[test]
    fn random_covers_every_action() {
        let e = env("3b1p");
        let mut p = Baseline::new(BaselineKind::Random);
        p.begin_episode(7);
        let mut seen = [0usize; 4];
        for _ in 0..4000 {
            seen[p.act(&e)] += 1;
        }
        // Each of 4 actions: expected 1000, sd ≈ 27; 850 is > 5 sd away.
        assert!(seen.iter().all(|&c| c > 850), "{seen:?}");
    }
}
