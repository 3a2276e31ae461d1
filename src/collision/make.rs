//! Making a layout's collision model end to end (docs/collision.md): the
//! settings of its pair data (with several presses, the background load
//! measured under a rule), the data, then the fitted model saved with its
//! metrics and reliability chart beside it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::data::{self, BackgroundLoad, Dataset, GenerationSettings};
use super::model::{fit_with_holdout, gbt_params, reliability_svg, FitReport};
use crate::agent_kind::BaselineKind;
use crate::facility::Layout;
use crate::scenario::{CollisionModelSettings, Scenario};
use crate::sim::Env;

/// Shifts of the background rule that measure a layout's press load.
pub const BACKGROUND_SHIFTS: u64 = 200;

/// The rule whose press load a pair's background presses carry.
pub const BACKGROUND_POLICY: BaselineKind = BaselineKind::GreedyHigh;

/// What making a collision model tells whoever shows its progress (the
/// command line words it and draws a bar).
pub trait ModelProgress: Sync {
    /// [`make_model`] begins the model of `layout`.
    fn making(&self, layout: &str);
    /// The press load of `layout`, of several presses, is measured.
    fn background_measured(&self, layout: &Layout, load: &BackgroundLoad);
    /// `total` pair simulations begin.
    fn generating(&self, total: u64);
    /// `pairs` more of them are done.
    fn simulated(&self, pairs: u64);
    /// All of them are done.
    fn generated(&self);
}

/// The generation settings of `layout`'s pair data with root seed `seed`;
/// with several presses, with the background load measured on
/// [`BACKGROUND_SHIFTS`] nominal shifts of the layout under
/// `background_rule`, which decides as [`BACKGROUND_POLICY`] does (the
/// rules are implemented in the `agent` layer, above this one).
pub fn generation_settings(
    scenario: &Scenario,
    layout: &Layout,
    model: &CollisionModelSettings,
    seed: u64,
    background_rule: impl FnMut(&Env) -> usize,
    progress: &dyn ModelProgress,
) -> anyhow::Result<GenerationSettings> {
    let mut settings = GenerationSettings::new(scenario, layout, model);
    settings.seed = seed;
    if layout.presses > 1 {
        let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
        let mut env = Env::new(Arc::new(layout.clone()), config);
        let load = BackgroundLoad::measure(
            &mut env,
            BACKGROUND_POLICY.name(),
            BACKGROUND_SHIFTS,
            seed,
            background_rule,
        )?;
        progress.background_measured(layout, &load);
        settings.background = Some(load);
    }
    Ok(settings)
}

/// The pair data of `settings`, reporting the simulations to `progress`.
pub fn generate(
    layout: &Layout,
    settings: &GenerationSettings,
    progress: &dyn ModelProgress,
) -> anyhow::Result<Dataset> {
    progress.generating(settings.repetitions);
    let data = data::generate(layout, settings, |pairs| progress.simulated(pairs))?;
    progress.generated();
    Ok(data)
}

