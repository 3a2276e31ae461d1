//! A small sweep of a two-press and a one-press layout with a `[costs]`
//! table, end to end: each press's busy time in the store and the report,
//! and the costs section, `summary.json`'s costs and `costs.csv`,
//! recomputed from the stored shifts.

use std::io::Write;
use std::path::Path;

use bunkerlab::agent_kind::SweepAgent;
use bunkerlab::metrics::Metric;
use bunkerlab::sweep::{store_path, Answer, EpisodeRecord, Store, SweepResults};
use serde_json::Value;

use crate::common::{bunkerlab_in as bunkerlab, ok, refused, rule_study_edits, scenario_dir};

/// The amounts of the study, in round numbers a reader can check.
const SHIFTS_PER_YEAR: f64 = 500.0;
const PRESS_PER_YEAR: f64 = 50_000.0;
const CONTAINER_PER_YEAR: f64 = 2_000.0;
const QUEUE_HOUR: f64 = 40.0;
const VALUE_HIGHER_PEAK: f64 = 12.0;
const VALUE_LOWER_PEAK: f64 = 9.0;
const VALUE_OTHER: f64 = 4.0;

/// The layouts of the study and their presses: two containers per press,
/// which the rules serve, and eight on one, where greedy-dual empties at
/// the lower peak too and shifts overflow and queue.
const LAYOUTS: [(&str, usize); 2] = [("4b2p", 2), ("8b1p", 1)];

fn presses_of(layout: &str) -> usize {
    LAYOUTS.iter().find(|(l, _)| *l == layout).unwrap().1
}

