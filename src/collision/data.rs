//! Monte Carlo pair data (docs/collision.md): short simulations of two
//! containers sharing the presses under a greedy operator, one labelled row
//! per repetition, on the simulator's own physics ([`crate::sim::fill`],
//! [`Press`], [`crate::sim::in_collision`]). With several presses, the
//! presses the pair does not hold run a background load measured on the
//! layout itself ([`BackgroundLoad`]).

use std::io::{Read, Write};
use std::path::Path;

use anyhow::{bail, ensure, Context};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::features::{write_features, FeatureSet, PairSide, PressTimes, MAX_FEATURES};
use crate::facility::{ContainerSpec, Layout};
use crate::limits::MAX_PRESSES;
use crate::rng::{derive_seed, seeded, SimRng};
use crate::scenario::{CollisionModelSettings, Scenario};
use crate::sim::{fill, first_free_in, in_collision, second_free_in, Env, Press};

/// How a data set was made; stored in the file and in the model fitted on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationSettings {
    pub layout: String,
    /// The layout's containers by name, in order: a model is used only on
    /// the layout it was made for.
    pub containers: Vec<String>,
    pub scenario_hash: String,
    pub seed: u64,
    pub repetitions: u64,
    pub horizon: usize,
    pub lead_steps: usize,
    pub rate_spread: f64,
    pub delta: f64,
    pub dt: f64,
    pub use_press_time: bool,
    pub features: Vec<String>,
    /// The layout's presses; absent (1) in files of one-press layouts, so
    /// those read and write as before presses were counted.
    #[serde(default = "one_press", skip_serializing_if = "is_one_press")]
    pub presses: usize,
    /// The load on the presses the pair does not hold; present exactly when
    /// `presses` > 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub background: Option<BackgroundLoad>,
}

fn one_press() -> usize {
    1
}

fn is_one_press(presses: &usize) -> bool {
    *presses == 1
}

impl GenerationSettings {
    pub fn new(scenario: &Scenario, layout: &Layout, model: &CollisionModelSettings) -> Self {
        Self {
            layout: layout.name.clone(),
            containers: layout.containers.iter().map(|k| k.name.clone()).collect(),
            scenario_hash: scenario.hash.clone(),
            seed: scenario.file.seed,
            repetitions: model.repetitions,
            horizon: model.horizon,
            lead_steps: model.lead_steps,
            rate_spread: model.rate_spread,
            delta: scenario.file.collision.delta,
            dt: scenario.file.episode.dt,
            use_press_time: model.use_press_time,
            features: FeatureSet::new(model.use_press_time, layout.presses).names(),
            presses: layout.presses,
            background: None,
        }
    }

    pub fn feature_set(&self) -> FeatureSet {
        FeatureSet::new(self.use_press_time, self.presses)
    }

    pub fn feature_count(&self) -> usize {
        self.feature_set().count()
    }

    /// A background load exactly with more than one press, and at most
    /// [`MAX_PRESSES`] presses.
    fn check_presses(&self) -> anyhow::Result<()> {
        ensure!(
            (1..=MAX_PRESSES).contains(&self.presses),
            "{} presses: at most {MAX_PRESSES}",
            self.presses
        );
        ensure!(
            (self.presses > 1) == self.background.is_some(),
            "{} press(es) {} a background load: a background load is needed exactly with more than one (docs/collision.md)",
            self.presses,
            if self.background.is_some() { "with" } else { "without" }
        );
        if let Some(load) = &self.background {
            load.check().context("the background load")?;
        }
        Ok(())
    }
}

/// How many evenly spaced quantiles of the press-job lengths a
/// [`BackgroundLoad`] keeps.
pub const JOB_QUANTILES: usize = 64;

/// The outside load on presses 1.. of a pair simulation with several
/// presses: at each step, each of those presses that is free takes an
/// outside job with probability `start_probability`, of a length drawn from
/// `job_seconds`. Both are measured on whole shifts of the layout under a
/// base policy, so that those presses are busy about as often, and for as
/// long at a time, as the layout's presses are (docs/collision.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackgroundLoad {
    /// The base policy it was measured under.
    pub policy: String,
    pub shifts: u64,
    /// The share of press-steps that began with the press busy.
    pub occupancy: f64,
    /// Press-job lengths, seconds: `JOB_QUANTILES` quantiles at (q + ½) / Q.
    pub job_seconds: Vec<f64>,
    pub start_probability: f64,
}

