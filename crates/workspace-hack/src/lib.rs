//! No code: this crate only turns on dependency features (see its `Cargo.toml`), so that
//! the release binaries, the tests and the Python module build every dependency once.
#![no_std]
