//! The facility: containers that fill as random walks and share the
//! layout's presses.
//!
//! [`Env`] follows Gymnasium's contract: [`Env::reset`] with a seed starts an
//! episode, [`Env::step`] applies one action and reports the reward, whether
//! the episode `terminated` (overflow) or was `truncated` (time limit), and
//! what happened. A step allocates nothing.

mod outages;
mod vec_env;

use std::sync::Arc;

use rand::Rng;
use rand_distr::{Distribution, LogNormal, StandardNormal};

use crate::facility::Layout;
use crate::limits::MAX_PRESSES;
use crate::reward::{RewardParams, RewardPhase};
use crate::rng::{seeded, SimRng};

pub use outages::{breakdown_seed, Breakdowns, DurationLaw, MaintenanceWindow, Outages};
pub use vec_env::{FinishedEpisode, VecEnv};

use outages::Schedule;

/// Everything about an episode's rules that is not the layout.
#[derive(Debug, Clone)]
pub struct EnvConfig {
    pub dt: f64,
    pub steps: usize,
    pub init_max: f64,
    /// Clip each initial volume's upper bound to the container's lower peak.
    pub init_clip_to_lower_peak: bool,
    pub reward: RewardParams,
    pub phase: RewardPhase,
    /// Waiting threshold: at or above `hi - delta`.
    pub delta: f64,
    pub collision_min_waiting: usize,
    pub fill: FillVariant,
    /// The variant's press outages (docs/model.md, "Outages"); empty = none.
    pub outages: Outages,
}

impl EnvConfig {
    /// `U(0, max)` initial volumes for every container, not clipped to peaks.
    pub fn with_init_max(mut self, max: f64) -> Self {
        self.init_max = max;
        self.init_clip_to_lower_peak = false;
        self
    }
}

/// How an episode's fill rates depart from the roster's: scale factors
/// first, then an optional lognormal draw around the scaled value.
#[derive(Debug, Clone, PartialEq)]
pub struct FillVariant {
    pub mu_scale: f64,
    pub sigma_scale: f64,
    /// Coefficient of variation of a per-episode lognormal `mu` (0 = fixed).
    pub mu_cv: f64,
    /// Coefficient of variation of a per-episode lognormal `sigma` (0 = fixed).
    pub sigma_cv: f64,
    /// The drift's multiplier in each hour of the shift (docs/model.md,
    /// "Fill-rate variants"); empty = 1 throughout, and a run longer than
    /// the list starts it again.
    pub drift_by_hour: Vec<f64>,
    /// Named containers' drift times a factor, after `mu_scale`.
    pub mu_scale_of: Option<ContainerScale>,
}

/// A factor on the drift of the containers named (a copy `NAME#2` of a
/// layout counts as `NAME`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContainerScale {
    pub names: Vec<String>,
    pub scale: f64,
}

impl ContainerScale {
    /// The factor on container `name`'s drift: `scale` if it is named, else 1.
    pub fn of(&self, name: &str) -> f64 {
        let roster_name = name.split_once('#').map_or(name, |(base, _)| base);
        if self.names.iter().any(|n| n == roster_name) {
            self.scale
        } else {
            1.0
        }
    }
}

impl FillVariant {
    /// Container `name`'s drift multiplier before the per-episode draw.
    pub fn mu_scale_for(&self, name: &str) -> f64 {
        match &self.mu_scale_of {
            None => self.mu_scale,
            Some(named) => self.mu_scale * named.of(name),
        }
    }

    /// The drift's multiplier during step `t` of `dt` seconds: that of the
    /// hour the step begins in.
    pub fn drift_scale(&self, t: usize, dt: f64) -> f64 {
        if self.drift_by_hour.is_empty() {
            return 1.0;
        }
        self.drift_by_hour[hour_of_step(t, dt) % self.drift_by_hour.len()]
    }
}

pub const SECONDS_PER_HOUR: f64 = 3600.0;

