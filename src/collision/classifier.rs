//! Offline collision classifier: predicts whether a pair of containers will need a
//! press while every press is busy (docs/collision.md, "Several presses").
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

/// Number of equal-width probability bins in [`ClassifierQuality::reliability`].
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

    /// The forust booster the prediction forest was flattened from, for comparing
    /// the two (`cargo bench --bench collision_fit`).
    pub fn booster(&self) -> &GradientBooster {
        &self.booster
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
    pub fn evaluate(&self, features: &[f32], labels: &[f32]) -> Result<ClassifierQuality> {
        let rows = check_dataset(features, labels, self.n_features)?;
        let mut probabilities = vec![0.0; rows];
        self.predict_proba_batch(features, &mut probabilities);
        Ok(ClassifierQuality {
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
        ensure!(
            (1..=crate::limits::MAX_TREES).contains(&tree_count),
            "{tree_count} trees: a model predicts with 1 to {} (one without trees predicts the base rate for every pair)",
            crate::limits::MAX_TREES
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
pub struct ClassifierQuality {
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
mod tests;
