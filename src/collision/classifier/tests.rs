use super::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

const N_FEATURES: usize = 11;

fn standard_normal(rng: &mut Pcg64) -> f32 {
    // Box–Muller; `1 - u` keeps the logarithm's argument in (0, 1].
    let u: f64 = rng.gen();
    let v: f64 = rng.gen();
    ((-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()) as f32
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

struct Dataset {
    features: Vec<f32>,
    labels: Vec<f32>,
    true_probabilities: Vec<f32>,
}

fn fit_default(data: &Dataset) -> Classifier {
    fit(
        &data.features,
        &data.labels,
        N_FEATURES,
        &GbtParams::default(),
    )
    .unwrap()
}

/// Standard-normal features; label ~ Bernoulli(sigmoid(3 x0 - 2 x1)), or a fair
/// coin independent of the features when `pure_noise`.
fn synthetic(rows: usize, seed: u64, pure_noise: bool) -> Dataset {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut data = Dataset {
        features: Vec::with_capacity(rows * N_FEATURES),
        labels: Vec::with_capacity(rows),
        true_probabilities: Vec::with_capacity(rows),
    };
    for _ in 0..rows {
        let start = data.features.len();
        data.features
            .extend((0..N_FEATURES).map(|_| standard_normal(&mut rng)));
        let row = &data.features[start..];
        let probability = if pure_noise {
            0.5
        } else {
            logistic(3.0 * f64::from(row[0]) - 2.0 * f64::from(row[1]))
        };
        data.labels
            .push(f32::from(u8::from(rng.gen::<f64>() < probability)));
        data.true_probabilities.push(probability as f32);
    }
    data
}

/// Data exercising every routing case: NaNs in features whose missingness carries
/// signal in both directions, and coarse discrete features so that many values sit
/// exactly on split thresholds.
fn awkward(rows: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut features = Vec::with_capacity(rows * N_FEATURES);
    let mut labels = Vec::with_capacity(rows);
    for _ in 0..rows {
        let mut row: Vec<f32> = (0..N_FEATURES).map(|_| standard_normal(&mut rng)).collect();
        row[3] = (row[3] * 2.0).round() / 4.0;
        row[4] = rng.gen_range(0..6) as f32;
        let mut logit = 2.0 * f64::from(row[0]) + f64::from(row[3]) - 0.5 * f64::from(row[4]);
        if rng.gen::<f64>() < 0.3 {
            row[1] = f32::NAN;
            logit += 1.5;
        } else {
            logit -= f64::from(row[1]);
        }
        if rng.gen::<f64>() < 0.3 {
            row[2] = f32::NAN;
            logit -= 1.5;
        } else {
            logit += f64::from(row[2]);
        }
        labels.push(f32::from(u8::from(rng.gen::<f64>() < logistic(logit))));
        features.extend(row);
    }
    (features, labels)
}

fn forust_log_odds(classifier: &Classifier, rows: &[f32]) -> Vec<f64> {
    let row_count = rows.len() / classifier.n_features;
    let columns = to_column_major_f64(rows, row_count, classifier.n_features);
    let matrix = Matrix::new(&columns, row_count, classifier.n_features);
    classifier.booster.predict(&matrix, false)
}

fn predictions(classifier: &Classifier, rows: &[f32]) -> Vec<f32> {
    let mut out = vec![0.0; rows.len() / classifier.n_features];
    classifier.predict_proba_batch(rows, &mut out);
    out
}

fn bits(values: &[f32]) -> Vec<u32> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Every number in the forest, bit for bit (NaN thresholds defeat `==`).
fn forest_bits(forest: &FlatForest) -> Vec<u64> {
    let mut all = vec![forest.base_score.to_bits(), forest.tree_count as u64];
    for group in &forest.groups {
        all.extend(group.roots.iter().map(|&root| u64::from(root)));
        all.push(u64::from(group.depth));
    }
    for (node, weight) in forest.nodes.iter().zip(&forest.leaf_weights) {
        all.extend(
            [
                node.threshold.to_bits(),
                node.feature_and_missing,
                node.right,
                weight.to_bits(),
            ]
            .map(u64::from),
        );
    }
    all
}

#[test]
fn learns_known_signal_close_to_bayes_auc() {
    let train = synthetic(50_000, 1, false);
    let test = synthetic(20_000, 2, false);
    let model = fit_default(&train);
    let evaluation = model.evaluate(&test.features, &test.labels).unwrap();
    let auc = evaluation.auc.unwrap();
    // Scoring with the true probabilities gives the best achievable AUC (about 0.94).
    let bayes_auc = roc_auc(&test.true_probabilities, &test.labels).unwrap();
    println!("held-out AUC {auc:.4}, Bayes AUC {bayes_auc:.4}");
    assert!(auc > 0.8, "AUC {auc}");
    assert!(auc > bayes_auc - 0.01, "AUC {auc} vs Bayes {bayes_auc}");
    assert!((0.92..0.96).contains(&bayes_auc), "Bayes AUC {bayes_auc}");
    assert_eq!(evaluation.rows, 20_000);
}

#[test]
fn pure_noise_labels_give_chance_auc() {
    let train = synthetic(50_000, 3, true);
    let test = synthetic(20_000, 4, true);
    let model = fit_default(&train);
    let auc = model
        .evaluate(&test.features, &test.labels)
        .unwrap()
        .auc
        .unwrap();
    assert!((auc - 0.5).abs() < 0.03, "AUC {auc}");
}

#[test]
fn auc_on_hand_made_cases() {
    let labels = [0.0, 0.0, 1.0, 1.0];
    assert_eq!(roc_auc(&[0.1, 0.2, 0.3, 0.4], &labels), Some(1.0));
    assert_eq!(roc_auc(&[0.4, 0.3, 0.2, 0.1], &labels), Some(0.0));
    assert_eq!(roc_auc(&[0.5; 4], &labels), Some(0.5));
    // Positives 0.35 and 0.8 against negatives 0.1 and 0.4: 3 of 4 pairs won.
    assert_eq!(roc_auc(&[0.1, 0.4, 0.35, 0.8], &labels), Some(0.75));
    // Positives 0.5 and 0.9 against negatives 0.2 and 0.5: 3 wins and 1 tie.
    assert_eq!(
        roc_auc(&[0.2, 0.5, 0.5, 0.9], &[0.0, 1.0, 0.0, 1.0]),
        Some(0.875)
    );
    assert_eq!(roc_auc(&[0.1, 0.9], &[1.0, 1.0]), None);
    assert_eq!(roc_auc(&[], &[]), None);
}

#[test]
fn brier_and_log_loss_on_hand_worked_numbers() {
    let probabilities = [0.9, 0.2, 0.6];
    let labels = [1.0, 0.0, 0.0];
    // ((0.1)^2 + (0.2)^2 + (0.6)^2) / 3
    assert!((brier_score(&probabilities, &labels) - 0.41 / 3.0).abs() < 1e-7);
    // -(ln 0.9 + ln 0.8 + ln 0.4) / 3
    assert!((log_loss(&probabilities, &labels) - 0.414_931_6).abs() < 1e-6);
    // A certain, wrong prediction is clamped, not infinite: -ln(1e-15).
    assert!((log_loss(&[1.0], &[0.0]) - 34.538_776).abs() < 1e-3);
    assert!(log_loss(&[0.0], &[0.0]).abs() < 1e-12);
}

#[test]
fn reliability_bins_place_edges_and_count_every_row() {
    let probabilities = [0.0, 0.05, 0.1, 0.55, 0.95, 1.0];
    let labels = [0.0, 0.0, 1.0, 1.0, 1.0, 0.0];
    let bins = reliability_bins(&probabilities, &labels);
    assert_eq!(bins.len(), 10);
    let counts: Vec<usize> = bins.iter().map(|b| b.count).collect();
    assert_eq!(counts, [2, 1, 0, 0, 0, 1, 0, 0, 0, 2]);
    assert_eq!(bins[0].observed_rate, Some(0.0));
    assert!((bins[0].mean_predicted.unwrap() - 0.025).abs() < 1e-7);
    assert_eq!(bins[9].observed_rate, Some(0.5));
    assert_eq!(bins[2].mean_predicted, None);
    assert_eq!(bins[2].observed_rate, None);
    assert!((bins[3].lo - 0.3).abs() < 1e-12 && (bins[3].hi - 0.4).abs() < 1e-12);

    let train = synthetic(20_000, 5, false);
    let test = synthetic(7_777, 6, false);
    let model = fit_default(&train);
    let evaluation = model.evaluate(&test.features, &test.labels).unwrap();
    let total: usize = evaluation.reliability.iter().map(|b| b.count).sum();
    assert_eq!(total, evaluation.rows);
    let positives = test.labels.iter().filter(|&&l| l == 1.0).count();
    assert!((evaluation.base_rate - positives as f64 / 7_777.0).abs() < 1e-12);
}

#[test]
fn fast_forest_equals_forust_predictions() {
    let (features, labels) = awkward(30_000, 7);
    let model = fit(&features, &labels, N_FEATURES, &GbtParams::default()).unwrap();
    let split_nodes: Vec<&FlatNode> = model
        .forest
        .nodes
        .iter()
        .filter(|node| !node.threshold.is_nan())
        .collect();
    let missing_left = split_nodes
        .iter()
        .filter(|node| node.feature_and_missing & MISSING_LEFT_FLAG != 0)
        .count();
    assert!(missing_left > 0 && missing_left < split_nodes.len());

    let (mut rows, _) = awkward(10_000, 8);
    // Put a third of the rows exactly on some split's threshold, where `<` and `<=` differ.
    let mut rng = Pcg64::seed_from_u64(9);
    let mut rows_on_threshold = 0;
    for row in rows.chunks_exact_mut(N_FEATURES).step_by(3) {
        for _ in 0..4 {
            let node = split_nodes[rng.gen_range(0..split_nodes.len())];
            row[(node.feature_and_missing & !MISSING_LEFT_FLAG) as usize] = node.threshold;
        }
        rows_on_threshold += 1;
    }
    assert!(rows_on_threshold > 3_000);

    let expected = forust_log_odds(&model, &rows);
    for (row, &forust) in rows.chunks_exact(N_FEATURES).zip(&expected) {
        assert_eq!(model.forest.log_odds(row), forust);
        let probability = model.predict_proba_one(row);
        assert!((f64::from(probability) - logistic(forust)).abs() < 1e-6);
    }
}

#[test]
fn f32_threshold_is_equivalent_to_the_f64_comparison() {
    let mut rng = Pcg64::seed_from_u64(10);
    let mut thresholds = vec![
        0.0,
        -0.0,
        f64::MAX,
        f64::MIN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::from(f32::MAX) * 1.000_000_01,
        1e-300,
        -1e-300,
    ];
    for _ in 0..2_000 {
        let base = f64::from(standard_normal(&mut rng) * 10.0);
        let nudge = base.abs() * 1e-9 * rng.gen_range(-1.0..1.0);
        thresholds.extend([base, base + nudge, base + f64::EPSILON * base]);
    }
    for &threshold in &thresholds {
        let converted = f32_threshold(threshold);
        let near = threshold as f32;
        for x in [
            near,
            near.next_up(),
            near.next_down(),
            converted,
            0.0,
            f32::MAX,
        ] {
            assert_eq!(
                f64::from(x) < threshold,
                x < converted,
                "x = {x:e}, threshold = {threshold:e}"
            );
        }
    }
}

#[test]
fn batch_prediction_equals_single_row_prediction() {
    let (features, labels) = awkward(5_000, 11);
    let model = fit(&features, &labels, N_FEATURES, &GbtParams::default()).unwrap();
    let batch = predictions(&model, &features);
    let single: Vec<f32> = features
        .chunks_exact(N_FEATURES)
        .map(|row| model.predict_proba_one(row))
        .collect();
    assert_eq!(bits(&batch), bits(&single));
}

#[test]
fn classifier_can_be_shared_across_threads() {
    fn assert_send_and_sync<T: Send + Sync>() {}
    assert_send_and_sync::<Classifier>();
}

#[test]
#[should_panic(expected = "row length != n_features")]
fn predict_proba_one_rejects_a_short_row() {
    let train = synthetic(2_000, 12, false);
    let model = fit_default(&train);
    model.predict_proba_one(&[0.0; N_FEATURES - 1]);
}

#[test]
fn json_round_trip_is_bit_identical() {
    let (features, labels) = awkward(20_000, 13);
    let model = fit(&features, &labels, N_FEATURES, &GbtParams::default()).unwrap();
    let meta = serde_json::json!({
        "feature_names": (0..N_FEATURES).map(|i| format!("f{i}")).collect::<Vec<_>>(),
        "scenario_hash": "abc123",
    });
    let text = model.to_json(&meta).unwrap();
    let (loaded, loaded_meta) = Classifier::from_json(&text).unwrap();
    assert_eq!(loaded_meta, meta);
    assert_eq!(loaded.n_features(), N_FEATURES);
    assert_eq!(forest_bits(&loaded.forest), forest_bits(&model.forest));
    let (rows, _) = awkward(10_000, 14);
    assert_eq!(
        bits(&predictions(&loaded, &rows)),
        bits(&predictions(&model, &rows))
    );
    assert_eq!(loaded.to_json(&loaded_meta).unwrap(), text);
}

#[test]
fn booster_stored_as_a_string_also_loads() {
    let train = synthetic(5_000, 15, false);
    let model = fit_default(&train);
    let mut document: Value = serde_json::from_str(&model.to_json(&Value::Null).unwrap()).unwrap();
    document["booster"] = Value::String(document["booster"].to_string());
    let (loaded, _) = Classifier::from_json(&document.to_string()).unwrap();
    assert_eq!(
        bits(&predictions(&loaded, &train.features)),
        bits(&predictions(&model, &train.features))
    );
}

#[test]
fn corrupted_model_files_give_clear_errors() {
    let train = synthetic(3_000, 16, false);
    let params = GbtParams {
        iterations: 5,
        max_depth: 3,
        ..GbtParams::default()
    };
    let model = fit(&train.features, &train.labels, N_FEATURES, &params).unwrap();
    let text = model.to_json(&serde_json::json!({"note": "test"})).unwrap();
    let valid: Value = serde_json::from_str(&text).unwrap();
    let edited = |edit: &dyn Fn(&mut Value)| {
        let mut document = valid.clone();
        edit(&mut document);
        document.to_string()
    };
    let first_split =
        |document: &mut Value| -> Value { document["booster"]["trees"][0]["nodes"][0].take() };
    let cases: Vec<(String, &str)> = vec![
        ("garbage \u{0}\u{1}".into(), "not valid JSON"),
        (text[..text.len() / 2].into(), "not valid JSON"),
        (String::new(), "not valid JSON"),
        ("[1, 2, 3]".into(), "must be a JSON object, found an array"),
        (
            edited(&|d| d["format"] = "some-other-model".into()),
            "format is \"some-other-model\"",
        ),
        (
            edited(&|d| {
                d.as_object_mut().unwrap().remove("format");
            }),
            "no \"format\" field",
        ),
        (
            edited(&|d| d["version"] = 2.into()),
            "unsupported model file version 2",
        ),
        (
            edited(&|d| d["version"] = "1".into()),
            "unsupported model file version \"1\"",
        ),
        (edited(&|d| d["extra"] = 1.into()), "unknown field `extra`"),
        (
            edited(&|d| {
                d.as_object_mut().unwrap().remove("booster");
            }),
            "missing field `booster`",
        ),
        (edited(&|d| d["n_features"] = 0.into()), "n_features = 0"),
        (edited(&|d| d["booster"] = 42.into()), "found a number"),
        (
            edited(&|d| d["booster"] = serde_json::json!({"trees": 5})),
            "not a valid forust model",
        ),
        (
            edited(&|d| d["booster"] = "{\"trees\": ".into()),
            "not a valid forust model",
        ),
        (
            edited(&|d| d["booster"]["objective_type"] = "SquaredLoss".into()),
            "expected LogLoss",
        ),
        (
            edited(&|d| d["booster"]["prediction_iteration"] = 999.into()),
            "prediction_iteration 999 exceeds",
        ),
        (
            edited(&|d| d["booster"]["trees"][0]["nodes"] = serde_json::json!([])),
            "tree 0",
        ),
        (
            edited(&|d| d["n_features"] = 1.into()),
            "but the model has 1 features",
        ),
        (
            edited(&|d| {
                let mut node = first_split(d);
                node["split_feature"] = 99.into();
                d["booster"]["trees"][0]["nodes"][0] = node;
            }),
            "splits on feature 99",
        ),
        (
            edited(&|d| {
                let mut node = first_split(d);
                node["left_child"] = 0.into();
                d["booster"]["trees"][0]["nodes"][0] = node;
            }),
            "has child 0 outside",
        ),
        (
            edited(&|d| {
                let mut node = first_split(d);
                node["missing_node"] = 77.into();
                d["booster"]["trees"][0]["nodes"][0] = node;
            }),
            "separate missing branch",
        ),
    ];
    for (corrupted, expected) in cases {
        let error = Classifier::from_json(&corrupted).unwrap_err();
        let message = format!("{error:#}");
        assert!(
            message.contains(expected),
            "expected {expected:?} in error: {message}"
        );
    }
}

#[test]
fn same_seed_gives_identical_models_and_the_seed_matters() {
    let train = synthetic(20_000, 17, false);
    let params = GbtParams {
        subsample: 0.7,
        colsample_bytree: 0.8,
        seed: 42,
        ..GbtParams::default()
    };
    let fit_with = |params: &GbtParams| {
        let model = fit(&train.features, &train.labels, N_FEATURES, params).unwrap();
        bits(&predictions(&model, &train.features))
    };
    let reference = fit_with(&params);
    assert_eq!(fit_with(&params), reference);
    let one_thread = GbtParams {
        num_threads: Some(1),
        ..params.clone()
    };
    assert_eq!(
        fit_with(&one_thread),
        reference,
        "thread count changed the model"
    );
    let other_seed = GbtParams { seed: 43, ..params };
    assert_ne!(fit_with(&other_seed), reference);
}

#[test]
fn feature_importance_ranks_signal_features_first() {
    let train = synthetic(30_000, 18, false);
    let model = fit_default(&train);
    let names: Vec<String> = (0..N_FEATURES).map(|i| format!("x{i}")).collect();
    let importance = model.feature_importance(&names).unwrap();
    assert_eq!(importance.len(), N_FEATURES);
    assert_eq!(importance[0].0, "x0");
    assert_eq!(importance[1].0, "x1");
    let total: f64 = importance.iter().map(|(_, share)| share).sum();
    assert!((total - 1.0).abs() < 1e-9);
    assert!(importance.windows(2).all(|pair| pair[0].1 >= pair[1].1));
    assert!(model.feature_importance(&names[..3]).is_err());
}

#[test]
fn fit_and_evaluate_reject_bad_input() {
    let train = synthetic(1_000, 19, false);
    let params = GbtParams::default();
    let error = |result: Result<Classifier>| format!("{:#}", result.unwrap_err());
    let mut labels = train.labels.clone();
    labels[5] = 0.5;
    assert!(error(fit(&train.features, &labels, N_FEATURES, &params)).contains("row 5 is 0.5"));
    let zeros = vec![0.0; 1_000];
    assert!(error(fit(&train.features, &zeros, N_FEATURES, &params)).contains("one class"));
    assert!(error(fit(&train.features, &train.labels, 7, &params)).contains("multiple"));
    assert!(error(fit(
        &train.features[..N_FEATURES * 999],
        &train.labels,
        N_FEATURES,
        &params
    ))
    .contains("999 feature rows"));
    let mut features = train.features.clone();
    features[N_FEATURES * 3 + 2] = f32::INFINITY;
    assert!(error(fit(&features, &train.labels, N_FEATURES, &params))
        .contains("feature 2 of row 3 is infinite"));
    let no_trees = GbtParams {
        iterations: 0,
        ..params.clone()
    };
    assert!(
        error(fit(&train.features, &train.labels, N_FEATURES, &no_trees)).contains("iterations")
    );
    let bad_subsample = GbtParams {
        subsample: 1.5,
        ..params.clone()
    };
    assert!(error(fit(
        &train.features,
        &train.labels,
        N_FEATURES,
        &bad_subsample
    ))
    .contains("subsample"));

    let model = fit(&train.features, &train.labels, N_FEATURES, &params).unwrap();
    assert!(model.evaluate(&train.features, &train.labels[1..]).is_err());
    assert!(model.evaluate(&[], &[]).is_err());
}

#[test]
fn gbt_params_fill_defaults_and_reject_unknown_fields() {
    let params: GbtParams = serde_json::from_str(r#"{"iterations": 10, "seed": 3}"#).unwrap();
    assert_eq!(
        params,
        GbtParams {
            iterations: 10,
            seed: 3,
            ..GbtParams::default()
        }
    );
    let typo = serde_json::from_str::<GbtParams>(r#"{"iteratons": 10}"#).unwrap_err();
    assert!(typo.to_string().contains("unknown field `iteratons`"));
}