/// The hour of the shift (from 0) that step `t` of `dt` seconds begins
/// in: what the hour's inflow and the override's θ by hour follow.
pub fn hour_of_step(t: usize, dt: f64) -> usize {
    (t as f64 * dt / SECONDS_PER_HOUR) as usize
}

/// The hours `steps` steps of `step_seconds` each last.
pub fn hours(steps: f64, step_seconds: f64) -> f64 {
    steps * step_seconds / SECONDS_PER_HOUR
}

/// What happened in one step, besides the state change.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepEvents {
    /// Container index and volume of a valid emptying.
    pub emptied: Option<(usize, f64)>,
    /// The request was lost: every press busy, or the container was empty.
    pub invalid_request: bool,
    /// Presses free (idle and up) at the start of the step.
    pub idle_presses: usize,
    /// The presses down (in maintenance or broken down) during the step,
    /// one bit per press index (docs/model.md, "Outages").
    pub presses_down: u32,
    /// Seconds each press (by index; 0 past the layout's presses) pressed
    /// during the step: a job started in it counts from the step's start,
    /// and no press time runs past the step (docs/model.md, "Metrics"). A
    /// fixed array keeps the step free of allocations.
    pub press_busy_seconds: [f64; MAX_PRESSES],
    /// Every press was busy at the start of the step while enough other
    /// containers waited at their higher peak (docs/model.md, "Metrics").
    pub collision: bool,
    /// The first container found above capacity after the step.
    pub overflow: Option<usize>,
}

impl StepEvents {
    /// Seconds pressed during the step, summed over presses in index order.
    pub fn busy_seconds(&self) -> f64 {
        self.press_busy_seconds.iter().sum()
    }

    /// How many presses were down during the step.
    pub fn down_presses(&self) -> usize {
        self.presses_down.count_ones() as usize
    }

    /// Whether press `j` (from 0) was down during the step.
    pub fn is_down(&self, j: usize) -> bool {
        self.presses_down >> j & 1 == 1
    }
}

// One bit of `StepEvents::presses_down` per press.
const _: () = assert!(MAX_PRESSES <= 32);

/// The outcome of [`Env::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub events: StepEvents,
}

impl Step {
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A press: its remaining busy time, the container it works on while
/// busy (`None` for a container outside the simulated set, as at the start
/// of a collision-model pair simulation), and the seconds it stays down
/// (docs/model.md, "Outages"): a job it holds resumes after the downtime.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Press {
    pub remaining: f64,
    pub pressing: Option<usize>,
    pub down: f64,
}

impl Press {
    /// A press busy for `remaining` seconds (free if `remaining` is 0).
    pub fn busy(remaining: f64, pressing: Option<usize>) -> Self {
        Self {
            remaining,
            pressing: pressing.filter(|_| remaining > 0.0),
            down: 0.0,
        }
    }

    /// Idle and up: it takes a request now.
    pub fn is_free(&self) -> bool {
        self.free_in() <= 0.0
    }

    /// Whether the press is down (in maintenance or broken down).
    pub fn is_down(&self) -> bool {
        self.down > 0.0
    }

    /// Seconds until the press takes a request: its downtime left, then
    /// its job's (0 without outages: exactly `remaining`).
    pub fn free_in(&self) -> f64 {
        self.down + self.remaining
    }

    /// Takes container `i` for `seconds`.
    pub fn start(&mut self, i: usize, seconds: f64) {
        self.remaining = seconds;
        self.pressing = Some(i);
    }

    /// One step of `dt` seconds; the seconds of it the press was busy. A
    /// press down at the step's start stays down through it and its job
    /// waits.
    pub fn count_down(&mut self, dt: f64) -> f64 {
        if self.down > 0.0 {
            self.down -= dt;
            // Downtimes are whole steps: a rounding residue is no downtime.
            if self.down <= 1e-9 * dt {
                self.down = 0.0;
            }
            return 0.0;
        }
        let busy = self.remaining.clamp(0.0, dt);
        self.remaining = (self.remaining - dt).max(0.0);
        if self.remaining == 0.0 {
            self.pressing = None;
        }
        busy
    }
}

