//! Validation of parsed scenario and roster files.
//!
//! Every rule is checked and every violation is reported, so a user fixes a
//! file in one pass. A violation names the file, the key path, the bad value
//! and what is allowed.

use std::fmt;

use super::costs::check_costs;
use super::grid::{tuning_seeds, tuning_thetas};
use super::headroom::check_headroom;
use super::outages::check_outages;
use super::planner::{check_planner, CheckedPlanner};
use super::schema::{
    CollisionModelSettings, CollisionSettings, CurriculumSettings, EpisodeSettings,
    EvaluationSettings, ExplicitLayout, LayoutEntry, PhaseSettings, PpoSettings, RewardSettings,
    RosterFile, ScenarioFile, SizingSettings,
};
use super::theta_blocks::{shift_hours, ThetaBlocks, ThetaByHourSettings};
use crate::limits;
use crate::sim::hours;

/// One broken rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub file: String,
    pub key: String,
    pub value: String,
    pub allowed: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: `{}` = {}: {}",
            self.file, self.key, self.value, self.allowed
        )
    }
}

/// Collects violations for one file.
pub(crate) struct Checker<'a> {
    file: &'a str,
    pub(crate) violations: Vec<Violation>,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(file: &'a str) -> Self {
        Self {
            file,
            violations: Vec::new(),
        }
    }

    pub(crate) fn fail(&mut self, key: impl Into<String>, value: impl fmt::Display, allowed: &str) {
        self.violations.push(Violation {
            file: self.file.to_string(),
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        });
    }

    pub(crate) fn positive(&mut self, key: impl Into<String>, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(key, value, "must be a finite number > 0");
        }
    }

    pub(crate) fn non_negative(&mut self, key: impl Into<String>, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.fail(key, value, "must be a finite number >= 0");
        }
    }

    pub(crate) fn finite(&mut self, key: impl Into<String>, value: f64) {
        if !value.is_finite() {
            self.fail(key, value, "must be a finite number");
        }
    }

    pub(crate) fn unit_interval(&mut self, key: impl Into<String>, value: f64) {
        if !(0.0..=1.0).contains(&value) {
            self.fail(key, value, "must lie in [0, 1]");
        }
    }

    /// What `name` parsed to, or a violation quoting it when it parsed to
    /// nothing, saying what is `allowed`.
    pub(crate) fn name_among<T>(
        &mut self,
        key: &str,
        name: &str,
        parsed: Option<T>,
        allowed: &str,
    ) -> Option<T> {
        if parsed.is_none() {
            self.fail(key, format!("{name:?}"), allowed);
        }
        parsed
    }

    /// A count within `min ..= max` (see [`crate::limits`]).
    pub(crate) fn within<T: PartialOrd + fmt::Display>(
        &mut self,
        key: impl Into<String>,
        value: T,
        min: T,
        max: T,
    ) {
        if value < min || value > max {
            self.fail(
                key,
                &value,
                &format!("must be an integer from {min} to {max}"),
            );
        }
    }

    /// A name that becomes part of a file path ([`limits::NAME_RULE`]).
    pub(crate) fn path_name(&mut self, key: impl Into<String>, name: &str) {
        if !limits::is_path_name(name) {
            self.fail(key, format!("{name:?}"), limits::NAME_RULE);
        }
    }

    /// A unit the reports print after numbers, as `example` is.
    pub(crate) fn unit_name(&mut self, key: &str, unit: &str, example: &str) {
        let trimmed = unit.trim();
        if trimmed.is_empty()
            || trimmed.chars().count() > limits::MAX_UNIT_NAME_CHARS
            || trimmed.chars().any(char::is_control)
        {
            self.fail(
                key,
                format!("{unit:?}"),
                &format!(
                    "must be 1 to {} printable characters, e.g. {example}",
                    limits::MAX_UNIT_NAME_CHARS
                ),
            );
        }
    }

    /// A list of at most `max` entries.
    pub(crate) fn at_most_entries(&mut self, key: &str, len: usize, max: usize) {
        if len > max {
            self.fail(
                key,
                format!("{len} entries"),
                &format!("must list at most {max}"),
            );
        }
    }
}

