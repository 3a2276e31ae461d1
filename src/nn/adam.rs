//! Adam optimizer (as `torch.optim.Adam`, no weight decay, no amsgrad) and global
//! gradient-norm clipping (as `torch.nn.utils.clip_grad_norm_`).

/// Adam state for one flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    beta1: f32,
    beta2: f32,
    eps: f32,
    steps: u64,
    first_moment: Vec<f32>,
    second_moment: Vec<f32>,
}

impl Adam {
    /// Zeroed moments for `n_params` parameters. PyTorch defaults are
    /// `beta1 = 0.9, beta2 = 0.999`; CleanRL's PPO uses `eps = 1e-5`.
    pub fn new(n_params: usize, beta1: f32, beta2: f32, eps: f32) -> Adam {
        Adam {
            beta1,
            beta2,
            eps,
            steps: 0,
            first_moment: vec![0.0; n_params],
            second_moment: vec![0.0; n_params],
        }
    }

    /// Number of steps taken so far (PyTorch's `state["step"]`).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One update with learning rate `lr`, following PyTorch's single-tensor Adam:
    /// `m = lerp(m, g, 1-β1)`, `v = β2 v + (1-β2) g²`,
    /// `p -= (lr / (1-β1^t)) · m / (sqrt(v) / sqrt(1-β2^t) + eps)`.
    ///
    /// # Panics
    /// If `params` or `grads` do not have `n_params` entries.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f32) {
        assert_eq!(params.len(), self.first_moment.len(), "params length");
        assert_eq!(grads.len(), self.first_moment.len(), "grads length");
        self.steps += 1;
        // Scalars in f64 as PyTorch computes them from a Python float step count.
        let t = self.steps as f64;
        let bias_correction1 = 1.0 - (self.beta1 as f64).powf(t);
        let bias_correction2_sqrt = (1.0 - (self.beta2 as f64).powf(t)).sqrt();
        let step_size = (lr as f64 / bias_correction1) as f32;
        let inv_bias_correction2_sqrt = (1.0 / bias_correction2_sqrt) as f32;
        let (one_minus_beta1, beta2, one_minus_beta2, eps) =
            (1.0 - self.beta1, self.beta2, 1.0 - self.beta2, self.eps);
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(&mut self.first_moment)
            .zip(&mut self.second_moment)
        {
            *m += one_minus_beta1 * (g - *m);
            *v = *v * beta2 + one_minus_beta2 * g * g;
            let denominator = v.sqrt() * inv_bias_correction2_sqrt + eps;
            *p -= step_size * *m / denominator;
        }
    }
}

/// Scales `grads` so their L2 norm is at most `max_norm` and returns the norm before
/// clipping, like `torch.nn.utils.clip_grad_norm_` (factor `max_norm / (norm + 1e-6)`,
/// applied only when below 1).
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    clip_grad_norm_joint(&mut [grads], max_norm)
}

/// [`clip_grad_norm`] over several gradient vectors sharing one global norm, as CleanRL
/// clips the actor's and critic's gradients together (`agent.parameters()`).
pub fn clip_grad_norm_joint(groups: &mut [&mut [f32]], max_norm: f32) -> f32 {
    // f64 accumulation keeps the norm accurate for large parameter counts.
    let squared: f64 = groups
        .iter()
        .flat_map(|g| g.iter())
        .map(|&g| (g as f64) * (g as f64))
        .sum();
    let total_norm = squared.sqrt() as f32;
    let factor = max_norm / (total_norm + 1e-6);
    if factor < 1.0 {
        groups
            .iter_mut()
            .flat_map(|g| g.iter_mut())
            .for_each(|g| *g *= factor);
    }
    total_norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_steps_match_hand_computation() {
        // β1 = 0.9, β2 = 0.999, eps = 1e-5, lr = 0.1.
        let mut adam = Adam::new(3, 0.9, 0.999, 1e-5);
        let mut params = [1.0f32, -2.0, 0.5];

        // Step 1, g = [0.1, -0.2, 0]:
        //   m = 0.1 g = [0.01, -0.02, 0];  v = 0.001 g² = [1e-5, 4e-5, 0]
        //   bc1 = 0.1, bc2 = 0.001 → m̂ = [0.1, -0.2, 0], sqrt(v̂) = [0.1, 0.2, 0]
        //   Δ = lr m̂ / (sqrt(v̂) + eps) = [0.1·0.1/0.10001, -0.1·0.2/0.20001, 0]
        //     = [0.0999900010, -0.0999950002, 0]
        adam.step(&mut params, &[0.1, -0.2, 0.0], 0.1);
        let expected1 = [0.900_009_999_0_f64, -1.900_004_999_8, 0.5];
        for (p, e) in params.iter().zip(expected1) {
            assert!((*p as f64 - e).abs() < 1e-6, "{p} vs {e}");
        }

        // Step 2, g = [0.3, 0.1, 0.4]:
        //   m = 0.9 m + 0.1 g = [0.039, -0.008, 0.04]
        //   v = 0.999 v + 0.001 g² = [9.999e-5, 4.996e-5, 1.6e-4]
        //   bc1 = 1 - 0.81 = 0.19, bc2 = 1 - 0.998001 = 0.001999
        //   m̂ = m / 0.19 = [0.2052632, -0.0421053, 0.2105263]
        //   sqrt(v̂) = sqrt(v / 0.001999) = [0.2236515, 0.1580902, 0.2829134]
        //   Δ = 0.1 m̂ / (sqrt(v̂) + 1e-5) = [0.0917740, -0.0266320, 0.0744111]
        adam.step(&mut params, &[0.3, 0.1, 0.4], 0.1);
        let expected2 = [0.808_235_990_5_f64, -1.873_372_980_4, 0.425_588_947_8];
        for (p, e) in params.iter().zip(expected2) {
            assert!((*p as f64 - e).abs() < 1e-6, "{p} vs {e}");
        }
        assert_eq!(adam.steps(), 2);
    }

    #[test]
    fn clip_scales_to_bound_and_returns_pre_clip_norm() {
        let mut grads = [3.0f32, 4.0];
        let norm = clip_grad_norm(&mut grads, 0.5);
        assert!((norm - 5.0).abs() < 1e-6);
        let clipped = (grads[0] * grads[0] + grads[1] * grads[1]).sqrt();
        assert!((clipped - 0.5).abs() < 1e-6, "clipped norm {clipped}");
        // Direction is preserved.
        assert!((grads[0] / grads[1] - 0.75).abs() < 1e-6);
    }

    #[test]
    fn clip_leaves_small_gradients_alone() {
        let mut grads = [0.3f32, -0.4];
        let norm = clip_grad_norm(&mut grads, 1.0);
        assert!((norm - 0.5).abs() < 1e-6);
        assert_eq!(grads, [0.3, -0.4]);
    }

    #[test]
    fn joint_clip_uses_one_global_norm() {
        let mut actor = [3.0f32];
        let mut critic = [0.0f32, 4.0];
        let norm = clip_grad_norm_joint(&mut [&mut actor, &mut critic], 1.0);
        assert!((norm - 5.0).abs() < 1e-6);
        assert!((actor[0] - 0.6).abs() < 1e-6);
        assert!((critic[1] - 0.8).abs() < 1e-6);
    }
}
