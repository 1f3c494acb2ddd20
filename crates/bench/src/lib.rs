//! bench: evaluation of navigation controllers.
//!
//! What it is for: the dynamic window approach (DWA) baseline, statistics of test runs
//! (success, collision and timeout rates with Wilson intervals, path length, time to goal)
//! their Markdown, CSV and JSON-lines tables, and trajectory figures (SVG text). What it is not for: learning, terminals
//! or files; the CLI reads and writes files and draws progress bars.

pub mod animate;
pub mod bars;
pub mod behaviour;
pub mod csv;
pub mod dwa;
pub mod dwa_controller;
pub mod ec_figure;
pub mod figure;
pub mod learned;
pub mod mcnemar;
pub mod navsim;
pub mod protocol;
pub mod recovery;
pub mod runner;
pub mod scenario;
pub mod shield;
pub mod social;
pub mod stats;
pub mod suite;
pub mod table;
pub mod tracks;
pub mod walker_motion;
