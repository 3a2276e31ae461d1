//! Offline collision classifier: predicts whether a pair of containers will need the
//! shared baling press at the same time.
//!
//! Training uses forust-ml's gradient-boosted trees with the log-loss objective. The
//! simulator queries the model many times per decision step, so after training (or
//! loading) the trees are flattened into a compact, allocation-free forest whose
//! predictions equal forust's own to the last bit of the log-odds.

use anyhow::{bail, ensure, Context, Result};
use forust_ml::gradientbooster::ImportanceMethod;
use forust_ml::objective::ObjectiveType;
use forust_ml::sampler::SampleMethod;
use forust_ml::tree::Tree;
use forust_ml::{GradientBooster, Matrix};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Value of the `format` field of a saved model file.
pub const MODEL_FORMAT: &str = "bunkerlab-collision-model";
/// Version of the saved model file layout this build reads and writes.
pub const MODEL_VERSION: u64 = 1;

/// Number of equal-width probability bins in [`Evaluation::reliability`].
const RELIABILITY_BINS: usize = 10;
/// Probabilities are clamped this far from 0 and 1 so log-loss stays finite.
const LOG_LOSS_EPSILON: f64 = 1e-15;

/// Gradient-boosting hyper-parameters, read from scenario settings.
///
/// Missing fields take the [`Default`] values; unknown fields are rejected so a typo in
/// a scenario file is an error rather than a silently ignored setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GbtParams {
    /// Number of boosting rounds (trees).
    pub iterations: usize,
    /// Shrinkage applied to every leaf weight.
    pub learning_rate: f32,
    /// Maximum depth of each tree.
    pub max_depth: usize,
    /// Maximum number of leaves of each tree; `None` leaves only `max_depth` to limit it.
    pub max_leaves: Option<usize>,
    /// Minimum hessian sum (for log-loss: sum of p(1-p)) a leaf must hold.
    pub min_leaf_weight: f32,
    /// L2 regularisation of leaf weights.
    pub l2: f32,
    /// Minimum loss reduction required to split a node.
    pub gamma: f32,
    /// Share of rows sampled (without replacement, per tree) in (0, 1]; 1 disables sampling.
    pub subsample: f32,
    /// Share of features sampled per tree in (0, 1].
    pub colsample_bytree: f64,
    /// Seed for row and feature sampling.
    pub seed: u64,
    /// Number of histogram bins per feature.
    pub nbins: u16,
    /// Threads used for fitting; `None` uses rayon's global pool (one per core).
    pub num_threads: Option<usize>,
}

impl Default for GbtParams {
    fn default() -> Self {
        Self {
            // Small trees and few of them: every tree costs prediction time in the simulator.
            iterations: 40,
            learning_rate: 0.3,
            max_depth: 5,
            max_leaves: None,
            min_leaf_weight: 1.0,
            l2: 1.0,
            gamma: 0.0,
            subsample: 1.0,
            colsample_bytree: 1.0,
            seed: 0,
            nbins: 256,
            num_threads: None,
        }
    }
}

impl GbtParams {
    /// Checks the ranges forust does not check itself (it accepts e.g. zero trees).
    fn validate(&self) -> Result<()> {
        ensure!(self.iterations >= 1, "iterations must be at least 1");
        ensure!(self.max_depth >= 1, "max_depth must be at least 1");
        ensure!(
            self.max_leaves.is_none_or(|leaves| leaves >= 2),
            "max_leaves must be at least 2"
        );
        ensure!(
            self.learning_rate.is_finite() && self.learning_rate > 0.0,
            "learning_rate must be positive, got {}",
            self.learning_rate
        );
        ensure!(
            self.subsample > 0.0 && self.subsample <= 1.0,
            "subsample must be in (0, 1], got {}",
            self.subsample
        );
        ensure!(
            self.colsample_bytree > 0.0 && self.colsample_bytree <= 1.0,
            "colsample_bytree must be in (0, 1], got {}",
            self.colsample_bytree
        );
        ensure!(self.nbins >= 2, "nbins must be at least 2");
        ensure!(
            self.num_threads != Some(0),
            "num_threads must be at least 1 (or absent for all cores)"
        );
        for (name, value) in [
            ("min_leaf_weight", self.min_leaf_weight),
            ("l2", self.l2),
            ("gamma", self.gamma),
        ] {
            ensure!(
                value.is_finite() && value >= 0.0,
                "{name} must be finite and non-negative, got {value}"
            );
        }
        Ok(())
    }