pub(crate) fn check_roster(file: &str, roster: &RosterFile) -> Vec<Violation> {
    let mut c = Checker::new(file);
    c.unit_name("volume_unit", &roster.volume_unit, "\"m³\"");
    c.positive("capacity", roster.capacity);
    if roster.containers.is_empty() {
        c.fail("container", "[]", "must list at least one [[container]]");
    }
    c.at_most_entries("container", roster.containers.len(), limits::MAX_CONTAINERS);
    let mut seen = std::collections::BTreeSet::new();
    for (i, k) in roster.containers.iter().enumerate() {
        let key = |field: &str| format!("container[{i}].{field}");
        if k.name.trim().is_empty()
            || k.name.len() > limits::MAX_NAME_CHARS
            || k.name.contains([',', '#'])
        {
            c.fail(
                key("name"),
                format!("{:?}", k.name),
                "must be a non-empty name of at most 64 bytes without commas or `#` (layouts name a container's copies NAME#2, …)",
            );
        } else if !seen.insert(k.name.as_str()) {
            c.fail(
                key("name"),
                format!("\"{}\"", k.name),
                "must be unique (another container has this name)",
            );
        }
        let capacity = k.capacity.unwrap_or(roster.capacity);
        if let Some(own) = k.capacity {
            c.positive(key("capacity"), own);
        }
        c.non_negative(key("fill_mu"), k.fill_mu);
        c.non_negative(key("fill_sigma"), k.fill_sigma);
        c.positive(key("bale_size"), k.bale_size);
        c.non_negative(key("press_slope_s"), k.press_slope_s);
        c.non_negative(key("press_offset_s"), k.press_offset_s);
        let [hi, lo] = k.peaks;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi && hi <= capacity) {
            c.fail(
                key("peaks"),
                format!("[{hi}, {lo}]"),
                &format!(
                    "must be [higher, lower] with 0 < lower < higher <= capacity ({capacity})"
                ),
            );
        }
    }
    c.violations
}

/// What checking a scenario file gives: every rule it breaks, and its
/// `[planner]` typed when that table broke none.
pub(crate) struct ScenarioCheck {
    pub(crate) violations: Vec<Violation>,
    pub(crate) planner: Option<CheckedPlanner>,
}

/// Every rule the file breaks, table by table in a fixed order, so that a
/// user fixes the file in one pass.
pub(crate) fn check_scenario(file: &str, s: &ScenarioFile) -> ScenarioCheck {
    let mut c = Checker::new(file);
    c.path_name("name", &s.name);
    check_episode(&mut c, s);
    check_reward(&mut c, &s.reward);
    check_collision(&mut c, &s.collision);
    check_theta_blocks(&mut c, s);
    check_ppo(&mut c, &s.ppo);
    check_curriculum(&mut c, &s.curriculum);
    check_sweep(&mut c, s);
    check_sizing(&mut c, &s.sizing);
    check_costs(&mut c, s);
    check_evaluation(&mut c, &s.evaluation);
    let planner = check_planner(&mut c, &s.planner);
    check_layouts(&mut c, &s.layouts);
    check_variants(&mut c, s);
    ScenarioCheck {
        violations: c.violations,
        planner,
    }
}

/// The shift's steps and its initial volumes.
fn check_episode(c: &mut Checker, s: &ScenarioFile) {
    c.positive("episode.dt", s.episode.dt);
    c.within("episode.steps", s.episode.steps, 1, limits::MAX_STEPS);
    c.non_negative("init.max", s.init.max);
}

