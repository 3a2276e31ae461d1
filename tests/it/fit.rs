//! `fit-roster` (docs/fit.md): logs simulated from known parameters are
//! fitted back within 3 standard errors, and a bad log is refused naming
//! its file, line and problem.

use std::path::Path;

use crate::common::{bunkerlab_in, refused, repo};
use bunkerlab::agent::Baseline;
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::fit::synthetic::{plant_logs, Sampling};
use bunkerlab::fit::{fit_roster, FitInputs, IncrementRules};
use bunkerlab::scenario::Scenario;

pub const LAYOUT: &str = "4b1p";

/// Plant facts of the roster's first containers (bale sizes and peaks as
/// the shipped roster's).
fn facts(scenario: &Scenario, containers: usize) -> String {
    let mut text = "volume_unit = \"m³\"\ncapacity = 40.0\n".to_string();
    for k in &scenario.roster[..containers] {
        text.push_str(&format!(
            "\n[[container]]\nname = \"{}\"\nbale_size = {}\npeaks = [{}, {}]\n",
            k.name, k.bale_size, k.hi, k.lo
        ));
    }
    text
}

/// The fill log, press log and facts of a simulated plant.
pub struct PlantFiles {
    pub fill: String,
    pub press: String,
    pub facts: String,
}

impl PlantFiles {
    /// The three files in `dir`, as [`inputs`] names them.
    pub fn write(&self, dir: &Path) {
        std::fs::write(dir.join("fill.csv"), &self.fill).unwrap();
        std::fs::write(dir.join("press.csv"), &self.press).unwrap();
        std::fs::write(dir.join("plant.toml"), &self.facts).unwrap();
    }
}

/// The logs of `steps` steps of 4b1p under greedy-dual, and its facts.
pub fn plant_files(steps: usize) -> PlantFiles {
    let scenario = Scenario::embedded();
    let layout = scenario.layout(LAYOUT).unwrap();
    let config = scenario.env_config(&scenario.variant(None).unwrap());
    let logs = plant_logs(
        &layout,
        &config,
        &mut Baseline::new(BaselineKind::GreedyDual),
        &Sampling {
            steps,
            sample_probability: 0.6,
            press_noise_s: 20.0,
            seed: 11,
        },
    );
    assert_eq!(
        logs.steps, steps,
        "the greedy plant ran without an overflow"
    );
    PlantFiles {
        fill: logs.fill_csv,
        press: logs.press_csv,
        facts: facts(&scenario, layout.len()),
    }
}

/// Simulated logs and their facts in a folder.
pub fn plant(steps: usize) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    plant_files(steps).write(dir.path());
    dir
}

pub fn inputs(dir: &Path) -> FitInputs {
    FitInputs {
        fill_log: dir.join("fill.csv"),
        press_log: dir.join("press.csv"),
        facts: dir.join("plant.toml"),
        rules: IncrementRules::default(),
    }
}

#[test]
fn simulated_logs_are_fitted_back_within_three_standard_errors() {
    let dir = plant(20_000);
    let fit = fit_roster(&inputs(dir.path())).unwrap();
    let scenario = Scenario::embedded();
    let truth = scenario.layout(LAYOUT).unwrap();
    assert_eq!(fit.containers.len(), truth.len());
    for (fitted, k) in fit.containers.iter().zip(&truth.containers) {
        for (what, estimate, true_value) in [
            ("fill_mu", fitted.fill.mu, k.mu),
            ("fill_sigma", fitted.fill.sigma, k.sigma),
            ("press_slope_s", fitted.press.slope, k.press_slope),
            ("press_offset_s", fitted.press.offset, k.press_offset),
        ] {
            assert!(
                estimate.se > 0.0 && (estimate.value - true_value).abs() <= 3.0 * estimate.se,
                "{} {what}: {} ± {} against {true_value}",
                k.name,
                estimate.value,
                estimate.se
            );
        }
        assert!(fitted.fill.emptyings > 10 && fitted.press.emptyings > 10);
        assert!(fitted.press.r_squared > 0.5 && fitted.press.r_squared < 1.0);
    }

    // Through the binary: the roster, its comment block and the report;
    // the roster serves a scenario; an existing roster needs --force.
    let here = dir.path();
    let fit_roster = |extra: &[&str]| {
        let args = [
            &[
                "fit-roster",
                "--fill",
                "fill.csv",
                "--press",
                "press.csv",
                "--facts",
                "plant.toml",
                "--out",
                "roster.toml",
            ][..],
            extra,
        ]
        .concat();
        bunkerlab_in(here, &args)
    };
    let out = fit_roster(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let roster = std::fs::read_to_string(here.join("roster.toml")).unwrap();
    assert!(
        roster.starts_with("# Fitted by `bunkerlab fit-roster`"),
        "{roster}"
    );
    assert!(
        roster.contains("fill.csv (") && roster.contains(" rows)"),
        "{roster}"
    );
    assert!(roster.contains("volume_unit = \"m³\""), "{roster}");
    for file in ["fit.json", "fill-increments.svg", "press-time.svg"] {
        let path = here.join("roster.fit").join(file);
        assert!(
            std::fs::metadata(&path).unwrap().len() > 500,
            "{}",
            path.display()
        );
    }
    let svg = std::fs::read_to_string(here.join("roster.fit/press-time.svg")).unwrap();
    roxmltree::Document::parse(&svg).unwrap();
    assert!(svg.contains("C1-20") && svg.contains("R²"));
    let scenario_text = std::fs::read_to_string(repo("scenarios/paper.toml"))
        .unwrap()
        .replacen("name = \"paper\"", "name = \"fitted\"", 1)
        .replacen(
            "layouts = [\"7b1p\", \"8b1p\", \"9b1p\", \"10b1p\", \"11b1p\", \"12b1p\"]",
            "layouts = [\"3b1p\", \"4b1p\"]",
            1,
        );
    std::fs::write(here.join("s.toml"), scenario_text).unwrap();
    let scenario = Scenario::load(&here.join("s.toml")).unwrap();
    assert_eq!(scenario.volume_unit, "m³");
    assert_eq!(scenario.roster[0].mu, fit.containers[0].fill.mu.value);
    assert_eq!(scenario.default_models_dir(), Path::new("models/fitted"));
    refused(fit_roster(&[]), "roster.toml exists: add --force");
    assert!(fit_roster(&["--force"]).status.success());
}

/// The error of fitting `dir`'s logs after `edit` rewrote one of them.
fn error_after(file: &str, edit: impl Fn(&str) -> String) -> String {
    let dir = plant(3_000);
    let path = dir.path().join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, edit(&text)).unwrap();
    format!("{:#}", fit_roster(&inputs(dir.path())).unwrap_err())
}