/// Fits a model on `data`, writes it to `out` with its metrics JSON and
/// reliability SVG beside it.
pub fn fit_and_save(scenario: &Scenario, data: &Dataset, out: &Path) -> anyhow::Result<FitReport> {
    let settings = &scenario.file.collision.model;
    let (mut model, report) = fit_with_holdout(
        data,
        &gbt_params(settings, data.settings.seed),
        settings.holdout,
    )?;
    model.facility = Some(scenario.facility(&scenario.layout(&data.settings.layout)?));
    model.save(out)?;
    crate::io::write_atomic(
        &sibling(out, ".metrics.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    crate::io::write_atomic(
        &sibling(out, ".reliability.svg"),
        reliability_svg(&report)?.as_bytes(),
    )?;
    Ok(report)
}

/// Makes the collision model of `layout` at `out` from the scenario's
/// settings and seed: [`generation_settings`], the pair data (kept in
/// memory only), then [`fit_and_save`].
pub fn make_model(
    scenario: &Scenario,
    layout: &Layout,
    out: &Path,
    background_rule: impl FnMut(&Env) -> usize,
    progress: &dyn ModelProgress,
) -> anyhow::Result<FitReport> {
    progress.making(&layout.name);
    let settings = generation_settings(
        scenario,
        layout,
        &scenario.file.collision.model,
        scenario.file.seed,
        background_rule,
        progress,
    )?;
    let data = generate(layout, &settings, progress)?;
    fit_and_save(scenario, &data, out)
}

/// `cm-12b1p.json` → `cm-12b1p.metrics.json` / `cm-12b1p.reliability.svg`.
fn sibling(model: &Path, suffix: &str) -> PathBuf {
    let stem = model
        .file_stem()
        .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned());
    model.with_file_name(format!("{stem}{suffix}"))
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;

    /// Every report, in order, as text.
    #[derive(Default)]
    struct Recorded(Mutex<Vec<String>>);

    impl Recorded {
        fn push(&self, event: String) {
            self.0.lock().unwrap().push(event);
        }
    }

    impl ModelProgress for Recorded {
        fn making(&self, layout: &str) {
            self.push(format!("making {layout}"));
        }
        fn background_measured(&self, layout: &Layout, load: &BackgroundLoad) {
            self.push(format!("{} under {}", layout.name, load.policy));
        }
        fn generating(&self, total: u64) {
            self.push(format!("generating {total}"));
        }
        fn simulated(&self, pairs: u64) {
            self.push(format!("simulated {pairs}"));
        }
        fn generated(&self) {
            self.push("generated".into());
        }
    }

    /// Waits always: no container is emptied, so there is no press load.
    fn waiting(_: &Env) -> usize {
        0
    }

    #[test]
    fn one_press_needs_no_background_and_reports_every_pair() {
        let scenario = Scenario::embedded();
        let layout = scenario.layout("3b1p").unwrap();
        let mut model = scenario.file.collision.model.clone();
        model.repetitions = 40;
        let recorded = Recorded::default();
        let settings =
            generation_settings(&scenario, &layout, &model, 7, waiting, &recorded).unwrap();
        assert_eq!((settings.seed, settings.background.is_none()), (7, true));
        let data = generate(&layout, &settings, &recorded).unwrap();
        assert_eq!(data.rows(), 40);
        assert_eq!(
            *recorded.0.lock().unwrap(),
            ["generating 40", "simulated 40", "generated"]
        );
    }

    #[test]
    fn several_presses_measure_the_background_under_the_rule() {
        let scenario = Scenario::embedded();
        let layout = scenario.layout("4b2p").unwrap();
        let model = &scenario.file.collision.model;
        let recorded = Recorded::default();
        let error = generation_settings(&scenario, &layout, model, 1, waiting, &recorded)
            .expect_err("no press load under a rule that waits");
        assert_eq!(
            error.to_string(),
            format!("greedy-high emptied no container in {BACKGROUND_SHIFTS} shifts of 4b2p: no press load to measure")
        );
        let mut emptying = |env: &Env| usize::from(env.a_press_is_free());
        let settings =
            generation_settings(&scenario, &layout, model, 1, &mut emptying, &recorded).unwrap();
        let load = settings.background.expect("a background load");
        assert_eq!((load.policy.as_str(), load.shifts), ("greedy-high", 200));
        assert_eq!(*recorded.0.lock().unwrap(), ["4b2p under greedy-high"]);
    }

    #[test]
    fn the_metrics_and_the_chart_go_beside_the_model() {
        let model = Path::new("models/cm-12b1p.json");
        assert_eq!(
            sibling(model, ".metrics.json"),
            Path::new("models/cm-12b1p.metrics.json")
        );
        assert_eq!(
            sibling(model, ".reliability.svg"),
            Path::new("models/cm-12b1p.reliability.svg")
        );
    }
}