    fn to_booster(&self) -> GradientBooster {
        // forust only samples rows when the sample method says so; `subsample` alone is ignored.
        let sample_method = if self.subsample < 1.0 {
            SampleMethod::Random
        } else {
            SampleMethod::None
        };
        GradientBooster::default()
            .set_objective_type(ObjectiveType::LogLoss)
            .set_iterations(self.iterations)
            .set_learning_rate(self.learning_rate)
            .set_max_depth(self.max_depth)
            .set_max_leaves(self.max_leaves.unwrap_or(usize::MAX))
            .set_min_leaf_weight(self.min_leaf_weight)
            .set_l2(self.l2)
            .set_gamma(self.gamma)
            .set_subsample(self.subsample)
            .set_sample_method(sample_method)
            .set_colsample_bytree(self.colsample_bytree)
            .set_seed(self.seed)
            .set_nbins(self.nbins)
            .set_num_threads(self.num_threads)
            .set_parallel(true)
            .set_tiled_histograms(true)
            .set_initialize_base_score(true)
            .set_missing(f64::NAN)
            .set_create_missing_branch(false)
    }
}

/// A trained collision classifier: the forust booster (kept for persistence and
/// feature importance) plus its flattened copy used for prediction.
pub struct Classifier {
    booster: GradientBooster,
    forest: FlatForest,
    n_features: usize,
}

impl std::fmt::Debug for Classifier {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Classifier")
            .field("n_features", &self.n_features)
            .field("trees", &self.forest.tree_count)
            .field("nodes", &self.forest.nodes.len())
            .field("base_score", &self.forest.base_score)
            .finish()
    }
}

/// Trains a classifier on row-major `features` (`rows × n_features`) and 0/1 `labels`.
///
/// NaN feature values are treated as missing; infinite values are rejected. Both
/// classes must be present.
pub fn fit(
    features: &[f32],
    labels: &[f32],
    n_features: usize,
    params: &GbtParams,
) -> Result<Classifier> {
    params.validate().context("invalid GBT parameters")?;
    let rows = check_dataset(features, labels, n_features)?;
    let positives = labels.iter().filter(|&&label| label == 1.0).count();
    ensure!(
        positives > 0 && positives < rows,
        "training labels contain only one class ({positives} positives in {rows} rows)"
    );
    if let Some(position) = features.iter().position(|value| value.is_infinite()) {
        bail!(
            "feature {} of row {} is infinite; use NaN for missing values",
            position % n_features,
            position / n_features
        );
    }

    let columns = to_column_major_f64(features, rows, n_features);
    let matrix = Matrix::new(&columns, rows, n_features);
    let targets: Vec<f64> = labels.iter().map(|&label| f64::from(label)).collect();
    let sample_weights = vec![1.0; rows];
    let mut booster = params.to_booster();
    booster
        .fit(&matrix, &targets, &sample_weights, None)
        .context("forust failed to fit the booster")?;
    Classifier::from_booster(booster, n_features)
}

