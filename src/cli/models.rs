use std::path::PathBuf;
use std::sync::Arc;

use crate::agent_kind::LearnedAgent;
use crate::collision::CollisionModel;
use crate::facility::Layout;
use crate::ppo::artifacts::{policy_dir, SeedFiles};
use crate::ppo::comparison::LayoutComparison;
use crate::sweep::run::collision_model_path;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Where the trained policies live (default: models/ for a study of
    /// the shipped roster, models/<scenario name>/ for any other).
    #[arg(long)]
    models: Option<PathBuf>,
    /// Record the scenario's facility in seeds and collision models that
    /// record none (made before models recorded theirs): a seed when it
    /// was trained with the scenario's settings (which cover the roster),
    /// a collision model when its layout, containers, presses and step are
    /// the scenario's; then tabulate as usual.
    #[arg(long)]
    record_facility: bool,
    /// Record the digest of each seed's weights in a sidecar that has none
    /// (seeds saved before digests existed), after checking the weights
    /// load; then tabulate as usual.
    #[arg(long)]
    record_digests: bool,
    /// Rewrite each seed's plain `seedK.log.csv` (seeds saved before logs
    /// were compressed) as `seedK.log.csv.gz`; then tabulate as usual.
    #[arg(long)]
    compress_logs: bool,
}

/// Prints, per layout, the best, median and worst seed of each learned
/// agent next to the rule-based agents on the same evaluation episodes the
/// seeds were scored on; then the convergence table, and writes
/// `<models>/<layout>/convergence.svg`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let config = Arc::new(scenario.env_config(&scenario.variant(None)?));
    let models = args
        .models
        .clone()
        .unwrap_or_else(|| scenario.default_models_dir());
    crate::io::refuse_file_as_folder("--models", &models, "<layout>/<agent>/seedK.json, …")?;
    if args.record_digests {
        let recorded = for_each_seed(&scenario, &models, |files, _| files.record_digest())?;
        eprintln!("recorded the weights digest of {recorded} seeds");
    }
    if args.compress_logs {
        let compressed = for_each_seed(&scenario, &models, |files, _| files.compress_log())?;
        eprintln!("compressed the training logs of {compressed} seeds");
    }
    if args.record_facility {
        let seeds = for_each_seed(&scenario, &models, |files, layout| {
            files.record_facility(&scenario, layout)
        })?;
        let mut collision_models = 0;
        for layout in &scenario.layouts {
            let path = collision_model_path(&models, &layout.name);
            if path.is_file() {
                collision_models += usize::from(CollisionModel::record_facility(
                    &path,
                    &scenario.facility(layout),
                )?);
            }
        }
        eprintln!("recorded the facility of {seeds} seeds and {collision_models} collision models");
    }
    let comparisons = scenario
        .layouts
        .iter()
        .map(|layout| LayoutComparison::compute(&scenario, config.clone(), layout, &models))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let found_none = comparisons
        .iter()
        .all(|c| c.without_seeds.len() == LearnedAgent::ALL.len());
    if found_none {
        eprintln!(
            "warning: {}: found no trained seeds of any learned agent for the layouts of {} (they would be <layout>/<agent>/seed0.json, … there): the tables show the rule-based agents only; train them with `bunkerlab train`, or name their folder with --models",
            models.display(),
            scenario.source
        );
    }
    let mut out = String::new();
    for (layout, comparison) in scenario.layouts.iter().zip(&comparisons) {
        out.push_str(&comparison.markdown()?);
        for note in &comparison.notes {
            eprintln!("warning: {}: {note}", layout.name);
        }
        for (agent, dir) in comparison.without_seeds.iter().filter(|_| !found_none) {
            eprintln!(
                "warning: {}: no finished seed of {} in {}: it is not in the table",
                layout.name,
                agent.name(),
                dir.display()
            );
        }
        if let Some(svg) = comparison.convergence_svg()? {
            let path = models.join(&layout.name).join("convergence.svg");
            crate::io::write_atomic(&path, svg.as_bytes())?;
            out.push_str(&format!("\nChart: `{}`.\n", path.display()));
        }
    }
    print!("{out}");
    Ok(())
}

/// Runs `upgrade` on seeds 0, 1, … of every learned agent on every layout
/// of the scenario, up to the first seed without a sidecar; how many it
/// changed.
fn for_each_seed(
    scenario: &crate::scenario::Scenario,
    models: &std::path::Path,
    upgrade: impl Fn(&SeedFiles, &Layout) -> anyhow::Result<bool>,
) -> anyhow::Result<usize> {
    let mut changed = 0;
    for layout in &scenario.layouts {
        for agent in LearnedAgent::ALL {
            let dir = policy_dir(models, &layout.name, agent);
            for seed in 0.. {
                let files = SeedFiles::new(&dir, seed);
                if !files.meta.exists() {
                    break;
                }
                changed += usize::from(upgrade(&files, layout)?);
            }
        }
    }
    Ok(changed)
}