/// One step of every container's fill random walk but the one just
/// emptied: its drift times `drift_scale` (the hour's inflow, 1 when
/// flat; a multiplication by 1 changes no bit) plus its noise scale times
/// the standard normal `z(i)`, never below empty. The simulator and the collision model's pair
/// data share it, so their facilities cannot drift apart. Inlined into
/// `Env::step`, the hot loop: as a call it costs 5% more instructions.
#[inline(always)]
pub fn fill(
    volumes: &mut [f64],
    drift_per_step: &[f64],
    drift_scale: f64,
    noise_per_step: &[f64],
    emptied: Option<usize>,
    mut z: impl FnMut(usize) -> f64,
) {
    let rates = drift_per_step.iter().zip(noise_per_step);
    for (i, (volume, (drift, noise))) in volumes.iter_mut().zip(rates).enumerate() {
        if Some(i) != emptied {
            *volume = (*volume + drift * drift_scale + noise * z(i)).max(0.0);
        }
    }
}

/// Containers waiting at or above their waiting level (`hi - delta`), not
/// counting those a press works on (docs/model.md, "Metrics"). Counting
/// every container first and taking the pressed ones off after keeps the
/// loop over containers free of the presses (it runs at every step): 24b2p
/// steps 4% faster than asking the presses about each waiting container
/// (`bench`, random actions, 6.07 M against 5.82 M steps/s).
fn waiting_count(volumes: &[f64], waiting_levels: &[f64], presses: &[Press]) -> usize {
    let waits = |i: usize| volumes[i] >= waiting_levels[i];
    let waiting = volumes
        .iter()
        .zip(waiting_levels)
        .filter(|(v, level)| v >= level)
        .count();
    // Two presses may work on one container (emptied again while pressed).
    let pressed_and_waiting = presses
        .iter()
        .enumerate()
        .filter_map(|(j, p)| p.pressing.filter(|&i| waits(i)).map(|i| (j, i)))
        .filter(|&(j, i)| presses[..j].iter().all(|q| q.pressing != Some(i)))
        .count();
    waiting - pressed_and_waiting
}

/// The collision state: every press busy while at least `min_waiting`
/// containers wait for one (counted only when all are busy: this runs at
/// every step). `waiting_levels`: each container's `hi - delta`.
pub fn in_collision(
    volumes: &[f64],
    waiting_levels: &[f64],
    presses: &[Press],
    min_waiting: usize,
) -> bool {
    presses.iter().all(|p| !p.is_free())
        && waiting_count(volumes, waiting_levels, presses) >= min_waiting
}

/// Seconds until the first of `presses` is free (0 when one is); a down
/// press's downtime counts.
pub fn first_free_in(presses: &[Press]) -> f64 {
    presses
        .iter()
        .map(Press::free_in)
        .fold(f64::INFINITY, f64::min)
}

/// Seconds until a second of `presses` is free, besides the first: how long
/// the presses can take one more request after the next (infinite with one
/// press).
pub fn second_free_in(presses: &[Press]) -> f64 {
    let (mut first, mut second) = (f64::INFINITY, f64::INFINITY);
    for p in presses.iter().map(Press::free_in) {
        if p < first {
            second = first;
            first = p;
        } else if p < second {
            second = p;
        }
    }
    second
}

/// One facility in one episode.
#[derive(Debug, Clone)]
pub struct Env {
    layout: Arc<Layout>,
    config: Arc<EnvConfig>,
    volumes: Vec<f64>,
    previous_volumes: Vec<f64>,
    /// This episode's fill drift per step (`mu·dt`), after the variant.
    drift_per_step: Vec<f64>,
    /// This episode's fill noise per step (`sigma·sqrt(dt)`), after the variant.
    noise_per_step: Vec<f64>,
    /// Each container's `hi - delta` and capacity, contiguous for the
    /// checks every step makes.
    waiting_levels: Vec<f64>,
    capacities: Vec<f64>,
    /// One per press of the layout, in index order: a request goes to the
    /// lowest-index free one.
    presses: Vec<Press>,
    /// This episode's outages of each press (inactive without outages).
    schedule: Schedule,
    t: usize,
    rng: SimRng,
}

