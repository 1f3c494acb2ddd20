//! nav-cli: the project's command-line programs and what they share.
//!
//! What it is for: parsing options, choosing methods and scenarios, progress on the terminal,
//! and writing result files. What it is not for: simulation, learning or statistics, which
//! live in the library crates (`nav-sim`, `hrl`, `bench`).

pub mod eval;
pub mod methods;
pub mod progress;
pub mod provenance;
pub mod report;
pub mod target;
pub mod train;
pub mod tuning;
