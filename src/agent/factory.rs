//! Building a policy from what it is made of (docs/model.md, "Agents"): the
//! one place where the sweep's cells, `simulate` and `bench` turn a typed
//! description into a [`Policy`].

use std::sync::Arc;

use super::PpoPolicy;
use super::{
    Baseline, CollisionOverride, Critic, McPlanner, OverrideSettings, PlannerConfig, Policy,
    ThetaSchedule,
};
use crate::agent_kind::{BaselineKind, Composition, LearnedAgent, OverrideBase, SweepAgent};
use crate::collision::PairRisk;
use crate::nn::Mlp;
use crate::scenario::Scenario;

/// The collision-model override a policy is wrapped in (docs/collision.md).
#[derive(Clone)]
pub struct Override {
    pub model: Arc<dyn PairRisk>,
    pub settings: OverrideSettings,
    /// θ by block of hours instead of `settings.theta` (docs/theta-by-hour.md).
    pub schedule: Option<Arc<ThetaSchedule>>,
}

impl Override {
    /// The override with one θ (`settings.theta`) all shift.
    pub fn constant(model: Arc<dyn PairRisk>, settings: OverrideSettings) -> Self {
        Self {
            model,
            settings,
            schedule: None,
        }
    }
}

/// What a policy is made of.
#[derive(Clone)]
pub enum PolicySpec {
    Rule(BaselineKind),
    /// A trained policy, loaded by the `ppo` layer, which reads the
    /// weights' files and their records (docs/architecture.md).
    Trained(PpoPolicy),
    /// The scenario's online Monte Carlo planner (its `[planner]`), whose
    /// rollouts follow `base` after their first step, or the scenario's
    /// `planner.base` rule when there is none (docs/planner.md).
    Planner {
        base: Option<Box<PolicySpec>>,
        /// A trained policy's value network valuing the state a rollout
        /// ends in, instead of the scenario's model-based terminal value.
        critic: Option<Arc<Mlp>>,
    },
    /// `base` wrapped in the collision-model override.
    Overridden {
        base: Box<PolicySpec>,
        with: Override,
    },
}

impl PolicySpec {
    /// The policy of a sweep agent, by its composition: `trained` gives the
    /// loaded policy of a learned agent (the one an override over PPO-CL
    /// wraps too), `with` the override of an overridden agent; each is
    /// asked for only when the agent needs it.
    pub fn of_agent(
        agent: SweepAgent,
        trained: impl FnOnce(LearnedAgent) -> PpoPolicy,
        with: impl FnOnce() -> anyhow::Result<Override>,
    ) -> anyhow::Result<Self> {
        Ok(match agent.composition() {
            Composition::Rule(kind) => Self::Rule(kind),
            Composition::Learned(learned) => Self::Trained(trained(learned)),
            Composition::Planner => Self::Planner {
                base: None,
                critic: None,
            },
            Composition::Overridden(base) => {
                let with = with()?;
                let base = match base {
                    OverrideBase::Baseline(kind) => Self::Rule(kind),
                    OverrideBase::PpoCl => Self::Trained(trained(LearnedAgent::PpoCl)),
                    OverrideBase::Planner => Self::Planner {
                        base: None,
                        critic: None,
                    },
                };
                base.overridden(with)
            }
        })
    }

    /// This policy wrapped in the override `with`.
    pub fn overridden(self, with: Override) -> Self {
        Self::Overridden {
            base: Box::new(self),
            with,
        }
    }
}