impl Env {
    /// Panics if the variant's outages name a press the layout lacks (the
    /// scenario checker refuses such a variant for the scenario's layouts).
    pub fn new(layout: Arc<Layout>, config: Arc<EnvConfig>) -> Self {
        let n = layout.len();
        if let Some(j) = config.outages.highest_press() {
            assert!(
                j < layout.presses,
                "the variant's outages name press {} but layout {} has {} press(es)",
                j + 1,
                layout.name,
                layout.presses
            );
        }
        let mut env = Self {
            presses: vec![Press::default(); layout.presses],
            waiting_levels: layout
                .containers
                .iter()
                .map(|k| k.hi - config.delta)
                .collect(),
            capacities: layout.containers.iter().map(|k| k.capacity).collect(),
            layout,
            config,
            volumes: vec![0.0; n],
            previous_volumes: vec![0.0; n],
            drift_per_step: vec![0.0; n],
            noise_per_step: vec![0.0; n],
            schedule: Schedule::default(),
            t: 0,
            rng: seeded(0),
        };
        env.reset(0);
        env
    }

    /// Starts an episode: draws this episode's fill rates (per the variant)
    /// and the initial volumes from `seed` alone.
    pub fn reset(&mut self, seed: u64) {
        self.rng = seeded(seed);
        let config = &self.config;
        let dt = config.dt;
        let variant = &config.fill;
        for (i, k) in self.layout.containers.iter().enumerate() {
            let mu = draw_around(
                k.mu * variant.mu_scale_for(&k.name),
                variant.mu_cv,
                &mut self.rng,
            );
            let sigma = draw_around(
                k.sigma * variant.sigma_scale,
                variant.sigma_cv,
                &mut self.rng,
            );
            (self.drift_per_step[i], self.noise_per_step[i]) = per_step(mu, sigma, dt);
            let upper = if config.init_clip_to_lower_peak {
                config.init_max.min(k.lo)
            } else {
                config.init_max
            };
            self.volumes[i] = upper * self.rng.gen::<f64>();
        }
        self.previous_volumes.copy_from_slice(&self.volumes);
        self.presses.fill(Press::default());
        self.t = 0;
        let rules = (config.dt, config.steps);
        let presses = self.presses.len();
        self.schedule
            .draw(&config.outages, presses, rules, seed, true);
        start_outages(&mut self.schedule, &mut self.presses, 0, config.dt);
    }

    /// Applies `action` (0 = wait, `i` = empty container `i - 1`).
    pub fn step(&mut self, action: usize) -> Step {
        debug_assert!(action <= self.layout.len(), "action {action} out of range");
        let config = &*self.config;
        let mut events = StepEvents {
            collision: self.in_collision(),
            ..StepEvents::default()
        };
        for (j, press) in self.presses.iter().enumerate() {
            events.idle_presses += usize::from(press.is_free());
            events.presses_down |= u32::from(press.is_down()) << j;
        }
        self.previous_volumes.copy_from_slice(&self.volumes);

        let mut reward = 0.0;
        if action > 0 {
            let i = action - 1;
            let volume = self.volumes[i];
            let free = self.presses.iter_mut().find(|p| p.is_free());
            if let Some(press) = free.filter(|_| volume > 0.0) {
                let k = &self.layout.containers[i];
                press.start(i, k.press_time(volume));
                self.volumes[i] = 0.0;
                events.emptied = Some((i, volume));
                reward = config.reward.empty_reward(config.phase, volume, k.hi, k.lo);
            } else {
                events.invalid_request = true;
                reward = config.reward.r_pen;
            }
        }

        let rng = &mut self.rng;
        fill(
            &mut self.volumes,
            &self.drift_per_step,
            config.fill.drift_scale(self.t, config.dt),
            &self.noise_per_step,
            events.emptied.map(|(i, _)| i),
            |_| StandardNormal.sample(rng),
        );
        for (busy, press) in events.press_busy_seconds.iter_mut().zip(&mut self.presses) {
            *busy = press.count_down(config.dt);
        }
        self.t += 1;
        start_outages(&mut self.schedule, &mut self.presses, self.t, config.dt);

        events.overflow = first_above(&self.volumes, &self.capacities);
        let terminated = events.overflow.is_some();
        if terminated {
            reward += config.reward.r_overflow;
        }
        Step {
            reward,
            terminated,
            truncated: !terminated && self.t >= config.steps,
            events,
        }
    }

