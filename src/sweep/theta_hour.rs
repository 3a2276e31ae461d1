//! θ by hour (docs/theta-by-hour.md): does an override threshold that
//! follows the time of day do better than the best constant one?
//!
//! On the sweep's common tuning shifts of a variant (the same facility
//! seeds its θ\* is chosen on), the best constant θ of `collision.theta_grid`
//! is chosen by `sweep.theta_star`, then one θ per block of hours is tuned
//! from it by coordinate descent with the same rule. Both are then run on
//! evaluation shifts of a stream of their own (common random numbers for
//! the two), and the paired differences, schedule minus constant, with the
//! interval of each figure's kind ([`crate::decision::difference`]) decide
//! whether the schedule helps.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::plan::{stream_root, GroupStatus};
use super::record::GroupKey;
use crate::agent::{self, Override, OverrideSettings, PolicySpec, PpoPolicy, ThetaSchedule};
use crate::agent_kind::SweepAgent;
use crate::collision::PairRisk;
use crate::decision::{difference, select, Candidate, Figure, Pairing, Target};
use crate::evaluate::Evaluation;
use crate::facility::Layout;
use crate::metrics::{Direction, EpisodeMetrics, Metric};
use crate::rng::derive_seed;
use crate::scenario::{
    parse_headroom_variant, Scenario, ScenarioFile, ThetaBlocks, ThetaCriterion, VariantSettings,
};
use crate::stats::CONFIDENCE_LEVEL;

/// The figures the schedule is judged by, risk first.
pub const THETA_HOUR_METRICS: [Metric; 6] = [
    Metric::Collisions,
    Metric::Overflow,
    Metric::SafetyPct,
    Metric::Volume,
    Metric::HigherPeakPct,
    Metric::Throughput,
];

/// The confidence of each paired interval: 95% over the six figures
/// together (Bonferroni), so that the verdict is wrong at most one time in
/// twenty.
pub fn interval_level() -> f64 {
    1.0 - (1.0 - CONFIDENCE_LEVEL) / THETA_HOUR_METRICS.len() as f64
}

/// How much the study runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StudySettings {
    /// Root of the random streams (the scenario's seed by default).
    pub seed: u64,
    /// Common tuning shifts `0..tuning_shifts` of the variant's tuning stream.
    pub tuning_shifts: u64,
    /// Evaluation shifts of the study's own stream.
    pub evaluation_shifts: u64,
    /// Passes of the coordinate descent over the blocks.
    pub passes: usize,
}

impl StudySettings {
    /// The settings given, each absent one the scenario's default: its
    /// seed, `sweep.race_budget` tuning shifts, `sizing.max_episodes`
    /// evaluation shifts.
    pub fn with_defaults(
        file: &ScenarioFile,
        seed: Option<u64>,
        tuning_shifts: Option<u64>,
        evaluation_shifts: Option<u64>,
        passes: usize,
    ) -> Self {
        Self {
            seed: seed.unwrap_or(file.seed),
            tuning_shifts: tuning_shifts.unwrap_or(file.sweep.race_budget as u64),
            evaluation_shifts: evaluation_shifts.unwrap_or(file.sizing.max_episodes as u64),
            passes,
        }
    }

    /// What `[sweep.theta_by_hour]` asks of a sweep; `None` without it.
    pub fn of_sweep(file: &ScenarioFile) -> Option<Self> {
        let study = file.sweep.theta_by_hour.as_ref()?;
        Some(Self::with_defaults(
            file,
            None,
            study.tuning_shifts.map(|n| n as u64),
            study.evaluation_shifts.map(|n| n as u64),
            study.passes,
        ))
    }
}

/// The studies `[sweep.theta_by_hour]` asks of a sweep whose groups stand
/// as `statuses` say, in group order: each chosen group of a studied
/// override agent under a variant of the grid (not a headroom search's)
/// whose blocks are more than one, with the seed its tuning deployed.
pub fn sweep_studies(
    scenario: &Scenario,
    statuses: &BTreeMap<GroupKey, GroupStatus>,
) -> Vec<(GroupKey, u64)> {
    let Some(study) = scenario.file.sweep.theta_by_hour.as_ref() else {
        return Vec::new();
    };
    let studied = |agent: SweepAgent| {
        agent.uses_override() && (study.agents.is_empty() || study.agents.contains(&agent))
    };
    let several_blocks = |variant: &str| {
        parse_headroom_variant(variant).is_none()
            && scenario
                .variant(Some(variant))
                .is_ok_and(|v| scenario.theta_blocks(&v).len() > 1)
    };
    statuses
        .iter()
        .filter(|(group, _)| studied(group.agent) && several_blocks(&group.variant))
        .filter_map(|(group, status)| Some((group.clone(), status.choice()?.deployed.seed)))
        .collect()
}

