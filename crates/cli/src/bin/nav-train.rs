//! `nav-train`: trains the low level, or an EC-HRL / HRL high level, from a TOML config.

use clap::Parser;

/// The learners allocate every tensor; mimalloc reuses freed blocks (docs/BENCHMARKS.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    match nav_cli::train::run(nav_cli::train::TrainArgs::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("nav-train: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