impl BackgroundLoad {
    /// Runs `shifts` shifts of `env` under `act` (seeded from `seed`) and
    /// measures its press occupancy and job lengths.
    pub fn measure(
        env: &mut Env,
        policy: &str,
        shifts: u64,
        seed: u64,
        mut act: impl FnMut(&Env) -> usize,
    ) -> anyhow::Result<Self> {
        let presses = env.presses().len();
        let (mut busy, mut press_steps) = (0usize, 0usize);
        let mut jobs = Vec::new();
        for shift in 0..shifts {
            env.reset(derive_seed(seed, "collision-background", shift));
            loop {
                let step = env.step(act(env));
                busy += presses - step.events.idle_presses;
                press_steps += presses;
                if let Some((k, volume)) = step.events.emptied {
                    jobs.push(env.layout().containers[k].press_time(volume));
                }
                if step.done() {
                    break;
                }
            }
        }
        ensure!(
            !jobs.is_empty(),
            "{policy} emptied no container in {shifts} shifts of {}: no press load to measure",
            env.layout().name
        );
        jobs.sort_by(f64::total_cmp);
        let job_seconds: Vec<f64> = (0..JOB_QUANTILES)
            .map(|q| jobs[(q * 2 + 1) * jobs.len() / (2 * JOB_QUANTILES)])
            .collect();
        let occupancy = busy as f64 / press_steps as f64;
        // A job of L seconds started at a step keeps its press busy at the
        // next ceil(L / dt) - 1 step starts; a free press waits 1 / p step
        // starts on average, so p sets the share of busy step starts.
        let dt = env.config().dt;
        let busy_starts = job_seconds
            .iter()
            .map(|l| ((l / dt).ceil() - 1.0).max(0.0))
            .sum::<f64>()
            / JOB_QUANTILES as f64;
        let start_probability = if occupancy >= 1.0 || busy_starts == 0.0 {
            1.0
        } else {
            (occupancy / ((1.0 - occupancy) * busy_starts)).min(1.0)
        };
        Ok(Self {
            policy: policy.to_string(),
            shifts,
            occupancy,
            job_seconds,
            start_probability,
        })
    }

    /// What [`BackgroundLoad::measure`] makes: shares in [0, 1] and
    /// `JOB_QUANTILES` finite, non-negative, sorted job lengths.
    fn check(&self) -> anyhow::Result<()> {
        ensure!(self.shifts >= 1, "measured on 0 shifts");
        for (name, share) in [
            ("occupancy", self.occupancy),
            ("start_probability", self.start_probability),
        ] {
            ensure!(
                (0.0..=1.0).contains(&share),
                "{name} = {share}: must lie in [0, 1]"
            );
        }
        ensure!(
            self.job_seconds.len() == JOB_QUANTILES,
            "{} job lengths: expected {JOB_QUANTILES} quantiles",
            self.job_seconds.len()
        );
        ensure!(
            self.job_seconds.iter().all(|l| l.is_finite() && *l >= 0.0)
                && self.job_seconds.is_sorted(),
            "job lengths must be finite, non-negative seconds in ascending order"
        );
        Ok(())
    }

    fn job(&self, rng: &mut SimRng) -> f64 {
        self.job_seconds[rng.gen_range(0..self.job_seconds.len())]
    }
}

/// Rows of features (row-major) and their 0/1 labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    pub settings: GenerationSettings,
    pub features: Vec<f32>,
    pub labels: Vec<u8>,
}

impl Dataset {
    pub fn rows(&self) -> usize {
        self.labels.len()
    }

    pub fn positive_rate(&self) -> f64 {
        self.labels.iter().map(|&l| f64::from(l)).sum::<f64>() / self.rows().max(1) as f64
    }

    pub fn row(&self, r: usize) -> &[f32] {
        let n = self.settings.feature_count();
        &self.features[r * n..(r + 1) * n]
    }
}