/// Checks shapes and labels, returning the number of rows.
fn check_dataset(features: &[f32], labels: &[f32], n_features: usize) -> Result<usize> {
    ensure!(n_features > 0, "n_features must be at least 1");
    ensure!(
        features.len().is_multiple_of(n_features),
        "features has {} values, not a multiple of n_features = {n_features}",
        features.len()
    );
    let rows = features.len() / n_features;
    ensure!(
        labels.len() == rows,
        "{} labels for {rows} feature rows",
        labels.len()
    );
    ensure!(rows > 0, "the dataset has no rows");
    if let Some(row) = labels.iter().position(|&l| l != 0.0 && l != 1.0) {
        bail!("label of row {row} is {}, expected 0 or 1", labels[row]);
    }
    Ok(rows)
}

fn to_column_major_f64(features: &[f32], rows: usize, n_features: usize) -> Vec<f64> {
    let mut columns = vec![0.0; features.len()];
    for (row, values) in features.chunks_exact(n_features).enumerate() {
        for (feature, &value) in values.iter().enumerate() {
            columns[feature * rows + row] = f64::from(value);
        }
    }
    columns
}

impl Classifier {
    fn from_booster(booster: GradientBooster, n_features: usize) -> Result<Self> {
        let forest = FlatForest::from_booster(&booster, n_features)?;
        Ok(Self {
            booster,
            forest,
            n_features,
        })
    }

    /// Number of features each row must have.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Probability that the pair collides, for one row of `n_features` values
    /// (NaN = missing). Allocation-free.
    ///
    /// # Panics
    /// If `row.len() != self.n_features()`.
    #[inline]
    pub fn predict_proba_one(&self, row: &[f32]) -> f32 {
        assert_eq!(row.len(), self.n_features, "row length != n_features");
        sigmoid(self.forest.log_odds(row))
    }

    /// Writes one probability per row of the row-major `rows` into `out`.
    ///
    /// # Panics
    /// If `rows.len() != out.len() * self.n_features()`.
    pub fn predict_proba_batch(&self, rows: &[f32], out: &mut [f32]) {
        assert_eq!(
            rows.len(),
            out.len() * self.n_features,
            "rows.len() != out.len() * n_features"
        );
        for (row, probability) in rows.chunks_exact(self.n_features).zip(out.iter_mut()) {
            *probability = sigmoid(self.forest.log_odds(row));
        }
    }

    /// Scores the classifier on row-major `features` and 0/1 `labels`.
    pub fn evaluate(&self, features: &[f32], labels: &[f32]) -> Result<Evaluation> {
        let rows = check_dataset(features, labels, self.n_features)?;
        let mut probabilities = vec![0.0; rows];
        self.predict_proba_batch(features, &mut probabilities);
        Ok(Evaluation {
            auc: roc_auc(&probabilities, labels),
            brier: brier_score(&probabilities, labels),
            log_loss: log_loss(&probabilities, labels),
            base_rate: labels.iter().map(|&l| f64::from(l)).sum::<f64>() / rows as f64,
            rows,
            reliability: reliability_bins(&probabilities, labels),
        })
    }

    /// Share of the total split gain earned by each feature, summing to 1 (all zeros
    /// if the model never splits), sorted from most to least important.
    pub fn feature_importance(&self, names: &[String]) -> Result<Vec<(String, f64)>> {
        ensure!(
            names.len() == self.n_features,
            "{} feature names for a model with {} features",
            names.len(),
            self.n_features
        );
        // Normalising ourselves: forust's own normalisation unwraps a float comparison.
        let gains = self
            .booster
            .calculate_feature_importance(ImportanceMethod::TotalGain, false);
        let per_feature: Vec<f64> = (0..self.n_features)
            .map(|feature| gains.get(&feature).map_or(0.0, |&gain| f64::from(gain)))
            .collect();
        let total: f64 = per_feature.iter().sum();
        let mut importance: Vec<(String, f64)> = names
            .iter()
            .cloned()
            .zip(per_feature)
            .map(|(name, gain)| (name, if total > 0.0 { gain / total } else { 0.0 }))
            .collect();
        importance.sort_by(|a, b| b.1.total_cmp(&a.1));
        Ok(importance)
    }

