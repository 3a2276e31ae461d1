//! Sweeps: grid expansion, parallel execution and a resumable result store.

pub mod record;

pub use record::{CellKey, EpisodeRecord, TraceContainer, TraceRecord};
