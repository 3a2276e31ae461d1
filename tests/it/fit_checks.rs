//! `fit-roster` checks the two logs against each other and the facts
//! before it fits (docs/fit.md, "What is checked"): each way a plant's
//! logs can disagree is refused naming the file, the line where one shows
//! it, and the likely cause; and logs of a simulated plant, changed in any
//! of those ways, are refused or fitted within 3 standard errors of the
//! roster that generated them.

use std::sync::OnceLock;

use proptest::prelude::*;

use crate::common::{bunkerlab_in, fixed_cases};
use crate::fit::{inputs, plant_files, PlantFiles, LAYOUT};
use bunkerlab::fit::logs::{parse_timestamp, rfc3339, TimeForm};
use bunkerlab::fit::{fit_roster, RosterFit};
use bunkerlab::scenario::Scenario;

/// Where dated logs start: 2026-03-02T06:00:00Z.
const START: f64 = 1_772_431_200.0;

/// The cells of a CSV log, header first (the simulated logs quote nothing).
fn cells(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn csv(rows: &[Vec<String>]) -> String {
    rows.iter().map(|r| r.join(",") + "\n").collect()
}

/// `text` with cell `column` of each row from `from` (a share of the
/// rows) on replaced by `change` of its number.
fn map_column(text: &str, column: usize, from: f64, change: impl Fn(f64) -> String) -> String {
    let mut rows = cells(text);
    let first = 1 + ((rows.len() - 1) as f64 * from) as usize;
    for row in &mut rows[first..] {
        row[column] = change(row[column].parse().unwrap());
    }
    csv(&rows)
}

/// `text` with every timestamp changed by `change` of its seconds, in
/// the form the log gives it (a date out of range becomes a number).
fn map_times(text: &str, change: impl Fn(f64) -> f64) -> String {
    let mut rows = cells(text);
    for row in &mut rows[1..] {
        let (seconds, form) = parse_timestamp(&row[0]).unwrap();
        let moved = change(seconds);
        row[0] = match form {
            TimeForm::Dated => rfc3339(moved).unwrap_or_else(|| format!("{moved}")),
            TimeForm::Seconds => format!("{moved}"),
        };
    }
    csv(&rows)
}

/// `text` with its timestamps as UTC dates `offset_s` after their moment
/// (numbers count from [`START`]).
fn to_dates(text: &str, offset_s: f64) -> String {
    let mut rows = cells(text);
    for row in &mut rows[1..] {
        let (seconds, form) = parse_timestamp(&row[0]).unwrap();
        let origin = if form == TimeForm::Seconds {
            START
        } else {
            0.0
        };
        row[0] = rfc3339(origin + seconds + offset_s).unwrap();
    }
    csv(&rows)
}

/// `text` with the readings of `container` changed by `change(index among
/// them, time, volume)` (`None` leaves a reading as it is).
fn map_readings(
    text: &str,
    container: &str,
    change: impl Fn(usize, f64, f64) -> Option<f64>,
) -> String {
    let mut rows = cells(text);
    let readings = rows.iter_mut().skip(1).filter(|r| r[1] == container);
    for (index, row) in readings.enumerate() {
        if let Some(volume) = change(index, row[0].parse().unwrap(), row[2].parse().unwrap()) {
            row[2] = format!("{volume}");
        }
    }
    csv(&rows)
}

/// The fit of `files`, written to a fresh folder, or its error's text.
fn fit(files: &PlantFiles) -> Result<RosterFit, String> {
    let dir = tempfile::tempdir().unwrap();
    files.write(dir.path());
    fit_roster(&inputs(dir.path())).map_err(|e| format!("{e:#}"))
}

/// `files` changed by `change`.
fn changed(files: &PlantFiles, change: impl Fn(&mut PlantFiles)) -> PlantFiles {
    let mut copy = PlantFiles {
        fill: files.fill.clone(),
        press: files.press.clone(),
        facts: files.facts.clone(),
    };
    change(&mut copy);
    copy
}

/// A case: how the logs are changed, and the parts the refusal names.
type Case = (
    &'static str,
    Box<dyn Fn(&mut PlantFiles)>,
    &'static [&'static str],
);

