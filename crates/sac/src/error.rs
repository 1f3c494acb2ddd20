//! The one error type of the crate.

use std::path::PathBuf;

/// Everything that can go wrong in this crate, with enough context to act on it.
#[derive(Debug, thiserror::Error)]
pub enum SacError {
    /// A configuration value is out of range or a key is unknown.
    #[error("config {source_name}: `{key}`: {message}")]
    Config {
        /// Where the configuration came from (a file name, or "SacConfig").
        source_name: String,
        /// The offending key.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// An input has the wrong shape or holds non-finite values.
    #[error("invalid input: {0}")]
    Input(String),
    /// A device was asked for that is unknown or not compiled in.
    #[error("device: {0}")]
    Device(String),
    /// Reading or writing a file failed (the error names the file).
    #[error(transparent)]
    File(#[from] fileio::FileError),
    /// A checkpoint or policy file is damaged or does not match what loads it.
    #[error("{}: {message}", path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is damaged or mismatched.
        message: String,
    },
}

impl SacError {
    /// An input error with a message.
    pub(crate) fn input(message: impl Into<String>) -> Self {
        Self::Input(message.into())
    }

    /// A checkpoint error for `path`.
    pub(crate) fn checkpoint(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Checkpoint {
            path: path.into(),
            message: message.into(),
        }
    }

    /// An I/O error for `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::File(fileio::FileError::io(path, source))
    }
}

/// Result with [`SacError`].
pub type Result<T, E = SacError> = std::result::Result<T, E>;
