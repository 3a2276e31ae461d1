//! `fit-roster`: a roster from a plant's own logs (docs/fit.md). The fill
//! log gives each container's drift and noise, the press log its press
//! slope and offset; the plant facts (a small TOML) give what no log
//! shows: capacities, bale sizes and ideal volumes. The result is a
//! roster TOML whose comment block names the sources and the fit figures,
//! and a fit report (JSON and SVG).

mod chart;
pub mod checks;
pub mod estimate;
pub mod logs;
pub mod synthetic;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use estimate::{Estimate, FillFit, IncrementRules, PressFit};
pub use logs::LogError;

use crate::scenario::{
    check_roster, RosterContainer, RosterFile, ScenarioError, DEFAULT_VOLUME_UNIT,
};

/// What the logs cannot tell: `plant.toml`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantFacts {
    #[serde(default = "default_unit")]
    pub volume_unit: String,
    /// Capacity of every container that does not give its own.
    pub capacity: f64,
    #[serde(rename = "container")]
    pub containers: Vec<ContainerFacts>,
}

fn default_unit() -> String {
    DEFAULT_VOLUME_UNIT.to_string()
}

/// One container's facts.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerFacts {
    pub name: String,
    pub bale_size: f64,
    /// Ideal emptying volumes `[higher, lower]`.
    #[serde(deserialize_with = "crate::scenario::two_peaks")]
    pub peaks: [f64; 2],
    #[serde(default)]
    pub capacity: Option<f64>,
}

impl PlantFacts {
    /// Reads and checks a facts file: every broken rule in one error.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source_error| ScenarioError::Io {
            file: source.clone(),
            source: source_error,
        })?;
        let facts: Self = crate::scenario::parse(&source, &text)?;
        // The roster rules with the fitted figures at a neutral value: any
        // violation is then the facts' own.
        let violations = check_roster(&source, &facts.roster(&[]));
        if violations.is_empty() {
            Ok(facts)
        } else {
            Err(ScenarioError::Invalid(violations))
        }
    }

    pub fn names(&self) -> Vec<String> {
        self.containers.iter().map(|k| k.name.clone()).collect()
    }

    /// The capacity of container `i`: its own, or the plant's.
    pub fn capacity_of(&self, i: usize) -> f64 {
        self.containers[i].capacity.unwrap_or(self.capacity)
    }

    /// The roster of these facts with the fitted figures of `fitted`, the
    /// containers in the facts' order (zeros where a container has none).
    fn roster(&self, fitted: &[ContainerFit]) -> RosterFile {
        RosterFile {
            volume_unit: self.volume_unit.clone(),
            capacity: self.capacity,
            containers: self
                .containers
                .iter()
                .enumerate()
                .map(|(i, k)| RosterContainer {
                    name: k.name.clone(),
                    fill_mu: fitted.get(i).map_or(0.0, |c| c.fill.mu.value),
                    fill_sigma: fitted.get(i).map_or(0.0, |c| c.fill.sigma.value),
                    bale_size: k.bale_size,
                    press_slope_s: fitted.get(i).map_or(0.0, |c| c.press.slope.value),
                    press_offset_s: fitted.get(i).map_or(0.0, |c| c.press.offset.value),
                    peaks: k.peaks,
                    capacity: k.capacity,
                })
                .collect(),
        }
    }
}

/// Where the inputs are and how increments are read.
pub struct FitInputs {
    pub fill_log: PathBuf,
    pub press_log: PathBuf,
    pub facts: PathBuf,
    pub rules: IncrementRules,
}

