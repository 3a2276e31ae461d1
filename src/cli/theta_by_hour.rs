//! `bunkerlab theta-by-hour`: tune one override threshold per block of
//! hours against the best constant θ and judge both on shared fresh shifts
//! (docs/theta-by-hour.md).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;

use crate::agent_kind::{LearnedAgent, SweepAgent};
use crate::collision::CollisionModel;
use crate::limits;
use crate::ppo::artifacts::{load_policy, policy_dir};
use crate::progress::Bars;
use crate::report::theta_hour_files;
use crate::scenario::{Scenario, DEFAULT_THETA_HOUR_PASSES};
use crate::sweep::run::collision_model_path;
use crate::sweep::theta_hour::{planned_shifts, theta_hour_study, StudyInputs, StudySettings};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Variant whose day the schedule follows (default: the scenario's first).
    #[arg(long)]
    variant: Option<String>,
    /// Comma-separated layouts (default: every layout of the scenario).
    #[arg(long)]
    layouts: Option<String>,
    /// An override agent: greedy-dual+cm, greedy-high+cm, ppo-cl+cm, mc-planner+cm.
    #[arg(long, default_value = "greedy-dual+cm")]
    agent: SweepAgent,
    /// The trained seed ppo-cl+cm runs (models/<layout>/ppo-cl/seedK.safetensors).
    #[arg(long, default_value_t = 0)]
    policy_seed: u64,
    /// Where the collision models (cm-<layout>.json) and trained policies
    /// are (default: as `sweep`, models/ or models/<scenario name>/).
    #[arg(long)]
    models: Option<PathBuf>,
    /// Output folder of the report (default: reports/theta-by-hour).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Root seed of the shifts (default: the scenario's; the tuning shifts
    /// are then the sweep's).
    #[arg(long)]
    seed: Option<u64>,
    /// Common tuning shifts (default: the scenario's sweep.race_budget).
    #[arg(long, value_name = "N")]
    tuning_shifts: Option<u64>,
    /// Evaluation shifts (default: the scenario's sizing.max_episodes).
    #[arg(long, value_name = "N")]
    shifts: Option<u64>,
    /// Passes of the coordinate descent over the blocks.
    #[arg(long, default_value_t = DEFAULT_THETA_HOUR_PASSES)]
    passes: usize,
    /// Worker threads, 1 to 256 (default: one per core).
    #[arg(long, value_parser = crate::limits::parse_jobs)]
    jobs: Option<usize>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let started = Instant::now();
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let variant = scenario.variant(args.variant.as_deref())?;
    anyhow::ensure!(
        args.agent.uses_override(),
        "--agent {}: θ by hour needs an override agent (BASE+cm)",
        args.agent
    );
    let file = &scenario.file;
    let settings = StudySettings::with_defaults(
        file,
        args.seed,
        args.tuning_shifts,
        args.shifts,
        args.passes,
    );
    let max = limits::MAX_EPISODES;
    limits::check_flag("--tuning-shifts", settings.tuning_shifts, 1, max)?;
    limits::check_flag("--shifts", settings.evaluation_shifts, 1, max)?;
    limits::check_flag(
        "--passes",
        settings.passes as u64,
        1,
        limits::MAX_THETA_HOUR_PASSES as u64,
    )?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports/theta-by-hour"));
    crate::io::refuse_file_as_folder("--out", &out, "the report's folder")?;
    let models = args
        .models
        .clone()
        .unwrap_or_else(|| scenario.default_models_dir());
    let inputs = layout_inputs(&scenario, &args, &models)?;
    let blocks = scenario.theta_blocks(&variant);
    println!(
        "θ by hour: {} under variant {}, {} layout(s), blocks {blocks}; {} tuning and {} evaluation shifts",
        args.agent,
        variant.name,
        inputs.len(),
        settings.tuning_shifts,
        settings.evaluation_shifts
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()?;
    let bars = Bars::new(true);
    let grid = file.collision.theta_grid.len();
    let total = planned_shifts(&settings, blocks.len(), grid) * inputs.len() as u64;
    let overall = bars.overall(
        total,
        "{prefix} [{bar:40}] {pos}/{len} shifts, {elapsed} elapsed, ETA {eta}",
        "θ by hour",
    );
    let mut studies = Vec::new();
    for input in &inputs {
        let study = pool
            .install(|| theta_hour_study(&scenario, &variant, input, settings, &overall))
            .with_context(|| format!("on {}", input.layout.name))?;
        studies.push(study);
    }
    overall.finish_and_clear();
    let command = documented_command(&args, &scenario);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    for (name, text) in theta_hour_files(&studies, &scenario, &command, &models)? {
        crate::io::write_atomic(&out.join(name), text.as_bytes())?;
    }
    for st in &studies {
        println!(
            "{}: constant θ {} → schedule {:?}: {} ({})",
            st.layout,
            st.tuning.constant.thetas[0],
            st.tuning.schedule.thetas,
            st.verdict.words(),
            st.reason
        );
    }
    println!(
        "wrote {} in {:.1} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Every layout's model (and trained policy, for a learned base), each
/// missing one named with the command that makes it.
fn layout_inputs(
    scenario: &Scenario,
    args: &Args,
    models: &std::path::Path,
) -> anyhow::Result<Vec<StudyInputs>> {
    let names: Vec<String> = match &args.layouts {
        Some(list) => list.split(',').map(|s| s.trim().to_string()).collect(),
        None => scenario.layouts.iter().map(|l| l.name.clone()).collect(),
    };
    let flag = scenario.scenario_flag();
    names
        .iter()
        .map(|name| {
            let layout = Arc::new(scenario.layout(name)?);
            let facility = scenario.facility(&layout);
            let path = collision_model_path(models, name);
            anyhow::ensure!(
                path.is_file(),
                "no collision model {} for {name}: make it with `bunkerlab collision generate{flag} --layout {name} --out data/cm-{name}.bin && bunkerlab collision fit{flag} --data data/cm-{name}.bin --out {}`",
                path.display(),
                path.display()
            );
            let model = Arc::new(CollisionModel::load_for(&path, &facility)?);
            let trained = match args.agent.without_override().learned() {
                Some(learned @ LearnedAgent::PpoCl) | Some(learned @ LearnedAgent::NaivePpo) => {
                    let file = policy_dir(models, name, learned)
                        .join(format!("seed{}.safetensors", args.policy_seed));
                    let policy = load_policy(&file, &layout, &facility, false).with_context(|| {
                        format!("{} needs the trained policy {}", args.agent, file.display())
                    })?;
                    Some((policy, args.policy_seed))
                }
                None => None,
            };
            Ok(StudyInputs {
                layout,
                agent: args.agent,
                model,
                trained,
            })
        })
        .collect()
}

/// The command that makes this report, as its README gives it.
fn documented_command(args: &Args, scenario: &Scenario) -> String {
    let mut words = vec!["bunkerlab theta-by-hour".to_string()];
    if let Some(path) = &args.scenario {
        words.push(format!("--scenario {}", path.display()));
    }
    if let Some(variant) = &args.variant {
        words.push(format!("--variant {variant}"));
    }
    if let Some(layouts) = &args.layouts {
        words.push(format!("--layouts {layouts}"));
    }
    words.push(format!("--agent {}", args.agent));
    if args.agent.without_override().learned().is_some() {
        words.push(format!("--policy-seed {}", args.policy_seed));
    }
    if let Some(models) = &args.models {
        words.push(format!("--models {}", models.display()));
    }
    if let Some(seed) = args.seed.filter(|&s| s != scenario.file.seed) {
        words.push(format!("--seed {seed}"));
    }
    for (flag, value) in [
        ("--tuning-shifts", args.tuning_shifts),
        ("--shifts", args.shifts),
    ] {
        if let Some(value) = value {
            words.push(format!("{flag} {value}"));
        }
    }
    if args.passes != DEFAULT_THETA_HOUR_PASSES {
        words.push(format!("--passes {}", args.passes));
    }
    if let Some(out) = &args.out {
        words.push(format!("--out {}", out.display()));
    }
    words.join(" ")
}
