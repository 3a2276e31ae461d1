//! A trained PPO policy network acting on the facility.

use std::sync::Arc;

use rand::Rng;

use super::Policy;
use crate::nn::{argmax, sample, Mlp};
use crate::rng::{seeded, SimRng};
use crate::sim::Env;

/// Acts by the argmax of the policy logits, or samples from them.
#[derive(Clone)]
pub struct PpoPolicy {
    name: String,
    network: Arc<Mlp>,
    sample: bool,
    observation: Vec<f32>,
    scratch: Vec<f32>,
    rng: SimRng,
}

impl PpoPolicy {
    pub fn new(name: String, network: Arc<Mlp>, sample: bool) -> Self {
        let observation = vec![0.0; network.input_size()];
        Self {
            name,
            network,
            sample,
            observation,
            scratch: Vec::new(),
            rng: seeded(0),
        }
    }
}

impl Policy for PpoPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn begin_episode(&mut self, seed: u64) {
        self.rng = seeded(seed);
    }

    fn act(&mut self, env: &Env) -> usize {
        env.observe(&mut self.observation);
        let logits = self
            .network
            .forward_one(&self.observation, &mut self.scratch);
        let action = if self.sample {
            sample(logits, self.rng.gen::<f32>())
        } else {
            argmax(logits)
        };
        action as usize
    }

    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