/// A fitted roster: per container of the facts, its fill and press fits.
#[derive(Debug, Serialize)]
pub struct RosterFit {
    pub facts: PlantFacts,
    pub containers: Vec<ContainerFit>,
    pub fill_rows: usize,
    pub press_rows: usize,
    pub sources: Sources,
    pub drop_threshold: f64,
    pub floor_sds: f64,
    /// What the checks of the logs let through but the reader should know
    /// (docs/fit.md, "What is checked").
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct Sources {
    pub fill_log: String,
    pub press_log: String,
    pub facts: String,
}

#[derive(Debug, Serialize)]
pub struct ContainerFit {
    pub name: String,
    pub fill: FillFit,
    pub press: PressFit,
}

/// Reads the logs and the facts, checks them against each other
/// ([`checks`]) and fits every container; any problem (in a log: with its
/// line) is an error and nothing is fitted.
pub fn fit_roster(inputs: &FitInputs) -> anyhow::Result<RosterFit> {
    let facts = PlantFacts::load(&inputs.facts)?;
    let names = facts.names();
    let bale_sizes: Vec<f64> = facts.containers.iter().map(|k| k.bale_size).collect();
    let fill = logs::read_fill_log(&inputs.fill_log, &names)?;
    let press = logs::read_press_log(&inputs.press_log, &names, &bale_sizes)?;
    let checked = checks::Logs {
        fill: &fill,
        press: &press,
        facts: &facts,
        facts_file: &inputs.facts.display().to_string(),
        rules: &inputs.rules,
    }
    .check()?;
    let mut containers = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        let walk = fill_walk(&fill, &press, &checked.lined_up, i);
        let samples: Vec<(f64, f64)> = walk.iter().map(|r| (r.time_s, r.volume)).collect();
        let fill_fit = estimate::fit_fill(&samples, &inputs.rules).map_err(|why| LogError {
            file: fill.file.clone(),
            line: None,
            problem: format!(
                "container {name}, with {} readings here and {} emptyings of {} at their falls: {why}",
                walk.iter().filter(|r| !r.in_press).count(),
                walk.iter().filter(|r| r.in_press).count(),
                press.file
            ),
        })?;
        let end = walk[fill_fit.largest.end];
        let file = if end.in_press {
            &press.file
        } else {
            &fill.file
        };
        if let Some(error) = checks::jump_error(
            &fill_fit.largest,
            (file, end.line),
            name,
            &facts.volume_unit,
            inputs.rules.drop_threshold,
        ) {
            return Err(error.into());
        }
        let points: Vec<(f64, f64)> = press
            .rows
            .iter()
            .filter(|r| r.container == i)
            .map(|r| (r.bales, r.duration_s))
            .collect();
        let press_fit = estimate::fit_press(&points).map_err(|why| LogError {
            file: press.file.clone(),
            line: None,
            problem: format!("container {name}: {why}"),
        })?;
        containers.push(ContainerFit {
            name: name.clone(),
            fill: fill_fit,
            press: press_fit,
        });
    }
    let fit = RosterFit {
        facts,
        containers,
        fill_rows: fill.rows.len(),
        press_rows: press.rows.len(),
        sources: Sources {
            fill_log: fill.file,
            press_log: press.file,
            facts: inputs.facts.display().to_string(),
        },
        drop_threshold: inputs.rules.drop_threshold,
        floor_sds: inputs.rules.floor_sds,
        warnings: checked.warnings,
    };
    let violations = check_roster("the fitted roster", &fit.roster());
    anyhow::ensure!(
        violations.is_empty(),
        "the fitted figures break the roster's rules (a negative drift or press figure means the logs do not follow the model: see docs/fit.md):\n{}",
        violations
            .iter()
            .map(|v| format!("  {v}"))
            .collect::<Vec<_>>()
            .join("\n")
    );
    Ok(fit)
}

/// A reading of a container's fill walk and the line that gives it.
#[derive(Debug, Clone, Copy)]
struct Reading {
    time_s: f64,
    volume: f64,
    line: u64,
    /// Whether `line` is the press log's (else the fill log's).
    in_press: bool,
}

/// Container `i`'s readings of its fill walk in time order: the fill
/// log's, and the volume just before each emptying the press log gives
/// that lies at a fall of the fill log (`lined_up`; a reading at the same
/// time as a fill-log row is that row). Without the emptyings the
/// increments that end in one would be left out, and those are the ones
/// that rose fastest, since a plant empties a container when it is full:
/// the drift would come out low. An emptying at no fall would be a reading
/// at the wrong time.
fn fill_walk(
    fill: &logs::FillLog,
    press: &logs::PressLog,
    lined_up: &[bool],
    i: usize,
) -> Vec<Reading> {
    let mut readings: Vec<Reading> = fill
        .rows
        .iter()
        .filter(|r| r.container == i)
        .map(|r| Reading {
            time_s: r.time_s,
            volume: r.volume,
            line: r.line,
            in_press: false,
        })
        .collect();
    let read: std::collections::HashSet<u64> =
        readings.iter().map(|r| r.time_s.to_bits()).collect();
    readings.extend(
        press
            .rows
            .iter()
            .zip(lined_up)
            .filter(|(r, &lined)| lined && r.container == i)
            .filter(|(r, _)| !read.contains(&r.time_s.to_bits()))
            .filter_map(|(r, _)| {
                Some(Reading {
                    time_s: r.time_s,
                    volume: r.volume?,
                    line: r.line,
                    in_press: true,
                })
            }),
    );
    readings.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    readings
}

