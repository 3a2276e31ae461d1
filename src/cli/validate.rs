use std::path::PathBuf;

use crate::scenario::Scenario;

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file.
    file: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let s = Scenario::load(&args.file)?;
    let f = &s.file;
    println!(
        "{}: valid scenario `{}` (sha256 {})",
        s.source,
        f.name,
        &s.hash[..16]
    );
    println!(
        "  roster: {} containers; episode: {} steps of {} s; seed {}",
        s.roster.len(),
        f.episode.steps,
        f.episode.dt,
        f.seed
    );
    for layout in &s.layouts {
        let names: Vec<&str> = layout.containers.iter().map(|k| k.name.as_str()).collect();
        println!("  layout {:>6}: {}", layout.name, names.join(", "));
    }
    for v in &f.variants {
        println!(
            "  variant {}: mu ×{} (cv {}), sigma ×{} (cv {})",
            v.name, v.mu_scale, v.mu_cv, v.sigma_scale, v.sigma_cv
        );
    }
    println!("  theta grid: {:?}", f.collision.theta_grid);
    println!(
        "  evaluation: {} policy seeds × {} rollouts",
        f.evaluation.policy_seeds, f.evaluation.rollouts
    );
    Ok(())
}
