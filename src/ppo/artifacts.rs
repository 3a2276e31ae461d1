//! A trained seed on disk: `seedK.safetensors` (weights, with the facts
//! needed to refuse a wrong layout in its own metadata), `seedK.json`
//! (everything about the run), `seedK.log.csv.gz` (one row per update,
//! gzipped: the logs are most of a models folder's bytes) and
//! `seedK.curve.svg` (learning curves).
//!
//! Each file is written atomically and the JSON last, so a seed counts as
//! complete only when its JSON exists: an interrupted run never leaves a
//! half seed that looks finished. The JSON records the SHA-256 of the
//! weights file, so weights that were truncated or replaced after training
//! are found ([`SeedFiles::check`]) instead of trusted by their sidecar.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use super::trainer::{Checkpoint, UpdateLog};
use super::Schedule;
use crate::agent::PpoPolicy;
use crate::agent_kind::LearnedAgent;
use crate::facility::{FacilityRecord, Layout, ModelKind};
use crate::metrics::EpisodeSummaries;
use crate::nn::{load_safetensors, save_safetensors, Mlp};
use crate::scenario::Scenario;

/// The folder of `agent`'s seeds on `layout` in a models folder.
pub fn policy_dir(models: &Path, layout: &str, agent: LearnedAgent) -> PathBuf {
    models.join(layout).join(agent.name())
}

/// The files of seed `seed` in `dir`.
#[derive(Debug, Clone)]
pub struct SeedFiles {
    pub weights: PathBuf,
    pub meta: PathBuf,
    pub log: PathBuf,
    pub curve: PathBuf,
}

impl SeedFiles {
    pub fn new(dir: &Path, seed: u64) -> Self {
        let file = |suffix: &str| dir.join(format!("seed{seed}{suffix}"));
        Self {
            weights: file(".safetensors"),
            meta: file(".json"),
            log: file(".log.csv.gz"),
            curve: file(".curve.svg"),
        }
    }

    /// The metadata of a finished seed whose weights are the ones it
    /// was saved with (for any scenario).
    pub fn check(&self) -> Result<PolicyMeta, SeedProblem> {
        if !self.meta.exists() {
            // No sidecar: never finished (it is written last).
            return Err(SeedProblem::Absent);
        }
        let damaged = |why: String| Err(SeedProblem::Damaged(why));
        let meta = match read_meta(&self.meta) {
            Ok(meta) => meta,
            Err(e) => return damaged(format!("{e:#}")),
        };
        if meta.weights_sha256.is_empty() {
            return damaged(format!(
                "{} records no digest of its weights (it predates digests: `bunkerlab models --record-digests` records them)",
                self.meta.display()
            ));
        }
        match file_sha256(&self.weights) {
            Err(e) => damaged(format!("{e:#}")),
            Ok(digest) if digest != meta.weights_sha256 => damaged(format!(
                "{} does not match the digest in {} (truncated or replaced after training)",
                self.weights.display(),
                self.meta.display()
            )),
            Ok(_) => Ok(meta),
        }
    }

    /// Records the digest of the weights in a sidecar that has none (one
    /// written before digests existed), once the weights load as a valid
    /// network; `false` when it already had one.
    pub fn record_digest(&self) -> anyhow::Result<bool> {
        let mut meta = read_meta(&self.meta)?;
        if !meta.weights_sha256.is_empty() {
            return Ok(false);
        }
        load_safetensors(&self.weights)?;
        meta.weights_sha256 = file_sha256(&self.weights)?;
        write_meta(&self.meta, &meta)?;
        Ok(true)
    }

    /// Records `scenario`'s facility of `layout` in a sidecar that records
    /// none (one written before models recorded theirs), when the seed was
    /// trained on `layout` with `scenario`'s training settings, which
    /// include the whole roster and the step; `false` when it already
    /// records one or was trained with other settings (then it stays
    /// refused: its facility is not known).
    pub fn record_facility(&self, scenario: &Scenario, layout: &Layout) -> anyhow::Result<bool> {
        let mut meta = read_meta(&self.meta)?;
        if meta.facility.is_some()
            || meta.training_hash != scenario.training_hash()
            || meta.layout != layout.name
        {
            return Ok(false);
        }
        meta.facility = Some(scenario.facility(layout));
        write_meta(&self.meta, &meta)?;
        Ok(true)
    }

