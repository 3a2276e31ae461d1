//! CleanRL's PPO losses for a categorical policy, with analytic gradients w.r.t. the
//! logits and values, plus the categorical-distribution helpers used when acting.

/// One minibatch for the clipped policy-gradient loss.
#[derive(Debug, Clone, Copy)]
pub struct PolicyLossInput<'a> {
    /// Current policy logits, row-major `[batch, n_actions]`.
    pub logits: &'a [f32],
    /// Number of actions (logits per row).
    pub n_actions: usize,
    /// Actions taken, `[batch]`, each `< n_actions`.
    pub actions: &'a [u32],
    /// Log-probabilities of `actions` under the policy that collected them, `[batch]`.
    pub old_log_probs: &'a [f32],
    /// Advantages, `[batch]` (already normalized if the caller wants CleanRL's `norm_adv`).
    pub advantages: &'a [f32],
    /// Ratio clip range `c`: ratios are clipped to `[1 - c, 1 + c]`.
    pub clip_coef: f32,
    /// Entropy bonus weight.
    pub ent_coef: f32,
}

/// Scalars CleanRL logs for the policy part of a PPO update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicyLossOutput {
    /// `mean(max(-A·r, -A·clip(r, 1-c, 1+c)))`.
    pub pg_loss: f32,
    /// Mean entropy of the policy rows.
    pub entropy: f32,
    /// `mean((r - 1) - log r)`, CleanRL's low-variance KL estimate.
    pub approx_kl: f32,
    /// Fraction of samples with `|r - 1| > c`.
    pub clip_frac: f32,
}

/// Computes the clipped policy loss and writes into `d_logits` (`[batch, n_actions]`,
/// overwritten) the gradient of `pg_loss - ent_coef · entropy` w.r.t. the logits.
///
/// At ties of the `max` (only possible inside the clip range or with `A = 0`, where
/// both branches have the same gradient) the unclipped branch is used.
///
/// # Panics
/// If the slice lengths disagree or an action is out of range.
pub fn policy_loss(input: &PolicyLossInput, d_logits: &mut [f32]) -> PolicyLossOutput {
    let n_actions = input.n_actions;
    let batch = input.actions.len();
    assert!(n_actions > 0, "n_actions must be positive");
    assert_eq!(input.logits.len(), batch * n_actions, "logits length");
    assert_eq!(d_logits.len(), batch * n_actions, "d_logits length");
    assert_eq!(input.old_log_probs.len(), batch, "old_log_probs length");
    assert_eq!(input.advantages.len(), batch, "advantages length");
    if batch == 0 {
        return PolicyLossOutput {
            pg_loss: 0.0,
            entropy: 0.0,
            approx_kl: 0.0,
            clip_frac: 0.0,
        };
    }

    let inv_batch = 1.0 / batch as f32;
    let entropy_weight = input.ent_coef * inv_batch;
    let (low, high) = (1.0 - input.clip_coef, 1.0 + input.clip_coef);
    // Sums in f64 so the means do not depend on batch order at large batch sizes.
    let (mut pg_sum, mut entropy_sum, mut kl_sum, mut clipped_count) =
        (0.0f64, 0.0f64, 0.0f64, 0usize);

    let rows = input
        .logits
        .chunks_exact(n_actions)
        .zip(d_logits.chunks_exact_mut(n_actions));
    for (i, (logits, d_row)) in rows.enumerate() {
        let action = input.actions[i] as usize;
        assert!(
            action < n_actions,
            "action {action} out of range 0..{n_actions}"
        );
        let advantage = input.advantages[i];

        // d_row first holds the log-probabilities, then is overwritten with the gradient.
        log_softmax_row(logits, d_row);
        let entropy = entropy_from_log_probs(d_row);
        let log_ratio = d_row[action] - input.old_log_probs[i];
        let ratio = log_ratio.exp();
        let unclipped = -advantage * ratio;
        let clipped = -advantage * ratio.clamp(low, high);

        pg_sum += unclipped.max(clipped) as f64;
        entropy_sum += entropy as f64;
        kl_sum += ((ratio - 1.0) - log_ratio) as f64;
        clipped_count += usize::from((ratio - 1.0).abs() > input.clip_coef);

        // When the clipped branch is strictly larger the ratio is outside the clip range,
        // so that branch is constant and passes no gradient.
        let d_ratio = if unclipped >= clipped {
            -advantage
        } else {
            0.0
        };
        // d ratio / d log p(a) = ratio; d log p(a) / d z_j = [j = a] - p_j;
        // d H / d z_j = -p_j (log p_j + H).
        let d_log_prob = d_ratio * ratio * inv_batch;
        for log_p in d_row.iter_mut() {
            let p = log_p.exp();
            *log_p = -d_log_prob * p + entropy_weight * p * (*log_p + entropy);
        }
        d_row[action] += d_log_prob;
    }

    let mean = |sum: f64| (sum / batch as f64) as f32;
    PolicyLossOutput {
        pg_loss: mean(pg_sum),
        entropy: mean(entropy_sum),
        approx_kl: mean(kl_sum),
        clip_frac: clipped_count as f32 * inv_batch,
    }
}

