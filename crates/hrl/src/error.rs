//! Errors of the hierarchical agents and their training.

use std::path::PathBuf;

/// What went wrong in `hrl`.
#[derive(Debug, thiserror::Error)]
pub enum HrlError {
    /// A configuration value is impossible.
    #[error("config field `{field}`: {problem}")]
    Config {
        /// The field, as written in the TOML file (`section.key`).
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A config file could not be parsed.
    #[error("{}: {problem}", file.display())]
    ConfigFile {
        /// The file.
        file: PathBuf,
        /// What is wrong (names the key).
        problem: String,
    },
    /// A file could not be read or written (the error names the file).
    #[error(transparent)]
    File(#[from] fileio::FileError),
    /// A run directory or model file is missing or damaged.
    #[error("{}: {problem}", path.display())]
    Run {
        /// The file or directory.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// Bad input to a function (wrong lengths, missing weights).
    #[error("{0}")]
    Input(String),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] nav_sim::env::EnvError),
    /// The learner failed.
    #[error(transparent)]
    Sac(#[from] sac::SacError),
}

impl HrlError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::File(fileio::FileError::io(path, source))
    }
}