/// The facility seeds' roots of the tuning shifts (the sweep's: tuning
/// cells and the race, `tuning/<variant>`) and of the study's evaluation
/// shifts (`theta-by-hour/evaluation/<variant>`): disjoint streams.
pub fn study_roots(seed: u64, variant: &str) -> (u64, u64) {
    (
        stream_root(seed, "tuning", variant),
        stream_root(seed, "theta-by-hour/evaluation", variant),
    )
}

/// One move of the coordinate descent: in `pass`, block `block` got θ
/// `theta`, and the schedule's tuning figures became `figures`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuningStep {
    pub pass: usize,
    pub block: usize,
    pub from: f64,
    pub theta: f64,
    pub figures: TunedFigures,
}

/// The tuning rule's figures of a schedule on the tuning shifts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TunedFigures {
    pub thetas: Vec<f64>,
    /// Sizing targets whose estimate misses its limit.
    pub misses: usize,
    pub volume: f64,
    pub mean_collisions: f64,
}

impl TunedFigures {
    fn of(thetas: &[f64], candidate: &Candidate) -> Self {
        Self {
            thetas: thetas.to_vec(),
            misses: candidate.misses,
            volume: candidate.volume,
            mean_collisions: candidate.mean_collisions,
        }
    }
}

/// What the tuning found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tuning {
    /// Every θ of the grid held all shift, in grid order.
    pub constants: Vec<TunedFigures>,
    /// The best of them by the rule: the descent's start.
    pub constant: TunedFigures,
    /// The tuned schedule.
    pub schedule: TunedFigures,
    /// The moves, in order (none: the constant θ stayed best).
    pub steps: Vec<TuningStep>,
    /// Passes run (the descent stops after a pass without a move).
    pub passes: usize,
    /// Distinct schedules scored.
    pub scored: usize,
}

/// The best constant θ of `grid` and, from it, one θ of `grid` per block
/// by coordinate descent: each pass visits the blocks in order and gives
/// each the θ that `criterion` ranks first with the other blocks held,
/// moving only when that θ is strictly better than the block's current one
/// (ties keep it), for at most `passes` passes. `score` gives a schedule's
/// candidate on the tuning shifts; it is asked once per distinct schedule.
pub fn tune(
    grid: &[f64],
    blocks: usize,
    passes: usize,
    criterion: ThetaCriterion,
    mut score: impl FnMut(&[f64]) -> Candidate,
) -> Tuning {
    let mut memo: HashMap<Vec<u64>, Candidate> = HashMap::new();
    let mut scored = |thetas: &[f64], theta: f64| -> Candidate {
        let key = thetas.iter().map(|t| t.to_bits()).collect();
        let candidate = *memo.entry(key).or_insert_with(|| score(thetas));
        Candidate {
            theta: Some(theta),
            ..candidate
        }
    };
    let constants: Vec<Candidate> = grid
        .iter()
        .map(|&theta| scored(&vec![theta; blocks], theta))
        .collect();
    let best = select(&constants, criterion).expect("a θ grid is not empty");
    let start = best.theta.expect("a constant candidate has its θ");
    let mut thetas = vec![start; blocks];
    let mut current = best;
    let mut steps = Vec::new();
    let mut passes_run = 0;
    for pass in 0..passes {
        passes_run += 1;
        let mut moved = false;
        for block in 0..blocks {
            let tries: Vec<Candidate> = grid
                .iter()
                .map(|&theta| {
                    let mut tried = thetas.clone();
                    tried[block] = theta;
                    scored(&tried, theta)
                })
                .collect();
            let chosen = select(&tries, criterion).expect("a θ grid is not empty");
            // The current schedule without a θ wins every tie: only a
            // strictly better one moves the block.
            let held = Candidate {
                theta: None,
                ..current
            };
            if select(&[held, chosen], criterion).and_then(|c| c.theta) == chosen.theta {
                let theta = chosen.theta.expect("a tried candidate has its θ");
                let from = thetas[block];
                thetas[block] = theta;
                current = chosen;
                moved = true;
                steps.push(TuningStep {
                    pass,
                    block,
                    from,
                    theta,
                    figures: TunedFigures::of(&thetas, &current),
                });
            }
        }
        if !moved {
            break;
        }
    }
    Tuning {
        constants: grid
            .iter()
            .zip(&constants)
            .map(|(&theta, c)| TunedFigures::of(&vec![theta; blocks], c))
            .collect(),
        constant: TunedFigures::of(&vec![start; blocks], &best),
        schedule: TunedFigures::of(&thetas, &current),
        steps,
        passes: passes_run,
        scored: memo.len(),
    }
}