/// CleanRL's value clipping: the new value may move at most `clip_coef` from the value
/// recorded at collection time before the clipped error takes over.
#[derive(Debug, Clone, Copy)]
pub struct ValueClip<'a> {
    /// Values predicted when the data was collected, `[batch]`.
    pub old_values: &'a [f32],
    /// Maximum move of the value away from `old_values`.
    pub clip_coef: f32,
}

/// One minibatch for the value loss.
#[derive(Debug, Clone, Copy)]
pub struct ValueLossInput<'a> {
    /// Current value predictions, `[batch]`.
    pub values: &'a [f32],
    /// Return targets, `[batch]`.
    pub returns: &'a [f32],
    /// `Some` for CleanRL's `clip_vloss`.
    pub clip: Option<ValueClip<'a>>,
    /// Weight of the value loss in the total loss.
    pub vf_coef: f32,
}

/// Returns the value loss as CleanRL logs it (WITHOUT `vf_coef`):
/// `0.5 · mean((v - R)²)`, or with clipping
/// `0.5 · mean(max((v - R)², (v_old + clip(v - v_old, -c, c) - R)²))`,
/// and writes into `d_values` (`[batch]`, overwritten) the gradient of
/// `vf_coef · value_loss` w.r.t. the values.
///
/// # Panics
/// If the slice lengths disagree.
pub fn value_loss(input: &ValueLossInput, d_values: &mut [f32]) -> f32 {
    let batch = input.values.len();
    assert_eq!(input.returns.len(), batch, "returns length");
    assert_eq!(d_values.len(), batch, "d_values length");
    if let Some(clip) = &input.clip {
        assert_eq!(clip.old_values.len(), batch, "old_values length");
    }
    if batch == 0 {
        return 0.0;
    }
    let grad_scale = input.vf_coef / batch as f32;
    let mut squared_sum = 0.0f64;
    for (i, d_value) in d_values.iter_mut().enumerate() {
        let error = input.values[i] - input.returns[i];
        let unclipped = error * error;
        let uses_unclipped = match &input.clip {
            None => {
                squared_sum += unclipped as f64;
                true
            }
            Some(clip) => {
                let old = clip.old_values[i];
                let moved = (input.values[i] - old).clamp(-clip.clip_coef, clip.clip_coef);
                let clipped_error = old + moved - input.returns[i];
                let clipped = clipped_error * clipped_error;
                squared_sum += unclipped.max(clipped) as f64;
                // A strictly larger clipped error means the value left the clip range,
                // where the clipped branch is constant.
                unclipped >= clipped
            }
        };
        *d_value = if uses_unclipped {
            grad_scale * error
        } else {
            0.0
        };
    }
    (0.5 * squared_sum / batch as f64) as f32
}