/// One pair simulation's row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairRow {
    pub features: [f32; MAX_FEATURES],
    pub label: u8,
}

/// The state of a simulated pair; a press's `pressing` is `None` when it
/// works for a container outside the pair.
#[derive(Debug, Clone, Copy)]
pub struct PairState {
    pub volumes: [f64; 2],
    pub previous: [f64; 2],
    presses: [Press; MAX_PRESSES],
    press_count: usize,
}

/// A pair is in collision as soon as one of its containers waits for the
/// busy press, whatever `collision.min_waiting` asks of a whole layout.
const PAIR_MIN_WAITING: usize = 1;

impl PairState {
    /// At most [`MAX_PRESSES`] presses.
    pub fn new(volumes: [f64; 2], previous: [f64; 2], presses: &[Press]) -> Self {
        let mut all = [Press::default(); MAX_PRESSES];
        all[..presses.len()].copy_from_slice(presses);
        Self {
            volumes,
            previous,
            presses: all,
            press_count: presses.len(),
        }
    }

    pub fn presses(&self) -> &[Press] {
        &self.presses[..self.press_count]
    }

    /// The pair's collision state: every press is busy and a container of
    /// the pair that none works on waits at or above `hi − delta`.
    pub fn in_collision(&self, pair: [&ContainerSpec; 2], delta: f64) -> bool {
        let waiting_levels = pair.map(|k| k.hi - delta);
        in_collision(
            &self.volumes,
            &waiting_levels,
            self.presses(),
            PAIR_MIN_WAITING,
        )
    }
}

/// Steps and labels pair trajectories. Rates are per second.
pub struct PairSimulator<'a> {
    pub pair: [&'a ContainerSpec; 2],
    pub mu: [f64; 2],
    pub sigma: [f64; 2],
    pub delta: f64,
    pub dt: f64,
    /// The load on presses 1..; `None` with one press.
    pub background: Option<&'a BackgroundLoad>,
}

impl PairSimulator<'_> {
    /// The greedy pair operator: when a press is free, the container
    /// further past its `hi − delta`, if either is and it holds material.
    pub fn greedy_choice(&self, s: &PairState) -> Option<usize> {
        if !s.presses().iter().any(Press::is_free) {
            return None;
        }
        let over = |k: usize| s.volumes[k] - (self.pair[k].hi - self.delta);
        let pick = if over(0) >= over(1) { 0 } else { 1 };
        (over(pick) >= 0.0 && s.volumes[pick] > 0.0).then_some(pick)
    }

    /// One step of the facility's physics under the greedy pair operator:
    /// the emptying (on the lowest-index free press), the background jobs
    /// (drawn from `rng`), the other container's fill with standard normal
    /// `noise`, the press countdown.
    pub fn step(&self, s: &mut PairState, noise: [f64; 2], rng: &mut SimRng) {
        s.previous = s.volumes;
        let emptied = self.greedy_choice(s);
        let count = s.press_count;
        if let Some(k) = emptied {
            let press = s.presses[..count]
                .iter_mut()
                .find(|p| p.is_free())
                .expect("the operator empties only with a press free");
            press.start(k, self.pair[k].press_time(s.volumes[k]));
            s.volumes[k] = 0.0;
        }
        if let Some(load) = self.background {
            for press in &mut s.presses[1..count] {
                if press.is_free() && rng.gen::<f64>() < load.start_probability {
                    *press = Press::busy(load.job(rng), None);
                }
            }
        }
        let drift = self.mu.map(|mu| mu * self.dt);
        let scale = self.sigma.map(|sigma| sigma * self.dt.sqrt());
        // The pair data are of the flat inflow (docs/model.md, "Fill-rate variants").
        fill(&mut s.volumes, &drift, 1.0, &scale, emptied, |k| noise[k]);
        for press in &mut s.presses[..count] {
            press.count_down(self.dt);
        }
    }

    /// 1 if the pair is in its collision state at any of the `horizon` states
    /// after `from`, driven by `rng`; the trajectory is not changed.
    pub fn label(&self, from: &PairState, horizon: usize, rng: &mut SimRng) -> u8 {
        let mut s = *from;
        for _ in 0..horizon {
            self.step(&mut s, normals(rng), rng);
            if s.in_collision(self.pair, self.delta) {
                return 1;
            }
        }
        0
    }

    pub fn features(&self, s: &PairState, set: FeatureSet, out: &mut [f32]) {
        let side = |k: usize| PairSide {
            volume: s.volumes[k],
            previous_volume: s.previous[k],
            hi: self.pair[k].hi,
            mu: self.mu[k],
            sigma: self.sigma[k],
        };
        let presses = PressTimes {
            first_free_in: first_free_in(s.presses()),
            second_free_in: second_free_in(s.presses()),
        };
        write_features(&side(0), &side(1), presses, set, out);
    }
}

