//! The inference-time override (docs/collision.md): wraps any policy, and when it
//! would wait with the press free, empties the riskiest container near a
//! peak if the collision model says a collision is likely.

use std::sync::Arc;

use super::Policy;
use crate::collision::features::{write_features, FeatureSet, PairSide, PressTimes, MAX_FEATURES};
use crate::collision::PairRisk;
use crate::scenario::RiskScore;
use crate::sim::Env;

/// The override's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverrideSettings {
    /// Fire when the top candidate's risk is at least this; 1 disables.
    pub theta: f64,
    /// Candidates are within `delta` of the lower peak or at or above the
    /// higher peak minus `delta`.
    pub delta: f64,
    pub risk: RiskScore,
}

impl OverrideSettings {
    /// The settings, refusing a θ outside [0, 1] (or NaN), which would
    /// make the override fire always or never without saying so.
    pub fn new(theta: f64, delta: f64, risk: RiskScore) -> anyhow::Result<Self> {
        anyhow::ensure!(
            (0.0..=1.0).contains(&theta),
            "θ = {theta}: the override threshold must lie in [0, 1]"
        );
        Ok(Self { theta, delta, risk })
    }
}

/// A policy with a collision-model override.
#[derive(Clone)]
pub struct CollisionOverride {
    base: Box<dyn Policy>,
    model: Arc<dyn PairRisk>,
    settings: OverrideSettings,
    overridden: bool,
}

impl CollisionOverride {
    pub fn new(
        base: Box<dyn Policy>,
        model: Arc<dyn PairRisk>,
        settings: OverrideSettings,
    ) -> Self {
        Self {
            base,
            model,
            settings,
            overridden: false,
        }
    }

    /// The risk score of container `i` against every other container.
    /// Only pairs that involve a candidate are ever queried.
    fn risk(&self, env: &Env, i: usize, features: &mut [f32; MAX_FEATURES]) -> f64 {
        let set = self.model.features();
        let count = set.count();
        let mut max = 0.0f64;
        let mut none = 1.0f64;
        for j in (0..env.layout().len()).filter(|&j| j != i) {
            pair_features(env, i, j, set, features);
            let p = f64::from(self.model.probability(&features[..count]));
            max = max.max(p);
            none *= 1.0 - p;
        }
        match self.settings.risk {
            RiskScore::Max => max,
            RiskScore::NoisyOr => 1.0 - none,
        }
    }
}

/// The features of pair `(i, j)` in the facility's current state, with the
/// roster's nominal rates (an operator knows those, not an episode's draw).
pub fn pair_features(env: &Env, i: usize, j: usize, set: FeatureSet, out: &mut [f32]) {
    let containers = &env.layout().containers;
    let side = |k: usize| PairSide {
        volume: env.volumes()[k],
        previous_volume: env.previous_volumes()[k],
        hi: containers[k].hi,
        mu: containers[k].mu,
        sigma: containers[k].sigma,
    };
    let presses = PressTimes {
        first_free_in: env.first_press_free_in(),
        second_free_in: env.second_press_free_in(),
    };
    write_features(&side(i), &side(j), presses, set, out);
}

impl Policy for CollisionOverride {
    fn name(&self) -> String {
        format!("{}+cm", self.base.name())
    }

    fn begin_episode(&mut self, seed: u64) {
        self.base.begin_episode(seed);
    }

    fn act(&mut self, env: &Env) -> usize {
        self.overridden = false;
        let action = self.base.act(env);
        if action != 0 || !env.a_press_is_free() || self.settings.theta >= 1.0 {
            return action;
        }
        let delta = self.settings.delta;
        let mut features = [0.0f32; MAX_FEATURES];
        let mut best = (0, f64::NEG_INFINITY);
        for (i, (v, k)) in env
            .volumes()
            .iter()
            .zip(&env.layout().containers)
            .enumerate()
        {
            let candidate = (v - k.lo).abs() <= delta || *v >= k.hi - delta;
            if candidate && *v > 0.0 {
                let risk = self.risk(env, i, &mut features);
                if risk > best.1 {
                    best = (i + 1, risk);
                }
            }
        }
        if best.0 != 0 && best.1 >= self.settings.theta {
            self.overridden = true;
            return best.0;
        }
        0
    }

    fn last_overridden(&self) -> bool {
        self.overridden
    }

    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