/// How a paired difference reads for the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reading {
    /// The interval lies wholly on the metric's good side of 0.
    Better,
    /// Wholly on its bad side.
    Worse,
    /// It holds 0 (or is undefined).
    Unclear,
}

impl Reading {
    pub fn of(metric: Metric, lo: f64, hi: f64) -> Reading {
        let (above, below) = (lo > 0.0, hi < 0.0);
        match (metric.info().direction, above, below) {
            (Direction::HigherIsBetter, true, _) | (Direction::LowerIsBetter, _, true) => {
                Reading::Better
            }
            (Direction::HigherIsBetter, _, true) | (Direction::LowerIsBetter, true, _) => {
                Reading::Worse
            }
            _ => Reading::Unclear,
        }
    }
}

/// One figure under the constant θ and the schedule on the same evaluation
/// shifts, and the paired difference (schedule minus constant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedFigure {
    pub metric: String,
    /// What it measures, in words (its descriptor's label).
    pub label: String,
    pub constant: f64,
    pub schedule: f64,
    pub difference: f64,
    pub lo: f64,
    pub hi: f64,
    pub reading: Reading,
    /// The sizing target on the figure, if any: `≤` or `≥` and its limit.
    pub target: Option<(String, f64)>,
}

/// What the study concludes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Better on some figure, worse on none.
    Helps,
    /// Worse on some figure and better on none, or the tuning kept the
    /// constant θ.
    DoesNotHelp,
    /// No interval excludes 0, or the schedule trades one figure for another.
    Undecided,
}

impl Verdict {
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Helps => "the schedule helps",
            Verdict::DoesNotHelp => "the schedule does not help",
            Verdict::Undecided => "undecided",
        }
    }
}

/// The verdict from the paired figures, with its reason.
pub fn verdict(same: bool, figures: &[PairedFigure]) -> (Verdict, String) {
    if same {
        return (
            Verdict::DoesNotHelp,
            "the tuning kept the constant θ in every block".to_string(),
        );
    }
    let named = |reading: Reading| -> Vec<&str> {
        figures
            .iter()
            .filter(|f| f.reading == reading)
            .map(|f| f.label.as_str())
            .collect()
    };
    let (better, worse) = (named(Reading::Better), named(Reading::Worse));
    match (better.is_empty(), worse.is_empty()) {
        (false, true) => (
            Verdict::Helps,
            format!("better on {}, worse on none", better.join(", ")),
        ),
        (true, false) => (
            Verdict::DoesNotHelp,
            format!("worse on {}, better on none", worse.join(", ")),
        ),
        (false, false) => (
            Verdict::Undecided,
            format!(
                "a trade: better on {}, worse on {}",
                better.join(", "),
                worse.join(", ")
            ),
        ),
        (true, true) => (
            Verdict::Undecided,
            "every interval holds 0: the shifts cannot tell the two apart".to_string(),
        ),
    }
}

impl ThetaHourStudy {
    /// What the study is of: its variant, layout and agent.
    pub fn key(&self) -> (&str, &str, SweepAgent) {
        (&self.variant, &self.layout, self.agent)
    }

    /// Whether this is `group`'s study.
    pub fn is_of(&self, group: &GroupKey) -> bool {
        self.key() == (&group.variant, &group.layout, group.agent)
    }
}