    /// Rewrites a plain `seedK.log.csv` (seeds saved before logs were
    /// compressed) as `seedK.log.csv.gz` at the log's precision; `false`
    /// when there is none.
    pub fn compress_log(&self) -> anyhow::Result<bool> {
        let plain = self.log.with_extension("");
        if !plain.exists() {
            return Ok(false);
        }
        let text = crate::io::read_bounded_text(&plain, crate::limits::MAX_MODEL_BYTES)?;
        let log = parse_log(&text).with_context(|| format!("reading {}", plain.display()))?;
        write_log(&self.log, &log)?;
        std::fs::remove_file(&plain).with_context(|| format!("removing {}", plain.display()))?;
        Ok(true)
    }
}

/// Why a seed's files do not make a finished seed.
#[derive(Debug, Clone, PartialEq)]
pub enum SeedProblem {
    /// Not trained, or its training was interrupted.
    Absent,
    /// Its files exist but do not agree: this says how.
    Damaged(String),
}

/// The SHA-256 of a file's bytes, in hex.
pub fn file_sha256(path: &Path) -> anyhow::Result<String> {
    let bytes = crate::io::read_bounded(path, crate::limits::MAX_MODEL_BYTES)?;
    Ok(crate::scenario::sha256_hex(&bytes))
}

/// Everything recorded about a trained seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyMeta {
    pub format: String,
    pub crate_version: String,
    pub scenario: String,
    /// [`crate::scenario::Scenario::training_hash`] of the scenario trained on.
    pub training_hash: String,
    pub layout: String,
    pub containers: Vec<String>,
    pub observation_size: usize,
    pub agent: String,
    pub seed: u64,
    pub schedule: serde_json::Value,
    pub hyperparameters: serde_json::Value,
    pub env_steps: u64,
    pub wall_time_s: f64,
    /// Final deterministic evaluation.
    pub evaluation: EpisodeSummaries,
    /// The convergence curve (absent in seeds trained before it existed).
    #[serde(default)]
    pub checkpoints: Vec<Checkpoint>,
    /// SHA-256 of the `.safetensors` file as saved (empty in seeds saved
    /// before digests existed, which [`SeedFiles::check`] refuses).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub weights_sha256: String,
    /// The facility trained on (absent in seeds saved before models
    /// recorded it, which are refused until `bunkerlab models
    /// --record-facility` records it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facility: Option<FacilityRecord>,
}

impl PolicyMeta {
    /// Why this seed may not run `wanted`: it records another facility, or
    /// none; `None` when it was trained on this one.
    pub fn facility_mismatch(&self, wanted: &FacilityRecord) -> Option<String> {
        FacilityRecord::refusal(self.facility.as_ref(), wanted, ModelKind::Policy)
    }
}

/// What a finished seed must have been trained with to count as the model
/// a scenario and schedule ask for on a layout: the layout's facility (a
/// seed of another one is never used), the scenario's training settings
/// (see [`Scenario::training_hash`]) and exactly this schedule.
pub struct TrainingSpec {
    pub facility: FacilityRecord,
    training_hash: String,
    schedule: serde_json::Value,
}

impl TrainingSpec {
    pub fn new(scenario: &Scenario, layout: &Layout, schedule: &Schedule) -> anyhow::Result<Self> {
        Ok(Self {
            facility: scenario.facility(layout),
            training_hash: scenario.training_hash(),
            schedule: serde_json::to_value(schedule)?,
        })
    }

    /// Trained with these settings and this schedule (on any facility).
    pub fn matches(&self, meta: &PolicyMeta) -> bool {
        meta.training_hash == self.training_hash && meta.schedule == self.schedule
    }
}

pub const POLICY_FORMAT: &str = "bunkerlab-policy-v1";

