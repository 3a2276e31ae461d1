//! Scenario files: parsing, validation and the resolved study a run uses.

mod costs;
mod grid;
mod headroom;
mod outages;
mod planner;
pub mod schema;
mod theta_blocks;
mod validate;

use std::fmt;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

pub use costs::{CostSettings, DEFAULT_CURRENCY};
pub use grid::{tuning_seeds, tuning_thetas};
pub use headroom::{
    headroom_variant_name, parse_headroom_variant, shift_stream_variant, variant_at_inflow,
    HeadroomSettings,
};
pub use outages::{BreakdownSettings, DurationSettings, MaintenanceSettings};
pub use planner::{CheckedPlanner, TerminalValue};
pub use schema::*;
pub use theta_blocks::{shift_hours, ThetaBlocks, ThetaByHourSettings, DEFAULT_THETA_HOUR_PASSES};
pub use validate::Violation;

use crate::facility::{ContainerSpec, FacilityRecord, Layout};
use crate::limits;
use crate::reward::RewardPhase;
use crate::sim::EnvConfig;

/// The default study, embedded so the binary runs without any file.
pub const EMBEDDED_SCENARIO: &str = include_str!("../../scenarios/paper.toml");
/// The facility roster the embedded study names.
pub const EMBEDDED_ROSTER: &str = include_str!("../../scenarios/roster.toml");
/// How the embedded study is named in messages and metadata.
pub const EMBEDDED_NAME: &str = "<embedded>/paper.toml";