fn normals(rng: &mut SimRng) -> [f64; 2] {
    [StandardNormal.sample(rng), StandardNormal.sample(rng)]
}

/// Repetition `index`: a random ordered pair with rates within ±spread of
/// the roster, random volumes below the higher peaks, press 0 busy for a
/// random time (and each background press busy with the measured occupancy,
/// for a random part of a job), run for a random `1..=lead_steps` steps,
/// then labelled.
pub fn repetition(layout: &Layout, settings: &GenerationSettings, index: u64) -> PairRow {
    let mut rng = seeded(derive_seed(settings.seed, "collision-data", index));
    let n = layout.len();
    let first = rng.gen_range(0..n);
    let second = (first + rng.gen_range(1..n)) % n;
    let pair = [&layout.containers[first], &layout.containers[second]];
    let spread = settings.rate_spread;
    let jitter = |x: f64, rng: &mut SimRng| x * (1.0 + spread * (2.0 * rng.gen::<f64>() - 1.0));
    let sim = PairSimulator {
        pair,
        mu: [jitter(pair[0].mu, &mut rng), jitter(pair[1].mu, &mut rng)],
        sigma: [
            jitter(pair[0].sigma, &mut rng),
            jitter(pair[1].sigma, &mut rng),
        ],
        delta: settings.delta,
        dt: settings.dt,
        background: settings.background.as_ref(),
    };
    let volumes = [pair[0].hi * rng.gen::<f64>(), pair[1].hi * rng.gen::<f64>()];
    let longest = pair[0]
        .press_time(pair[0].hi)
        .max(pair[1].press_time(pair[1].hi));
    let mut presses = [Press::default(); MAX_PRESSES];
    presses[0] = Press::busy(longest * rng.gen::<f64>(), None);
    if let Some(load) = sim.background {
        for press in &mut presses[1..settings.presses] {
            if rng.gen::<f64>() < load.occupancy {
                *press = Press::busy(load.job(&mut rng) * rng.gen::<f64>(), None);
            }
        }
    }
    let mut state = PairState::new(volumes, volumes, &presses[..settings.presses]);
    let lead = rng.gen_range(1..=settings.lead_steps);
    for _ in 0..lead {
        sim.step(&mut state, normals(&mut rng), &mut rng);
    }
    let mut features = [0.0f32; MAX_FEATURES];
    sim.features(&state, settings.feature_set(), &mut features);
    let label = sim.label(&state, settings.horizon, &mut rng);
    PairRow { features, label }
}

/// All repetitions, in parallel; the output depends only on the settings.
pub fn generate(
    layout: &Layout,
    settings: &GenerationSettings,
    progress: impl Fn(u64) + Sync,
) -> anyhow::Result<Dataset> {
    ensure!(
        layout.len() >= 2,
        "layout `{}` has fewer than two containers: no pairs",
        layout.name
    );
    ensure!(
        settings.presses == layout.presses,
        "the generation settings are for {} presses, layout `{}` has {}",
        settings.presses,
        layout.name,
        layout.presses
    );
    settings
        .check_presses()
        .with_context(|| format!("layout `{}`", layout.name))?;
    const CHUNK: u64 = 16_384;
    let n_features = settings.feature_count();
    let chunks: Vec<(Vec<f32>, Vec<u8>)> = (0..settings.repetitions.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(settings.repetitions);
            let mut features = Vec::with_capacity((range.end - range.start) as usize * n_features);
            let mut labels = Vec::with_capacity((range.end - range.start) as usize);
            for index in range.clone() {
                let row = repetition(layout, settings, index);
                features.extend_from_slice(&row.features[..n_features]);
                labels.push(row.label);
            }
            progress(range.end - range.start);
            (features, labels)
        })
        .collect();
    let mut data = Dataset {
        settings: settings.clone(),
        features: Vec::with_capacity(settings.repetitions as usize * n_features),
        labels: Vec::with_capacity(settings.repetitions as usize),
    };
    for (features, labels) in chunks {
        data.features.extend(features);
        data.labels.extend(labels);
    }
    Ok(data)
}