#[test]
fn logs_that_disagree_are_refused_naming_the_file_line_and_cause() {
    let base = plant_files(3_000);
    assert!(fit(&base).is_ok(), "{:?}", fit(&base).err());
    let cases: Vec<Case> = vec![
        (
            "the last part of the fill log in thousands",
            Box::new(|f| f.fill = map_column(&f.fill, 2, 0.91, |v| format!("{}", v / 1000.0))),
            &[
                "press.csv:",
                "this and the next ",
                "from here one log likely changes its unit or its clock",
            ],
        ),
        (
            "a dated fill log against a press log in seconds",
            Box::new(|f| f.fill = to_dates(&f.fill, 0.0)),
            &[
                "press.csv: ",
                "emptyings (the first at line 2) lie at no fall of",
                "fill.csv gives dates and",
                "press.csv numbers of seconds",
                "fill.csv spans 2026-03-02T06:00:00Z (line 2) to",
            ],
        ),
        (
            "both logs in milliseconds",
            Box::new(|f| {
                f.fill = map_times(&f.fill, |t| t * 1000.0);
                f.press = map_times(&f.press, |t| t * 1000.0);
            }),
            &[
                "press.csv: its ",
                "press runs add up to",
                "(lines 2 to ",
                "likely count milliseconds",
            ],
        ),
        (
            "the fill log in milliseconds, the press log in seconds",
            Box::new(|f| f.fill = map_times(&f.fill, |t| t * 1000.0)),
            &[
                "press.csv: ",
                "one log likely counts milliseconds and the other seconds",
            ],
        ),
        (
            "both logs in minutes",
            Box::new(|f| {
                f.fill = map_times(&f.fill, |t| t / 60.0);
                f.press = map_times(&f.press, |t| t / 60.0);
            }),
            &[
                "press.csv:",
                "press runs are under way at this emptying",
                "more than the 4 presses",
                "likely count minutes or hours",
            ],
        ),
        (
            "press readings in local time, fill readings in UTC",
            Box::new(|f| {
                f.fill = to_dates(&f.fill, 0.0);
                f.press = to_dates(&f.press, 3600.0);
            }),
            &[
                "press.csv: ",
                "line up once the press log is moved back by 1 h",
                "local time",
            ],
        ),
        (
            "a press log stamped at the end of each run",
            Box::new(|f| {
                let mut rows = cells(&f.press);
                for row in &mut rows[1..] {
                    let end: f64 = row[0].parse::<f64>().unwrap() + row[3].parse::<f64>().unwrap();
                    row[0] = format!("{end}");
                }
                f.press = csv(&rows);
            }),
            &[
                "press.csv: ",
                "moved back by its duration_s",
                "the end of each press run",
            ],
        ),
        (
            "timestamps at 1e300",
            Box::new(|f| {
                let mut rows = cells(&f.fill);
                let last = rows.len() - 1;
                rows[last][0] = "1e300".into();
                f.fill = csv(&rows);
            }),
            &["fill.csv:", "timestamp `1e300` is beyond ±1e11 seconds"],
        ),
        (
            "timestamps at -1e308",
            Box::new(|f| {
                let mut rows = cells(&f.fill);
                rows[1][0] = "-1e308".into();
                f.fill = csv(&rows);
            }),
            &["fill.csv:2: timestamp `-1e308` is beyond ±1e11 seconds"],
        ),
        (
            "a fill log that turns to dates",
            Box::new(|f| {
                let dates = to_dates(&f.fill, 0.0);
                let mut rows = cells(&f.fill);
                let half = rows.len() / 2;
                rows[half..].clone_from_slice(&cells(&dates)[half..]);
                f.fill = csv(&rows);
            }),
            &[
                "fill.csv:",
                "is one of dates where line 2 gives numbers of seconds",
            ],
        ),
        (
            "half the fill log in litres",
            Box::new(|f| f.fill = map_column(&f.fill, 2, 0.5, |v| format!("{}", v * 1000.0))),
            &[
                "fill.csv:",
                "capacity of 40 m³ (",
                "plant.toml) by more than 10%",
                "another unit",
            ],
        ),
        (
            "the press log's volumes in litres",
            Box::new(|f| f.press = map_column(&f.press, 2, 0.0, |v| format!("{}", v * 1000.0))),
            &["press.csv:2: volume ", "emptied is above"],
        ),
        (
            "the press log's volumes in thousands",
            Box::new(|f| f.press = map_column(&f.press, 2, 0.0, |v| format!("{}", v / 1000.0))),
            &[
                "press.csv:",
                ": the volume emptied here is 0.001× the fall",
                "another unit",
            ],
        ),
        (
            "a bales column holding volumes",
            Box::new(|f| {
                f.press = f.press.replacen(
                    "timestamp,container,volume,",
                    "timestamp,container,bales,",
                    1,
                )
            }),
            &[
                "press.csv:2: ",
                "bales of ",
                "the column likely holds volumes",
            ],
        ),
        (
            "the facts in litres, the logs in m³",
            Box::new(|f| {
                f.facts = f
                    .facts
                    .lines()
                    .map(|line| match line.split_once(" = ") {
                        Some((key @ ("capacity" | "bale_size"), value)) => {
                            format!("{key} = {}\n", value.parse::<f64>().unwrap() * 1000.0)
                        }
                        Some(("peaks", value)) => {
                            let peaks: Vec<String> = value
                                .trim_matches(['[', ']'])
                                .split(", ")
                                .map(|v| format!("{}", v.parse::<f64>().unwrap() * 1000.0))
                                .collect();
                            format!("peaks = [{}]\n", peaks.join(", "))
                        }
                        _ => format!("{line}\n"),
                    })
                    .collect()
            }),
            &[
                "fill.csv: C1-20 never reads more than",
                "under 10% of its lower peak",
                "smaller unit",
            ],
        ),
        (
            "a stuck sensor",
            Box::new(|f| {
                let held = std::cell::Cell::new(None);
                f.fill = map_readings(&f.fill, "C1-30", |_, t, v| {
                    (60_000.0..72_000.0).contains(&t).then(|| {
                        let value = held.get().unwrap_or(v);
                        held.set(Some(value));
                        value
                    })
                })
            }),
            &[
                "fill.csv:",
                "C1-30 reads ",
                "readings from here to line ",
                "a stuck sensor",
            ],
        ),
        (
            "a reading that jumps",
            Box::new(|f| {
                let done = std::cell::Cell::new(false);
                f.fill = map_readings(&f.fill, "C1-20", |_, t, v| {
                    (t > 60_000.0 && (10.0..20.0).contains(&v) && !done.replace(true))
                        .then_some(v + 15.0)
                })
            }),
            &[
                "fill.csv:",
                "C1-20 changes by +",
                "noise standard deviations of its fit",
                "a glitch of the sensor",
            ],
        ),
    ];
    for (what, change, expected) in cases {
        let error = fit(&changed(&base, change))
            .err()
            .unwrap_or_else(|| panic!("{what}: fitted"));
        for part in expected.iter() {
            assert!(
                error.contains(part),
                "{what}: expected `{part}` in: {error}"
            );
        }
    }
}

