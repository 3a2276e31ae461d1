//! Logs of a plant simulated from known parameters (`bunkerlab plant-logs`):
//! to try `fit-roster`, and to test that it fits the parameters back. The
//! fill log samples each container at some steps only (irregular
//! sampling); the press log adds measurement noise to each press time, as
//! a real one has.

use std::fmt::Write as _;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use crate::agent::Policy;
use crate::facility::Layout;
use crate::rng::derive_seed;
use crate::sim::{Env, EnvConfig};

/// How to sample the logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Decision steps simulated, in one run.
    pub steps: usize,
    /// Chance that a container's volume is logged at a step.
    pub sample_probability: f64,
    /// Standard deviation of the press log's measurement noise, seconds.
    pub press_noise_s: f64,
    pub seed: u64,
}

/// The two logs as CSV text.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantLogs {
    pub fill_csv: String,
    pub press_csv: String,
    /// Steps simulated: fewer than asked when a container overflowed,
    /// which ends the run.
    pub steps: usize,
}

/// Runs `policy` on `layout` for `sampling.steps` steps and logs it.
/// Timestamps are seconds from the start.
pub fn plant_logs(
    layout: &Layout,
    config: &EnvConfig,
    policy: &mut dyn Policy,
    sampling: &Sampling,
) -> PlantLogs {
    let config = Arc::new(EnvConfig {
        steps: sampling.steps,
        ..config.clone()
    });
    let dt = config.dt;
    let mut env = Env::new(Arc::new(layout.clone()), config);
    env.reset(derive_seed(sampling.seed, "plant-logs-facility", 0));
    policy.begin_episode(derive_seed(sampling.seed, "plant-logs-policy", 0));
    let mut rng =
        rand_pcg::Pcg64::seed_from_u64(derive_seed(sampling.seed, "plant-logs-sampling", 0));
    let noise = Normal::new(0.0, sampling.press_noise_s.max(0.0)).expect("a finite noise");
    let mut fill_csv = String::from("timestamp,container,volume\n");
    let mut press_csv = String::from("timestamp,container,volume,duration_s\n");
    let log_volumes = |env: &Env, time: f64, csv: &mut String, rng: &mut rand_pcg::Pcg64| {
        for (k, v) in layout.containers.iter().zip(env.volumes()) {
            if rng.gen::<f64>() < sampling.sample_probability {
                let _ = writeln!(csv, "{time},{},{v:.6}", k.name);
            }
        }
    };
    log_volumes(&env, 0.0, &mut fill_csv, &mut rng);
    let mut steps = 0;
    while steps < sampling.steps {
        let action = policy.act(&env);
        let step = env.step(action);
        steps += 1;
        let time = steps as f64 * dt;
        if let Some((i, volume)) = step.events.emptied {
            let k = &layout.containers[i];
            // The press time is never measured as zero or less.
            let duration = (k.press_time(volume) + noise.sample(&mut rng)).max(1.0);
            let _ = writeln!(
                press_csv,
                "{},{},{volume:.6},{duration:.3}",
                time - dt,
                k.name
            );
        }
        if step.terminated {
            break;
        }
        log_volumes(&env, time, &mut fill_csv, &mut rng);
        if step.truncated {
            break;
        }
    }
    PlantLogs {
        fill_csv,
        press_csv,
        steps,
    }
}
