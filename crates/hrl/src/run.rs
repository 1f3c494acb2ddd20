//! A run folder: the resolved config, metadata, the metrics log, checkpoints and the final
//! policy. Everything but the append-only metrics log is written atomically; the loop's own
//! state lives inside the checkpoint folder, so one rename commits learner and loop together.

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::HrlError;

/// The file name of the training loop's state inside the checkpoint folder.
pub const LOOP_STATE: &str = "loop_state.json";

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

/// Column names of the validation log, in order.
pub const VALIDATION_HEADER: &str = "env_steps,success_rate,collision_rate";

/// Keeps the header of the CSV log at `path` and its whole rows up to `env_steps`.
fn truncate_log(path: &Path, header: &str, env_steps: u64) -> Result<(), HrlError> {
    let Ok(text) = fs::read_to_string(path) else {
        return Ok(());
    };
    let columns = header.split(',').count();
    let mut kept = String::with_capacity(text.len());
    for (i, line) in text.lines().enumerate() {
        let whole = line.split(',').count() == columns;
        let step = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
        if i == 0 || (whole && step.is_some_and(|s| s <= env_steps)) {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept != text {
        fileio::write_atomic(path, kept.as_bytes())?;
    }
    Ok(())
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

    /// The training loop's own state, a file of the checkpoint folder.
    pub fn loop_state_path(&self) -> PathBuf {
        self.checkpoint_path().join(LOOP_STATE)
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

    /// The validation log: one row per validation of the policy being trained.
    pub fn validation_path(&self) -> PathBuf {
        self.root.join("validation.csv")
    }

    /// Appends a validation row (writing the header first when the log is new).
    pub fn append_validation(
        &self,
        env_steps: u64,
        success: f64,
        collision: f64,
    ) -> Result<(), HrlError> {
        let path = self.validation_path();
        let header = if path.exists() {
            String::new()
        } else {
            format!("{VALIDATION_HEADER}\n")
        };
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| HrlError::io(&path, e))?;
        file.write_all(format!("{header}{env_steps},{success:.4},{collision:.4}\n").as_bytes())
            .map_err(|e| HrlError::io(&path, e))
    }

    /// Drops the rows of the metrics and validation logs past `env_steps` (written after the
    /// checkpoint a resumed run starts from) and a last line cut short by a kill.
    pub fn truncate_metrics(&self, env_steps: u64) -> Result<(), HrlError> {
        truncate_log(&self.metrics_path(), METRICS_HEADER, env_steps)?;
        truncate_log(&self.validation_path(), VALIDATION_HEADER, env_steps)
    }

    /// Reads the metadata.
    pub fn load_meta(&self) -> Result<RunMeta, HrlError> {
        Ok(fileio::read_json(&self.meta_path())?)
    }

    /// Writes the metadata atomically.
    pub fn save_meta(&self, meta: &RunMeta) -> Result<(), HrlError> {
        Ok(fileio::write_json(&self.meta_path(), meta)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        // A resume from step 0 drops the later row, and a half-written line.
        let mut file = OpenOptions::new()
            .append(true)
            .open(run.metrics_path())
            .unwrap();
        file.write_all(b"9,1,2").unwrap();
        run.truncate_metrics(0).unwrap();
        let text = fs::read_to_string(run.metrics_path()).unwrap();
        assert_eq!(text.lines().count(), 2, "{text}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