/// Writes the weights (policy and value) with the layout facts in the
/// safetensors metadata.
pub fn save_weights(
    path: &Path,
    policy: &Mlp,
    value: &Mlp,
    meta: &PolicyMeta,
) -> anyhow::Result<()> {
    let mut metadata = BTreeMap::new();
    metadata.insert("format".to_string(), POLICY_FORMAT.to_string());
    metadata.insert("layout".to_string(), meta.layout.clone());
    metadata.insert("containers".to_string(), meta.containers.join(","));
    metadata.insert(
        "observation_size".to_string(),
        meta.observation_size.to_string(),
    );
    metadata.insert("agent".to_string(), meta.agent.clone());
    metadata.insert("seed".to_string(), meta.seed.to_string());
    metadata.insert("training_hash".to_string(), meta.training_hash.clone());
    save_safetensors(path, &[("policy", policy), ("value", value)], &metadata)
}

/// Significant digits of the training log's statistics: they are noisy
/// means over one rollout, so further digits only make the committed logs
/// (one row per update, thousands per seed) larger.
const LOG_SIGNIFICANT_DIGITS: i32 = 5;

/// `value` rounded to `digits` significant digits in plain decimal notation,
/// without trailing zeros; `NaN` for an undefined value (CSV readers parse
/// both). The integer part is never rounded away.
fn significant(value: f64, digits: i32) -> String {
    if !value.is_finite() {
        return "NaN".to_string();
    }
    if value == 0.0 {
        return "0".to_string();
    }
    let magnitude = value.abs().log10().floor() as i32;
    let decimals = (digits - 1 - magnitude).max(0) as usize;
    // At least `digits` significant digits are printed, so a nonzero value
    // never rounds to a (signed) zero.
    let text = format!("{value:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

const LOG_HEADER: &str = "env_steps,phase,reward_phase,policy_frozen,episode_return,episode_length,overflow_rate,approx_kl,clip_frac,value_loss,entropy,explained_variance,epochs,learning_rate";

/// Writes the training log as gzipped CSV (`zcat` or any CSV reader that
/// takes gzip reads it).
pub fn write_log(path: &Path, log: &[UpdateLog]) -> anyhow::Result<()> {
    let mut out = format!("{LOG_HEADER}\n");
    let statistic = |value: f64| significant(value, LOG_SIGNIFICANT_DIGITS);
    for r in log {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.env_steps,
            r.phase,
            r.reward_phase,
            u8::from(r.policy_frozen),
            statistic(r.episode_return),
            statistic(r.episode_length),
            statistic(r.overflow_rate),
            statistic(r.approx_kl),
            statistic(r.clip_frac),
            statistic(r.value_loss),
            statistic(r.entropy),
            statistic(r.explained_variance),
            r.epochs,
            statistic(r.learning_rate)
        ));
    }
    let mut gzip = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    std::io::Write::write_all(&mut gzip, out.as_bytes())?;
    crate::io::write_atomic(path, &gzip.finish()?)
}

/// Reads a log [`write_log`] wrote (tests: the charts read the sidecars'
/// checkpoints, not the log).
#[cfg(test)]
fn read_log(path: &Path) -> anyhow::Result<Vec<UpdateLog>> {
    let bytes = crate::io::read_bounded(path, crate::limits::MAX_MODEL_BYTES)?;
    let mut text = String::new();
    std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(&bytes[..]), &mut text)
        .with_context(|| format!("{}: not a gzipped training log", path.display()))?;
    parse_log(&text).with_context(|| format!("reading {}", path.display()))
}

fn parse_log(text: &str) -> anyhow::Result<Vec<UpdateLog>> {
    let mut lines = text.lines();
    anyhow::ensure!(
        lines.next() == Some(LOG_HEADER),
        "the header is not `{LOG_HEADER}`"
    );
    lines
        .enumerate()
        .map(|(i, line)| {
            let row = || format!("row {}", i + 1);
            let cells: Vec<&str> = line.split(',').collect();
            anyhow::ensure!(
                cells.len() == 14,
                "{}: {} columns, not 14",
                row(),
                cells.len()
            );
            let int = |c: usize| cells[c].parse::<u64>().with_context(row);
            let real = |c: usize| cells[c].parse::<f64>().with_context(row);
            Ok(UpdateLog {
                env_steps: int(0)?,
                phase: int(1)? as usize,
                reward_phase: int(2)? as u8,
                policy_frozen: int(3)? == 1,
                episode_return: real(4)?,
                episode_length: real(5)?,
                overflow_rate: real(6)?,
                approx_kl: real(7)?,
                clip_frac: real(8)?,
                value_loss: real(9)?,
                entropy: real(10)?,
                explained_variance: real(11)?,
                epochs: int(12)? as usize,
                learning_rate: real(13)?,
            })
        })
        .collect()
}