fn check_reward(c: &mut Checker, r: &RewardSettings) {
    c.finite("reward.r_pen", r.r_pen);
    c.finite("reward.r_overflow", r.r_overflow);
    c.finite("reward.phase1.h", r.phase1.h);
    c.positive("reward.phase1.w", r.phase1.w);
    c.finite("reward.phase2.h_hi", r.phase2.h_hi);
    c.finite("reward.phase2.h_lo", r.phase2.h_lo);
    c.positive("reward.phase2.w_hi", r.phase2.w_hi);
    c.positive("reward.phase2.w_lo", r.phase2.w_lo);
    c.non_negative("reward.phase3.tolerance", r.phase3.tolerance);
}

fn check_collision(c: &mut Checker, collision: &CollisionSettings) {
    c.non_negative("collision.delta", collision.delta);
    c.within(
        "collision.min_waiting",
        collision.min_waiting,
        1,
        limits::MAX_CONTAINERS,
    );
    let grid = &collision.theta_grid;
    if grid.is_empty() {
        c.fail("collision.theta_grid", "[]", "must list at least one θ");
    }
    c.at_most_entries("collision.theta_grid", grid.len(), limits::MAX_THETAS);
    let mut thetas = grid.clone();
    thetas.sort_by(f64::total_cmp);
    if thetas.windows(2).any(|w| w[0] == w[1]) {
        c.fail(
            "collision.theta_grid",
            format!("{grid:?}"),
            "must not repeat a θ",
        );
    }
    for (i, theta) in grid.iter().enumerate() {
        c.unit_interval(format!("collision.theta_grid[{i}]"), *theta);
    }
    check_collision_model(c, &collision.model);
}

/// The θ schedule's blocks: explicit bounds covering the shift in whole
/// hours, or a tolerance to group the inflow profile's hours by.
fn check_theta_blocks(c: &mut Checker, s: &ScenarioFile) {
    let collision = &s.collision;
    c.non_negative(
        "collision.theta_block_tolerance",
        collision.theta_block_tolerance,
    );
    let bounds = &collision.theta_blocks_hours;
    if bounds.is_empty() || !(s.episode.dt.is_finite() && s.episode.dt > 0.0) {
        return;
    }
    let hours = shift_hours(s.episode.steps, s.episode.dt);
    if let Err(allowed) = ThetaBlocks::new(bounds, hours) {
        c.fail(
            "collision.theta_blocks_hours",
            format!("{bounds:?}"),
            &format!("must list {allowed}"),
        );
    }
}

fn check_collision_model(c: &mut Checker, m: &CollisionModelSettings) {
    c.within(
        "collision.model.repetitions",
        m.repetitions,
        10,
        limits::MAX_REPETITIONS,
    );
    c.within("collision.model.horizon", m.horizon, 1, limits::MAX_STEPS);
    c.within(
        "collision.model.lead_steps",
        m.lead_steps,
        1,
        limits::MAX_STEPS,
    );
    if !(0.0..1.0).contains(&m.rate_spread) {
        c.fail(
            "collision.model.rate_spread",
            m.rate_spread,
            "must lie in [0, 1)",
        );
    }
    if !(m.holdout > 0.0 && m.holdout < 1.0) {
        c.fail("collision.model.holdout", m.holdout, "must lie in (0, 1)");
    }
    c.within(
        "collision.model.iterations",
        m.iterations,
        1,
        limits::MAX_TREES,
    );
    c.positive("collision.model.learning_rate", m.learning_rate);
    c.within(
        "collision.model.max_depth",
        m.max_depth,
        1,
        limits::MAX_TREE_DEPTH,
    );
}

fn check_evaluation(c: &mut Checker, e: &EvaluationSettings) {
    c.within(
        "evaluation.policy_seeds",
        e.policy_seeds,
        1,
        limits::MAX_POLICY_SEEDS,
    );
    c.within("evaluation.rollouts", e.rollouts, 1, limits::MAX_ROLLOUTS);
    c.non_negative("evaluation.safety_margin", e.safety_margin);
}

