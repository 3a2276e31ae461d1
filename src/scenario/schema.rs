//! The TOML schema of scenario and roster files, as serde types.
//!
//! Every table rejects unknown keys, so a typo (`dt_s = 60`) is an error and
//! never a silently ignored setting. Defaults are documented in docs/scenario.md.

use serde::{Deserialize, Serialize};

use super::costs::CostSettings;
use super::headroom::HeadroomSettings;
use super::outages::{BreakdownSettings, MaintenanceSettings};
use super::theta_blocks::ThetaByHourSettings;
use crate::agent_kind::SweepAgent;
use crate::reward::RewardParams;
use crate::sim::{ContainerScale, FillVariant};

/// The facility's container data (`roster.toml`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosterFile {
    /// The unit of every volume in the roster, as reports print it.
    #[serde(default = "default_volume_unit")]
    pub volume_unit: String,
    /// Capacity of every container that does not give its own.
    pub capacity: f64,
    #[serde(rename = "container")]
    pub containers: Vec<RosterContainer>,
}

/// What a roster that names no volume unit measures in.
pub const DEFAULT_VOLUME_UNIT: &str = "volume units";

fn default_volume_unit() -> String {
    DEFAULT_VOLUME_UNIT.to_string()
}

/// One container of the roster, in the roster's own units.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosterContainer {
    pub name: String,
    /// Drift of the fill random walk, volume units per second.
    pub fill_mu: f64,
    /// Noise of the fill random walk, volume units per sqrt(second).
    pub fill_sigma: f64,
    /// Volume of one bale.
    pub bale_size: f64,
    /// Press seconds per bale.
    pub press_slope_s: f64,
    /// Constant press seconds per emptying (conveyor transport).
    pub press_offset_s: f64,
    /// Ideal emptying volumes `[higher, lower]`.
    #[serde(deserialize_with = "two_peaks")]
    pub peaks: [f64; 2],
    /// Overrides the roster-wide capacity.
    #[serde(default)]
    pub capacity: Option<f64>,
}

/// `peaks` as exactly two volumes: a fixed-size array alone would read
/// the first two of a longer list and drop the rest without a word.
pub fn two_peaks<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<[f64; 2], D::Error> {
    let peaks = Vec::<f64>::deserialize(deserializer)?;
    <[f64; 2]>::try_from(peaks.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "`peaks` holds {} values {peaks:?}: give two, [higher, lower]",
            peaks.len()
        ))
    })
}

/// A study: which layouts, which dynamics, which rewards, which evaluation.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name, used for report folders.
    pub name: String,
    /// Path of the roster, relative to the scenario file.
    pub roster: String,
    /// Root of every random stream of the study.
    pub seed: u64,
    /// `NbMp` (first N roster containers, cycling, and M presses) or a
    /// table with explicit names.
    pub layouts: Vec<LayoutEntry>,
    pub episode: EpisodeSettings,
    #[serde(default)]
    pub init: InitSettings,
    #[serde(default)]
    pub reward: RewardSettings,
    #[serde(default)]
    pub collision: CollisionSettings,
    #[serde(default)]
    pub evaluation: EvaluationSettings,
    #[serde(default)]
    pub sweep: SweepSettings,
    #[serde(default)]
    pub sizing: SizingSettings,
    #[serde(default)]
    pub ppo: PpoSettings,
    #[serde(default)]
    pub curriculum: CurriculumSettings,
    #[serde(default)]
    pub planner: PlannerSettings,
    /// What the plant pays and earns (docs/costs.md); without it the
    /// report has no costs section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub costs: Option<CostSettings>,
    /// Fill-rate variants; the first is the default of `simulate`.
    #[serde(rename = "variant", default = "default_variants")]
    pub variants: Vec<VariantSettings>,
}

/// A layout is either `"NbMp"` or `{ name = "...", containers = [...],
/// presses = M }`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LayoutEntry {
    Prefix(String),
    Explicit(ExplicitLayout),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplicitLayout {
    pub name: String,
    /// Roster names; a name may repeat (the copies are `NAME#2`, …).
    pub containers: Vec<String>,
    #[serde(default = "one_press")]
    pub presses: usize,
}

fn one_press() -> usize {
    1
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSettings {
    /// Seconds per decision step.
    pub dt: f64,
    /// Steps after which an episode is truncated.
    pub steps: usize,
}

/// Initial volumes are `U(0, max)`, optionally clipped to each lower peak.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitSettings {
    #[serde(default = "default_init_max")]
    pub max: f64,
    #[serde(default = "default_true")]
    pub clip_to_lower_peak: bool,
}

