use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use serde_json::json;

use crate::agent::{
    Baseline, CollisionOverride, McPlanner, OverrideSettings, PlannerConfig, Policy,
};
use crate::agent_kind::BaselineKind;
use crate::collision::CollisionModel;
use crate::evaluate::Evaluation;
use crate::facility::{FacilityRecord, Layout};
use crate::limits;
use crate::metrics::{summarize_all, EpisodeMetrics, EpisodeSummaries};
use crate::ppo::artifacts::load_policy;
use crate::scenario::{RiskScore, Scenario};
use crate::sim::{Env, Step};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Layout name, e.g. 12b1p.
    #[arg(long)]
    layout: String,
    /// random, noop, greedy-high, greedy-dual, mc-planner (the online
    /// Monte Carlo planner of the scenario's `[planner]`), or a trained
    /// policy file (`models/12b1p/ppo-cl/seed3.safetensors`).
    #[arg(long)]
    policy: String,
    /// The policy mc-planner's rollouts follow after their first step: a
    /// rule or a trained policy file (default: the scenario's planner.base).
    #[arg(long, value_name = "POLICY")]
    planner_base: Option<String>,
    /// Sample a trained policy's actions instead of taking the most likely.
    #[arg(long)]
    sample: bool,
    #[arg(long, default_value_t = 400)]
    episodes: u64,
    /// Root seed of the episodes (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Initial volumes U(0, X) for every container, not clipped to the peaks.
    #[arg(long, value_name = "X")]
    init_max: Option<f64>,
    /// Fill-rate variant of the scenario (default: its first).
    #[arg(long)]
    variant: Option<String>,
    /// Wrap the policy in the collision-model override with this model file.
    #[arg(long = "override", value_name = "MODEL.json")]
    override_model: Option<PathBuf>,
    /// Override threshold θ in [0, 1] (default 0.5); 1 disables the override.
    #[arg(long, requires = "override_model")]
    theta: Option<f64>,
    /// How a candidate's pair risks combine (default: the scenario's).
    #[arg(long, value_enum, requires = "override_model")]
    risk: Option<RiskArg>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the first episode step by step as CSV.
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let layout = Arc::new(scenario.layout(&args.layout)?);
    let facility = scenario.facility(&layout);
    let variant = scenario.variant(args.variant.as_deref())?;
    let mut config = scenario.env_config(&variant);
    if let Some(max) = args.init_max {
        anyhow::ensure!(
            max.is_finite() && max >= 0.0,
            "--init-max {max}: must be a finite number >= 0"
        );
        config = config.with_init_max(max);
    }
    limits::check_flag("--episodes", args.episodes, 1, limits::MAX_EPISODES)?;
    if let Some(path) = &args.trace {
        crate::io::check_writable(path).context("in --trace")?;
    }
    anyhow::ensure!(
        args.planner_base.is_none() || args.policy == PLANNER,
        "--planner-base applies to --policy {PLANNER} only"
    );
    let mut policy = if args.policy == PLANNER {
        planner(
            &scenario,
            args.planner_base.as_deref(),
            &layout,
            args.sample,
        )?
    } else {
        make_policy(&args.policy, &layout, &facility, args.sample)?
    };
    if let Some(path) = &args.override_model {
        let settings = OverrideSettings::new(
            args.theta.unwrap_or(0.5),
            scenario.file.collision.delta,
            args.risk
                .map_or(scenario.file.collision.risk, RiskArg::into),
        )
        .context("in --theta")?;
        let model = CollisionModel::load_for(path, &facility)?;
        policy = Box::new(CollisionOverride::new(policy, Arc::new(model), settings));
    }
    let seed = args.seed.unwrap_or(scenario.file.seed);
    let evaluation = Evaluation {
        layout: layout.clone(),
        config: Arc::new(config),
        root_seed: seed,
        safety_margin: scenario.file.evaluation.safety_margin,
    };
    let episodes = evaluation.run(policy.as_ref(), 0..args.episodes);
    if let Some(path) = &args.trace {
        write_trace(path, &evaluation, policy.as_ref())
            .with_context(|| format!("writing trace {}", path.display()))?;
    }
    if args.json {
        let report = json!({
            "layout": layout.name,
            "policy": policy.name(),
            "variant": variant.name,
            "volume_unit": scenario.volume_unit,
            "episodes": args.episodes,
            "seed": seed,
            "metrics": EpisodeSummaries::of(&episodes),
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(
            &layout,
            &policy.name(),
            &variant.name,
            &scenario.volume_unit,
            seed,
            &episodes,
        );
    }
    Ok(())
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum RiskArg {
    Max,
    NoisyOr,
}

impl From<RiskArg> for RiskScore {
    fn from(risk: RiskArg) -> Self {
        match risk {
            RiskArg::Max => RiskScore::Max,
            RiskArg::NoisyOr => RiskScore::NoisyOr,
        }
    }
}

/// The `--policy` name of the online Monte Carlo planner.
const PLANNER: &str = "mc-planner";

/// The scenario's planner, over `base` (a rule or a trained policy file)
/// instead of its planner.base when given.
fn planner(
    scenario: &Scenario,
    base: Option<&str>,
    layout: &Layout,
    sample: bool,
) -> anyhow::Result<Box<dyn Policy>> {
    let (config, rule) = PlannerConfig::from_scenario(scenario)?;
    let base = match base {
        Some(spec) => make_policy(spec, layout, &scenario.facility(layout), sample)
            .context("in --planner-base")?,
        None => Box::new(Baseline::new(rule)),
    };
    Ok(Box::new(McPlanner::new(base, config)?))
}

pub(crate) fn make_policy(
    spec: &str,
    layout: &Layout,
    facility: &FacilityRecord,
    sample: bool,
) -> anyhow::Result<Box<dyn Policy>> {
    if let Some(kind) = BaselineKind::from_name(spec) {
        return Ok(Box::new(Baseline::new(kind)));
    }
    if spec.ends_with(".safetensors") {
        return Ok(Box::new(load_policy(
            Path::new(spec),
            layout,
            facility,
            sample,
        )?));
    }
    anyhow::bail!(
        "unknown policy `{spec}`: use one of {}, {PLANNER}, or a trained policy file (*.safetensors)",
        BaselineKind::ALL.map(|k| k.name()).join(", ")
    )
}

fn print_table(
    layout: &Layout,
    policy: &str,
    variant: &str,
    volume_unit: &str,
    seed: u64,
    episodes: &[EpisodeMetrics],
) {
    println!(
        "{} containers ({}), policy {policy}, variant {variant}, {} episodes, seed {seed}",
        layout.len(),
        layout.name,
        episodes.len()
    );
    println!("{:<42} {:>12} {:>12} {:>12}", "metric", "mean", "std", "se");
    for (metric, s) in summarize_all(episodes) {
        println!(
            "{:<42} {:>12.4} {:>12.4} {:>12.4}",
            metric.label(volume_unit),
            s.mean,
            s.std,
            s.se
        );
    }
}

/// Episode 0 step by step: the action, what it did, and the state after.
fn write_trace(path: &Path, evaluation: &Evaluation, policy: &dyn Policy) -> anyhow::Result<()> {
    let layout = &evaluation.layout;
    let mut out = String::from(
        "step,action,emptied_container,emptied_volume,invalid_request,reward,presses_free_before,collision_before,overflow",
    );
    for k in &layout.containers {
        out.push_str(&format!(",volume_{}", k.name));
    }
    for press in 1..=layout.presses {
        out.push_str(&format!(",press{press}_remaining_s"));
    }
    out.push('\n');
    let mut env = Env::new(layout.clone(), evaluation.config.clone());
    let mut policy = policy.clone_box();
    evaluation.run_episode(
        &mut env,
        policy.as_mut(),
        0,
        |env: &Env, action, step: &Step| {
            let e = &step.events;
            let (container, volume) = match e.emptied {
                Some((i, v)) => (layout.containers[i].name.clone(), format!("{v}")),
                None => (String::new(), String::new()),
            };
            out.push_str(&format!(
                "{},{action},{container},{volume},{},{},{},{},{}",
                env.t(),
                u8::from(e.invalid_request),
                step.reward,
                e.idle_presses,
                u8::from(e.collision),
                e.overflow
                    .map_or(String::new(), |i| layout.containers[i].name.clone()),
            ));
            for v in env.volumes() {
                out.push_str(&format!(",{v}"));
            }
            for press in env.presses() {
                out.push_str(&format!(",{}", press.remaining));
            }
            out.push('\n');
        },
    );
    crate::io::write_atomic(path, out.as_bytes())
}
