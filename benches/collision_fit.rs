//! `cargo bench --bench collision_fit`: the collision model's offline cost
//! on 12b1p with the default scenario's settings (Monte Carlo generation,
//! boosted-tree fit on all but the hold-out share, using every core) and its
//! online cost (one `predict_proba_one` call, one core).

use std::hint::black_box;
use std::time::Instant;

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

    let n = settings.feature_count();
    let rows = data.rows();
    let calls = 1_000_000;
    let started = Instant::now();
    let mut checksum = 0.0;
    for i in 0..calls {
        // A stride through the rows, so that successive calls do not hit the same cache lines.
        let row = (i * 7_919) % rows;
        checksum += fitted
            .classifier
            .predict_proba_one(black_box(&data.features[row * n..(row + 1) * n]));
    }
    println!(
        "12b1p: predict_proba_one {:.0} ns per row (1 core, checksum {checksum:.1})",
        started.elapsed().as_nanos() as f64 / calls as f64
    );
}