/// The policy `spec` describes, with the planner's settings from
/// `scenario`; refuses the planner's refusals (no rollouts, no horizon, a
/// `planner.base` that is no rule) and a planner whose rollouts would
/// follow another planner or an override.
pub fn build(spec: PolicySpec, scenario: &Scenario) -> anyhow::Result<Box<dyn Policy>> {
    Ok(match spec {
        PolicySpec::Rule(kind) => Box::new(Baseline::new(kind)),
        PolicySpec::Trained(policy) => Box::new(policy),
        PolicySpec::Planner { base, critic } => {
            let (config, rule) = PlannerConfig::from_scenario(scenario);
            let base = match base.map(|base| *base) {
                None => PolicySpec::Rule(rule),
                Some(base @ (PolicySpec::Rule(_) | PolicySpec::Trained(_))) => base,
                Some(PolicySpec::Planner { .. } | PolicySpec::Overridden { .. }) => anyhow::bail!(
                    "the planner's rollouts follow a rule or a trained policy (docs/planner.md), not another planner or an overridden policy"
                ),
            };
            Box::new(
                McPlanner::new(build(base, scenario)?, config)?
                    .with_critic(critic.map(Critic::new)),
            )
        }
        PolicySpec::Overridden { base, with } => Box::new(
            CollisionOverride::new(build(*base, scenario)?, with.model, with.settings)
                .with_schedule(with.schedule),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::features::FeatureSet;
    use crate::nn::Mlp;
    use crate::rng::seeded;
    use crate::scenario::RiskScore;
    use crate::sim::{Env, Press};

    /// A pair risk that is always its value, on one press's features.
    struct Constant(f32);

    impl PairRisk for Constant {
        fn probability(&self, _features: &[f32]) -> f32 {
            self.0
        }
        fn features(&self) -> FeatureSet {
            FeatureSet::new(true, 1)
        }
    }

    fn trained(name: &str) -> PpoPolicy {
        let layout = Scenario::embedded().layout("2b1p").unwrap();
        let network = Mlp::new(
            &[layout.observation_size(), 8, layout.len() + 1],
            0.01,
            &mut seeded(1),
        );
        PpoPolicy::new(name.to_string(), Arc::new(network), false)
    }

    fn always_overriding() -> Override {
        Override::constant(
            Arc::new(Constant(1.0)),
            OverrideSettings::new(0.5, 1.0, RiskScore::Max).unwrap(),
        )
    }

    fn name(spec: PolicySpec, scenario: &Scenario) -> String {
        build(spec, scenario).expect("built").name()
    }

    fn refusal(spec: PolicySpec, scenario: &Scenario) -> String {
        build(spec, scenario).err().expect("refused").to_string()
    }

    #[test]
    fn every_kind_is_built_under_its_name() {
        let scenario = Scenario::embedded();
        let planner = |base: Option<PolicySpec>| PolicySpec::Planner {
            critic: None,
            base: base.map(Box::new),
        };
        for (spec, expected) in [
            (PolicySpec::Rule(BaselineKind::GreedyDual), "greedy-dual"),
            (PolicySpec::Trained(trained("ppo-cl/seed3")), "ppo-cl/seed3"),
            (planner(None), "mc-planner"),
            (
                planner(Some(PolicySpec::Trained(trained("x")))),
                "mc-planner",
            ),
            (
                PolicySpec::Rule(BaselineKind::Noop).overridden(always_overriding()),
                "noop+cm",
            ),
            (
                planner(None).overridden(always_overriding()),
                "mc-planner+cm",
            ),
        ] {
            assert_eq!(name(spec, &scenario), expected);
        }
    }

    #[test]
    fn the_override_wraps_its_base() {
        let scenario = Scenario::embedded();
        let layout = Arc::new(scenario.layout("2b1p").unwrap());
        let config = Arc::new(scenario.env_config(&scenario.variant(None).unwrap()));
        let mut env = Env::new(layout.clone(), config);
        env.reset(0);
        let near_lower_peak: Vec<f64> = layout.containers.iter().map(|k| k.lo).collect();
        env.set_state(&near_lower_peak, &[Press::default()]);
        // noop waits; a certain collision makes the override empty one.
        let spec = PolicySpec::Rule(BaselineKind::Noop);
        assert_eq!(build(spec.clone(), &scenario).unwrap().act(&env), 0);
        let mut wrapped = build(spec.overridden(always_overriding()), &scenario).unwrap();
        assert_ne!(wrapped.act(&env), 0);
        assert!(wrapped.last_overridden());
    }

    #[test]
    fn a_sweep_agent_is_made_of_its_composition() {
        let scenario = Scenario::embedded();
        let unused = || -> anyhow::Result<Override> { panic!("no override asked for") };
        let of = |agent: SweepAgent| {
            let spec = PolicySpec::of_agent(
                agent,
                |learned| trained(&format!("{}/seed0", learned.name())),
                || Ok(always_overriding()),
            );
            name(spec.unwrap(), &scenario)
        };
        assert_eq!(of(SweepAgent::GreedyHigh), "greedy-high");
        assert_eq!(of(SweepAgent::NaivePpo), "naive-ppo/seed0");
        assert_eq!(of(SweepAgent::PpoClCm), "ppo-cl/seed0+cm");
        assert_eq!(of(SweepAgent::GreedyDualCm), "greedy-dual+cm");
        assert_eq!(of(SweepAgent::McPlanner), "mc-planner");
        assert_eq!(of(SweepAgent::McPlannerCm), "mc-planner+cm");
        let rule = PolicySpec::of_agent(SweepAgent::GreedyDual, |_| trained("x"), unused);
        assert_eq!(name(rule.unwrap(), &scenario), "greedy-dual");
        let error = PolicySpec::of_agent(
            SweepAgent::GreedyHighCm,
            |_| trained("x"),
            || anyhow::bail!("no model here"),
        )
        .err()
        .expect("refused");
        assert_eq!(error.to_string(), "no model here");
    }

    #[test]
    fn bad_planners_are_refused_with_their_reason() {
        let mut scenario = Scenario::embedded();
        let planner_over = |base: PolicySpec| PolicySpec::Planner {
            critic: None,
            base: Some(Box::new(base)),
        };
        let nested = planner_over(PolicySpec::Planner {
            base: None,
            critic: None,
        });
        let overridden =
            planner_over(PolicySpec::Rule(BaselineKind::Noop).overridden(always_overriding()));
        for spec in [nested, overridden] {
            assert_eq!(
                refusal(spec, &scenario),
                "the planner's rollouts follow a rule or a trained policy (docs/planner.md), not another planner or an overridden policy"
            );
        }
        // A scenario's settings passed its checker (and its base is a
        // rule by type); settings changed in code meet the planner's guard.
        scenario.planner.rollouts = 0;
        assert_eq!(
            refusal(
                PolicySpec::Planner {
                    base: None,
                    critic: None
                },
                &scenario
            ),
            "the planner needs at least 1 rollout per candidate (planner.rollouts = 0)"
        );
    }
}
