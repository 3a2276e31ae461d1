//! The offline pairwise collision model (docs/collision.md): Monte Carlo data,
//! features, the boosted-tree classifier and its quality, and the [`make`]ing
//! of a layout's model end to end.

pub mod classifier;
pub mod data;
pub mod features;
pub mod make;
pub mod model;

pub use model::CollisionModel;

/// Anything that gives the probability that a pair will collide, from the
/// features of [`features::write_features`].
pub trait PairRisk: Send + Sync {
    fn probability(&self, features: &[f32]) -> f32;
    fn features(&self) -> features::FeatureSet;
    fn feature_count(&self) -> usize {
        self.features().count()
    }
}
