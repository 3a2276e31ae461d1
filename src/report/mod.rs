//! Report output: charts ([`plot`]) and the paginated PDF ([`pdf`]).

pub mod pdf;
pub mod plot;