fn check_layouts(c: &mut Checker, layouts: &[LayoutEntry]) {
    if layouts.is_empty() {
        c.fail("layouts", "[]", "must list at least one layout");
    }
    c.at_most_entries("layouts", layouts.len(), limits::MAX_LAYOUTS);
    let mut layout_names = std::collections::BTreeSet::new();
    for (i, entry) in layouts.iter().enumerate() {
        let name = match entry {
            LayoutEntry::Prefix(text) => {
                let shape = super::parse_prefix_layout(text)
                    .ok_or_else(|| {
                        "must be \"NbMp\" (the first N roster containers, cycling, and M presses) or { name = ..., containers = [...] }".to_string()
                    })
                    .and_then(|shape| super::check_prefix_layout(text, shape));
                if let Err(why) = shape {
                    c.fail(format!("layouts[{i}]"), format!("\"{text}\""), &why);
                }
                text.clone()
            }
            LayoutEntry::Explicit(layout) => {
                check_explicit_layout(c, i, layout);
                layout.name.clone()
            }
        };
        if !layout_names.insert(name.clone()) {
            c.fail(
                format!("layouts[{i}]"),
                format!("\"{name}\""),
                "must be unique (another layout has this name)",
            );
        }
    }
}

fn check_explicit_layout(c: &mut Checker, i: usize, layout: &ExplicitLayout) {
    if layout.containers.is_empty() {
        c.fail(
            format!("layouts[{i}].containers"),
            "[]",
            "must name at least one roster container",
        );
    }
    c.path_name(format!("layouts[{i}].name"), &layout.name);
    c.at_most_entries(
        &format!("layouts[{i}].containers"),
        layout.containers.len(),
        limits::MAX_CONTAINERS,
    );
    c.within(
        format!("layouts[{i}].presses"),
        layout.presses,
        1,
        layout.containers.len().clamp(1, limits::MAX_PRESSES),
    );
}

fn check_variants(c: &mut Checker, s: &ScenarioFile) {
    if s.variants.is_empty() {
        c.fail("variant", "[]", "must list at least one [[variant]]");
    }
    c.at_most_entries("variant", s.variants.len(), limits::MAX_VARIANTS);
    let mut variant_names = std::collections::BTreeSet::new();
    for (i, v) in s.variants.iter().enumerate() {
        let key = |field: &str| format!("variant[{i}].{field}");
        c.path_name(key("name"), &v.name);
        if !variant_names.insert(v.name.as_str()) {
            c.fail(
                key("name"),
                format!("\"{}\"", v.name),
                "must be unique (another variant has this name)",
            );
        }
        c.positive(key("mu_scale"), v.mu_scale);
        c.positive(key("sigma_scale"), v.sigma_scale);
        c.non_negative(key("mu_cv"), v.mu_cv);
        c.non_negative(key("sigma_cv"), v.sigma_cv);
        check_drift_by_hour(c, &key("drift_by_hour"), &v.drift_by_hour, &s.episode);
        check_outages(c, i, v, s);
    }
}

/// A daily inflow profile covers every hour of the shift, with a
/// non-negative multiplier each and not all of them zero.
fn check_drift_by_hour(c: &mut Checker, key: &str, profile: &[f64], episode: &EpisodeSettings) {
    if profile.is_empty() {
        return;
    }
    c.at_most_entries(key, profile.len(), limits::MAX_PROFILE_HOURS);
    for (hour, &scale) in profile.iter().enumerate() {
        c.non_negative(format!("{key}[{hour}]"), scale);
    }
    if profile.iter().all(|&scale| scale == 0.0) {
        c.fail(key, "all zero", "at least one hour must have inflow");
    }
    let shift_hours = hours(episode.steps as f64, episode.dt).ceil();
    if (profile.len() as f64) < shift_hours {
        c.fail(
            key,
            format!("{} hours", profile.len()),
            &format!(
                "one multiplier per hour of the shift: episode.steps × episode.dt is {shift_hours} hours"
            ),
        );
    }
}