    /// Writes the observation (docs/model.md, "Agents"): volumes / capacity,
    /// each press's timer / the layout's longest press time (sorted
    /// ascending: presses are interchangeable), higher peaks / capacity,
    /// lower peaks / capacity. A down press's timer is its time until it
    /// takes a job (downtime, then its job), clipped to 1.
    pub fn observe(&self, out: &mut [f32]) {
        let (n, m) = (self.layout.len(), self.presses.len());
        assert_eq!(out.len(), 3 * n + m, "observation buffer size");
        for (i, k) in self.layout.containers.iter().enumerate() {
            out[i] = (self.volumes[i] / k.capacity) as f32;
            out[n + m + i] = (k.hi / k.capacity) as f32;
            out[2 * n + m + i] = (k.lo / k.capacity) as f32;
        }
        let timers = &mut out[n..n + m];
        for (timer, press) in timers.iter_mut().zip(&self.presses) {
            *timer = if press.is_down() {
                (press.free_in() / self.layout.max_press_time).min(1.0) as f32
            } else {
                (press.remaining / self.layout.max_press_time) as f32
            };
        }
        timers.sort_unstable_by(f32::total_cmp);
    }

    /// Number of containers waiting at or above `hi - delta`, not counting
    /// those a press works on.
    pub fn waiting_count(&self) -> usize {
        waiting_count(&self.volumes, &self.waiting_levels, &self.presses)
    }

    /// The collision state (docs/model.md, "Metrics") of the current state.
    pub fn in_collision(&self) -> bool {
        in_collision(
            &self.volumes,
            &self.waiting_levels,
            &self.presses,
            self.config.collision_min_waiting,
        )
    }

    /// Whether some press would take a request now.
    pub fn a_press_is_free(&self) -> bool {
        self.presses.iter().any(Press::is_free)
    }

    /// Seconds until the first press is free (0 when one is).
    pub fn first_press_free_in(&self) -> f64 {
        first_free_in(&self.presses)
    }

    /// Seconds until a second press is free (infinite with one press).
    pub fn second_press_free_in(&self) -> f64 {
        second_free_in(&self.presses)
    }

    pub fn presses(&self) -> &[Press] {
        &self.presses
    }

    pub fn volumes(&self) -> &[f64] {
        &self.volumes
    }

    /// Volumes before the last step (equal to the current ones after reset).
    pub fn previous_volumes(&self) -> &[f64] {
        &self.previous_volumes
    }

