//! A fitted pairwise collision model on disk: the classifier plus how its
//! data were made, checked on load so that a model never meets features it
//! was not trained on.

use std::path::Path;
use std::time::Instant;

use anyhow::{ensure, Context};
use serde::Serialize;

use super::classifier::{fit, Classifier, ClassifierQuality, GbtParams};
use super::data::{Dataset, GenerationSettings};
use super::features::{FeatureSet, MAX_FEATURES};
use super::PairRisk;
use crate::facility::{FacilityRecord, ModelKind};
use crate::render::chart::{lines, LineSeries};
use crate::scenario::CollisionModelSettings;

/// A classifier and the generation settings of its training data.
#[derive(Debug)]
pub struct CollisionModel {
    pub classifier: Classifier,
    pub generation: GenerationSettings,
    /// The facility its pair data simulated (absent in models made before
    /// models recorded it: refused by [`CollisionModel::load_for`]).
    pub facility: Option<FacilityRecord>,
}

/// The key of the facility record in the model file's metadata, beside the
/// generation settings.
const FACILITY_KEY: &str = "facility";

impl PairRisk for CollisionModel {
    fn probability(&self, features: &[f32]) -> f32 {
        self.classifier.predict_proba_one(features)
    }

    fn features(&self) -> FeatureSet {
        self.generation.feature_set()
    }
}

/// What `collision fit` reports beside the model.
#[derive(Debug, Serialize)]
pub struct FitReport {
    pub layout: String,
    pub training_rows: usize,
    pub holdout_rows: usize,
    pub fit_seconds: f64,
    pub holdout: ClassifierQuality,
    pub feature_importance: Vec<(String, f64)>,
    pub generation: GenerationSettings,
}

/// The boosted-tree settings of a scenario.
pub fn gbt_params(settings: &CollisionModelSettings, seed: u64) -> GbtParams {
    GbtParams {
        iterations: settings.iterations,
        learning_rate: settings.learning_rate as f32,
        max_depth: settings.max_depth,
        seed,
        ..GbtParams::default()
    }
}

/// Fits on all but the last `holdout` share of the rows and evaluates on
/// those. Repetitions are independent draws, so the last rows are as random
/// a sample as any.
pub fn fit_with_holdout(
    data: &Dataset,
    params: &GbtParams,
    holdout: f64,
) -> anyhow::Result<(CollisionModel, FitReport)> {
    let rows = data.rows();
    let held = ((rows as f64) * holdout).round() as usize;
    ensure!(
        held >= 1 && held < rows,
        "holdout {holdout} of {rows} rows leaves no training or no evaluation rows"
    );
    let train_rows = rows - held;
    let n = data.settings.feature_count();
    let labels: Vec<f32> = data.labels.iter().map(|&l| f32::from(l)).collect();
    let start = Instant::now();
    let classifier = fit(
        &data.features[..train_rows * n],
        &labels[..train_rows],
        n,
        params,
    )?;
    let fit_seconds = start.elapsed().as_secs_f64();
    let holdout = classifier.evaluate(&data.features[train_rows * n..], &labels[train_rows..])?;
    let feature_importance = classifier.feature_importance(&data.settings.features)?;
    let report = FitReport {
        layout: data.settings.layout.clone(),
        training_rows: train_rows,
        holdout_rows: held,
        fit_seconds,
        holdout,
        feature_importance,
        generation: data.settings.clone(),
    };
    Ok((
        CollisionModel {
            classifier,
            generation: data.settings.clone(),
            facility: None,
        },
        report,
    ))
}