/// The study of one layout under one override agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThetaHourStudy {
    pub layout: String,
    pub containers: usize,
    pub agent: SweepAgent,
    /// The trained seed a learned base ran (the sweep's deployed one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_seed: Option<u64>,
    pub variant: String,
    /// The blocks' bounds in hours.
    pub blocks: Vec<usize>,
    /// The variant's inflow multiplier in each hour of the shift.
    pub inflow_by_hour: Vec<f64>,
    pub settings: StudySettings,
    pub tuning: Tuning,
    /// The confidence of each paired interval.
    pub level: f64,
    pub figures: Vec<PairedFigure>,
    pub verdict: Verdict,
    pub reason: String,
}

/// What the study runs a policy with.
#[derive(Clone)]
pub struct StudyInputs {
    pub layout: Arc<Layout>,
    pub agent: SweepAgent,
    pub model: Arc<dyn PairRisk>,
    /// The trained policy an override over a learned agent wraps, and its
    /// seed.
    pub trained: Option<(PpoPolicy, u64)>,
}

/// Tells how many shifts have run: by the end of a study, its
/// [`planned_shifts`] in all, those the descent did not need included.
pub trait StudyProgress: Sync {
    fn shifts_done(&self, shifts: u64);
}

impl StudyProgress for indicatif::ProgressBar {
    fn shifts_done(&self, shifts: u64) {
        self.inc(shifts);
    }
}

/// The most shifts [`theta_hour_study`] runs for these settings, blocks
/// and grid (fewer when the descent stops early or meets a schedule again).
pub fn planned_shifts(settings: &StudySettings, blocks: usize, grid: usize) -> u64 {
    let tuning = (grid + settings.passes * blocks * grid) as u64;
    tuning * settings.tuning_shifts + 2 * settings.evaluation_shifts
}

/// Tunes and judges a θ schedule for `inputs` under `variant`.
pub fn theta_hour_study(
    scenario: &Scenario,
    variant: &VariantSettings,
    inputs: &StudyInputs,
    settings: StudySettings,
    progress: &dyn StudyProgress,
) -> anyhow::Result<ThetaHourStudy> {
    anyhow::ensure!(
        inputs.agent.uses_override(),
        "{} has no override: θ by hour needs an agent spelled BASE+cm",
        inputs.agent
    );
    let file = &scenario.file;
    let blocks = scenario.theta_blocks(variant);
    let (tuning_root, evaluation_root) = study_roots(settings.seed, &variant.name);
    let evaluation = |root_seed| Evaluation {
        layout: inputs.layout.clone(),
        config: Arc::new(scenario.env_config(variant)),
        root_seed,
        safety_margin: file.evaluation.safety_margin,
    };
    let ran = std::cell::Cell::new(0);
    let run = |thetas: &[f64], on: &Evaluation, shifts: u64| {
        let episodes = policy(scenario, inputs, &blocks, thetas)
            .map(|policy| on.run(policy.as_ref(), 0..shifts));
        progress.shifts_done(shifts);
        ran.set(ran.get() + shifts);
        episodes
    };
    let tuning_shifts = evaluation(tuning_root);
    let mut failure = None;
    let tuning = tune(
        &file.collision.theta_grid,
        blocks.len(),
        settings.passes,
        file.sweep.theta_star,
        |thetas| match run(thetas, &tuning_shifts, settings.tuning_shifts) {
            Ok(episodes) => Candidate::new(None, 0, &episodes, &file.sizing),
            Err(error) => {
                failure.get_or_insert(error);
                Candidate::new(None, 0, &[] as &[EpisodeMetrics], &file.sizing)
            }
        },
    );
    if let Some(error) = failure {
        return Err(error);
    }
    let fresh = evaluation(evaluation_root);
    let constant = run(&tuning.constant.thetas, &fresh, settings.evaluation_shifts)?;
    let schedule = run(&tuning.schedule.thetas, &fresh, settings.evaluation_shifts)?;
    // The descent may stop early or meet a schedule again: the progress
    // moves on to the study's whole share.
    let grid = file.collision.theta_grid.len();
    progress.shifts_done(planned_shifts(&settings, blocks.len(), grid).saturating_sub(ran.get()));
    let level = interval_level();
    let stream = format!("theta-by-hour/{}/{}", inputs.layout.name, inputs.agent);
    let figures: Vec<PairedFigure> = THETA_HOUR_METRICS
        .iter()
        .map(|&metric| {
            let (d, ci) = difference(
                metric,
                &constant,
                &schedule,
                Pairing::Paired,
                level,
                file.sweep.bootstrap_resamples,
                derive_seed(settings.seed, &format!("{stream}/{}", metric.name()), 0),
            );
            let figure = Figure::of(metric);
            PairedFigure {
                metric: metric.name().to_string(),
                label: metric.info().label.to_string(),
                constant: figure.estimate(&constant),
                schedule: figure.estimate(&schedule),
                difference: d,
                lo: ci.lo,
                hi: ci.hi,
                reading: Reading::of(metric, ci.lo, ci.hi),
                target: Target::ALL
                    .into_iter()
                    .find(|t| t.metric() == metric)
                    .map(|t| (t.relation().to_string(), t.limit(&file.sizing))),
            }
        })
        .collect();
    let (verdict, reason) = verdict(tuning.schedule == tuning.constant, &figures);
    let hours = blocks.hours();
    Ok(ThetaHourStudy {
        layout: inputs.layout.name.clone(),
        containers: inputs.layout.len(),
        agent: inputs.agent,
        policy_seed: inputs.trained.as_ref().map(|(_, seed)| *seed),
        variant: variant.name.clone(),
        blocks: blocks.bounds().to_vec(),
        inflow_by_hour: (0..hours)
            .map(|h| variant.fill().drift_scale(h * 3600, 1.0))
            .collect(),
        settings,
        tuning,
        level,
        figures,
        verdict,
        reason,
    })
}

