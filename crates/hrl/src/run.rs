//! A run folder: the resolved config, metadata, the metrics log, checkpoints and the final
//! policy. Everything but the append-only metrics log is written atomically.

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::HrlError;

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// reader never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), HrlError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(|e| HrlError::io(parent, e))?;
    }
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    fs::write(&tmp, bytes).map_err(|e| HrlError::io(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| HrlError::io(path, e))
}

/// The files of one run.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
}

/// One row of the metrics log.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Environment steps so far.
    pub env_steps: u64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Gradient updates so far.
    pub updates: u64,
    /// Wall-clock seconds so far (all invocations of the run).
    pub wall_seconds: f64,
    /// Environment steps per second over the last interval.
    pub steps_per_s: f64,
    /// Share of the recent episodes that reached the goal.
    pub success_rate: f64,
    /// Share of the recent episodes with at least one crash.
    pub collision_rate: f64,
    /// Mean return of the recent episodes (the trained level's reward).
    pub mean_return: f64,
    /// Mean length of the recent episodes in steps.
    pub mean_length: f64,
    /// Entropy temperature.
    pub alpha: f64,
    /// Last critic loss.
    pub critic_loss: f64,
    /// Last actor loss.
    pub actor_loss: f64,
    /// Last policy-entropy estimate.
    pub entropy: f64,
}

/// Column names of the metrics log, in order.
pub const METRICS_HEADER: &str = "env_steps,episodes,updates,wall_seconds,steps_per_s,success_rate,collision_rate,mean_return,mean_length,alpha,critic_loss,actor_loss,entropy";

impl MetricsRow {
    fn csv(&self) -> String {
        format!(
            "{},{},{},{:.1},{:.1},{:.4},{:.4},{:.4},{:.1},{:.6},{:.6},{:.6},{:.6}",
            self.env_steps,
            self.episodes,
            self.updates,
            self.wall_seconds,
            self.steps_per_s,
            self.success_rate,
            self.collision_rate,
            self.mean_return,
            self.mean_length,
            self.alpha,
            self.critic_loss,
            self.actor_loss,
            self.entropy
        )
    }
}

/// Metadata of a run, rewritten at every checkpoint and at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunMeta {
    /// The stage trained.
    pub stage: String,
    /// The run's seed.
    pub seed: u64,
    /// Source commit of every invocation of the run, oldest first.
    pub commits: Vec<String>,
    /// Wall-clock seconds of training over all invocations.
    pub wall_seconds: f64,
    /// Environment steps done.
    pub env_steps: u64,
    /// Gradient updates done.
    pub updates: u64,
    /// Whether the run reached its step budget.
    pub finished: bool,
    /// The last metrics row.
    pub last_metrics: MetricsRow,
}

impl RunDir {
    /// The run at `root` (created on first write).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The resolved config.
    pub fn config_path(&self) -> PathBuf {
        self.root.join("config.toml")
    }

    /// The metadata file.
    pub fn meta_path(&self) -> PathBuf {
        self.root.join("meta.json")
    }

    /// The metrics log.
    pub fn metrics_path(&self) -> PathBuf {
        self.root.join("metrics.csv")
    }

    /// The learner's checkpoint folder.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.root.join("checkpoint")
    }

    /// The training loop's own state, saved with each checkpoint.
    pub fn loop_state_path(&self) -> PathBuf {
        self.root.join("loop_state.json")
    }

    /// The final policy file of `stage` (with its model card beside it).
    pub fn policy_path(&self, stage: &str) -> PathBuf {
        self.root.join(format!("{stage}.policy"))
    }

    /// Appends a metrics row (writing the header first when the log is new).
    pub fn append_metrics(&self, row: &MetricsRow) -> Result<(), HrlError> {
        fs::create_dir_all(&self.root).map_err(|e| HrlError::io(&self.root, e))?;
        let path = self.metrics_path();
        let new = !path.exists();
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| HrlError::io(&path, e))?;
        let mut text = String::new();
        if new {
            text.push_str(METRICS_HEADER);
            text.push('\n');
        }
        text.push_str(&row.csv());
        text.push('\n');
        file.write_all(text.as_bytes())
            .map_err(|e| HrlError::io(&path, e))
    }

    /// Reads the metadata.
    pub fn load_meta(&self) -> Result<RunMeta, HrlError> {
        let path = self.meta_path();
        let bytes = fs::read(&path).map_err(|e| HrlError::io(&path, e))?;
        serde_json::from_slice(&bytes).map_err(|e| HrlError::Run {
            path,
            problem: format!("not valid run metadata: {e}"),
        })
    }

    /// Writes the metadata atomically.
    pub fn save_meta(&self, meta: &RunMeta) -> Result<(), HrlError> {
        let bytes = serde_json::to_vec_pretty(meta).map_err(|e| HrlError::Run {
            path: self.meta_path(),
            problem: e.to_string(),
        })?;
        write_atomic(&self.meta_path(), &bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp_file() {
        let dir = std::env::temp_dir().join(format!("hrl-run-test-{}", std::process::id()));
        let path = dir.join("a/b.json");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        let leftovers: Vec<_> = fs::read_dir(dir.join("a")).unwrap().collect();
        assert_eq!(leftovers.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn metrics_log_has_one_header() {
        let dir = std::env::temp_dir().join(format!("hrl-metrics-test-{}", std::process::id()));
        let run = RunDir::new(&dir);
        run.append_metrics(&MetricsRow::default()).unwrap();
        run.append_metrics(&MetricsRow {
            env_steps: 5,
            ..Default::default()
        })
        .unwrap();
        let text = fs::read_to_string(run.metrics_path()).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], METRICS_HEADER);
        assert!(lines[2].starts_with("5,"));
        assert_eq!(
            lines[1].split(',').count(),
            METRICS_HEADER.split(',').count()
        );
        fs::remove_dir_all(&dir).unwrap();
    }
}
