//! `bunkerlab compare` on small real sweeps: pairing, matching layouts by
//! containers per press or by their containers, and the stores and studies
//! it refuses.

use std::collections::BTreeMap;
use std::path::Path;

use bunkerlab::metrics::Metric;

use crate::common::{bunkerlab_in as bunkerlab, refused, rule_study_edits, scenario_dir};

/// paper.toml cut down to two rule-based agents, two seeds of two shifts
/// and evaluations of 20 shifts, with `layouts` and `extra` edits.
fn small_study(layouts: &str, extra: &[(&str, &str)]) -> tempfile::TempDir {
    // One look of 20 shifts: both studies of a pair run the same shifts.
    let owned = rule_study_edits(layouts, 20);
    let mut edits: Vec<(&str, &str)> = owned.iter().map(|(k, v)| (*k, v.as_str())).collect();
    edits.extend_from_slice(extra);
    let dir = scenario_dir(&edits);
    let out = bunkerlab(dir.path(), &["sweep", "s.toml", "--out", "study"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

fn study(dir: &tempfile::TempDir) -> String {
    dir.path().join("study").display().to_string()
}

/// compare.csv as one map per row, by column name.
fn rows(dir: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("compare.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|line| {
            header
                .iter()
                .zip(line.split(','))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn number(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {}", row[key]))
}

#[test]
fn studies_on_the_same_shifts_are_paired_and_differ_only_where_they_should() {
    let base = small_study(r#""7b1p", "8b1p""#, &[]);
    // A lower critical limit: the same shifts and actions, more violations.
    let strict = small_study(
        r#""7b1p", "8b1p""#,
        &[("safety_margin = 5.0", "safety_margin = 3.0")],
    );
    let out_dir = tempfile::tempdir().unwrap();
    let out = bunkerlab(
        out_dir.path(),
        &["compare", &study(&base), &study(&strict), "--out", "cmp"],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("4 paired"), "{stdout}");
    let cmp = out_dir.path().join("cmp");
    for file in [
        "compare.md",
        "compare.html",
        "compare.pdf",
        "compare.csv",
        "differences.svg",
    ] {
        assert!(cmp.join(file).is_file(), "{file} missing");
    }
    let rows = rows(&cmp);
    // 2 layouts × 2 agents × every metric.
    assert_eq!(rows.len(), 4 * Metric::ALL.len());
    let mut lower_bound_above_zero = 0;
    for row in &rows {
        assert_eq!(row["pairing"], "paired", "{row:?}");
        assert_eq!(row["baseline_layout"], row["study_layout"]);
        assert_eq!(row["baseline_shifts"], row["study_shifts"]);
        match row["metric"].as_str() {
            "overflow" | "collisions" | "volume" | "empties" => {
                assert_eq!(number(row, "difference"), 0.0, "{row:?}");
            }
            "safety_pct" => {
                let d = number(row, "difference");
                assert!(d > 0.0, "{row:?}");
                assert!(number(row, "difference_lo") <= d && d <= number(row, "difference_hi"));
                if number(row, "difference_lo") > 0.0 {
                    lower_bound_above_zero += 1;
                }
            }
            _ => {}
        }
    }
    assert!(
        lower_bound_above_zero >= 2,
        "the paired intervals should show the added violations"
    );
    // The overflow rate's interval is Newcombe's: never a point, even for
    // a difference of exactly 0.
    let overflow = rows.iter().find(|r| r["metric"] == "overflow").unwrap();
    assert!(number(overflow, "difference_hi") > number(overflow, "difference_lo"));
    let md = std::fs::read_to_string(cmp.join("compare.md")).unwrap();
    assert!(md.contains("## Sizing answers side by side"), "{md}");
    assert!(md.contains("| paired |"), "{md}");
}

/// `compare BASE OTHER --out cmp [flags]` in a new folder: compare.csv's rows.
fn compared(
    base: &tempfile::TempDir,
    other: &tempfile::TempDir,
    flags: &[&str],
) -> Vec<BTreeMap<String, String>> {
    let out_dir = tempfile::tempdir().unwrap();
    let (base, other) = (study(base), study(other));
    let mut args = vec!["compare", &base, &other, "--out", "cmp"];
    args.extend_from_slice(flags);
    let out = bunkerlab(out_dir.path(), &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    rows(&out_dir.path().join("cmp"))
}

#[test]
fn layouts_are_matched_by_containers_per_press_or_by_containers_and_unpaired_across_press_counts() {
    let one_press = small_study(r#""7b1p", "8b1p""#, &[]);
    let two_presses = small_study(r#""14b2p", "8b2p""#, &[]);
    let per_press = compared(&one_press, &two_presses, &[]);
    assert_eq!(
        per_press.len(),
        2 * Metric::ALL.len(),
        "7b1p against 14b2p, two agents; 8b2p (4 per press) meets nothing"
    );
    for row in &per_press {
        assert_eq!(row["baseline_layout"], "7b1p");
        assert_eq!(row["study_layout"], "14b2p");
        assert_eq!(number(row, "containers_per_press"), 7.0);
    }
    let same_plant = compared(&one_press, &two_presses, &["--match", "containers"]);
    assert_eq!(
        same_plant.len(),
        2 * Metric::ALL.len(),
        "8b1p against 8b2p, two agents"
    );
    for row in &same_plant {
        assert_eq!(row["baseline_layout"], "8b1p");
        assert_eq!(row["study_layout"], "8b2p");
        assert_eq!(number(row, "containers"), 8.0);
    }
    // A second press shortens the queue of the same eight containers.
    let queue = same_plant
        .iter()
        .find(|r| r["metric"] == Metric::Collisions.name() && r["agent"] == "greedy-dual")
        .expect("collision steps are compared");
    assert!(number(queue, "difference_hi") < 0.0, "{queue:?}");
    for row in per_press.iter().chain(&same_plant) {
        assert_eq!(row["pairing"], "unpaired");
        if row["difference"].is_empty() {
            continue; // undefined for this agent, e.g. overrides
        }
        let (d, lo, hi) = (
            number(row, "difference"),
            number(row, "difference_lo"),
            number(row, "difference_hi"),
        );
        assert!(lo <= d && d <= hi, "{row:?}");
        let figure = number(row, "study_value") - number(row, "baseline_value");
        // Both sides are printed with six decimals.
        assert!(
            (figure - d).abs() <= 2.5e-6,
            "difference of the figures: {row:?}"
        );
    }
}

#[test]
fn studies_without_a_common_size_or_a_readable_complete_store_are_refused() {
    let small = small_study(r#""7b1p""#, &[]);
    let other_size = small_study(r#""9b1p""#, &[]);
    let out_dir = tempfile::tempdir().unwrap();
    let cmp = out_dir.path().join("cmp");
    refused(
        bunkerlab(
            out_dir.path(),
            &[
                "compare",
                &study(&small),
                &study(&other_size),
                "--out",
                "cmp",
            ],
        ),
        "share no layout of the same containers per press: there is nothing to compare (`--match containers` matches containers)",
    );
    refused(
        bunkerlab(out_dir.path(), &["compare", &study(&small), "--out", "cmp"]),
        "nothing to compare",
    );
    assert!(!cmp.exists(), "a refused comparison left its --out folder");

    let garbage = out_dir.path().join("garbage");
    std::fs::create_dir(&garbage).unwrap();
    std::fs::write(garbage.join("results.sqlite"), b"not a store at all").unwrap();
    let garbage_text = garbage.display().to_string();
    let out = bunkerlab(
        out_dir.path(),
        &["compare", &study(&small), &garbage_text, "--out", "cmp"],
    );
    refused(out, "garbage/results.sqlite");
    refused(
        bunkerlab(
            out_dir.path(),
            &["compare", &study(&small), "no-such-folder", "--out", "cmp"],
        ),
        "no result store there",
    );

    // A shard holds part of its grid: compared, it would answer from part.
    let shard = out_dir.path().join("shard");
    let out = bunkerlab(
        small.path(),
        &[
            "sweep",
            "s.toml",
            "--layouts",
            "7b1p",
            "--shard",
            "0/2",
            "--out",
            &shard.display().to_string(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    refused(
        bunkerlab(
            out_dir.path(),
            &[
                "compare",
                &study(&small),
                &shard.display().to_string(),
                "--out",
                "cmp",
            ],
        ),
        "holds part of its grid",
    );
    assert!(!cmp.exists(), "a refused comparison left its --out folder");
}