    /// Serialises the model and the caller's `meta` (feature names, generation
    /// settings, scenario hash, ...) as one JSON document.
    pub fn to_json(&self, meta: &Value) -> Result<String> {
        let booster_text = self
            .booster
            .json_dump()
            .context("forust failed to serialise the booster")?;
        let booster: Value =
            serde_json::from_str(&booster_text).context("forust produced invalid JSON")?;
        let file = ModelFile {
            format: MODEL_FORMAT.to_owned(),
            version: MODEL_VERSION,
            n_features: self.n_features,
            meta: meta.clone(),
            booster,
        };
        serde_json::to_string(&file).context("failed to serialise the model file")
    }

    /// Loads a model written by [`Classifier::to_json`], returning it with its `meta`.
    ///
    /// Every structural property the predictor relies on is validated, so a corrupted
    /// file yields an error rather than a panic or a wrong model.
    pub fn from_json(text: &str) -> Result<(Classifier, Value)> {
        let document: Value = serde_json::from_str(text)
            .context("collision model file is not valid JSON (truncated or corrupted?)")?;
        let Value::Object(fields) = &document else {
            bail!(
                "collision model file must be a JSON object, found {}",
                json_type_name(&document)
            );
        };
        match fields.get("format") {
            Some(Value::String(format)) if format == MODEL_FORMAT => {}
            Some(other) => bail!("model file format is {other}, expected \"{MODEL_FORMAT}\""),
            None => bail!("model file has no \"format\" field; not a {MODEL_FORMAT} file"),
        }
        match fields.get("version").and_then(Value::as_u64) {
            Some(MODEL_VERSION) => {}
            _ => bail!(
                "unsupported model file version {}; this build reads version {MODEL_VERSION}",
                fields.get("version").unwrap_or(&Value::Null)
            ),
        }
        let file: ModelFile =
            serde_json::from_value(document).context("malformed collision model file")?;
        ensure!(file.n_features > 0, "model file declares n_features = 0");

        let booster_text = match file.booster {
            Value::String(text) => text,
            object @ Value::Object(_) => object.to_string(),
            other => bail!(
                "\"booster\" must be a forust model object or string, found {}",
                json_type_name(&other)
            ),
        };
        let booster = GradientBooster::from_json(&booster_text)
            .context("\"booster\" is not a valid forust model")?;
        let classifier = Classifier::from_booster(booster, file.n_features)
            .context("\"booster\" holds an unusable model")?;
        Ok((classifier, file.meta))
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u64,
    n_features: usize,
    meta: Value,
    booster: Value,
}

fn json_type_name(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[inline]
fn sigmoid(log_odds: f64) -> f32 {
    (1.0 / (1.0 + (-log_odds).exp())) as f32
}

/// Bit of `FlatNode::feature_and_missing` set when missing values go left.
const MISSING_LEFT_FLAG: u32 = 1 << 31;

/// One tree node, in depth-first order so a split's left child directly follows it.
///
/// A leaf has a NaN threshold and is its own right child: every row "goes right" and
/// stays put, so all rows take the same number of steps through a tree. The walk
/// then has no data-dependent branches, which is what makes it fast.
#[derive(Debug, Clone, Copy)]
struct FlatNode {
    /// The smallest f32 not below forust's f64 split value, so that for every f32 `x`,
    /// `x < threshold` exactly when forust's `f64::from(x) < split_value`; NaN for a leaf.
    threshold: f32,
    /// Split feature, with `MISSING_LEFT_FLAG` when NaN goes to the left child.
    feature_and_missing: u32,
    /// Index of the right child in `FlatForest::nodes`.
    right: u32,
}

/// Trees walked side by side: their walks are independent, so the CPU overlaps
/// their memory loads instead of waiting on one chain of loads at a time.
const TREES_PER_GROUP: usize = 8;

/// Index of the zero-weight leaf that pads the last group.
const PADDING_LEAF: u32 = 0;

#[derive(Debug, Clone, Copy)]
struct TreeGroup {
    roots: [u32; TREES_PER_GROUP],
    /// Depth of the deepest leaf in the group: the number of steps every walk takes.
    depth: u32,
}

/// The booster's prediction trees, flattened into one contiguous node array.
#[derive(Debug)]
struct FlatForest {
    base_score: f64,
    tree_count: usize,
    groups: Vec<TreeGroup>,
    nodes: Vec<FlatNode>,
    /// Leaf weight by node index (0 for splits); kept apart so the walk touches less memory.
    leaf_weights: Vec<f32>,
}

impl FlatForest {
    fn from_booster(booster: &GradientBooster, n_features: usize) -> Result<Self> {
        ensure!(
            matches!(booster.objective_type, ObjectiveType::LogLoss),
            "objective is {:?}, expected LogLoss",
            booster.objective_type
        );
        // With any other missing marker forust panics on NaN inputs, and the predictor
        // here routes NaN to the missing branch.
        ensure!(
            booster.missing.is_nan(),
            "booster treats {} as missing, expected NaN",
            booster.missing
        );
        ensure!(
            booster.base_score.is_finite(),
            "base score {} is not finite",
            booster.base_score
        );
        ensure!(
            u32::try_from(n_features).is_ok_and(|n| n & MISSING_LEFT_FLAG == 0),
            "n_features = {n_features} is too large"
        );
        // forust predicts with the first `prediction_iteration` trees (set by early stopping).
        let tree_count = booster.prediction_iteration.unwrap_or(booster.trees.len());
        ensure!(
            tree_count <= booster.trees.len(),
            "prediction_iteration {tree_count} exceeds the {} trees stored",
            booster.trees.len()
        );
        let mut forest = FlatForest {
            base_score: booster.base_score,
            tree_count,
            groups: Vec::with_capacity(tree_count.div_ceil(TREES_PER_GROUP)),
            nodes: Vec::new(),
            leaf_weights: Vec::new(),
        };
        forest.push_leaf(0.0);
        for (group_index, trees) in booster.trees[..tree_count]
            .chunks(TREES_PER_GROUP)
            .enumerate()
        {
            let mut group = TreeGroup {
                roots: [PADDING_LEAF; TREES_PER_GROUP],
                depth: 0,
            };
            for (slot, tree) in trees.iter().enumerate() {
                let (root, depth) = forest
                    .push_tree(tree, n_features)
                    .with_context(|| format!("tree {}", group_index * TREES_PER_GROUP + slot))?;
                group.roots[slot] = root;
                group.depth = group.depth.max(depth);
            }
            forest.groups.push(group);
        }
        Ok(forest)
    }

    fn next_index(&self) -> Result<u32> {
        u32::try_from(self.nodes.len()).context("forest has more than 2^32 nodes")
    }

    fn push_leaf(&mut self, weight: f32) {
        let itself = self.nodes.len() as u32;
        self.nodes.push(FlatNode {
            threshold: f32::NAN,
            feature_and_missing: 0,
            right: itself,
        });
        self.leaf_weights.push(weight);
    }

    /// Appends a tree's nodes in depth-first order, validating its structure, and
    /// returns its root and depth.
    fn push_tree(&mut self, tree: &Tree, n_features: usize) -> Result<(u32, u32)> {
        let nodes = &tree.nodes;
        ensure!(!nodes.is_empty(), "tree has no nodes");
        let root = self.next_index()?;
        let mut depth = 0;
        // (forust node, its depth, flat split whose right child it is)
        let mut pending: Vec<(usize, u32, Option<usize>)> = vec![(0, 0, None)];
        let mut reached = vec![false; nodes.len()];
        while let Some((index, node_depth, right_of)) = pending.pop() {
            ensure!(!reached[index], "node {index} is reached twice; not a tree");
            reached[index] = true;
            let position = self.next_index()?;
            if let Some(parent) = right_of {
                self.nodes[parent].right = position;
            }
            depth = depth.max(node_depth);
            let node = &nodes[index];
            if node.is_leaf {
                ensure!(
                    node.weight_value.is_finite(),
                    "leaf {index} has weight {}",
                    node.weight_value
                );
                self.push_leaf(node.weight_value);
                continue;
            }
            ensure!(
                node.split_feature < n_features,
                "node {index} splits on feature {} but the model has {n_features} features",
                node.split_feature
            );
            ensure!(
                !node.split_value.is_nan(),
                "node {index} has a NaN split value"
            );
            ensure!(
                node.missing_node == node.left_child || node.missing_node == node.right_child,
                "node {index} has a separate missing branch, which is not supported"
            );
            for child in [node.left_child, node.right_child] {
                // forust creates children after their parent; requiring it rules out cycles.
                ensure!(
                    child > index && child < nodes.len(),
                    "node {index} has child {child} outside {}..{}",
                    index + 1,
                    nodes.len()
                );
            }
            let missing_flag = if node.missing_node == node.left_child {
                MISSING_LEFT_FLAG
            } else {
                0
            };
            self.nodes.push(FlatNode {
                threshold: f32_threshold(node.split_value),
                feature_and_missing: node.split_feature as u32 | missing_flag,
                right: position,
            });
            self.leaf_weights.push(0.0);
            // Popped left first, so the left child lands right after its parent.
            pending.push((node.right_child, node_depth + 1, Some(position as usize)));
            pending.push((node.left_child, node_depth + 1, None));
        }
        Ok((root, depth))
    }

    /// Sum of the base score and every tree's leaf weight, added in forust's order
    /// (padding leaves add +0.0, which leaves the sum unchanged).
    #[inline]
    fn log_odds(&self, row: &[f32]) -> f64 {
        // One check per row spares rows without missing values a NaN test per node.
        if row.iter().any(|value| value.is_nan()) {
            self.sum_leaves::<true>(row)
        } else {
            self.sum_leaves::<false>(row)
        }
    }

    #[inline(always)]
    fn sum_leaves<const ROW_HAS_NAN: bool>(&self, row: &[f32]) -> f64 {
        let mut score = self.base_score;
        for group in &self.groups {
            let mut positions = group.roots.map(|root| root as usize);
            for _ in 0..group.depth {
                for position in &mut positions {
                    *position = self.step::<ROW_HAS_NAN>(*position, row);
                }
            }
            for position in positions {
                score += f64::from(self.leaf_weights[position]);
            }
        }
        score
    }

    /// The child of node `position` that `row` goes to; a leaf returns itself.
    #[inline(always)]
    fn step<const ROW_HAS_NAN: bool>(&self, position: usize, row: &[f32]) -> usize {
        let node = &self.nodes[position];
        let value = row[(node.feature_and_missing & !MISSING_LEFT_FLAG) as usize];
        let mut go_left = value < node.threshold;
        if ROW_HAS_NAN {
            // Non-short-circuit operators keep this branch-free.
            go_left |= value.is_nan() & (node.feature_and_missing & MISSING_LEFT_FLAG != 0);
        }
        // The direction is data-dependent, so a branch would be mispredicted half the time.
        std::hint::select_unpredictable(go_left, position + 1, node.right as usize)
    }
}

/// The f32 threshold equivalent to comparing `f64::from(x) < split_value`.
fn f32_threshold(split_value: f64) -> f32 {
    let nearest = split_value as f32;
    if f64::from(nearest) < split_value {
        nearest.next_up()
    } else {
        nearest
    }
}

/// Held-out quality of a classifier.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Exact ROC AUC (Mann–Whitney, ties count half); `None` if only one class is present.
    pub auc: Option<f64>,
    /// Mean squared error of the probabilities.
    pub brier: f64,
    /// Mean negative log-likelihood, probabilities clamped to [1e-15, 1 - 1e-15].
    pub log_loss: f64,
    /// Share of positive labels.
    pub base_rate: f64,
    /// Number of rows evaluated.
    pub rows: usize,
    /// Calibration over 10 equal-width probability bins covering [0, 1].
    pub reliability: Vec<ReliabilityBin>,
}

/// One calibration bin: predictions in `[lo, hi)` (the last bin includes 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReliabilityBin {
    /// Lower edge of the bin.
    pub lo: f64,
    /// Upper edge of the bin.
    pub hi: f64,
    /// Number of predictions in the bin.
    pub count: usize,
    /// Mean predicted probability in the bin; `None` if the bin is empty.
    pub mean_predicted: Option<f64>,
    /// Share of positive labels in the bin; `None` if the bin is empty.
    pub observed_rate: Option<f64>,
}

