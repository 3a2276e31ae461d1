//! Small CPU neural-network toolkit for PPO: an f32 MLP with a flat parameter vector and
//! hand-written backward pass, Adam, CleanRL's PPO losses with analytic gradients, and
//! safetensors checkpoints.
//!
//! One PPO minibatch step:
//! `Mlp::forward` (policy and value) → `policy_loss` / `value_loss` write the output
//! gradients → `Mlp::backward` adds parameter gradients into zeroed buffers →
//! `clip_grad_norm_joint` over both buffers → `Adam::step` per network.

pub mod adam;
pub mod io;
pub mod mlp;
pub mod ppo_loss;
pub mod tanh;

pub use adam::{clip_grad_norm, clip_grad_norm_joint, Adam};
pub use io::{load_safetensors, save_safetensors, LoadedCheckpoint};
pub use mlp::{Mlp, MlpCache, MlpShapeError};
pub use ppo_loss::{
    argmax, entropy, log_prob, log_softmax, policy_loss, sample, value_loss, PolicyLossInput,
    PolicyLossOutput, ValueClip, ValueLossInput,
};
pub use tanh::{fast_tanh, FAST_TANH_MAX_ABS_ERROR};