/// A glitch the fit can live with is a warning on stderr and in the
/// roster's comment block, and the fit stands.
#[test]
fn a_fall_without_an_emptying_is_a_warning_in_the_roster() {
    let files = changed(&plant_files(3_000), |f| {
        f.fill = map_readings(&f.fill, "C1-40", |i, _, v| {
            (i == 400 && v > 10.0).then_some(0.0)
        })
    });
    let dir = tempfile::tempdir().unwrap();
    files.write(dir.path());
    let out = bunkerlab_in(
        dir.path(),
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
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let warning = "fill.csv: 1 of its ";
    assert!(stderr.contains(&format!("warning: {warning}")), "{stderr}");
    assert!(
        stderr.contains("have no emptying in press.csv (the readings after them: lines "),
        "{stderr}"
    );
    let roster = std::fs::read_to_string(dir.path().join("roster.toml")).unwrap();
    assert!(
        roster.contains(&format!("# warning: {warning}")),
        "{roster}"
    );
}

/// Which log a change applies to.
#[derive(Debug, Clone, Copy)]
enum Log {
    Fill,
    Press,
    Both,
}

/// A way a plant's logs go wrong (or do not).
#[derive(Debug, Clone)]
enum Change {
    /// Every timestamp moved by whole seconds.
    Shift(Log, i32),
    /// Timestamps in another unit: times this factor.
    TimeUnit(Log, f64),
    /// Timestamps as UTC dates, moved by whole hours (local time).
    Dated(Log, i32),
    /// Volumes from a share of the rows on in another unit.
    VolumeUnit(Log, f64, f64),
    /// The press log's volume column named `bales`.
    BalesColumn,
    /// One container's readings held for hours from a share of the log.
    Stuck(usize, f64, f64),
    /// One reading of a container, from a share of the log on, raised by
    /// a volume, or read as empty (`None`).
    Glitch(usize, f64, Option<f64>),
}

fn log() -> impl Strategy<Value = Log> {
    prop_oneof![Just(Log::Fill), Just(Log::Press), Just(Log::Both)]
}

fn change() -> impl Strategy<Value = Change> {
    let share = 0.05..0.95f64;
    prop_oneof![
        (log(), prop_oneof![-60..60i32, -7200..7200i32]).prop_map(|(l, s)| Change::Shift(l, s)),
        (
            log(),
            prop_oneof![Just(1000.0), Just(0.001), Just(1.0 / 60.0)]
        )
            .prop_map(|(l, f)| Change::TimeUnit(l, f)),
        (log(), -2..=2i32).prop_map(|(l, h)| Change::Dated(l, h)),
        (log(), prop_oneof![Just(1000.0), Just(0.001)], share.clone())
            .prop_map(|(l, f, s)| Change::VolumeUnit(l, f, s)),
        Just(Change::BalesColumn),
        (0..4usize, share.clone(), 1.5..6.0f64).prop_map(|(k, s, h)| Change::Stuck(k, s, h)),
        (0..4usize, share, proptest::option::of(1.0..30.0f64))
            .prop_map(|(k, s, v)| Change::Glitch(k, s, v)),
    ]
}

impl Change {
    /// A change that leaves both logs on one clock in one unit: it must
    /// not be refused.
    fn harmless(&self) -> bool {
        matches!(
            self,
            Change::Shift(Log::Both, _) | Change::Dated(Log::Both, _)
        )
    }

    /// Whether it changes timestamps: those apply after the changes of
    /// readings, whose times count seconds from the start.
    fn of_time(&self) -> bool {
        matches!(
            self,
            Change::Shift(..) | Change::TimeUnit(..) | Change::Dated(..)
        )
    }

    fn apply(&self, files: &mut PlantFiles, names: &[String], span: f64) {
        let each = |files: &mut PlantFiles, log: Log, edit: &dyn Fn(&str) -> String| {
            if matches!(log, Log::Fill | Log::Both) {
                files.fill = edit(&files.fill);
            }
            if matches!(log, Log::Press | Log::Both) {
                files.press = edit(&files.press);
            }
        };
        match *self {
            Change::Shift(log, s) => each(files, log, &|t| map_times(t, |x| x + s as f64)),
            Change::TimeUnit(log, f) => each(files, log, &|t| map_times(t, |x| x * f)),
            Change::Dated(log, h) => each(files, log, &|t| to_dates(t, 3600.0 * h as f64)),
            Change::VolumeUnit(log, f, from) => each(files, log, &|t| {
                map_column(t, 2, from, |v| format!("{}", v * f))
            }),
            Change::BalesColumn => {
                files.press = files.press.replacen(",volume,", ",bales,", 1);
            }
            Change::Stuck(k, from, hours) => {
                let start = from * span;
                let held = std::cell::Cell::new(None);
                files.fill = map_readings(&files.fill, &names[k], |_, t, v| {
                    (start..start + 3600.0 * hours).contains(&t).then(|| {
                        let value = held.get().unwrap_or(v);
                        held.set(Some(value));
                        value
                    })
                });
            }
            Change::Glitch(k, from, raise) => {
                let done = std::cell::Cell::new(false);
                files.fill = map_readings(&files.fill, &names[k], |_, t, v| {
                    (t >= from * span && v > 1.0 && !done.replace(true))
                        .then(|| raise.map_or(0.0, |r| v + r))
                });
            }
        }
    }
}

/// The logs of 20,000 steps of 4b1p, read once for every case.
fn base() -> &'static PlantFiles {
    static BASE: OnceLock<PlantFiles> = OnceLock::new();
    BASE.get_or_init(|| plant_files(20_000))
}

