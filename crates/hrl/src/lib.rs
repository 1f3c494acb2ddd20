//! hrl: the paper's hierarchical navigation method.
//!
//! What it is for: the reward-conditioned low-level agent (Eq. 4) and the high-level agents
//! that choose its skill weights (Eq. 5), with the EC features of `ec-metrics` (EC-HRL) or
//! without them (HRL), the flat LONG and GRING baselines, and the loops that train them all
//! in `nav-sim` with `sac`.
//! What it is not for: terminals, progress bars or argument parsing (the CLIs do that).

pub mod baseline;
pub mod config;
pub mod controller;
pub mod error;
pub mod hindsight;
pub mod model;
pub mod observation;
pub mod run;
pub mod train;
pub mod weights;
