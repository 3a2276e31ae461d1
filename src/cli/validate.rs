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
        let profile = if v.drift_by_hour.is_empty() {
            String::new()
        } else {
            format!(", drift by hour {:?}", v.drift_by_hour)
        };
        println!(
            "  variant {}: mu ×{} (cv {}), sigma ×{} (cv {}){profile}",
            v.name, v.mu_scale, v.mu_cv, v.sigma_scale, v.sigma_cv
        );
        if let Some(outages) = v.outages_text() {
            println!("    outages: {outages}");
        }
    }
    println!("  theta grid: {:?}", f.collision.theta_grid);
    println!(
        "  evaluation: {} policy seeds × {} rollouts",
        f.evaluation.policy_seeds, f.evaluation.rollouts
    );
    if let Some(costs) = &f.costs {
        let given: Vec<String> = costs
            .entries()
            .into_iter()
            .filter_map(|(key, amount)| Some(format!("{key} {}", amount?)))
            .collect();
        println!("  costs ({}): {}", costs.currency, given.join(", "));
    }
    Ok(())
}