impl RosterFit {
    pub fn roster(&self) -> RosterFile {
        self.facts.roster(&self.containers)
    }

    /// The roster TOML, headed by [`RosterFit::comment`].
    pub fn roster_toml(&self) -> anyhow::Result<String> {
        Ok(format!(
            "{}\n{}",
            self.comment(),
            toml::to_string(&self.roster())?
        ))
    }

    /// The roster's comment block: the sources, the row counts and every
    /// fit figure, each line starting `#`.
    pub fn comment(&self) -> String {
        let unit = &self.facts.volume_unit;
        let mut head = vec![
            "Fitted by `bunkerlab fit-roster` (docs/fit.md) from".to_string(),
            format!(
                "  fill log    {} ({} rows)",
                self.sources.fill_log, self.fill_rows
            ),
            format!(
                "  press log   {} ({} rows)",
                self.sources.press_log, self.press_rows
            ),
            format!("  plant facts {}", self.sources.facts),
            format!(
                "A fall of more than {} {unit} between two samples is an emptying; increments starting",
                self.drop_threshold
            ),
            format!(
                "below {} noise SDs above empty are left out. Figures are estimate ± standard error.",
                self.floor_sds
            ),
        ];
        head.extend(self.warnings.iter().map(|w| format!("warning: {w}")));
        head.extend([
            String::new(),
            format!(
                "{:<12} {:>24} {:>24} {:>6} {:>5} | {:>16} {:>16} {:>7} {:>5}",
                "container",
                format!("fill_mu ({unit}/s)"),
                format!("fill_sigma ({unit}/√s)"),
                "incr",
                "empt",
                "press_slope_s",
                "press_offset_s",
                "R²",
                "rows"
            ),
        ]);
        for c in &self.containers {
            head.push(format!(
                "{:<12} {:>24} {:>24} {:>6} {:>5} | {:>16} {:>16} {:>7.4} {:>5}",
                c.name,
                estimate_text(c.fill.mu, 2),
                estimate_text(c.fill.sigma, 2),
                c.fill.increments,
                c.fill.emptyings,
                estimate_text(c.press.slope, 2),
                estimate_text(c.press.offset, 2),
                c.press.r_squared,
                c.press.emptyings
            ));
        }
        head.iter()
            .map(|line| format!("# {line}").trim_end().to_string() + "\n")
            .collect()
    }

    /// Writes the roster to `out` and the fit report (`fit.json`,
    /// `fill-increments.svg`, `press-time.svg`) into `report_dir`.
    pub fn write(&self, out: &Path, report_dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
        let json = report_dir.join("fit.json");
        let increments = report_dir.join("fill-increments.svg");
        let press = report_dir.join("press-time.svg");
        for path in [out, json.as_path(), increments.as_path(), press.as_path()] {
            crate::io::check_writable(path)?;
        }
        crate::io::write_atomic(&json, serde_json::to_string_pretty(self)?.as_bytes())?;
        crate::io::write_atomic(&increments, chart::increments_svg(self)?.as_bytes())?;
        crate::io::write_atomic(&press, chart::press_svg(self)?.as_bytes())?;
        crate::io::write_atomic(out, self.roster_toml()?.as_bytes())?;
        Ok(vec![out.to_path_buf(), json, increments, press])
    }
}

/// `0.0031 ± 0.0001` at `digits` significant digits of the error.
fn estimate_text(e: Estimate, digits: i32) -> String {
    let scale = if e.se > 0.0 {
        e.se.abs().log10().floor() as i32
    } else {
        e.value.abs().max(1e-300).log10().floor() as i32 - 3
    };
    let decimals = (digits - 1 - scale).max(0) as usize;
    format!("{:.decimals$} ± {:.decimals$}", e.value, e.se)
}