/// Exact ROC AUC: the probability that a random positive outscores a random negative,
/// with tied scores counting one half.
fn roc_auc(scores: &[f32], labels: &[f32]) -> Option<f64> {
    let mut pairs: Vec<(f32, bool)> = scores
        .iter()
        .zip(labels)
        .map(|(&score, &label)| (score, label == 1.0))
        .collect();
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut negatives_below = 0u64;
    let mut winning_pairs = 0.0f64;
    for tie_group in pairs.chunk_by(|a, b| a.0 == b.0) {
        let positives = tie_group.iter().filter(|(_, positive)| *positive).count() as u64;
        let negatives = tie_group.len() as u64 - positives;
        winning_pairs += positives as f64 * (negatives_below as f64 + 0.5 * negatives as f64);
        negatives_below += negatives;
    }
    let positives = (pairs.len() as u64 - negatives_below) as f64;
    let negatives = negatives_below as f64;
    (positives > 0.0 && negatives > 0.0).then(|| winning_pairs / (positives * negatives))
}

fn brier_score(probabilities: &[f32], labels: &[f32]) -> f64 {
    let total: f64 = probabilities
        .iter()
        .zip(labels)
        .map(|(&p, &label)| (f64::from(p) - f64::from(label)).powi(2))
        .sum();
    total / probabilities.len() as f64
}

