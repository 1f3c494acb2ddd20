//! What nav-sim's file tests share: scratch folders that are deleted when a test ends.

use std::path::PathBuf;

/// A fresh folder for one test's files, named `nav-sim-KIND-TEST-…` after `kind` and the
/// calling thread's test (tests run on parallel threads, each named after its test), and the
/// guard that deletes it when dropped: keep the guard alive while the files are used.
pub fn scratch_folder(kind: &str) -> (tempfile::TempDir, PathBuf) {
    let test = std::thread::current()
        .name()
        .unwrap_or("main")
        .replace("::", "-");
    let guard = tempfile::Builder::new()
        .prefix(&format!("nav-sim-{kind}-{test}-"))
        .tempdir()
        .expect("a scratch folder in the system's temporary folder");
    let dir = guard.path().to_path_buf();
    (guard, dir)
}
