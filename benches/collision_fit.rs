//! `cargo bench --bench collision_fit`: the collision model's offline cost
//! on 12b1p with the default scenario's settings (Monte Carlo generation,
//! boosted-tree fit on all but the hold-out share, using every core) and its
//! online cost on one core: the flat forest's single-row and batch
//! prediction against forust-ml's own `predict` on the same booster and the
//! same rows, which must give bit-identical probabilities.

use std::hint::black_box;
use std::time::Instant;

use forust_ml::Matrix;

use bunkerlab::collision::data::{generate, GenerationSettings};
use bunkerlab::collision::model::{fit_with_holdout, gbt_params};
use bunkerlab::scenario::Scenario;

fn main() {
    let scenario = Scenario::embedded();
    let layout = scenario.layout("12b1p").unwrap();
    let model = &scenario.file.collision.model;
    let settings = GenerationSettings::new(&scenario, &layout, model);

    let started = Instant::now();
    let data = generate(&layout, &settings, |_| {}).unwrap();
    let generated = started.elapsed();
    let (fitted, report) =
        fit_with_holdout(&data, &gbt_params(model, settings.seed), model.holdout).unwrap();
    println!(
        "12b1p: generate {} repetitions {:.2} s, fit {} rows {:.2} s, held-out AUC {:.4}",
        settings.repetitions,
        generated.as_secs_f64(),
        report.training_rows,
        report.fit_seconds,
        report.holdout.auc.unwrap_or(f64::NAN),
    );

    let classifier = &fitted.classifier;
    let booster = classifier.booster();
    let n = settings.feature_count();
    let rows = data.rows();
    // A stride through the rows, so that successive calls do not hit the same cache lines.
    let strided_row = |i: usize| {
        let row = (i * 7_919) % rows;
        &data.features[row * n..(row + 1) * n]
    };
    let calls = 1_000_000;

    let started = Instant::now();
    let mut flat_checksum = 0.0;
    for i in 0..calls {
        flat_checksum += classifier.predict_proba_one(black_box(strided_row(i)));
    }
    let flat_one = started.elapsed();

    // forust reads column-major f64; for one row that is the row itself, widened.
    let mut widened = vec![0.0; n];
    let started = Instant::now();
    let mut forust_checksum = 0.0;
    for i in 0..calls {
        for (wide, &value) in widened.iter_mut().zip(strided_row(i)) {
            *wide = f64::from(value);
        }
        let log_odds = booster.predict(&Matrix::new(black_box(&widened), 1, n), false);
        forust_checksum += probability(log_odds[0]);
    }
    let forust_one = started.elapsed();
    // Same rows in the same order: equal per-row probabilities give equal sums.
    assert_eq!(
        flat_checksum.to_bits(),
        forust_checksum.to_bits(),
        "single-row probabilities differ between the flat forest and forust"
    );
    let per_call = |elapsed: std::time::Duration| elapsed.as_nanos() as f64 / calls as f64;
    println!(
        "12b1p: one row: flat forest {:.0} ns, forust {:.0} ns (1 core, {calls} calls, checksum {flat_checksum:.1})",
        per_call(flat_one),
        per_call(forust_one),
    );

    let held_out = &data.features[report.training_rows * n..];
    let held_rows = report.holdout_rows;
    let mut flat = vec![0.0; held_rows];
    let started = Instant::now();
    classifier.predict_proba_batch(black_box(held_out), &mut flat);
    let flat_batch = started.elapsed();

    // The column-major copy forust needs is made before its clock starts.
    let mut columns = vec![0.0; held_out.len()];
    for (row, values) in held_out.chunks_exact(n).enumerate() {
        for (feature, &value) in values.iter().enumerate() {
            columns[feature * held_rows + row] = f64::from(value);
        }
    }
    let started = Instant::now();
    let log_odds = booster.predict(&Matrix::new(black_box(&columns), held_rows, n), false);
    let forust_batch = started.elapsed();
    let mismatches = flat
        .iter()
        .zip(&log_odds)
        .filter(|&(&flat, &log_odds)| flat.to_bits() != probability(log_odds).to_bits())
        .count();
    assert_eq!(
        mismatches, 0,
        "{mismatches} of {held_rows} batch probabilities differ between the flat forest and forust"
    );
    let per_row = |elapsed: std::time::Duration| elapsed.as_nanos() as f64 / held_rows as f64;
    println!(
        "12b1p: batch of {held_rows} held-out rows: flat forest {:.0} ns per row, forust {:.0} ns per row (1 core), probabilities bit-identical",
        per_row(flat_batch),
        per_row(forust_batch),
    );
}

/// The classifier's logistic link, applied to forust's log-odds.
fn probability(log_odds: f64) -> f32 {
    (1.0 / (1.0 + (-log_odds).exp())) as f32
}
