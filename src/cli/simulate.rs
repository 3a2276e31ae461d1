use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use serde_json::json;

use crate::agent::{self, Override, OverrideSettings, Policy, PolicySpec, ThetaSchedule};
use crate::agent_kind::BaselineKind;
use crate::collision::CollisionModel;
use crate::evaluate::Evaluation;
use crate::facility::{FacilityRecord, Layout};
use crate::limits;
use crate::metrics::{summarize_all, EpisodeMetrics, EpisodeSummaries};
use crate::ppo::artifacts::{load_critic, load_policy};
use crate::scenario::{variant_at_inflow, RiskScore};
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
    /// A trained policy file whose critic (value network) values the state
    /// each mc-planner rollout ends in, times planner.terminal_weight,
    /// instead of planner.terminal_value (docs/planner.md).
    #[arg(long, value_name = "FILE.safetensors")]
    planner_critic: Option<PathBuf>,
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
    /// Every container's fill drift times K, on top of the variant's: a
    /// multiplier of the growth headroom (docs/sweep.md, "Growth headroom").
    #[arg(long, value_name = "K")]
    inflow: Option<f64>,
    /// Wrap the policy in the collision-model override with this model file.
    #[arg(long = "override", value_name = "MODEL.json")]
    override_model: Option<PathBuf>,
    /// Override threshold θ in [0, 1] (default 0.5); 1 disables the override.
    #[arg(long, requires = "override_model")]
    theta: Option<f64>,
    /// One θ per block of hours of the shift instead of --theta, written
    /// FROM-TO:θ in whole hours from 0 to the shift's end, each θ in (0, 1]:
    /// `0-4:0.1,4-5:0.3,5-10:0.2` (docs/theta-by-hour.md).
    #[arg(
        long,
        value_name = "SCHEDULE",
        requires = "override_model",
        conflicts_with = "theta"
    )]
    theta_by_hour: Option<String>,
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
    let mut variant = scenario.variant(args.variant.as_deref())?;
    if let Some(k) = args.inflow {
        anyhow::ensure!(
            k.is_finite() && k > 0.0 && k <= limits::MAX_HEADROOM,
            "--inflow {k}: must be a multiplier > 0 and at most {}",
            limits::MAX_HEADROOM
        );
        variant = variant_at_inflow(&variant, k, &[]);
    }
    let mut config = scenario.env_config(&variant);
    if let Some(j) = config.outages.highest_press() {
        anyhow::ensure!(
            j < layout.presses,
            "variant `{}` takes press {} out of service, but layout {} has {} press(es)",
            variant.name,
            j + 1,
            layout.name,
            layout.presses
        );
    }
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
    let mut spec = simulated_policy(&args, &layout, &facility)?;
    if let Some(path) = &args.override_model {
        let settings = OverrideSettings::new(
            args.theta.unwrap_or(0.5),
            scenario.file.collision.delta,
            args.risk
                .map_or(scenario.file.collision.risk, RiskArg::into),
        )
        .context("in --theta")?;
        let schedule = args
            .theta_by_hour
            .as_deref()
            .map(|text| ThetaSchedule::parse(text, scenario.shift_hours()))
            .transpose()
            .context("in --theta-by-hour")?;
        let model = Arc::new(CollisionModel::load_for(path, &facility)?);
        spec = spec.overridden(Override {
            model,
            settings,
            schedule: schedule.map(Arc::new),
        });
    }
    let policy = agent::build(spec, &scenario)?;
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
        let mut report = report;
        if let Some(schedule) = &args.theta_by_hour {
            report["theta_by_hour"] = json!(schedule);
        }
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        if let Some(schedule) = &args.theta_by_hour {
            println!("θ by hour: {schedule}");
        }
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

/// The policy `--policy` names, with the planner's `--planner-base` and
/// `--planner-critic`, which apply to the planner only.
fn simulated_policy(
    args: &Args,
    layout: &Layout,
    facility: &FacilityRecord,
) -> anyhow::Result<PolicySpec> {
    for (flag, given) in [
        ("--planner-base", args.planner_base.is_some()),
        ("--planner-critic", args.planner_critic.is_some()),
    ] {
        anyhow::ensure!(
            !given || args.policy == PLANNER,
            "{flag} applies to --policy {PLANNER} only"
        );
    }
    if args.policy != PLANNER {
        return policy_spec(&args.policy, layout, facility, args.sample);
    }
    let base = args
        .planner_base
        .as_deref()
        .map(|name| policy_spec(name, layout, facility, args.sample))
        .transpose()
        .context("in --planner-base")?;
    let critic = args
        .planner_critic
        .as_deref()
        .map(|path| load_critic(path, layout, facility))
        .transpose()
        .context("in --planner-critic")?;
    Ok(PolicySpec::Planner {
        base: base.map(Box::new),
        critic: critic.map(Arc::new),
    })
}

/// The policy `name` gives (a rule or a trained policy file), to run on
/// `layout` of `facility`.
pub(crate) fn policy_spec(
    name: &str,
    layout: &Layout,
    facility: &FacilityRecord,
    sample: bool,
) -> anyhow::Result<PolicySpec> {
    if let Some(kind) = BaselineKind::from_name(name) {
        return Ok(PolicySpec::Rule(kind));
    }
    if name.ends_with(".safetensors") {
        return Ok(PolicySpec::Trained(load_policy(
            Path::new(name),
            layout,
            facility,
            sample,
        )?));
    }
    anyhow::bail!(
        "unknown policy `{name}`: use one of {}, {PLANNER}, or a trained policy file (*.safetensors)",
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