/// Row-wise numerically stable log-softmax of `[rows, n_actions]` logits into `out`.
///
/// # Panics
/// If `n_actions` is zero or the lengths are not equal multiples of `n_actions`.
pub fn log_softmax(logits: &[f32], n_actions: usize, out: &mut [f32]) {
    assert!(n_actions > 0, "n_actions must be positive");
    assert_eq!(logits.len(), out.len(), "logits and out lengths differ");
    assert_eq!(
        logits.len() % n_actions,
        0,
        "length is not a multiple of n_actions"
    );
    for (row, out_row) in logits
        .chunks_exact(n_actions)
        .zip(out.chunks_exact_mut(n_actions))
    {
        log_softmax_row(row, out_row);
    }
}

/// Log-probability of `action` under the softmax of one row of logits.
///
/// # Panics
/// If `action` is out of range.
pub fn log_prob(logits: &[f32], action: u32) -> f32 {
    let (max, sum) = shifted_exp_sum(logits);
    logits[action as usize] - max - sum.ln()
}

/// Entropy of the softmax of one row of logits.
pub fn entropy(logits: &[f32]) -> f32 {
    let (max, sum) = shifted_exp_sum(logits);
    // H = log S - Σ e_j (z_j - max) / S with e_j = exp(z_j - max): no large cancellation.
    let weighted: f32 = logits
        .iter()
        .map(|&z| {
            let shifted = z - max;
            let e = shifted.exp();
            if e > 0.0 {
                e * shifted
            } else {
                0.0
            }
        })
        .sum();
    sum.ln() - weighted / sum
}

/// Draws an action from the softmax of one row of logits by inverting its CDF at the
/// uniform sample `u ∈ [0, 1)`. Never returns an action of probability zero.
///
/// # Panics
/// If `logits` is empty.
pub fn sample(logits: &[f32], u: f32) -> u32 {
    assert!(!logits.is_empty(), "no logits");
    let (max, sum) = shifted_exp_sum(logits);
    let threshold = u * sum;
    let mut cumulative = 0.0f32;
    let mut last_possible = 0;
    for (j, &z) in logits.iter().enumerate() {
        let p = (z - max).exp();
        if p > 0.0 {
            cumulative += p;
            last_possible = j;
            if cumulative > threshold {
                return j as u32;
            }
        }
    }
    // Rounding can leave the cumulative sum just below `threshold` for u close to 1.
    last_possible as u32
}

/// Index of the largest logit (the first one on ties): the greedy action.
///
/// # Panics
/// If `logits` is empty.
pub fn argmax(logits: &[f32]) -> u32 {
    assert!(!logits.is_empty(), "no logits");
    let mut best = 0;
    for (j, &z) in logits.iter().enumerate().skip(1) {
        if z > logits[best] {
            best = j;
        }
    }
    best as u32
}

/// Maximum logit and `Σ exp(z - max)`.
fn shifted_exp_sum(logits: &[f32]) -> (f32, f32) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum = logits.iter().map(|&z| (z - max).exp()).sum();
    (max, sum)
}

fn log_softmax_row(logits: &[f32], out: &mut [f32]) {
    let (max, sum) = shifted_exp_sum(logits);
    let log_normalizer = max + sum.ln();
    out.iter_mut()
        .zip(logits)
        .for_each(|(o, &z)| *o = z - log_normalizer);
}