fn check_ppo(c: &mut Checker, p: &PpoSettings) {
    c.within("ppo.num_envs", p.num_envs, 1, limits::MAX_NUM_ENVS);
    c.within("ppo.num_steps", p.num_steps, 1, limits::MAX_BATCH);
    let batch = p.num_envs.saturating_mul(p.num_steps);
    if batch > limits::MAX_BATCH {
        c.fail(
            "ppo.num_steps",
            format!("a batch of num_envs · num_steps = {batch}"),
            &format!("the batch must be at most {}", limits::MAX_BATCH),
        );
    }
    if !(1..=batch.max(1)).contains(&p.num_minibatches) {
        c.fail(
            "ppo.num_minibatches",
            p.num_minibatches,
            &format!("must be from 1 to the batch size num_envs · num_steps = {batch}"),
        );
    }
    c.within(
        "ppo.update_epochs",
        p.update_epochs,
        1,
        limits::MAX_UPDATE_EPOCHS,
    );
    c.unit_interval("ppo.gamma", p.gamma);
    c.unit_interval("ppo.gae_lambda", p.gae_lambda);
    c.non_negative("ppo.ent_coef", p.ent_coef);
    c.non_negative("ppo.vf_coef", p.vf_coef);
    c.positive("ppo.max_grad_norm", p.max_grad_norm);
    c.positive("ppo.adam_eps", p.adam_eps);
    if p.hidden.is_empty()
        || p.hidden.len() > limits::MAX_HIDDEN_LAYERS
        || p.hidden
            .iter()
            .any(|&w| !(1..=limits::MAX_HIDDEN_WIDTH).contains(&w))
    {
        c.fail(
            "ppo.hidden",
            format!("{:?}", p.hidden),
            &format!(
                "must list 1 to {} layer sizes from 1 to {}",
                limits::MAX_HIDDEN_LAYERS,
                limits::MAX_HIDDEN_WIDTH
            ),
        );
    }
    c.within(
        "ppo.eval_episodes",
        p.eval_episodes,
        1,
        limits::MAX_EVAL_EPISODES,
    );
    if p.checkpoint_every > 0 {
        c.within(
            "ppo.checkpoint_every",
            p.checkpoint_every,
            batch as u64,
            limits::MAX_TRAINING_STEPS,
        );
        c.within(
            "ppo.checkpoint_episodes",
            p.checkpoint_episodes,
            1,
            limits::MAX_EVAL_EPISODES,
        );
    }
}

/// Each schedule's phases, then the budgets that make the two learned
/// agents' comparison fair.
fn check_curriculum(c: &mut Checker, curriculum: &CurriculumSettings) {
    let schedules = [
        ("curriculum.ppo-cl", &curriculum.ppo_cl),
        ("curriculum.naive-ppo", &curriculum.naive_ppo),
    ];
    for (name, phases) in schedules {
        if phases.is_empty() {
            c.fail(name, "[]", "must list at least one phase");
        }
        for (i, phase) in phases.iter().enumerate() {
            check_phase(c, &format!("{name}[{i}]"), phase);
        }
    }
    let total = |phases: &[PhaseSettings]| {
        phases
            .iter()
            .fold(0u64, |sum, p| sum.saturating_add(p.budget))
    };
    let (cl, naive) = (total(&curriculum.ppo_cl), total(&curriculum.naive_ppo));
    for (name, total) in [("curriculum.ppo-cl", cl), ("curriculum.naive-ppo", naive)] {
        if total > limits::MAX_TRAINING_STEPS {
            c.fail(
                name,
                format!("total budget {total}"),
                &format!("must be at most {} steps", limits::MAX_TRAINING_STEPS),
            );
        }
    }
    if cl != naive {
        c.fail(
            "curriculum.naive-ppo",
            format!("total budget {naive}"),
            &format!("must equal the ppo-cl total budget {cl}, so the comparison is fair"),
        );
    }
    if curriculum.naive_ppo.iter().any(|p| p.reward != 3) {
        c.fail(
            "curriculum.naive-ppo",
            "a phase with reward != 3",
            "naive PPO trains on the phase-3 reward only",
        );
    }
}

