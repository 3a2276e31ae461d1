//! Sweeps: grid expansion, making the inputs it misses, parallel execution
//! and a resumable result store.

pub mod grid;
pub mod growth;
pub mod headroom;
pub mod integrity;
pub mod make;
pub mod plan;
pub mod record;
pub mod run;
pub mod store;
pub mod theta_hour;

pub use grid::{Grid, Growth, Shard};
pub use growth::MissingForGrowth;
pub use plan::{Answer, GroupStatus};
pub use record::{
    CellKey, EpisodeRecord, GroupKey, Stage, SweepResults, TraceContainer, TraceRecord,
};
pub use run::{run_sweep, SweepOptions, SweepOutcome};
pub use store::{lock_merge_target, store_path, Store};