pub fn write_meta(path: &Path, meta: &PolicyMeta) -> anyhow::Result<()> {
    crate::io::write_atomic(path, serde_json::to_string_pretty(meta)?.as_bytes())
}

/// The metadata beside a weights file: `seedK.safetensors` → `seedK.json`.
pub fn sidecar(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

/// Loads a policy network to run `facility` (the layout `layout`),
/// refusing one whose metadata sidecar is missing or records another
/// facility, and weights whose shapes or containers do not fit the layout.
pub fn load_policy(
    path: &Path,
    layout: &Layout,
    facility: &FacilityRecord,
    sample: bool,
) -> anyhow::Result<PpoPolicy> {
    load_policy_and_meta(path, layout, facility, sample).map(|(policy, _)| policy)
}

/// [`load_policy`], with the sidecar it read (its training record).
pub fn load_policy_and_meta(
    path: &Path,
    layout: &Layout,
    facility: &FacilityRecord,
    sample: bool,
) -> anyhow::Result<(PpoPolicy, PolicyMeta)> {
    let meta = facility_meta(path, facility, "a policy", "")?;
    let (network, metadata) = load_network(path, layout, "policy", layout.len() + 1)?;
    let agent = metadata
        .get("agent")
        .cloned()
        .unwrap_or_else(|| "ppo".to_string());
    let seed = metadata
        .get("seed")
        .map_or(String::new(), |s| format!("/seed{s}"));
    let policy = PpoPolicy::new(format!("{agent}{seed}"), Arc::new(network), sample);
    Ok((policy, meta))
}

/// The value network (the critic) of a trained policy for `facility`, with
/// the refusals of [`load_policy`]: another facility, other shapes or
/// containers (docs/planner.md, "The critic of a trained policy").
pub fn load_critic(path: &Path, layout: &Layout, facility: &FacilityRecord) -> anyhow::Result<Mlp> {
    facility_meta(path, facility, "a critic", " as a critic")?;
    Ok(load_network(path, layout, "value", 1)?.0)
}

/// The metadata sidecar of the weights at `path`, loaded as `what` ("a
/// policy", "a critic"), refused (`is refused{as_what}: why`) unless it
/// records `facility`.
fn facility_meta(
    path: &Path,
    facility: &FacilityRecord,
    what: &str,
    as_what: &str,
) -> anyhow::Result<PolicyMeta> {
    let meta_path = sidecar(path);
    let meta = read_meta(&meta_path).with_context(|| {
        format!(
            "{}: {what} is loaded with its metadata {}, which records the facility it was trained on",
            path.display(),
            meta_path.display()
        )
    })?;
    if let Some(why) = meta.facility_mismatch(facility) {
        bail!("{} is refused{as_what}: {why}", path.display());
    }
    Ok(meta)
}

/// The network `name` of a weights file, refused unless it reads
/// `layout`'s observation and has `outputs` outputs and the file's
/// containers are the layout's; with the file's metadata.
fn load_network(
    path: &Path,
    layout: &Layout,
    name: &str,
    outputs: usize,
) -> anyhow::Result<(Mlp, std::collections::BTreeMap<String, String>)> {
    let (nets, metadata) = load_safetensors(path)?;
    let network = nets
        .into_iter()
        .find(|(net, _)| net == name)
        .map(|(_, net)| net)
        .with_context(|| format!("{}: no `{name}` network in the file", path.display()))?;
    let trained_for = metadata
        .get("layout")
        .map_or("an unknown layout", String::as_str);
    let expected = layout.observation_size();
    if network.input_size() != expected || network.output_size() != outputs {
        bail!(
            "{} was trained for {trained_for} (observation size {}, {} outputs of `{name}`), but layout `{}` has {} containers (observation size {expected}, {outputs} outputs)",
            path.display(),
            network.input_size(),
            network.output_size(),
            layout.name,
            layout.len(),
        );
    }
    let names: Vec<&str> = layout.containers.iter().map(|k| k.name.as_str()).collect();
    if let Some(containers) = metadata.get("containers") {
        if containers != &names.join(",") {
            bail!(
                "{} was trained for {trained_for} with containers [{containers}], but layout `{}` has [{}]",
                path.display(),
                layout.name,
                names.join(",")
            );
        }
    }
    Ok((network, metadata))
}

/// Reads a seed's metadata JSON.
pub fn read_meta(path: &Path) -> anyhow::Result<PolicyMeta> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{}: not a bunkerlab policy metadata file", path.display()))
}