proptest! {
    #![proptest_config(fixed_cases(32))]

    #[test]
    fn changed_logs_are_refused_or_fitted_within_three_standard_errors(
        changes in prop::collection::vec(change(), 1..=2)
    ) {
        let scenario = Scenario::embedded();
        let truth = scenario.layout(LAYOUT).unwrap();
        let names: Vec<String> = truth.containers.iter().map(|k| k.name.clone()).collect();
        let files = changed(base(), |f| {
            let (of_time, of_readings): (Vec<&Change>, Vec<&Change>) =
                changes.iter().partition(|c| c.of_time());
            for change in of_readings.into_iter().chain(of_time) {
                change.apply(f, &names, 20_000.0 * 60.0);
            }
        });
        match fit(&files) {
            Err(error) => {
                prop_assert!(
                    !(changes.len() == 1 && changes[0].harmless()),
                    "{:?} refused: {}", changes, error
                );
                prop_assert!(
                    ["fill.csv", "press.csv", "plant.toml"].iter().any(|f| error.contains(f)),
                    "{}", error
                );
            }
            Ok(fit) => {
                for (fitted, k) in fit.containers.iter().zip(&truth.containers) {
                    for (what, estimate, true_value) in [
                        ("fill_mu", fitted.fill.mu, k.mu),
                        ("fill_sigma", fitted.fill.sigma, k.sigma),
                        ("press_slope_s", fitted.press.slope, k.press_slope),
                        ("press_offset_s", fitted.press.offset, k.press_offset),
                    ] {
                        prop_assert!(
                            (estimate.value - true_value).abs() <= 3.0 * estimate.se,
                            "{:?}: {} {}: {} ± {} against {}",
                            changes, k.name, what, estimate.value, estimate.se, true_value
                        );
                    }
                }
            }
        }
    }
}
