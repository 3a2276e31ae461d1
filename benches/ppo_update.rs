//! `cargo bench --bench ppo_update`: one PPO minibatch update (policy and
//! value forward, losses, backward, joint gradient clip, two Adam steps) at
//! 12b1p's sizes, and one single-row policy forward pass, on one core.

use std::time::Instant;

use bunkerlab::nn::{
    argmax, clip_grad_norm_joint, policy_loss, value_loss, Adam, Mlp, MlpCache, PolicyLossInput,
    ValueClip, ValueLossInput,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn main() {
    let (obs, n_actions, batch) = (60, 13, 64);
    let mut rng = Pcg64::seed_from_u64(0);
    let mut policy = Mlp::new(&[obs, 64, 64, n_actions], 0.01, &mut rng);
    let mut value = Mlp::new(&[obs, 64, 64, 1], 1.0, &mut rng);
    let mut policy_adam = Adam::new(policy.n_params(), 0.9, 0.999, 1e-5);
    let mut value_adam = Adam::new(value.n_params(), 0.9, 0.999, 1e-5);
    let observations: Vec<f32> = (0..batch * obs).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let actions: Vec<u32> = (0..batch)
        .map(|_| rng.gen_range(0..n_actions as u32))
        .collect();
    let old_log_probs = vec![-(n_actions as f32).ln(); batch];
    let advantages: Vec<f32> = (0..batch).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let returns: Vec<f32> = (0..batch).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let old_values = vec![0.0; batch];

    let (mut policy_cache, mut value_cache) = (MlpCache::new(), MlpCache::new());
    let mut d_logits = vec![0.0; batch * n_actions];
    let mut d_values = vec![0.0; batch];
    let mut policy_grad = vec![0.0; policy.n_params()];
    let mut value_grad = vec![0.0; value.n_params()];

    let mut step = || {
        let logits = policy.forward(&observations, batch, &mut policy_cache);
        let stats = policy_loss(
            &PolicyLossInput {
                logits,
                n_actions,
                actions: &actions,
                old_log_probs: &old_log_probs,
                advantages: &advantages,
                clip_coef: 0.2,
                ent_coef: 0.01,
            },
            &mut d_logits,
        );
        let values = value.forward(&observations, batch, &mut value_cache);
        let v_loss = value_loss(
            &ValueLossInput {
                values,
                returns: &returns,
                clip: Some(ValueClip {
                    old_values: &old_values,
                    clip_coef: 0.2,
                }),
                vf_coef: 0.5,
            },
            &mut d_values,
        );
        policy_grad.fill(0.0);
        value_grad.fill(0.0);
        policy.backward(
            &observations,
            &mut policy_cache,
            &d_logits,
            &mut policy_grad,
        );
        value.backward(&observations, &mut value_cache, &d_values, &mut value_grad);
        clip_grad_norm_joint(&mut [&mut policy_grad, &mut value_grad], 0.5);
        policy_adam.step(policy.params_mut(), &policy_grad, 2.5e-4);
        value_adam.step(value.params_mut(), &value_grad, 2.5e-4);
        stats.pg_loss + v_loss
    };

    for _ in 0..200 {
        step();
    }
    let iterations = 5000;
    let start = Instant::now();
    let mut checksum = 0.0;
    for _ in 0..iterations {
        checksum += step();
    }
    let micros = start.elapsed().as_secs_f64() * 1e6 / iterations as f64;
    println!("PPO minibatch step (policy [60,64,64,13] + value [60,64,64,1], batch 64): {micros:.1} µs (checksum {checksum})");

    let mut scratch = Vec::new();
    let rows = 100_000;
    let start = Instant::now();
    let mut greedy = 0u64;
    for row in observations.chunks_exact(obs).cycle().take(rows) {
        greedy += u64::from(argmax(policy.forward_one(row, &mut scratch)));
    }
    let micros = start.elapsed().as_secs_f64() * 1e6 / rows as f64;
    println!("policy forward_one: {micros:.2} µs per row (checksum {greedy})");
}