impl CollisionModel {
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let mut meta = serde_json::to_value(&self.generation)?;
        if let (Some(facility), Some(fields)) = (&self.facility, meta.as_object_mut()) {
            fields.insert(FACILITY_KEY.into(), serde_json::to_value(facility)?);
        }
        crate::io::write_atomic(path, self.classifier.to_json(&meta)?.as_bytes())
    }

    /// Records `facility` in a model file that records none (made before
    /// models recorded theirs), when the model's layout, containers,
    /// presses and step are the facility's; `false` when it already
    /// records one or was made for something else.
    pub fn record_facility(path: &Path, facility: &FacilityRecord) -> anyhow::Result<bool> {
        let mut model = Self::load(path)?;
        if model.facility.is_some()
            || !model.is_of_layout(facility)
            || model.generation.dt != facility.dt_s
        {
            return Ok(false);
        }
        model.facility = Some(facility.clone());
        model.save(path)?;
        Ok(true)
    }

    /// Whether the model's pair data were generated for the layout of
    /// `facility`: its name, its containers by name, its presses.
    fn is_of_layout(&self, facility: &FacilityRecord) -> bool {
        let g = &self.generation;
        g.layout == facility.layout
            && g.presses == facility.presses
            && g.containers
                .iter()
                .eq(facility.containers.iter().map(|k| &k.name))
    }

    /// Loads the model to run `facility`, refusing one made for another
    /// layout (by name or by containers) or another facility, or recording
    /// none.
    pub fn load_for(path: &Path, facility: &FacilityRecord) -> anyhow::Result<Self> {
        let model = Self::load(path)?;
        let layout = &facility.layout;
        let containers: Vec<&str> = facility
            .containers
            .iter()
            .map(|k| k.name.as_str())
            .collect();
        ensure!(
            model.is_of_layout(facility),
            "{}: a collision model of layout {} (containers {}; {} press(es)), not of {} (containers {}; {} press(es)): fit one for {} with `bunkerlab collision generate --layout {}` and `bunkerlab collision fit`",
            path.display(),
            model.generation.layout,
            model.generation.containers.join(", "),
            model.generation.presses,
            layout,
            containers.join(", "),
            facility.presses,
            layout,
            layout
        );
        if let Some(why) =
            FacilityRecord::refusal(model.facility.as_ref(), facility, ModelKind::CollisionModel)
        {
            anyhow::bail!("{} is refused: {why}", path.display());
        }
        Ok(model)
    }

    /// Loads a model, refusing one whose recorded features are not the ones
    /// this build computes.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = crate::io::read_bounded_text(path, crate::limits::MAX_MODEL_BYTES)?;
        let what = || format!("{}: not a usable collision model", path.display());
        let (classifier, meta) = Classifier::from_json(&text).with_context(what)?;
        let facility = meta
            .get(FACILITY_KEY)
            .map(|record| serde_json::from_value::<FacilityRecord>(record.clone()))
            .transpose()
            .context("its facility record is malformed")
            .with_context(what)?;
        let generation: GenerationSettings = serde_json::from_value(meta)
            .context("its metadata lacks the generation settings (a model made before models recorded their containers: refit it with `bunkerlab collision fit`)")
            .with_context(what)?;
        let expected = generation.feature_set().names();
        ensure!(
            generation.features == expected,
            "{}: the model's features {:?} differ from this version's {:?}; regenerate it with `bunkerlab collision generate` and `bunkerlab collision fit`",
            path.display(),
            generation.features,
            expected
        );
        ensure!(
            classifier.n_features() == expected.len() && expected.len() <= MAX_FEATURES,
            "{}: the classifier takes {} features, its metadata names {}",
            path.display(),
            classifier.n_features(),
            expected.len()
        );
        Ok(Self {
            classifier,
            generation,
            facility,
        })
    }
}

/// The reliability curve: observed collision rate against predicted
/// probability, per bin, with the diagonal of perfect calibration.
pub fn reliability_svg(report: &FitReport) -> anyhow::Result<String> {
    let points = report
        .holdout
        .reliability
        .iter()
        .filter_map(|bin| Some((bin.mean_predicted?, bin.observed_rate?)))
        .collect();
    lines(
        &format!(
            "Collision model {}: reliability on {} held-out rows",
            report.layout, report.holdout_rows
        ),
        "predicted collision probability",
        "observed collision rate",
        &[
            LineSeries {
                name: "model".into(),
                points,
                err: None,
            },
            LineSeries {
                name: "perfect calibration".into(),
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                err: None,
            },
        ],
        &[],
    )
}