/// A change to a log's text.
type Edit = Box<dyn Fn(&str) -> String>;

/// `text` with line `n` (1-based) replaced.
fn with_line(text: &str, n: usize, line: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[n - 1] = line;
    lines.join("\n") + "\n"
}

#[test]
fn bad_logs_are_refused_naming_the_file_line_and_problem() {
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "fill.csv",
            Box::new(|t| with_line(t, 6, "0,C1-20,3.0")),
            "fill.csv:6: its timestamp is earlier than line 5's: a log must be sorted by time",
        ),
        (
            "fill.csv",
            Box::new(|t| {
                let row = t.lines().nth(1).unwrap().to_string();
                with_line(t, 3, &row)
            }),
            "fill.csv:3: container ",
        ),
        (
            "fill.csv",
            Box::new(|t| with_line(t, 4, "0,C9-99,3.0")),
            "fill.csv:4: unknown container `C9-99`: the plant facts name C1-20, C1-30, C1-40, C1-60",
        ),
        (
            "fill.csv",
            Box::new(|t| {
                let time = t.lines().nth(4).unwrap().split(',').next().unwrap().to_string();
                with_line(t, 5, &format!("{time},C1-40,-0.5"))
            }),
            "fill.csv:5: volume -0.5 is negative",
        ),
        (
            "fill.csv",
            Box::new(|t| {
                t.lines()
                    .filter(|l| !l.contains("C1-60") || l.starts_with("0,"))
                    .map(|l| format!("{l}\n"))
                    .collect()
            }),
            "fill.csv: container C1-60, with 0 readings here | usable increments (rises or falls by at most 5 between two samples, not starting near empty), and the fit needs at least 30",
        ),
        ("fill.csv", Box::new(|_| String::new()), "fill.csv: the file is empty"),
        (
            "fill.csv",
            Box::new(|t| t.replacen("timestamp,container,volume", "time,bin,level", 1)),
            "fill.csv:1: the columns are `time,bin,level`; a log has the columns `timestamp,container,volume`",
        ),
        (
            "fill.csv",
            Box::new(|t| with_line(t, 7, "60,C1-20")),
            "fill.csv:7: 2 fields where the header has 3",
        ),
        (
            "press.csv",
            Box::new(|t| t.lines().take(1).map(|l| format!("{l}\n")).collect()),
            "press.csv: the file has a header but no rows",
        ),
        (
            "press.csv",
            Box::new(|t| {
                let fields: Vec<String> =
                    t.lines().nth(2).unwrap().split(',').map(str::to_string).collect();
                with_line(t, 3, &format!("{},{},{},-4", fields[0], fields[1], fields[2]))
            }),
            "press.csv:3: duration_s -4 is not positive",
        ),
        (
            "press.csv",
            Box::new(|t| with_line(t, 2, "yesterday,C1-20,20,300")),
            "press.csv:2: timestamp `yesterday` is neither seconds",
        ),
    ];
    for (file, edit, expected) in cases {
        let error = error_after(file, edit);
        for part in expected.split(" | ") {
            assert!(error.contains(part), "expected `{part}` in: {error}");
        }
    }
}

#[test]
fn broken_plant_facts_are_refused_with_every_rule_they_break() {
    let dir = plant(2_000);
    let facts = dir.path().join("plant.toml");
    let text = std::fs::read_to_string(&facts).unwrap();
    std::fs::write(
        &facts,
        text.replacen("bale_size = 27", "bale_size = -1", 1)
            .replacen("peaks = [26.52, 17.68]", "peaks = [17.68, 26.52]", 1),
    )
    .unwrap();
    let error = format!("{:#}", fit_roster(&inputs(dir.path())).unwrap_err());
    assert!(
        error.contains("plant.toml: `container[0].bale_size` = -1")
            && error.contains("plant.toml: `container[1].peaks`"),
        "{error}"
    );
    std::fs::write(
        &facts,
        text.replacen("peaks = [26.52, 17.68]", "peaks = [26.52, 17.68, 3.0]", 1),
    )
    .unwrap();
    let error = format!("{:#}", fit_roster(&inputs(dir.path())).unwrap_err());
    assert!(
        error.contains("plant.toml:")
            && error
                .contains("`peaks` holds 3 values [26.52, 17.68, 3.0]: give two, [higher, lower]"),
        "{error}"
    );
}
