//! The inference-time override (docs/collision.md): wraps any policy, and when it
//! would wait with the press free, empties the riskiest container near a
//! peak if the collision model says a collision is likely.

use std::sync::Arc;

use super::Policy;
use crate::collision::features::{write_features, FeatureSet, PairSide, PressTimes, MAX_FEATURES};
use crate::collision::PairRisk;
use crate::scenario::{RiskScore, ThetaBlocks};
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

/// One override threshold per block of hours of the shift
/// (docs/theta-by-hour.md): step `t` uses the θ of the block of the hour it
/// begins in.
#[derive(Debug, Clone, PartialEq)]
pub struct ThetaSchedule {
    blocks: ThetaBlocks,
    thetas: Vec<f64>,
}

impl ThetaSchedule {
    /// A θ per block, each in (0, 1].
    pub fn new(blocks: ThetaBlocks, thetas: Vec<f64>) -> anyhow::Result<Self> {
        anyhow::ensure!(
            thetas.len() == blocks.len(),
            "{} θ for {} blocks ({blocks}): one θ per block",
            thetas.len(),
            blocks.len()
        );
        if let Some(theta) = thetas.iter().find(|t| !(**t > 0.0 && **t <= 1.0)) {
            anyhow::bail!("θ = {theta}: each block's threshold must lie in (0, 1]");
        }
        Ok(Self { blocks, thetas })
    }

    /// The same θ in every block.
    pub fn uniform(blocks: ThetaBlocks, theta: f64) -> anyhow::Result<Self> {
        let thetas = vec![theta; blocks.len()];
        Self::new(blocks, thetas)
    }

    /// A schedule written `0-4:0.1,4-6:0.3,6-10:0.2` (hours `a` to `b` at
    /// θ), whose blocks follow each other from hour 0 to the shift's
    /// `shift_hours`; the error says what is wrong and what is allowed.
    pub fn parse(text: &str, shift_hours: usize) -> anyhow::Result<Self> {
        let mut bounds = vec![];
        let mut thetas = vec![];
        for part in text.split(',').map(str::trim) {
            let parsed = part.split_once(':').and_then(|(span, theta)| {
                let (from, to) = span.split_once('-')?;
                let hour = |h: &str| h.trim().parse::<u32>().ok().map(f64::from);
                Some((hour(from)?, hour(to)?, theta.trim().parse::<f64>().ok()?))
            });
            let Some((from, to, theta)) = parsed else {
                anyhow::bail!(
                    "`{part}`: write each block as FROM-TO:θ in whole hours, e.g. 0-4:0.1,4-6:0.3,6-10:0.2"
                );
            };
            anyhow::ensure!(
                bounds.last().is_none_or(|&end| end == from),
                "`{part}`: each block starts where the one before ends (hour {}), in order",
                bounds.last().copied().unwrap_or(0.0)
            );
            if bounds.is_empty() {
                bounds.push(from);
            }
            bounds.push(to);
            thetas.push(theta);
        }
        let blocks = ThetaBlocks::new(&bounds, shift_hours)
            .map_err(|allowed| anyhow::anyhow!("`{text}`: the blocks must have {allowed}"))?;
        Self::new(blocks, thetas)
    }

    pub fn blocks(&self) -> &ThetaBlocks {
        &self.blocks
    }

    pub fn thetas(&self) -> &[f64] {
        &self.thetas
    }

    /// The threshold of step `t` of `dt` seconds.
    pub fn theta_at(&self, t: usize, dt: f64) -> f64 {
        self.thetas[self.blocks.block_of_step(t, dt)]
    }
}

impl std::fmt::Display for ThetaSchedule {
    /// As `--theta-by-hour` takes it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self
            .blocks
            .bounds()
            .windows(2)
            .zip(&self.thetas)
            .map(|(w, theta)| format!("{}-{}:{theta}", w[0], w[1]))
            .collect();
        write!(f, "{}", parts.join(","))
    }
}

/// A policy with a collision-model override.
#[derive(Clone)]
pub struct CollisionOverride {
    base: Box<dyn Policy>,
    model: Arc<dyn PairRisk>,
    settings: OverrideSettings,
    /// θ by hour instead of `settings.theta`.
    schedule: Option<Arc<ThetaSchedule>>,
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
            schedule: None,
            overridden: false,
        }
    }

    /// The override with θ by hour from `schedule` instead of one θ.
    pub fn with_schedule(mut self, schedule: Option<Arc<ThetaSchedule>>) -> Self {
        self.schedule = schedule;
        self
    }

    /// The threshold of the step the facility is at.
    fn theta(&self, env: &Env) -> f64 {
        match &self.schedule {
            None => self.settings.theta,
            Some(schedule) => schedule.theta_at(env.t(), env.config().dt),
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
        let theta = self.theta(env);
        if action != 0 || !env.a_press_is_free() || theta >= 1.0 {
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
        if best.0 != 0 && best.1 >= theta {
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