impl Default for InitSettings {
    fn default() -> Self {
        Self {
            max: default_init_max(),
            clip_to_lower_peak: true,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardSettings {
    #[serde(default = "default_r_pen")]
    pub r_pen: f64,
    #[serde(default = "default_r_overflow")]
    pub r_overflow: f64,
    #[serde(default)]
    pub phase1: Phase1Settings,
    #[serde(default)]
    pub phase2: Phase2Settings,
    #[serde(default)]
    pub phase3: Phase3Settings,
}

impl RewardSettings {
    /// The parameters the simulator's reward function reads.
    pub fn params(&self) -> RewardParams {
        RewardParams {
            r_pen: self.r_pen,
            r_overflow: self.r_overflow,
            h: self.phase1.h,
            w: self.phase1.w,
            h_hi: self.phase2.h_hi,
            h_lo: self.phase2.h_lo,
            w_hi: self.phase2.w_hi,
            w_lo: self.phase2.w_lo,
            tolerance: self.phase3.tolerance,
        }
    }
}

impl Default for RewardSettings {
    fn default() -> Self {
        Self {
            r_pen: default_r_pen(),
            r_overflow: default_r_overflow(),
            phase1: Phase1Settings::default(),
            phase2: Phase2Settings::default(),
            phase3: Phase3Settings::default(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase1Settings {
    pub h: f64,
    pub w: f64,
}

impl Default for Phase1Settings {
    fn default() -> Self {
        Self { h: 1.0, w: 2.0 }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase2Settings {
    pub h_hi: f64,
    pub h_lo: f64,
    pub w_hi: f64,
    pub w_lo: f64,
}

impl Default for Phase2Settings {
    fn default() -> Self {
        Self {
            h_hi: 1.0,
            h_lo: 0.5,
            w_hi: 2.0,
            w_lo: 1.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase3Settings {
    /// An empty within this distance of a peak earns 1 (and counts as a hit).
    pub tolerance: f64,
}

impl Default for Phase3Settings {
    fn default() -> Self {
        Self { tolerance: 1.0 }
    }
}

/// Collision definition (metrics) and the collision model's settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSettings {
    /// A container is "waiting" at or above its higher peak minus `delta`.
    #[serde(default = "default_delta")]
    pub delta: f64,
    /// A busy step is a collision step when at least this many others wait.
    #[serde(default = "default_min_waiting")]
    pub min_waiting: usize,
    /// Override thresholds swept by the study.
    #[serde(default = "default_theta_grid")]
    pub theta_grid: Vec<f64>,
    /// How a candidate's pairwise risks combine.
    #[serde(default)]
    pub risk: RiskScore,
    /// The bounds in hours of a θ schedule's blocks (docs/theta-by-hour.md);
    /// empty = derived from each variant's `drift_by_hour`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub theta_blocks_hours: Vec<f64>,
    /// Hours whose inflow multipliers differ by at most this from their
    /// block's first hour share a block, when the blocks are derived.
    #[serde(default = "default_theta_block_tolerance")]
    pub theta_block_tolerance: f64,
    /// The offline pairwise model's data and training settings.
    #[serde(default)]
    pub model: CollisionModelSettings,
}

impl Default for CollisionSettings {
    fn default() -> Self {
        Self {
            delta: default_delta(),
            min_waiting: default_min_waiting(),
            theta_grid: default_theta_grid(),
            risk: RiskScore::default(),
            theta_blocks_hours: Vec::new(),
            theta_block_tolerance: default_theta_block_tolerance(),
            model: CollisionModelSettings::default(),
        }
    }
}

/// `max`: the riskiest pair decides; `noisy_or`: `1 − Π (1 − P)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RiskScore {
    #[default]
    Max,
    NoisyOr,
}

/// Monte Carlo pair data (docs/collision.md) and the boosted trees fitted on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionModelSettings {
    /// Pair simulations, one labelled row each.
    #[serde(default = "default_repetitions")]
    pub repetitions: u64,
    /// Look-ahead of the label, in steps.
    #[serde(default = "default_horizon")]
    pub horizon: usize,
    /// Steps a pair simulation runs beyond the horizon; the row is sampled
    /// among them so that its look-ahead is whole.
    #[serde(default = "default_lead_steps")]
    pub lead_steps: usize,
    /// `mu` and `sigma` are drawn uniformly within ± this fraction of the roster.
    #[serde(default = "default_rate_spread")]
    pub rate_spread: f64,
    /// Include the press's remaining busy time as a feature.
    #[serde(default = "default_true")]
    pub use_press_time: bool,
    /// Share of rows held out for evaluation.
    #[serde(default = "default_holdout")]
    pub holdout: f64,
    #[serde(default = "default_gbt_iterations")]
    pub iterations: usize,
    #[serde(default = "default_gbt_learning_rate")]
    pub learning_rate: f64,
    #[serde(default = "default_gbt_max_depth")]
    pub max_depth: usize,
}

impl Default for CollisionModelSettings {
    fn default() -> Self {
        Self {
            repetitions: default_repetitions(),
            horizon: default_horizon(),
            lead_steps: default_lead_steps(),
            rate_spread: default_rate_spread(),
            use_press_time: true,
            holdout: default_holdout(),
            iterations: default_gbt_iterations(),
            learning_rate: default_gbt_learning_rate(),
            max_depth: default_gbt_max_depth(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationSettings {
    /// Training seeds per agent and layout.
    #[serde(default = "default_policy_seeds")]
    pub policy_seeds: usize,
    /// Common tuning shifts of every candidate (θ, seed) before the race
    /// narrows them (docs/sweep.md, "Tuning and evaluation").
    #[serde(default = "default_rollouts")]
    pub rollouts: usize,
    /// An empty above `hi + safety_margin` violates the critical limit.
    #[serde(default = "default_safety_margin")]
    pub safety_margin: f64,
}

impl Default for EvaluationSettings {
    fn default() -> Self {
        Self {
            policy_seeds: default_policy_seeds(),
            rollouts: default_rollouts(),
            safety_margin: default_safety_margin(),
        }
    }
}

/// A fill-rate variant, applied per episode: scale factors first, then an
/// optional lognormal draw around the scaled value.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantSettings {
    pub name: String,
    #[serde(default = "default_one")]
    pub mu_scale: f64,
    #[serde(default = "default_one")]
    pub sigma_scale: f64,
    /// Coefficient of variation of a per-episode lognormal `mu` (0 = fixed).
    #[serde(default)]
    pub mu_cv: f64,
    /// Coefficient of variation of a per-episode lognormal `sigma` (0 = fixed).
    #[serde(default)]
    pub sigma_cv: f64,
    /// A daily inflow profile: the fill drift's multiplier in each hour of
    /// the shift, e.g. lower during breaks (empty = flat).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub drift_by_hour: Vec<f64>,
    /// Named containers' drift times a factor: how a headroom search
    /// (`sizing.headroom.containers`) grows a subset's inflow. Not a key
    /// of a scenario's own variants.
    #[serde(skip)]
    pub mu_scale_of: Option<ContainerScale>,
    /// Scheduled maintenance windows, `[[variant.maintenance]]` (none = none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub maintenance: Vec<MaintenanceSettings>,
    /// Random breakdowns, `[[variant.breakdown]]` (none = none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub breakdown: Vec<BreakdownSettings>,
}

impl VariantSettings {
    /// The departure from the roster's fill rates the simulator applies.
    pub fn fill(&self) -> FillVariant {
        FillVariant {
            mu_scale: self.mu_scale,
            sigma_scale: self.sigma_scale,
            mu_cv: self.mu_cv,
            sigma_cv: self.sigma_cv,
            drift_by_hour: self.drift_by_hour.clone(),
            mu_scale_of: self.mu_scale_of.clone(),
        }
    }

    pub fn nominal() -> Self {
        Self {
            name: "nominal".into(),
            mu_scale: 1.0,
            sigma_scale: 1.0,
            mu_cv: 0.0,
            sigma_cv: 0.0,
            drift_by_hour: Vec::new(),
            mu_scale_of: None,
            maintenance: Vec::new(),
            breakdown: Vec::new(),
        }
    }
}

fn default_variants() -> Vec<VariantSettings> {
    vec![VariantSettings::nominal()]
}
fn default_init_max() -> f64 {
    30.0
}
fn default_true() -> bool {
    true
}
fn default_r_pen() -> f64 {
    -0.1
}
fn default_r_overflow() -> f64 {
    -10.0
}
fn default_delta() -> f64 {
    1.0
}
fn default_min_waiting() -> usize {
    1
}
fn default_theta_block_tolerance() -> f64 {
    0.15
}
fn default_theta_grid() -> Vec<f64> {
    vec![0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9]
}
fn default_repetitions() -> u64 {
    2_000_000
}
fn default_horizon() -> usize {
    120
}
fn default_lead_steps() -> usize {
    40
}
fn default_rate_spread() -> f64 {
    0.3
}
fn default_holdout() -> f64 {
    0.1
}
fn default_gbt_iterations() -> usize {
    40
}
fn default_gbt_learning_rate() -> f64 {
    0.3
}
fn default_gbt_max_depth() -> usize {
    5
}
fn default_policy_seeds() -> usize {
    15
}
fn default_rollouts() -> usize {
    10
}
fn default_safety_margin() -> f64 {
    5.0
}
fn default_one() -> f64 {
    1.0
}

/// PPO hyperparameters, CleanRL's names and meanings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoSettings {
    /// Environments stepped together in a rollout.
    pub num_envs: usize,
    /// Steps per environment per rollout; batch = num_envs · num_steps.
    pub num_steps: usize,
    pub num_minibatches: usize,
    pub update_epochs: usize,
    pub gamma: f64,
    pub gae_lambda: f64,
    pub norm_adv: bool,
    pub clip_vloss: bool,
    pub ent_coef: f64,
    pub vf_coef: f64,
    pub max_grad_norm: f64,
    /// Decay the learning rate linearly to 0 within each phase.
    pub anneal_lr: bool,
    pub adam_eps: f64,
    /// Hidden layer sizes of both the policy and the value network.
    pub hidden: Vec<usize>,
    /// Episodes of the final evaluation stored with each trained policy.
    pub eval_episodes: u64,
    /// Env steps between deterministic checkpoint evaluations during
    /// training (the convergence curve); 0 = none.
    pub checkpoint_every: u64,
    /// Episodes of each checkpoint evaluation (the same ones every time).
    pub checkpoint_episodes: u64,
}

impl Default for PpoSettings {
    fn default() -> Self {
        Self {
            num_envs: 16,
            num_steps: 128,
            num_minibatches: 32,
            update_epochs: 4,
            gamma: 0.995,
            gae_lambda: 0.95,
            norm_adv: true,
            clip_vloss: true,
            ent_coef: 0.01,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            anneal_lr: true,
            adam_eps: 1e-5,
            hidden: vec![64, 64],
            eval_episodes: 50,
            checkpoint_every: 250_000,
            checkpoint_episodes: 16,
        }
    }
}

/// One phase of a training schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSettings {
    /// Reward phase 1, 2 or 3.
    pub reward: u8,
    /// Environment steps of this phase.
    pub budget: u64,
    /// Share of the phase, from its start, in which only the value net learns.
    #[serde(default)]
    pub frozen_fraction: f64,
    pub learning_rate: f64,
    pub clip_coef: f64,
    /// Stop an update's epochs once the approximate KL exceeds this.
    #[serde(default)]
    pub target_kl: Option<f64>,
}

/// The schedules of the learned agents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumSettings {
    #[serde(rename = "ppo-cl")]
    pub ppo_cl: Vec<PhaseSettings>,
    /// A single phase-3 schedule with the same total budget as `ppo-cl`.
    #[serde(rename = "naive-ppo")]
    pub naive_ppo: Vec<PhaseSettings>,
}

impl Default for CurriculumSettings {
    fn default() -> Self {
        let phase =
            |reward, budget, frozen_fraction, learning_rate, clip_coef, target_kl| PhaseSettings {
                reward,
                budget,
                frozen_fraction,
                learning_rate,
                clip_coef,
                target_kl,
            };
        Self {
            ppo_cl: vec![
                phase(1, 3_000_000, 0.0, 3e-4, 0.2, None),
                phase(2, 3_000_000, 0.25, 3e-4, 0.2, None),
                phase(3, 6_000_000, 0.0, 3e-4, 0.1, Some(0.01)),
            ],
            naive_ppo: vec![phase(3, 12_000_000, 0.0, 3e-4, 0.2, None)],
        }
    }
}

/// What `bunkerlab sweep` runs by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSettings {
    /// Agents of the grid: greedy-high, greedy-dual, naive-ppo, ppo-cl,
    /// ppo-cl+cm, and any rule-based `NAME+cm`.
    #[serde(default = "default_sweep_agents")]
    pub agents: Vec<SweepAgent>,
    /// Fill-rate variants of the grid (names of `[[variant]]`); empty = all.
    #[serde(default = "default_sweep_variants")]
    pub variants: Vec<String>,
    /// Resamples of the bootstrap confidence intervals.
    #[serde(default = "default_bootstrap_resamples")]
    pub bootstrap_resamples: usize,
    /// How θ\* is chosen per layout and override agent.
    #[serde(default)]
    pub theta_star: ThetaCriterion,
    /// Common tuning shifts a race of candidates may reach (with
    /// `theta_star = "targets"`): rounds double `evaluation.rollouts` up to
    /// it (docs/sweep.md, "The race").
    #[serde(default = "default_race_budget")]
    pub race_budget: usize,
    /// θ by hour after the sizing (docs/theta-by-hour.md, "In a sweep");
    /// absent = not studied.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_by_hour: Option<ThetaByHourSettings>,
}

/// The online Monte Carlo planner (docs/planner.md): at each decision with
/// a press free, `rollouts` rollouts of `horizon` steps per candidate
/// action, the first step taking the candidate and the rest the `base`
/// rule. A rollout scores the reward of `reward_phase` for every empty,
/// minus the penalties below, plus `terminal_weight` × the terminal value
/// of the state it stops in at its horizon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSettings {
    #[serde(default = "default_planner_rollouts")]
    pub rollouts: usize,
    /// Steps per rollout, the candidate's step included.
    #[serde(default = "default_planner_horizon")]
    pub horizon: usize,
    /// The rule that acts after a rollout's first step.
    #[serde(default = "default_planner_base")]
    pub base: String,
    /// A container is a candidate from `min_fill` × its lower peak on.
    #[serde(default = "default_planner_min_fill")]
    pub min_fill: f64,
    /// Which reward phase ([reward.phaseN]) scores an empty.
    #[serde(default = "default_planner_reward_phase")]
    pub reward_phase: u8,
    /// Subtracted once when a rollout ends in an overflow.
    #[serde(default = "default_planner_overflow_penalty")]
    pub overflow_penalty: f64,
    /// Subtracted per empty above `hi + evaluation.safety_margin`.
    #[serde(default = "default_planner_safety_penalty")]
    pub safety_penalty: f64,
    /// Subtracted per collision step.
    #[serde(default = "default_planner_collision_penalty")]
    pub collision_penalty: f64,
    /// The value of the state a rollout ends in: "none", "next-empty" or
    /// "content" (docs/planner.md, "The state a rollout ends in").
    #[serde(default = "default_planner_terminal_value")]
    pub terminal_value: String,
    /// The terminal value's weight in a rollout's score.
    #[serde(default = "default_planner_terminal_weight")]
    pub terminal_weight: f64,
    /// The terminal value's discount per step until each next empty.
    #[serde(default = "default_planner_terminal_discount")]
    pub terminal_discount: f64,
    /// How much better than the base rule's own action another candidate
    /// must score to be taken instead (docs/planner.md, "Deviation margin").
    #[serde(default)]
    pub deviation_margin: f64,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            rollouts: default_planner_rollouts(),
            horizon: default_planner_horizon(),
            base: default_planner_base(),
            min_fill: default_planner_min_fill(),
            reward_phase: default_planner_reward_phase(),
            overflow_penalty: default_planner_overflow_penalty(),
            safety_penalty: default_planner_safety_penalty(),
            collision_penalty: default_planner_collision_penalty(),
            terminal_value: default_planner_terminal_value(),
            terminal_weight: default_planner_terminal_weight(),
            terminal_discount: default_planner_terminal_discount(),
            deviation_margin: 0.0,
        }
    }
}

fn default_planner_rollouts() -> usize {
    16
}
fn default_planner_horizon() -> usize {
    30
}
fn default_planner_base() -> String {
    "greedy-dual".to_string()
}
fn default_planner_min_fill() -> f64 {
    0.75
}
fn default_planner_reward_phase() -> u8 {
    1
}
fn default_planner_overflow_penalty() -> f64 {
    10.0
}
fn default_planner_safety_penalty() -> f64 {
    1.0
}
fn default_planner_collision_penalty() -> f64 {
    0.1
}
fn default_planner_terminal_value() -> String {
    "none".to_string()
}
fn default_planner_terminal_weight() -> f64 {
    1.0
}
fn default_planner_terminal_discount() -> f64 {
    0.99
}

/// How θ\* is chosen on tuning shifts (docs/sweep.md, "Tuning and
/// evaluation"). `targets`: among the θ that meet every sizing target, the
/// one with the most volume processed. `min_cv`: the published method's
/// lowest CV% of collision steps, which favours θ values with many
/// collisions (CV% = std/mean). `min_collisions`: the fewest mean collision
/// steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThetaCriterion {
    #[default]
    Targets,
    MinCv,
    MinCollisions,
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            agents: default_sweep_agents(),
            variants: default_sweep_variants(),
            bootstrap_resamples: default_bootstrap_resamples(),
            theta_star: ThetaCriterion::default(),
            race_budget: default_race_budget(),
            theta_by_hour: None,
        }
    }
}

/// Targets of the sizing recommendation and how many evaluation shifts may
/// decide them (docs/sweep.md, "Sizing").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizingSettings {
    /// Share of shifts that end in an overflow.
    #[serde(default = "default_max_overflow_rate")]
    pub max_overflow_rate: f64,
    /// Share of empties above the critical limit, in %.
    #[serde(default = "default_max_safety_pct")]
    pub max_safety_pct: f64,
    /// Collision steps per shift.
    #[serde(default = "default_max_collisions")]
    pub max_collisions_per_shift: f64,
    /// Volume deviation from the nearest ideal volume, in % of the volume
    /// processed (bale quality).
    #[serde(default = "default_max_dev_pct")]
    pub max_dev_pct: f64,
    /// Volume processed per hour of press time: small bales waste the
    /// press's fixed transport time.
    #[serde(default = "default_min_throughput")]
    pub min_throughput: f64,
    /// Empties within tolerance of the higher peak (the best bales), in % of
    /// all empties.
    #[serde(default = "default_min_higher_peak_pct")]
    pub min_higher_peak_pct: f64,
    /// The interval of the overflow rate.
    #[serde(default)]
    pub rate_interval: RateInterval,
    /// Evaluation shifts of the first look; each further look doubles them.
    #[serde(default = "default_first_look")]
    pub first_look: usize,
    /// Evaluation shifts after which a verdict still open is "undecided".
    #[serde(default = "default_max_episodes")]
    pub max_episodes: usize,
    /// Add layouts past the largest listed one, one container per press
    /// at a time, until every agent's answer is decided (docs/sweep.md,
    /// "Growing the range").
    #[serde(default)]
    pub grow: bool,
    /// The cap of the grown layouts, in containers per press.
    #[serde(default = "default_max_per_press")]
    pub max_per_press: usize,
    /// The largest inflow each layout holds its targets at (docs/sweep.md,
    /// "Growth headroom"); absent = not searched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headroom: Option<HeadroomSettings>,
}

impl Default for SizingSettings {
    fn default() -> Self {
        Self {
            max_overflow_rate: default_max_overflow_rate(),
            max_safety_pct: default_max_safety_pct(),
            max_collisions_per_shift: default_max_collisions(),
            max_dev_pct: default_max_dev_pct(),
            min_throughput: default_min_throughput(),
            min_higher_peak_pct: default_min_higher_peak_pct(),
            rate_interval: RateInterval::default(),
            first_look: default_first_look(),
            max_episodes: default_max_episodes(),
            grow: false,
            max_per_press: default_max_per_press(),
            headroom: None,
        }
    }
}

/// `wilson`: close to its nominal coverage for every rate. `clopper_pearson`:
/// at least its nominal coverage, so wider (fewer layouts decided).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RateInterval {
    #[default]
    Wilson,
    ClopperPearson,
}

fn default_sweep_agents() -> Vec<SweepAgent> {
    vec![
        SweepAgent::GreedyHigh,
        SweepAgent::GreedyDual,
        SweepAgent::NaivePpo,
        SweepAgent::PpoCl,
        SweepAgent::PpoClCm,
        SweepAgent::GreedyDualCm,
    ]
}
fn default_sweep_variants() -> Vec<String> {
    vec!["nominal".to_string()]
}
fn default_race_budget() -> usize {
    640
}
fn default_bootstrap_resamples() -> usize {
    2000
}
fn default_max_overflow_rate() -> f64 {
    0.05
}
fn default_max_safety_pct() -> f64 {
    5.0
}
fn default_max_collisions() -> f64 {
    120.0
}
fn default_max_dev_pct() -> f64 {
    50.0
}
fn default_min_throughput() -> f64 {
    140.0
}
fn default_min_higher_peak_pct() -> f64 {
    10.0
}
fn default_first_look() -> usize {
    75
}
fn default_max_episodes() -> usize {
    2000
}
fn default_max_per_press() -> usize {
    30
}
