//! Rendering with no knowledge of the simulator: SVG [`chart`]s drawn with
//! plotters and the paginated [`pdf`] built from text, tables and SVGs.
//! Nothing here imports from the rest of the crate, so every layer can draw.

pub mod chart;
pub mod pdf;