fn log_loss(probabilities: &[f32], labels: &[f32]) -> f64 {
    let total: f64 = probabilities
        .iter()
        .zip(labels)
        .map(|(&p, &label)| {
            let p = f64::from(p).clamp(LOG_LOSS_EPSILON, 1.0 - LOG_LOSS_EPSILON);
            if label == 1.0 {
                -p.ln()
            } else {
                -(1.0 - p).ln()
            }
        })
        .sum();
    total / probabilities.len() as f64
}

fn reliability_bins(probabilities: &[f32], labels: &[f32]) -> Vec<ReliabilityBin> {
    let mut counts = [0usize; RELIABILITY_BINS];
    let mut predicted_sums = [0.0f64; RELIABILITY_BINS];
    let mut positive_counts = [0usize; RELIABILITY_BINS];
    for (&p, &label) in probabilities.iter().zip(labels) {
        let bin = ((p * RELIABILITY_BINS as f32) as usize).min(RELIABILITY_BINS - 1);
        counts[bin] += 1;
        predicted_sums[bin] += f64::from(p);
        positive_counts[bin] += usize::from(label == 1.0);
    }
    (0..RELIABILITY_BINS)
        .map(|bin| {
            let count = counts[bin];
            let share = |total: f64| (count > 0).then(|| total / count as f64);
            ReliabilityBin {
                lo: bin as f64 / RELIABILITY_BINS as f64,
                hi: (bin + 1) as f64 / RELIABILITY_BINS as f64,
                count,
                mean_predicted: share(predicted_sums[bin]),
                observed_rate: share(positive_counts[bin] as f64),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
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
        let mut document: Value =
            serde_json::from_str(&model.to_json(&Value::Null).unwrap()).unwrap();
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
            error(fit(&train.features, &train.labels, N_FEATURES, &no_trees))
                .contains("iterations")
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
}