/// One phase of a schedule, its keys under `at` (e.g. `curriculum.ppo-cl[0]`).
fn check_phase(c: &mut Checker, at: &str, phase: &PhaseSettings) {
    let key = |field: &str| format!("{at}.{field}");
    if !(1..=3).contains(&phase.reward) {
        c.fail(key("reward"), phase.reward, "must be 1, 2 or 3");
    }
    c.within(key("budget"), phase.budget, 1, limits::MAX_TRAINING_STEPS);
    if !(0.0..1.0).contains(&phase.frozen_fraction) {
        c.fail(
            key("frozen_fraction"),
            phase.frozen_fraction,
            "must lie in [0, 1)",
        );
    }
    c.positive(key("learning_rate"), phase.learning_rate);
    c.positive(key("clip_coef"), phase.clip_coef);
    if let Some(kl) = phase.target_kl {
        c.positive(key("target_kl"), kl);
    }
}

fn check_sweep(c: &mut Checker, s: &ScenarioFile) {
    if s.sweep.agents.is_empty() {
        c.fail("sweep.agents", "[]", "must list at least one agent");
    }
    for (i, name) in s.sweep.variants.iter().enumerate() {
        if !s.variants.iter().any(|v| &v.name == name) {
            c.fail(
                format!("sweep.variants[{i}]"),
                format!("\"{name}\""),
                "must name a [[variant]] of this scenario",
            );
        }
    }
    let shifts = sweep_shifts(s);
    if shifts > limits::MAX_SWEEP_SHIFTS {
        c.fail(
            "sweep",
            format!("a full sweep of up to {shifts} shifts"),
            &format!(
                "must hold at most {} shifts (layouts × variants × agents × θ × policy_seeds × sweep.race_budget, plus sizing.max_episodes per agent and layout): narrow the grid",
                limits::MAX_SWEEP_SHIFTS
            ),
        );
    }
    c.within(
        "sweep.race_budget",
        s.sweep.race_budget,
        s.evaluation.rollouts,
        limits::MAX_ROLLOUTS,
    );
    c.within(
        "sweep.bootstrap_resamples",
        s.sweep.bootstrap_resamples,
        100,
        limits::MAX_BOOTSTRAP_RESAMPLES,
    );
    if let Some(study) = &s.sweep.theta_by_hour {
        check_theta_by_hour(c, s, study);
    }
}

/// `[sweep.theta_by_hour]`: override agents of the grid, and shifts and
/// passes within the `theta-by-hour` command's own limits.
fn check_theta_by_hour(c: &mut Checker, s: &ScenarioFile, study: &ThetaByHourSettings) {
    for (i, agent) in study.agents.iter().enumerate() {
        if !agent.uses_override() || !s.sweep.agents.contains(agent) {
            c.fail(
                format!("sweep.theta_by_hour.agents[{i}]"),
                format!("\"{agent}\""),
                "must name an override agent (BASE+cm) of sweep.agents",
            );
        }
    }
    if study.agents.is_empty() && !s.sweep.agents.iter().any(|a| a.uses_override()) {
        c.fail(
            "sweep.theta_by_hour",
            "a table",
            "needs an override agent (BASE+cm) in sweep.agents: θ by hour tunes the override's threshold",
        );
    }
    let most = limits::MAX_EPISODES as usize;
    for (key, shifts) in [
        ("sweep.theta_by_hour.tuning_shifts", study.tuning_shifts),
        (
            "sweep.theta_by_hour.evaluation_shifts",
            study.evaluation_shifts,
        ),
    ] {
        if let Some(shifts) = shifts {
            c.within(key, shifts, 1, most);
        }
    }
    c.within(
        "sweep.theta_by_hour.passes",
        study.passes,
        1,
        limits::MAX_THETA_HOUR_PASSES,
    );
}

