//! Where a result came from: the source commit and the command line that produced it.

use serde::Serialize;

/// The commit the working tree is at (`-dirty` when tracked files have changes), or
/// "unknown" outside a git checkout.
pub fn source_commit() -> String {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let dirty = std::process::Command::new("git")
                .args(["status", "--porcelain", "--untracked-files=no"])
                .output()
                .map(|s| !s.stdout.is_empty())
                .unwrap_or(false);
            let hash = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if dirty { format!("{hash}-dirty") } else { hash }
        }
        _ => "unknown".into(),
    }
}

/// How this process was started, written beside its results (`command.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Invocation {
    /// The program and its version.
    pub program: String,
    /// The source commit ([`source_commit`]).
    pub commit: String,
    /// The arguments after the program's name, as given.
    pub args: Vec<String>,
}

impl Invocation {
    /// This process's invocation, as the program `name`.
    pub fn of_this_process(name: &str) -> Self {
        Self {
            program: format!("{name} {}", env!("CARGO_PKG_VERSION")),
            commit: source_commit(),
            args: std::env::args_os()
                .skip(1)
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
        }
    }
}