    /// Steps taken in this episode.
    pub fn t(&self) -> usize {
        self.t
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Sets the reward phase used from the next step on (the curriculum).
    pub fn set_phase(&mut self, phase: RewardPhase) {
        if self.config.phase != phase {
            let mut config = (*self.config).clone();
            config.phase = phase;
            self.config = Arc::new(config);
        }
    }

    /// A facility for planning from this one's states: the same layout and
    /// rules, but the roster's nominal fill rates (an operator knows those,
    /// not an episode's draw of a variant), the maintenance schedule but no
    /// breakdown to come (a breakdown in progress is in the presses' state)
    /// and a generator of its own.
    pub fn planning_twin(&self) -> Env {
        let mut twin = self.clone();
        let config = &self.config;
        let rules = (config.dt, config.steps);
        twin.schedule
            .draw(&config.outages, self.presses.len(), rules, 0, false);
        twin.schedule.seek(self.t);
        for (i, k) in self.layout.containers.iter().enumerate() {
            (twin.drift_per_step[i], twin.noise_per_step[i]) =
                per_step(k.mu, k.sigma, self.config.dt);
        }
        twin
    }

    /// Whether `other` simulates the same layout and rules objects (a
    /// planning twin of it, or the facility it was made from).
    pub fn same_facility(&self, other: &Env) -> bool {
        Arc::ptr_eq(&self.layout, &other.layout) && Arc::ptr_eq(&self.config, &other.config)
    }

    /// Continues from `from`'s current state (volumes, presses, time) with
    /// this facility's own rates and fresh noise from `seed`: a rollout
    /// that cannot see `from`'s future.
    pub fn continue_from(&mut self, from: &Env, seed: u64) {
        self.volumes.copy_from_slice(&from.volumes);
        self.previous_volumes
            .copy_from_slice(&from.previous_volumes);
        self.presses.copy_from_slice(&from.presses);
        self.t = from.t;
        self.rng = seeded(seed);
        if self.schedule.active {
            self.schedule.seek(from.t);
        }
    }

    /// Puts the facility in a given state (tests and constructed cases):
    /// the volumes and one [`Press`] per press of the layout.
    pub fn set_state(&mut self, volumes: &[f64], presses: &[Press]) {
        assert_eq!(presses.len(), self.presses.len(), "one state per press");
        self.volumes.copy_from_slice(volumes);
        self.previous_volumes.copy_from_slice(volumes);
        for (press, given) in self.presses.iter_mut().zip(presses) {
            *press = Press {
                down: given.down.max(0.0),
                ..Press::busy(given.remaining, given.pressing)
            };
        }
    }

    /// This episode's outages of press `j` (from 0) as step ranges
    /// `[start, end)`: the press is down in each step of one.
    pub fn outage_steps(&self, j: usize) -> &[(usize, usize)] {
        self.schedule.ranges(j)
    }
}

/// Puts down the presses whose outage starts at step `t` (nothing without
/// outages).
#[inline]
fn start_outages(schedule: &mut Schedule, presses: &mut [Press], t: usize, dt: f64) {
    if !schedule.active {
        return;
    }
    schedule.start_due(t, |j, steps| {
        let press = &mut presses[j];
        press.down = press.down.max(steps as f64 * dt);
    });
}

/// The first index where `values` exceeds `limits`. Overflows are rare:
/// the test without an early exit compiles to vector compares, and only
/// an overflow pays for the search.
fn first_above(values: &[f64], limits: &[f64]) -> Option<usize> {
    let any = values
        .iter()
        .zip(limits)
        .fold(false, |any, (value, limit)| any | (value > limit));
    if !any {
        return None;
    }
    values
        .iter()
        .zip(limits)
        .position(|(value, limit)| value > limit)
}

/// A fill drift `mu` per second and noise `sigma` per √s as the drift and
/// noise scale of one step of `dt` seconds.
fn per_step(mu: f64, sigma: f64, dt: f64) -> (f64, f64) {
    (mu * dt, sigma * dt.sqrt())
}

/// `nominal` itself when `cv` is 0, else a lognormal draw with that mean and
/// coefficient of variation.
fn draw_around(nominal: f64, cv: f64, rng: &mut SimRng) -> f64 {
    if cv == 0.0 || nominal == 0.0 {
        return nominal;
    }
    let log_var = (1.0 + cv * cv).ln();
    let distribution = LogNormal::new(nominal.ln() - 0.5 * log_var, log_var.sqrt())
        .expect("a finite positive mean and cv give a valid lognormal");
    distribution.sample(rng)
}