fn entropy_from_log_probs(log_probs: &[f32]) -> f32 {
    -log_probs
        .iter()
        .map(|&lp| {
            let p = lp.exp();
            if p > 0.0 {
                p * lp
            } else {
                0.0
            }
        })
        .sum::<f32>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::mlp::tests::{
        assert_gradients_match, numerical_gradient, random_net, random_vec, reference_forward,
        to_f64,
    };
    use crate::nn::mlp::MlpCache;

    fn reference_log_softmax(row: &[f64]) -> Vec<f64> {
        let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = max + row.iter().map(|z| (z - max).exp()).sum::<f64>().ln();
        row.iter().map(|z| z - lse).collect()
    }

    /// The per-sample quantities of a reference PPO evaluation, straight from CleanRL's
    /// formulas in f64.
    struct ReferencePpo {
        total: f64,
        pg_loss: f64,
        entropy: f64,
        approx_kl: f64,
        clip_frac: f64,
        value_loss: f64,
    }

    struct Minibatch {
        actions: Vec<u32>,
        old_log_probs: Vec<f32>,
        advantages: Vec<f32>,
        returns: Vec<f32>,
        old_values: Vec<f32>,
    }

    const CLIP: f64 = 0.2;
    const ENT_COEF: f64 = 0.05;
    const VF_COEF: f64 = 0.5;

    fn reference_ppo(
        logits: &[f64],
        values: &[f64],
        n_actions: usize,
        mb: &Minibatch,
    ) -> ReferencePpo {
        let batch = mb.actions.len() as f64;
        let (mut pg, mut ent, mut kl, mut clipped, mut vl) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, row) in logits.chunks_exact(n_actions).enumerate() {
            let log_p = reference_log_softmax(row);
            let log_ratio = log_p[mb.actions[i] as usize] - mb.old_log_probs[i] as f64;
            let ratio = log_ratio.exp();
            let a = mb.advantages[i] as f64;
            pg += (-a * ratio).max(-a * ratio.clamp(1.0 - CLIP, 1.0 + CLIP));
            ent -= log_p.iter().map(|lp| lp.exp() * lp).sum::<f64>();
            kl += (ratio - 1.0) - log_ratio;
            clipped += f64::from((ratio - 1.0).abs() > CLIP);
            let (v, ret, old) = (values[i], mb.returns[i] as f64, mb.old_values[i] as f64);
            let v_clipped = old + (v - old).clamp(-CLIP, CLIP);
            vl += ((v - ret).powi(2)).max((v_clipped - ret).powi(2));
        }
        let (pg, ent, kl, clipped, vl) = (
            pg / batch,
            ent / batch,
            kl / batch,
            clipped / batch,
            0.5 * vl / batch,
        );
        ReferencePpo {
            total: pg - ENT_COEF * ent + VF_COEF * vl,
            pg_loss: pg,
            entropy: ent,
            approx_kl: kl,
            clip_frac: clipped,
            value_loss: vl,
        }
    }

    #[test]
    fn full_ppo_loss_gradient_through_networks_matches_finite_differences() {
        let (obs, n_actions, batch) = (4, 3, 8);
        let policy_sizes = [obs, 6, 5, n_actions];
        let value_sizes = [obs, 6, 5, 1];
        let policy = random_net(&policy_sizes, 31);
        let value = random_net(&value_sizes, 32);
        let observations = random_vec(batch * obs, 1.5, 33);
        let obs64 = to_f64(&observations);

        // Build the minibatch around the current outputs so each sample sits well inside
        // a known branch: ratios below, inside and above [0.8, 1.2] with both advantage
        // signs, and values inside and outside the clip range with either error larger.
        let logits_now = reference_forward(&policy_sizes, &to_f64(policy.params()), &obs64, batch);
        let values_now = reference_forward(&value_sizes, &to_f64(value.params()), &obs64, batch);
        let ratios = [0.5, 0.5, 0.9, 1.0, 1.1, 1.5, 1.5, 0.7];
        let advantages = [1.0f32, -0.7, 0.5, -1.2, 0.8, 1.3, -0.6, -0.9];
        let value_moves = [0.5, 0.5, -0.4, -0.4, 0.1, -0.05, 0.3, 0.0];
        let return_offsets = [0.5, -1.0, 0.6, -0.3, 0.4, -0.2, -0.8, 0.7];
        let actions: Vec<u32> = (0..batch).map(|i| (i % n_actions) as u32).collect();
        let old_log_probs = (0..batch)
            .map(|i| {
                let log_p = reference_log_softmax(&logits_now[i * n_actions..(i + 1) * n_actions]);
                (log_p[actions[i] as usize] - f64::ln(ratios[i])) as f32
            })
            .collect();
        let mb = Minibatch {
            actions,
            old_log_probs,
            advantages: advantages.to_vec(),
            returns: (0..batch)
                .map(|i| (values_now[i] + return_offsets[i]) as f32)
                .collect(),
            old_values: (0..batch)
                .map(|i| (values_now[i] - value_moves[i]) as f32)
                .collect(),
        };

        // Analytic: loss gradients w.r.t. outputs, then backward through both nets.
        let mut policy_cache = MlpCache::new();
        let mut value_cache = MlpCache::new();
        let logits = policy
            .forward(&observations, batch, &mut policy_cache)
            .to_vec();
        let values = value
            .forward(&observations, batch, &mut value_cache)
            .to_vec();
        let mut d_logits = vec![f32::NAN; batch * n_actions];
        let stats = policy_loss(
            &PolicyLossInput {
                logits: &logits,
                n_actions,
                actions: &mb.actions,
                old_log_probs: &mb.old_log_probs,
                advantages: &mb.advantages,
                clip_coef: CLIP as f32,
                ent_coef: ENT_COEF as f32,
            },
            &mut d_logits,
        );
        let mut d_values = vec![f32::NAN; batch];
        let v_loss = value_loss(
            &ValueLossInput {
                values: &values,
                returns: &mb.returns,
                clip: Some(ValueClip {
                    old_values: &mb.old_values,
                    clip_coef: CLIP as f32,
                }),
                vf_coef: VF_COEF as f32,
            },
            &mut d_values,
        );
        let mut grad = vec![0.0; policy.n_params() + value.n_params()];
        let (policy_grad, value_grad) = grad.split_at_mut(policy.n_params());
        policy.backward(&observations, &mut policy_cache, &d_logits, policy_grad);
        value.backward(&observations, &mut value_cache, &d_values, value_grad);

        // Reported scalars agree with the reference, and the minibatch hits both sides of
        // every clip.
        let reference = reference_ppo(&logits_now, &values_now, n_actions, &mb);
        let close = |a: f32, b: f64| (a as f64 - b).abs() < 1e-5;
        assert!(close(stats.pg_loss, reference.pg_loss), "{stats:?}");
        assert!(close(stats.entropy, reference.entropy), "{stats:?}");
        assert!(close(stats.approx_kl, reference.approx_kl), "{stats:?}");
        assert!(close(stats.clip_frac, reference.clip_frac), "{stats:?}");
        assert!(close(v_loss, reference.value_loss), "{v_loss}");
        assert_eq!(stats.clip_frac, 5.0 / 8.0);
        let mut d_pg_only = vec![0.0; batch * n_actions];
        policy_loss(
            &PolicyLossInput {
                logits: &logits,
                n_actions,
                actions: &mb.actions,
                old_log_probs: &mb.old_log_probs,
                advantages: &mb.advantages,
                clip_coef: CLIP as f32,
                ent_coef: 0.0,
            },
            &mut d_pg_only,
        );
        let rows_without_pg_grad = d_pg_only
            .chunks_exact(n_actions)
            .filter(|row| row.iter().all(|&d| d == 0.0))
            .count();
        // Samples 1, 5 and 7 take the clipped branch (see `ratios` and `advantages`).
        assert_eq!(rows_without_pg_grad, 3);
        assert!(
            d_values.iter().filter(|&&d| d == 0.0).count() >= 2,
            "no clipped value: {d_values:?}"
        );
        assert!(
            d_values.iter().filter(|&&d| d != 0.0).count() >= 4,
            "{d_values:?}"
        );

        let policy_len = policy.n_params();
        let mut params = to_f64(policy.params());
        params.extend(to_f64(value.params()));
        let numerical = numerical_gradient(&params, |p| {
            let (pp, vp) = p.split_at(policy_len);
            let logits = reference_forward(&policy_sizes, pp, &obs64, batch);
            let values = reference_forward(&value_sizes, vp, &obs64, batch);
            reference_ppo(&logits, &values, n_actions, &mb).total
        });
        assert_gradients_match(&grad, &numerical);
    }

    #[test]
    fn unclipped_value_loss_and_gradient() {
        let mut d_values = [0.0f32; 2];
        let loss = value_loss(
            &ValueLossInput {
                values: &[1.0, -1.0],
                returns: &[0.0, 1.0],
                clip: None,
                vf_coef: 0.5,
            },
            &mut d_values,
        );
        // 0.5 * mean(1, 4) = 1.25; gradient vf_coef * (v - R) / batch.
        assert_eq!(loss, 1.25);
        assert_eq!(d_values, [0.25, -0.5]);
    }

    #[test]
    fn policy_loss_single_sample_by_hand() {
        // Two equal logits: p = 0.5, log p = -ln 2, entropy ln 2. old log p = ln 0.25
        // gives ratio 2, clipped to 1.2; A = 1 → max(-2, -1.2) = -1.2, no gradient.
        let logits = [0.0f32, 0.0];
        let mut d_logits = [0.0f32; 2];
        let out = policy_loss(
            &PolicyLossInput {
                logits: &logits,
                n_actions: 2,
                actions: &[1],
                old_log_probs: &[0.25f32.ln()],
                advantages: &[1.0],
                clip_coef: 0.2,
                ent_coef: 0.0,
            },
            &mut d_logits,
        );
        assert!((out.pg_loss + 1.2).abs() < 1e-6);
        assert!((out.entropy - std::f32::consts::LN_2).abs() < 1e-6);
        // (r - 1) - log r = 1 - ln 2.
        assert!((out.approx_kl - (1.0 - std::f32::consts::LN_2)).abs() < 1e-6);
        assert_eq!(out.clip_frac, 1.0);
        assert_eq!(d_logits, [0.0, 0.0]);
    }

    #[test]
    fn log_softmax_is_stable_for_extreme_logits() {
        let logits = [1000.0f32, 0.0, -1000.0, 3.0, 3.0, 3.0];
        let mut out = [0.0f32; 6];
        log_softmax(&logits, 3, &mut out);
        assert_eq!(&out[..3], &[0.0, -1000.0, -2000.0]);
        for &lp in &out[3..] {
            assert!((lp + 3f32.ln()).abs() < 1e-6);
        }
        assert_eq!(log_prob(&logits[..3], 1), -1000.0);
    }

    #[test]
    fn entropy_matches_definition() {
        assert!((entropy(&[2.0; 5]) - 5f32.ln()).abs() < 1e-6);
        let logits = [0.3f32, -1.2, 2.0, 0.0];
        let mut log_p = [0.0; 4];
        log_softmax(&logits, 4, &mut log_p);
        let direct: f32 = -log_p.iter().map(|lp| lp.exp() * lp).sum::<f32>();
        assert!((entropy(&logits) - direct).abs() < 1e-6);
        // A certain action has zero entropy, without NaN from 0 · log 0.
        assert_eq!(entropy(&[0.0, -1e30]), 0.0);
    }

    #[test]
    fn sample_inverts_the_cdf() {
        // p = [0.25, 0.75]
        let logits = [0.0f32, 3f32.ln()];
        assert_eq!(sample(&logits, 0.0), 0);
        assert_eq!(sample(&logits, 0.2), 0);
        assert_eq!(sample(&logits, 0.3), 1);
        assert_eq!(sample(&logits, 0.999_999_9), 1);
        // Impossible actions are never drawn, even at the top of the range.
        assert_eq!(sample(&[0.0, -1e30], 0.999_999_9), 0);
        assert_eq!(sample(&[-1e30, 5.0, -1e30], 0.0), 1);
        // Frequencies over a fine grid of u follow the probabilities.
        let draws = 10_000;
        let ones = (0..draws)
            .filter(|&k| sample(&logits, (k as f32 + 0.5) / draws as f32) == 1)
            .count();
        assert!((ones as f32 / draws as f32 - 0.75).abs() < 1e-3);
    }

    #[test]
    fn argmax_takes_first_maximum() {
        assert_eq!(argmax(&[0.1, 3.0, -2.0, 3.0]), 1);
        assert_eq!(argmax(&[-5.0]), 0);
    }
}