#[cfg(test)]
mod tests {
    use super::{read_log, read_meta, significant, SeedFiles, LOG_HEADER};

    #[test]
    fn committed_seed_files_read_and_write_back_byte_for_byte() {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
        let mut checked = 0;
        for layout in std::fs::read_dir(&models).unwrap() {
            let layout = layout.unwrap().path();
            for agent in std::fs::read_dir(&layout).into_iter().flatten() {
                let agent = agent.unwrap().path();
                for file in std::fs::read_dir(&agent).into_iter().flatten() {
                    let path = file.unwrap().path();
                    let name = path.file_name().unwrap().to_string_lossy().into_owned();
                    if !(name.starts_with("seed") && name.ends_with(".json")) {
                        continue;
                    }
                    let meta = read_meta(&path).unwrap();
                    let written = serde_json::to_string_pretty(&meta).unwrap();
                    assert!(
                        written == std::fs::read_to_string(&path).unwrap(),
                        "{} changes when read and written back",
                        path.display()
                    );
                    checked += 1;
                }
            }
        }
        assert!(
            checked > 0,
            "no committed seed files under {}",
            models.display()
        );
    }

    #[test]
    fn log_statistics_keep_five_significant_digits() {
        for (value, text) in [
            (-15.878363013151583, "-15.878"),
            (0.00948279196745716, "0.0094828"),
            (0.00029979519999999996, "0.0002998"),
            (96.73684210526316, "96.737"),
            (1.0, "1"),
            (0.0, "0"),
            (-0.0000001, "-0.0000001"),
            (123456.7, "123457"),
            // A carry into a new digit still keeps the value.
            (9.999996, "10"),
            (-0.000004, "-0.000004"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(significant(value, 5), text, "{value}");
        }
        for value in [1.234567, -2.345678e-7, 42.424242] {
            let rounded: f64 = significant(value, 5).parse().unwrap();
            assert!(((rounded - value) / value).abs() <= 5e-5, "{value}");
        }
    }

    #[test]
    fn a_plain_log_is_rewritten_gzipped_at_the_log_precision() {
        let dir = tempfile::tempdir().unwrap();
        let files = SeedFiles::new(dir.path(), 3);
        let plain = dir.path().join("seed3.log.csv");
        let rows = [
            "2048,1,1,0,-17.027630121338905,86.42857142857143,1,0.011654400994302705,0.12255859375,2.8680002987384796,2.067923828959465,-0.0067747605281074375,4,0.0003",
            "4096,2,2,1,NaN,600,0,0.0058652,0,1.7317517008632421,2.057420864701271,0.0028063867812576637,2,0.00029979519999999996",
        ];
        std::fs::write(&plain, format!("{LOG_HEADER}\n{}\n", rows.join("\n"))).unwrap();
        assert!(files.compress_log().unwrap());
        assert!(!plain.exists() && files.log.is_file());
        assert!(!files.compress_log().unwrap(), "nothing left to compress");
        let log = read_log(&files.log).unwrap();
        assert_eq!(log.len(), 2);
        assert_eq!(
            (log[0].env_steps, log[0].phase, log[0].epochs),
            (2048, 1, 4)
        );
        assert_eq!(log[0].episode_return, -17.028);
        assert_eq!(log[1].learning_rate, 0.0002998);
        assert!(log[1].policy_frozen && log[1].episode_return.is_nan());
        // The file is gzip: its first bytes are gzip's magic.
        assert_eq!(&std::fs::read(&files.log).unwrap()[..2], &[0x1f, 0x8b]);

        std::fs::write(&plain, "step,return\n1,2\n").unwrap();
        let error = format!("{:#}", files.compress_log().unwrap_err());
        assert!(
            error.contains("seed3.log.csv") && error.contains("header"),
            "{error}"
        );
    }
}