const MAGIC: &[u8; 8] = b"BLCMDATA";
const FORMAT_VERSION: u32 = 1;

/// Writes the compact binary form: magic, version, settings as JSON, then
/// little-endian f32 features and u8 labels. Written to a temporary file and
/// renamed, so a crash never leaves a half file under the final name.
pub fn save(data: &Dataset, path: &Path) -> anyhow::Result<()> {
    let meta = serde_json::to_vec(&data.settings)?;
    let mut bytes = Vec::with_capacity(32 + meta.len() + data.features.len() * 4 + data.rows());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(meta.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&meta);
    bytes.extend_from_slice(&(data.rows() as u64).to_le_bytes());
    for x in &data.features {
        bytes.extend_from_slice(&x.to_le_bytes());
    }
    bytes.extend_from_slice(&data.labels);
    crate::io::write_atomic(path, &bytes)
}

pub fn load(path: &Path) -> anyhow::Result<Dataset> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .with_context(|| format!("reading {}", path.display()))?;
    parse(&bytes).with_context(|| {
        format!(
            "{}: not a valid bunkerlab collision data file",
            path.display()
        )
    })
}

fn parse(bytes: &[u8]) -> anyhow::Result<Dataset> {
    let mut at = 0usize;
    let mut take = |n: usize| -> anyhow::Result<&[u8]> {
        let end = at.checked_add(n).context("the file is truncated")?;
        let slice = bytes.get(at..end).context("the file is truncated")?;
        at += n;
        Ok(slice)
    };
    ensure!(take(8)? == MAGIC, "wrong magic bytes");
    let version = u32::from_le_bytes(take(4)?.try_into()?);
    ensure!(
        version == FORMAT_VERSION,
        "format version {version}, expected {FORMAT_VERSION}"
    );
    let meta_len = u64::from_le_bytes(take(8)?.try_into()?) as usize;
    let settings: GenerationSettings =
        serde_json::from_slice(take(meta_len)?).context("bad settings header")?;
    let rows = u64::from_le_bytes(take(8)?.try_into()?);
    ensure!(
        rows <= crate::limits::MAX_REPETITIONS,
        "{rows} rows: at most {} (one per repetition)",
        crate::limits::MAX_REPETITIONS
    );
    settings.check_presses()?;
    let rows = rows as usize;
    let n_features = settings.feature_count();
    ensure!(
        settings.features == settings.feature_set().names(),
        "the features {:?} are not the ones this version computes",
        settings.features
    );
    let features: Vec<f32> = take(rows * n_features * 4)?
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().expect("chunks of 4")))
        .collect();
    let labels = take(rows)?.to_vec();
    if labels.iter().any(|&l| l > 1) {
        bail!("labels must be 0 or 1");
    }
    ensure!(
        features.iter().all(|x: &f32| !x.is_infinite()),
        "a feature is infinite (a missing one is NaN)"
    );
    ensure!(at == bytes.len(), "{} trailing bytes", bytes.len() - at);
    Ok(Dataset {
        settings,
        features,
        labels,
    })
}

/// Writes the rows as CSV with a header of feature names and `label`.
pub fn write_csv(data: &Dataset, out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(out, "{},label", data.settings.features.join(","))?;
    for r in 0..data.rows() {
        let row: Vec<String> = data.row(r).iter().map(|x| x.to_string()).collect();
        writeln!(out, "{},{}", row.join(","), data.labels[r])?;
    }
    Ok(())
}