/// The agent's policy with θ `thetas` by block: today's constant override
/// when every block has the same θ, else a schedule.
fn policy(
    scenario: &Scenario,
    inputs: &StudyInputs,
    blocks: &ThetaBlocks,
    thetas: &[f64],
) -> anyhow::Result<Box<dyn agent::Policy>> {
    let collision = &scenario.file.collision;
    let settings = OverrideSettings::new(thetas[0], collision.delta, collision.risk)?;
    let schedule = if thetas.iter().all(|&t| t == thetas[0]) {
        None
    } else {
        Some(Arc::new(ThetaSchedule::new(
            blocks.clone(),
            thetas.to_vec(),
        )?))
    };
    let spec = PolicySpec::of_agent(
        inputs.agent,
        |_| {
            inputs
                .trained
                .as_ref()
                .map(|(policy, _)| policy.clone())
                .expect("the caller loads the trained policy of a learned base")
        },
        || {
            Ok(Override {
                model: inputs.model.clone(),
                settings,
                schedule,
            })
        },
    )?;
    agent::build(spec, scenario)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(misses: usize, volume: f64, collisions: f64) -> Candidate {
        Candidate {
            theta: None,
            seed: 0,
            misses,
            volume,
            mean_collisions: collisions,
            cv_pct: f64::NAN,
        }
    }

    /// A made-up tuning landscape over 3 blocks: volume peaks at θ = 0.3
    /// in block 1 and 0.1 elsewhere; θ = 0.9 in block 2 misses a target.
    fn landscape(thetas: &[f64]) -> Candidate {
        let want = [0.1, 0.3, 0.1];
        let volume = 1000.0
            - thetas
                .iter()
                .zip(want)
                .map(|(t, w)| 100.0 * (t - w).abs())
                .sum::<f64>();
        candidate(usize::from(thetas[2] == 0.9), volume, 10.0)
    }

    #[test]
    fn coordinate_descent_finds_each_blocks_best_and_never_ends_worse_than_its_start() {
        let grid = [0.05, 0.1, 0.2, 0.3, 0.9];
        let tuning = tune(&grid, 3, 2, ThetaCriterion::Targets, landscape);
        assert_eq!(tuning.constant.thetas, vec![0.1; 3]);
        assert_eq!(tuning.schedule.thetas, vec![0.1, 0.3, 0.1]);
        assert_eq!(tuning.steps.len(), 1);
        assert_eq!((tuning.steps[0].block, tuning.steps[0].theta), (1, 0.3));
        // The second pass moves nothing, so the descent stops there.
        assert_eq!(tuning.passes, 2);
        assert!(tuning.schedule.volume > tuning.constant.volume);
        assert_eq!(tuning.schedule.misses, 0);
        // 5 constants + 2 passes × 3 blocks × 5 θ, schedules met again scored once.
        assert!(tuning.scored < 5 + 30, "{}", tuning.scored);
    }

    #[test]
    fn ties_keep_the_constant_theta() {
        let flat = |_: &[f64]| candidate(0, 500.0, 3.0);
        let tuning = tune(&[0.05, 0.2, 0.5], 4, 3, ThetaCriterion::Targets, flat);
        assert_eq!(tuning.schedule, tuning.constant);
        assert_eq!(tuning.constant.thetas, vec![0.05; 4]);
        assert!(tuning.steps.is_empty());
        assert_eq!(tuning.passes, 1);
    }

    #[test]
    fn tuning_never_picks_a_schedule_worse_by_the_rule_than_its_start() {
        // Many pseudo-random landscapes: the tuned schedule never ranks
        // below the best constant θ by the targets rule.
        for seed in 0..200u64 {
            let value = |thetas: &[f64], salt: u64| {
                let mut h = seed ^ salt;
                for t in thetas {
                    h = derive_seed(h, "landscape", t.to_bits());
                }
                (h % 1000) as f64
            };
            let score =
                |t: &[f64]| candidate((value(t, 1) % 3.0) as usize, value(t, 2), value(t, 3));
            let tuning = tune(&[0.05, 0.2, 0.5, 0.9], 3, 2, ThetaCriterion::Targets, score);
            let (start, end) = (&tuning.constant, &tuning.schedule);
            assert!(end.misses <= start.misses, "seed {seed}");
            if end.misses == start.misses && start.misses == 0 {
                assert!(end.volume >= start.volume, "seed {seed}");
            } else if end.misses == start.misses {
                assert!(end.mean_collisions <= start.mean_collisions, "seed {seed}");
            }
        }
    }

    #[test]
    fn the_verdict_follows_the_intervals() {
        let figure = |metric: &str, reading| PairedFigure {
            metric: metric.to_string(),
            label: metric.to_string(),
            constant: 1.0,
            schedule: 1.0,
            difference: 0.0,
            lo: -1.0,
            hi: 1.0,
            reading,
            target: None,
        };
        let better = figure("collisions", Reading::Better);
        let worse = figure("volume", Reading::Worse);
        let unclear = figure("overflow", Reading::Unclear);
        let v = |figures: &[&PairedFigure]| {
            let owned: Vec<PairedFigure> = figures.iter().map(|&f| f.clone()).collect();
            verdict(false, &owned)
        };
        assert_eq!(v(&[&better, &unclear]).0, Verdict::Helps);
        assert_eq!(v(&[&worse, &unclear]).0, Verdict::DoesNotHelp);
        assert_eq!(
            v(&[&better, &worse]),
            (
                Verdict::Undecided,
                "a trade: better on collisions, worse on volume".to_string()
            )
        );
        assert_eq!(v(&[&unclear]).0, Verdict::Undecided);
        assert_eq!(verdict(true, &[better]).0, Verdict::DoesNotHelp);
        assert_eq!(Reading::of(Metric::Collisions, -3.0, -1.0), Reading::Better);
        assert_eq!(Reading::of(Metric::Volume, -3.0, -1.0), Reading::Worse);
        assert_eq!(Reading::of(Metric::Volume, -3.0, 1.0), Reading::Unclear);
        assert_eq!(Reading::of(Metric::Overflow, 0.01, 0.02), Reading::Worse);
    }

    #[test]
    fn tuning_and_evaluation_shifts_come_from_disjoint_streams() {
        let (tuning, evaluation) = study_roots(20240917, "daily");
        assert_eq!(
            tuning,
            derive_seed(20240917, "tuning/daily", 0),
            "the sweep's tuning shifts"
        );
        let seeds = |root| -> std::collections::BTreeSet<u64> {
            (0..2000)
                .map(|i| crate::evaluate::episode_seed(root, i))
                .collect()
        };
        assert!(seeds(tuning).is_disjoint(&seeds(evaluation)));
    }
}