fn check_sizing(c: &mut Checker, sizing: &SizingSettings) {
    c.unit_interval("sizing.max_overflow_rate", sizing.max_overflow_rate);
    c.non_negative("sizing.max_safety_pct", sizing.max_safety_pct);
    c.non_negative(
        "sizing.max_collisions_per_shift",
        sizing.max_collisions_per_shift,
    );
    c.non_negative("sizing.max_dev_pct", sizing.max_dev_pct);
    c.non_negative("sizing.min_throughput", sizing.min_throughput);
    if !(0.0..=100.0).contains(&sizing.min_higher_peak_pct) {
        c.fail(
            "sizing.min_higher_peak_pct",
            sizing.min_higher_peak_pct,
            "must be a percentage in [0, 100]",
        );
    }
    c.within(
        "sizing.first_look",
        sizing.first_look,
        10,
        limits::MAX_SIZING_EPISODES,
    );
    c.within(
        "sizing.max_episodes",
        sizing.max_episodes,
        sizing.first_look.max(10),
        limits::MAX_SIZING_EPISODES,
    );
    c.within(
        "sizing.max_per_press",
        sizing.max_per_press,
        1,
        limits::MAX_CONTAINERS,
    );
    if let Some(headroom) = &sizing.headroom {
        check_headroom(c, headroom, sizing.first_look);
    }
}

/// The most shifts a headroom search evaluates on one layout: each
/// evaluation halves one of its two open gaps (docs/sweep.md, "Growth
/// headroom"), and each stops at the headroom's cap.
fn headroom_shifts(s: &ScenarioFile) -> u64 {
    s.sizing.headroom.as_ref().map_or(0, |h| {
        // Settings refused above still give a bounded count here.
        let count = h.count().unwrap_or(1).min(limits::MAX_HEADROOM_MULTIPLIERS) as u64;
        let evaluations = 2 * u64::from(count.ilog2() + 1) + 1;
        let cap = h.max_episodes.unwrap_or(s.sizing.max_episodes) as u64;
        evaluations.saturating_mul(cap)
    })
}

/// The most shifts the scenario's full grid can store: every tuning shift,
/// and both answers of every group at their cap.
fn sweep_shifts(s: &ScenarioFile) -> u64 {
    let variants = s.sweep_variants().len() as u64;
    let per_layout_variant: u64 = s
        .sweep
        .agents
        .iter()
        .map(|&agent| {
            // An empty θ grid is refused above; it counts as one θ here, so
            // that the other factors are still bounded.
            let cells = tuning_thetas(agent, &s.collision.theta_grid).len().max(1) as u64;
            let seeds = tuning_seeds(agent, s.evaluation.policy_seeds as u64);
            let shifts = s.evaluation.rollouts.max(s.sweep.race_budget) as u64;
            let tuning = cells.saturating_mul(seeds).saturating_mul(shifts);
            let sizing = 2u64.saturating_mul(s.sizing.max_episodes as u64);
            tuning
                .saturating_add(sizing)
                .saturating_add(headroom_shifts(s))
        })
        .fold(0, u64::saturating_add);
    // Growth adds at most a layout per container per press up to the cap.
    let largest_per_press = s
        .layouts
        .iter()
        .map(|entry| entry.shape().map_or(0, |(n, m)| n / m.max(1)))
        .max()
        .unwrap_or(0);
    let grown = if s.sizing.grow {
        s.sizing.max_per_press.saturating_sub(largest_per_press)
    } else {
        0
    };
    ((s.layouts.len() + grown) as u64)
        .saturating_mul(variants)
        .saturating_mul(per_layout_variant)
}