/// Why a scenario could not be loaded.
#[derive(Debug)]
pub enum ScenarioError {
    Io {
        file: String,
        source: std::io::Error,
    },
    /// Malformed TOML or a key of the wrong type or unknown: with line and column.
    Parse {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// Well-formed but breaks one or more rules.
    Invalid(Vec<Violation>),
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Io { file, source } => write!(f, "{file}: cannot read: {source}"),
            ScenarioError::Parse {
                file,
                line,
                column,
                message,
            } => write!(f, "{file}:{line}:{column}: {message}"),
            ScenarioError::Invalid(violations) => {
                write!(f, "{} invalid setting(s):", violations.len())?;
                for v in violations {
                    write!(f, "\n  {v}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Every rule a roster breaks, naming `source` (what `fit-roster` checks
/// its plant facts and its result with).
pub fn check_roster(source: &str, roster: &RosterFile) -> Vec<Violation> {
    validate::check_roster(source, roster)
}

/// The roster's containers in the simulator's terms.
fn container_specs(roster: &RosterFile) -> Vec<ContainerSpec> {
    roster
        .containers
        .iter()
        .map(|k| ContainerSpec {
            name: k.name.clone(),
            capacity: k.capacity.unwrap_or(roster.capacity),
            mu: k.fill_mu,
            sigma: k.fill_sigma,
            bale_size: k.bale_size,
            press_slope: k.press_slope_s,
            press_offset: k.press_offset_s,
            hi: k.peaks[0],
            lo: k.peaks[1],
        })
        .collect()
}

/// A validated study with its layouts resolved against the roster.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where the scenario came from (a path, or [`EMBEDDED_NAME`]).
    pub source: String,
    pub file: ScenarioFile,
    pub roster: Vec<ContainerSpec>,
    /// The roster's volume unit, as reports print it.
    pub volume_unit: String,
    pub layouts: Vec<Layout>,
    /// The `[planner]` settings as the checker passed them.
    pub planner: CheckedPlanner,
    /// SHA-256 over the scenario text and the roster text: identifies the
    /// study in model metadata and result stores.
    pub hash: String,
    /// The scenario text as read, stored with results.
    pub text: String,
    /// The roster text as read, stored with results.
    pub roster_text: String,
}

impl Scenario {
    /// Loads and validates a scenario file and the roster it names.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let source = path.display().to_string();
        let text = read(path)?;
        let file: ScenarioFile = parse(&source, &text)?;
        let roster_path: PathBuf = path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(&file.roster);
        let roster_text = read(&roster_path)?;
        Self::assemble(
            source,
            text,
            file,
            &roster_path.display().to_string(),
            &roster_text,
        )
    }

    /// The `--scenario …` argument that names this study in a suggested
    /// command; empty for the embedded one, which every command defaults to.
    pub fn scenario_flag(&self) -> String {
        if self.source == EMBEDDED_NAME {
            String::new()
        } else {
            format!(" --scenario {}", self.source)
        }
    }

    /// The default study compiled into the binary.
    pub fn embedded() -> Self {
        Self::from_texts(
            EMBEDDED_NAME,
            EMBEDDED_SCENARIO,
            "<embedded>/roster.toml",
            EMBEDDED_ROSTER,
        )
        .expect("the embedded scenario is validated by the test suite")
    }

    /// Builds a scenario from texts (used for the embedded study and tests).
    pub fn from_texts(
        source: &str,
        text: &str,
        roster_source: &str,
        roster_text: &str,
    ) -> Result<Self, ScenarioError> {
        let file: ScenarioFile = parse(source, text)?;
        Self::assemble(
            source.to_string(),
            text.to_string(),
            file,
            roster_source,
            roster_text,
        )
    }

    fn assemble(
        source: String,
        text: String,
        file: ScenarioFile,
        roster_source: &str,
        roster_text: &str,
    ) -> Result<Self, ScenarioError> {
        let roster_file: RosterFile = parse(roster_source, roster_text)?;
        let mut violations = validate::check_roster(roster_source, &roster_file);
        let checked = validate::check_scenario(&source, &file);
        violations.extend(checked.violations);
        let roster = container_specs(&roster_file);
        let mut layouts = Vec::new();
        for (i, entry) in file.layouts.iter().enumerate() {
            match resolve_layout(entry, &roster) {
                Ok(layout) => layouts.push(layout),
                Err(missing) => violations.push(Violation {
                    file: source.clone(),
                    key: format!("layouts[{i}].containers"),
                    value: format!("\"{missing}\""),
                    allowed: format!(
                        "must name roster containers ({})",
                        roster
                            .iter()
                            .map(|k| k.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                }),
            }
        }
        if let Some(headroom) = &file.sizing.headroom {
            violations.extend(headroom::unknown_containers(&source, headroom, &roster));
        }
        if let Some(planner) = &checked.planner {
            violations.extend(planner::unreachable_min_fill(
                &source,
                planner.min_fill,
                &layouts,
                roster_file.volume_unit.trim(),
            ));
        }
        let planner = match checked.planner {
            Some(planner) if violations.is_empty() => planner,
            _ => return Err(ScenarioError::Invalid(violations)),
        };
        let hash = sha256_hex(format!("{text}\0{roster_text}").as_bytes());
        Ok(Self {
            source,
            file,
            roster,
            volume_unit: roster_file.volume_unit.trim().to_string(),
            layouts,
            planner,
            hash,
            text,
            roster_text: roster_text.to_string(),
        })
    }

    /// The facility a model of `layout` is made for in this study.
    pub fn facility(&self, layout: &Layout) -> FacilityRecord {
        FacilityRecord::new(layout, self.file.episode.dt)
    }

    /// Where this study's trained policies and collision models live by
    /// default: `models/` for a study of the shipped roster, whose models
    /// are committed there, and `models/<name>/` for any other, so that a
    /// plant's models never mix with the shipped ones.
    pub fn default_models_dir(&self) -> PathBuf {
        let shipped: RosterFile = toml::from_str(EMBEDDED_ROSTER)
            .expect("the embedded roster is validated by the test suite");
        if self.roster == container_specs(&shipped) {
            PathBuf::from("models")
        } else {
            Path::new("models").join(&self.file.name)
        }
    }

    /// SHA-256 over what decides a trained policy: the seed, the roster, the
    /// episode rules, the rewards, the PPO settings and schedules, and the
    /// training variant. Trained models record it, so that editing a
    /// scenario's sweep or report settings does not orphan them.
    pub fn training_hash(&self) -> String {
        let f = &self.file;
        let relevant = serde_json::json!({
            "seed": f.seed,
            "roster": self.roster,
            "episode": f.episode,
            "init": f.init,
            "reward": f.reward,
            "ppo": f.ppo,
            "curriculum": f.curriculum,
            "variant": f.variants[0],
        });
        sha256_hex(relevant.to_string().as_bytes())
    }

    /// A layout of the study by name, or any `NbMp` layout of the roster.
    pub fn layout(&self, name: &str) -> anyhow::Result<Layout> {
        if let Some(layout) = self.layouts.iter().find(|l| l.name == name) {
            return Ok(layout.clone());
        }
        match parse_prefix_layout(name).map(|shape| check_prefix_layout(name, shape)) {
            Some(Ok(())) => Ok(prefix_layout(name, &self.roster)),
            Some(Err(why)) => anyhow::bail!("layout `{name}` {why}"),
            None => anyhow::bail!(
                "unknown layout `{name}`: the scenario defines {}; `NbMp` (the first N roster containers, cycling past the {}th, and M presses) also works",
                self.layouts.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", "),
                self.roster.len()
            ),
        }
    }

    /// The presses every named layout has; `None` without names or when
    /// they differ.
    pub fn shared_presses<'a>(
        &self,
        names: impl IntoIterator<Item = &'a str>,
    ) -> anyhow::Result<Option<usize>> {
        let mut shared = None;
        for name in names {
            let presses = self.layout(name)?.presses;
            match shared {
                None => shared = Some(presses),
                Some(seen) if seen != presses => return Ok(None),
                Some(_) => {}
            }
        }
        Ok(shared)
    }

    /// The scenario's episode rules with the given fill-rate variant, scored
    /// by the task (phase-3) reward.
    pub fn env_config(&self, variant: &VariantSettings) -> EnvConfig {
        let f = &self.file;
        EnvConfig {
            dt: f.episode.dt,
            steps: f.episode.steps,
            init_max: f.init.max,
            init_clip_to_lower_peak: f.init.clip_to_lower_peak,
            reward: f.reward.params(),
            phase: RewardPhase::Three,
            delta: f.collision.delta,
            collision_min_waiting: f.collision.min_waiting,
            fill: variant.fill(),
            outages: variant.outages(),
        }
    }

    /// The whole hours of a shift.
    pub fn shift_hours(&self) -> usize {
        shift_hours(self.file.episode.steps, self.file.episode.dt)
    }

    /// The blocks of a θ schedule under `variant` (docs/theta-by-hour.md):
    /// `collision.theta_blocks_hours` when given (the checker passed them),
    /// else grouped from the variant's inflow profile.
    pub fn theta_blocks(&self, variant: &VariantSettings) -> ThetaBlocks {
        let collision = &self.file.collision;
        let hours = self.shift_hours();
        if collision.theta_blocks_hours.is_empty() {
            ThetaBlocks::from_profile(
                &variant.drift_by_hour,
                collision.theta_block_tolerance,
                hours,
            )
        } else {
            ThetaBlocks::new(&collision.theta_blocks_hours, hours)
                .expect("the scenario checker passed collision.theta_blocks_hours")
        }
    }

    /// A fill-rate variant by name; `None` gives the scenario's first.
    pub fn variant(&self, name: Option<&str>) -> anyhow::Result<VariantSettings> {
        let variants = &self.file.variants;
        match name {
            None => Ok(variants[0].clone()),
            Some(name) => variants
                .iter()
                .find(|v| v.name == name)
                .cloned()
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "unknown variant `{name}`: the scenario defines {}",
                        variants
                            .iter()
                            .map(|v| v.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }),
        }
    }
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl LayoutEntry {
    /// Its containers and presses as written, before any check; `None` for
    /// a prefix that does not parse.
    pub(crate) fn shape(&self) -> Option<(usize, usize)> {
        match self {
            LayoutEntry::Prefix(text) => parse_prefix_layout(text),
            LayoutEntry::Explicit(named) => Some((named.containers.len(), named.presses)),
        }
    }
}

/// `"12b1p"` → (12, 1), `"24b2p"` → (24, 2).
pub(crate) fn parse_prefix_layout(text: &str) -> Option<(usize, usize)> {
    let (containers, presses) = text.strip_suffix('p')?.split_once('b')?;
    Some((containers.parse().ok()?, presses.parse().ok()?))
}

/// Why an `NbMp` name cannot be a layout, if it cannot: the allowed
/// ranges, and one spelling per layout.
pub(crate) fn check_prefix_layout(text: &str, (n, m): (usize, usize)) -> Result<(), String> {
    if !(1..=limits::MAX_CONTAINERS).contains(&n) {
        return Err(format!(
            "uses {n} containers (allowed: 1 ..= {})",
            limits::MAX_CONTAINERS
        ));
    }
    if !(1..=n.min(limits::MAX_PRESSES)).contains(&m) {
        return Err(format!(
            "has {m} presses (allowed: 1 ..= {}, at most one per container)",
            n.min(limits::MAX_PRESSES)
        ));
    }
    if text != format!("{n}b{m}p") {
        return Err(format!(
            "must be written \"{n}b{m}p\", so one layout has one name"
        ));
    }
    Ok(())
}

/// The first N roster containers, cycling through the roster past its end.
fn prefix_layout(text: &str, roster: &[ContainerSpec]) -> Layout {
    // Clamped: this also runs on names the checker refuses.
    let (n, m) = parse_prefix_layout(text).unwrap_or((0, 1));
    let n = n.min(limits::MAX_CONTAINERS);
    let containers = roster.iter().cycle().take(n).cloned().collect();
    Layout::new(text.to_string(), with_copy_names(containers))
        .with_presses(m.clamp(1, limits::MAX_PRESSES))
}

/// Names a container's second and later copies in a layout `NAME#2`,
/// `NAME#3`, … (the roster refuses `#` in names, so these are unique).
fn with_copy_names(mut containers: Vec<ContainerSpec>) -> Vec<ContainerSpec> {
    let mut copies = std::collections::BTreeMap::<String, usize>::new();
    for k in &mut containers {
        let copy = copies.entry(k.name.clone()).or_insert(0);
        *copy += 1;
        if *copy > 1 {
            k.name = format!("{}#{copy}", k.name);
        }
    }
    containers
}

fn resolve_layout(entry: &LayoutEntry, roster: &[ContainerSpec]) -> Result<Layout, String> {
    match entry {
        LayoutEntry::Prefix(text) => Ok(prefix_layout(text, roster)),
        LayoutEntry::Explicit(layout) => {
            let containers = layout
                .containers
                .iter()
                .map(|name| {
                    roster
                        .iter()
                        .find(|k| &k.name == name)
                        .cloned()
                        .ok_or_else(|| name.clone())
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(
                Layout::new(layout.name.clone(), with_copy_names(containers))
                    .with_presses(layout.presses.clamp(1, limits::MAX_PRESSES)),
            )
        }
    }
}

fn read(path: &Path) -> Result<String, ScenarioError> {
    std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
        file: path.display().to_string(),
        source,
    })
}

pub(crate) fn parse<T: serde::de::DeserializeOwned>(
    file: &str,
    text: &str,
) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|span| line_column(text, span.start))
            .unwrap_or((1, 1));
        ScenarioError::Parse {
            file: file.to_string(),
            line,
            column,
            message: e.message().trim().to_string(),
        }
    })
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
    }

    #[test]
    fn suggested_commands_name_a_scenario_file_but_not_the_embedded_default() {
        let embedded = Scenario::embedded();
        assert_eq!(embedded.scenario_flag(), "");
        let file = Scenario::from_texts(
            "studies/site.toml",
            EMBEDDED_SCENARIO,
            "studies/roster.toml",
            EMBEDDED_ROSTER,
        )
        .unwrap();
        assert_eq!(file.scenario_flag(), " --scenario studies/site.toml");
    }

    #[test]
    fn embedded_scenario_is_valid() {
        let s = Scenario::embedded();
        assert_eq!(s.roster.len(), 12);
        assert_eq!(s.layouts.first().map(|l| l.containers.len()), Some(7));
        assert_eq!(s.layouts.last().map(|l| l.containers.len()), Some(12));
        assert_eq!(s.hash.len(), 64);
    }
}
