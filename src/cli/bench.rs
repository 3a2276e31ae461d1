use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use crate::agent::{Baseline, BaselineKind, Policy};
use crate::rng::derive_seed;
use crate::sim::{Env, EnvConfig, Layout};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (default: the embedded paper study).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Environment steps per measurement and thread.
    #[arg(long, default_value_t = 5_000_000)]
    steps: u64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scenario = super::load_scenario(args.scenario.as_ref())?;
    let config = Arc::new(EnvConfig::from_scenario(&scenario, scenario.variant(None)?));
    let threads = rayon::current_num_threads();
    println!(
        "environment steps per second ({} steps per thread; all cores = {threads} threads)",
        args.steps
    );
    println!(
        "{:<8} {:<12} {:>16} {:>16}",
        "layout", "policy", "1 thread", "all cores"
    );
    for layout in &scenario.layouts {
        let layout = Arc::new(layout.clone());
        for kind in [BaselineKind::Random, BaselineKind::GreedyHigh] {
            let single = steps_per_second(&layout, &config, kind, args.steps, 1);
            let all = steps_per_second(&layout, &config, kind, args.steps, threads);
            println!(
                "{:<8} {:<12} {:>16.0} {:>16.0}",
                layout.name,
                kind.name(),
                single,
                all
            );
        }
    }
    Ok(())
}

/// Steps/s of `threads` independent workers, each stepping `steps` times.
pub fn steps_per_second(
    layout: &Arc<Layout>,
    config: &Arc<EnvConfig>,
    kind: BaselineKind,
    steps: u64,
    threads: usize,
) -> f64 {
    let start = Instant::now();
    let checksum: f64 = (0..threads as u64)
        .into_par_iter()
        .map(|worker| {
            let mut env = Env::new(layout.clone(), config.clone());
            let mut policy = Baseline::new(kind);
            let mut episode = 0;
            let reset = |env: &mut Env, policy: &mut Baseline, episode: u64| {
                env.reset(derive_seed(worker, "bench", episode));
                policy.begin_episode(derive_seed(worker, "bench-policy", episode));
            };
            reset(&mut env, &mut policy, episode);
            let mut total = 0.0;
            for _ in 0..steps {
                let step = env.step(policy.act(&env));
                total += step.reward;
                if step.done() {
                    episode += 1;
                    reset(&mut env, &mut policy, episode);
                }
            }
            total
        })
        .sum();
    std::hint::black_box(checksum);
    (threads as u64 * steps) as f64 / start.elapsed().as_secs_f64()
}
