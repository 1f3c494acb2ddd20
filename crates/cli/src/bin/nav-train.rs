//! `nav-train`: trains the low level, or an EC-HRL / HRL high level, from a TOML config.

use clap::Parser;

/// The learners allocate every tensor; mimalloc reuses freed blocks (docs/BENCHMARKS.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Exit status of a run stopped by Ctrl-C after saving its checkpoint (128 + SIGINT, as
/// shells report an interrupted command), so scripts can tell it from a finished run.
const INTERRUPTED: u8 = 130;

fn main() -> std::process::ExitCode {
    match nav_cli::train::run(nav_cli::train::TrainArgs::parse()) {
        Ok(hrl::train::Finish::Completed) => std::process::ExitCode::SUCCESS,
        Ok(hrl::train::Finish::Interrupted) => std::process::ExitCode::from(INTERRUPTED),
        Err(e) => {
            eprintln!("nav-train: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