/// paper.toml cut down to two rules on [`LAYOUTS`], with one look of 80
/// evaluation shifts (enough for no overflow to pass the 5% target), and
/// costs of every key but `overflow_stop`.
fn study() -> tempfile::TempDir {
    let edits = rule_study_edits(r#""4b2p", "8b1p""#, 80);
    let edits: Vec<(&str, &str)> = edits.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let dir = scenario_dir(&edits);
    let mut scenario = std::fs::OpenOptions::new()
        .append(true)
        .open(dir.path().join("s.toml"))
        .unwrap();
    write!(
        scenario,
        "\n[costs]\ncurrency = \"EUR\"\nshifts_per_year = {SHIFTS_PER_YEAR}\n\
         press_per_year = {PRESS_PER_YEAR}\ncontainer_per_year = {CONTAINER_PER_YEAR}\n\
         queue_hour = {QUEUE_HOUR}\nvalue_higher_peak = {VALUE_HIGHER_PEAK}\n\
         value_lower_peak = {VALUE_LOWER_PEAK}\nvalue_other = {VALUE_OTHER}\n"
    )
    .unwrap();
    ok(bunkerlab(
        dir.path(),
        &["sweep", "s.toml", "--out", "study"],
    ));
    dir
}

fn number(value: &Value) -> f64 {
    value
        .as_f64()
        .unwrap_or_else(|| panic!("not a number: {value}"))
}

#[test]
fn a_sweep_stores_each_press_and_reports_what_each_layout_costs() {
    let study = study();
    let dir = study.path().join("study");
    let results = Store::open(&store_path(&dir)).unwrap().contents().unwrap();
    each_press_adds_up_to_the_shift_in_every_stored_episode(&results);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    the_report_shows_each_press(&dir, &summary);
    the_costs_are_the_stored_shifts_costs(&dir, &results, &summary);
    an_older_store_is_refused(study.path());
}

/// Every stored shift: each press busy within the shift, its free time the
/// rest; the presses' mean is the stored `busy_hours`, and of two presses
/// the first, which takes a request whenever it is free, works the most.
fn each_press_adds_up_to_the_shift_in_every_stored_episode(results: &SweepResults) {
    let dt = results.scenario.file.episode.dt;
    let mut two_presses = [0.0; 2];
    assert!(!results.episodes.is_empty());
    for record in &results.episodes {
        let presses = presses_of(&record.cell.layout);
        let value = |m: Metric| record.metric(m);
        let shift = value(Metric::Steps) * dt / 3600.0;
        let busy: Vec<f64> = record
            .busy_seconds_per_press
            .iter()
            .map(|s| s / 3600.0)
            .collect();
        assert_eq!(busy.len(), presses, "{}", record.cell.id());
        for (press, &hours) in busy.iter().enumerate() {
            let free = shift - hours;
            assert!(
                (0.0..=shift + 1e-9).contains(&hours) && free >= -1e-9,
                "{} press {press}: busy {hours} h of a shift of {shift} h",
                record.cell.id()
            );
            if presses == 2 {
                two_presses[press] += hours;
            }
        }
        let mean = busy.iter().sum::<f64>() / presses as f64;
        assert!(
            (mean - value(Metric::BusyHours)).abs() < 1e-9
                && (shift - mean - value(Metric::FreeHours)).abs() < 1e-9,
            "{}: presses {busy:?} h against busy_hours {}",
            record.cell.id(),
            value(Metric::BusyHours)
        );
    }
    assert!(two_presses[0] > two_presses[1], "{two_presses:?}");
}

/// The appendix table and `summary.json` give each press's hours, busy and
/// free adding up to the shift, for the layout of two presses only.
fn the_report_shows_each_press(dir: &Path, summary: &Value) {
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let section = &report[report
        .find("### Press time per press")
        .expect("the section")..];
    let table = &section[..section[3..]
        .find("\n### ")
        .map_or(section.len(), |end| end + 3)];
    for press in [1, 2] {
        let row = format!("| 4b2p | greedy-dual | 80 | {press} |");
        assert!(table.contains(&row), "{row}");
    }
    assert!(
        !table.contains("| 8b1p |"),
        "one press has no table of its own"
    );
    let deployed: Vec<&Value> = summary["summary"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["stage"] == "deployed")
        .collect();
    assert_eq!(deployed.len(), 4);
    for config in deployed {
        if config["layout"] == "8b1p" {
            assert!(config.get("press_times").is_none(), "{config}");
            continue;
        }
        let presses = config["press_times"].as_array().unwrap();
        assert_eq!(presses.len(), 2, "{config}");
        let steps = number(&config["metrics"]["steps"]["mean"]);
        let shift = steps * 60.0 / 3600.0;
        let mut busy = 0.0;
        for press in presses {
            let (b, f) = (
                number(&press["busy_hours"]["estimate"]),
                number(&press["free_hours"]["estimate"]),
            );
            assert!((b + f - shift).abs() < 1e-9, "{press}");
            let utilisation = number(&press["utilisation"]["estimate"]);
            assert!((0.0..=100.0).contains(&utilisation), "{press}");
            busy += b;
        }
        let mean = number(&config["metrics"]["busy_hours"]["mean"]);
        assert!((busy / 2.0 - mean).abs() < 1e-9, "{config}");
    }
}

/// One shift's cost by the formula of docs/costs.md, written out here;
/// overflow_stop is not given, so a stopped shift costs nothing more.
fn cost_of(record: &EpisodeRecord) -> f64 {
    let m = |metric: Metric| record.metric(metric);
    let presses = presses_of(&record.cell.layout) as f64;
    let containers = record.cell.containers as f64;
    let fixed = (presses * PRESS_PER_YEAR + containers * CONTAINER_PER_YEAR) / SHIFTS_PER_YEAR;
    let other = m(Metric::Volume) - m(Metric::VolumeHi) - m(Metric::VolumeLo);
    fixed + QUEUE_HOUR * m(Metric::QueueHours)
        - VALUE_HIGHER_PEAK * m(Metric::VolumeHi)
        - VALUE_LOWER_PEAK * m(Metric::VolumeLo)
        - VALUE_OTHER * other
}

fn the_costs_are_the_stored_shifts_costs(dir: &Path, results: &SweepResults, summary: &Value) {
    let costs = &summary["costs"];
    assert_eq!(costs["currency"], "EUR");
    let given: Vec<&str> = costs["given"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    assert!(!given.contains(&"overflow_stop") && given.contains(&"shifts_per_year"));
    assert_eq!(given.len(), 7);
    let variant = &costs["variants"][0];
    assert_eq!(variant["variant"], "nominal");
    let layouts = variant["layouts"].as_array().unwrap();
    assert_eq!(layouts.len(), 4, "two layouts × two agents");
    // The presses' and containers' share of a shift, by hand: presses at
    // 50,000 and containers at 2,000 a year, over 500 shifts.
    let fixed = |layout: &str| match layout {
        // (2 × 50,000 + 4 × 2,000) / 500
        "4b2p" => 216.0,
        // (50,000 + 8 × 2,000) / 500
        "8b1p" => 132.0,
        other => panic!("layout {other}"),
    };
    // Every term of the cost is at work in some shift (of today's inflow:
    // the headroom search's shifts are costed nowhere).
    let deployed: Vec<&EpisodeRecord> = results
        .episodes
        .iter()
        .filter(|r| {
            Answer::of(r.cell.stage) == Some(Answer::Deployed) && r.cell.variant == "nominal"
        })
        .collect();
    let some = |metric: fn(&EpisodeRecord) -> f64| deployed.iter().any(|r| metric(r) > 0.0);
    assert!(some(|r| r.metric(Metric::VolumeLo)) && some(|r| r.metric(Metric::QueueHours)));
    assert!(some(|r| r.metric(Metric::Volume)
        - r.metric(Metric::VolumeHi)
        - r.metric(Metric::VolumeLo)));
    for entry in layouts {
        let layout = entry["layout"].as_str().unwrap();
        assert_eq!(number(&entry["fixed_per_shift"]), fixed(layout), "{entry}");
        let agent: SweepAgent = entry["agent"].as_str().unwrap().parse().unwrap();
        let shifts: Vec<&&EpisodeRecord> = deployed
            .iter()
            .filter(|r| r.cell.layout == layout && r.cell.agent == agent)
            .collect();
        assert_eq!(shifts.len(), 80);
        let mean = shifts.iter().map(|r| cost_of(r)).sum::<f64>() / 80.0;
        let per_shift = number(&entry["per_shift"]["estimate"]);
        assert!((per_shift - mean).abs() < 1e-6, "{entry}: {mean}");
        let (lo, hi) = (
            number(&entry["per_shift"]["ci_lo"]),
            number(&entry["per_shift"]["ci_hi"]),
        );
        assert!(lo < per_shift && per_shift < hi, "{entry}");
        let per_year = number(&entry["per_year"]["estimate"]);
        assert!((per_year - SHIFTS_PER_YEAR * per_shift).abs() < 1e-6);
        assert_eq!(
            entry["meets_targets"].as_bool().unwrap(),
            entry["verdict"] == "pass"
        );
    }
    // The cheapest of each agent among its layouts meeting every target,
    // which some layouts do and some do not.
    let meets = |e: &Value| e["meets_targets"] == true;
    assert!(layouts.iter().any(meets) && !layouts.iter().all(meets));
    let cheapest_of = |agent: Option<&str>| {
        layouts
            .iter()
            .filter(|e| meets(e) && agent.is_none_or(|a| e["agent"] == a))
            .min_by(|a, b| {
                number(&a["per_shift"]["estimate"]).total_cmp(&number(&b["per_shift"]["estimate"]))
            })
    };
    for entry in variant["cheapest"].as_array().unwrap() {
        let agent = entry["agent"].as_str().unwrap();
        let stated = Some(&entry["cheapest"]).filter(|c| !c.is_null());
        assert_eq!(stated, cheapest_of(Some(agent)), "{agent}");
    }
    let overall = cheapest_of(None).unwrap();
    assert_eq!(&variant["cheapest_overall"], overall);

    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for text in [
        "### Costs",
        "Given in [costs]: press_per_year, container_per_year, queue_hour, value_higher_peak, value_lower_peak, value_other, shifts_per_year; not given, so counted 0 (or, for shifts_per_year, no cost per year): overflow_stop.",
        "| cost per shift (EUR) |",
        &format!(
            "Cheapest layout meeting every target (variant nominal): {} with {},",
            overall["layout"].as_str().unwrap(),
            overall["agent"].as_str().unwrap()
        ),
        "| 4b2p | greedy-high | 80 |",
    ] {
        assert!(
            report.contains(text) || report.replace('\n', " ").contains(text),
            "report.md lacks {text:?}"
        );
    }
    let csv = std::fs::read_to_string(dir.join("costs.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("variant,layout,containers,presses,agent,shifts,verdict,meets_targets,fixed_per_shift,cost_per_shift,"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4);
    for (start, fixed) in [
        ("nominal,4b2p,4,2,greedy-high,80,", ",216.000000,"),
        ("nominal,8b1p,8,1,greedy-dual,80,", ",132.000000,"),
    ] {
        assert!(
            rows.iter()
                .any(|r| r.starts_with(start) && r.contains(fixed)),
            "{start}: {rows:?}"
        );
    }
    assert_eq!(
        rows.iter().filter(|r| r.ends_with(",true")).count(),
        1,
        "one cheapest overall"
    );
}

/// A store of the format before the outage metrics were kept.
fn an_older_store_is_refused(dir: &Path) {
    std::fs::create_dir_all(dir.join("old")).unwrap();
    std::fs::copy(store_path(&dir.join("study")), store_path(&dir.join("old"))).unwrap();
    let connection = rusqlite::Connection::open(store_path(&dir.join("old"))).unwrap();
    connection
        .execute("UPDATE meta SET value = '8' WHERE key = 'store_format'", [])
        .unwrap();
    drop(connection);
    refused(
        bunkerlab(dir, &["report", "old"]),
        "a result store of format 8, made by another version of bunkerlab (this one reads format 9)",
    );
}
