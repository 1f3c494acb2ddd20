//! What an evaluation runs on (named scenarios or a suite), loaded in full before any run
//! starts, and the whole evaluation of it: the runs ([`crate::eval`]) and their tables and
//! files ([`crate::report`]).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use bench::navsim::NavScenario;
use bench::suite::Suite;
use fileio::FolderLock;
use nav_sim::config::EnvConfig;

use crate::eval::{EvalPlan, evaluate_scenario, evaluate_suite_methods};
use crate::methods::Selected;
use crate::provenance::Invocation;
use crate::report::{Format, ScenarioReport, write_suite};

/// What an evaluation runs on, loaded in full before any run starts.
pub enum EvalTarget {
    /// Named scenarios, in the order given.
    Scenarios(Vec<(String, NavScenario)>),
    /// A benchmark suite.
    Suite(Box<Suite>),
}

impl EvalTarget {
    /// The scenarios `given` (names of files in `dir`, or paths of `.toml` files), each once,
    /// every one loaded, their runs under `config`.
    pub fn scenarios(dir: &Path, given: &[String], config: &EnvConfig) -> Result<Self> {
        let mut loaded: Vec<(String, NavScenario)> = Vec::new();
        for name in given {
            let (name, file) = scenario_file(dir, name)?;
            if loaded.iter().any(|(n, _)| *n == name) {
                bail!("scenario `{name}` is named twice");
            }
            let scenario = NavScenario::load(&file, config.clone())?;
            loaded.push((name, scenario));
        }
        Ok(Self::Scenarios(loaded))
    }

    /// The suite in `file`, loaded, its runs under `config`.
    pub fn suite(file: &Path, config: &EnvConfig) -> Result<Self> {
        Ok(Self::Suite(Box::new(Suite::load(file, config)?)))
    }

    /// Evaluates `methods` as `plan` says, prints the tables in `format` and writes the
    /// results, figures and `command.json` (`invocation`) into the plan's output folder.
    ///
    /// The folder is locked against other evaluations while this one runs, and the results
    /// are written into a staging sibling that replaces the folder whole at the end: a failed
    /// or interrupted evaluation (Ctrl-C: exit status 130) leaves the old folder as it was.
    pub fn evaluate(
        &self,
        methods: &Selected,
        plan: &EvalPlan<'_>,
        format: Format,
        invocation: &Invocation,
    ) -> Result<()> {
        let out = plan.out;
        let _lock = FolderLock::acquire(out, &lock_file(out))
            .with_context(|| format!("--out {}", out.display()))?;
        fileio::recover_dir(out)?;
        let staged = fileio::sibling(out, "tmp");
        fileio::create_dir_all(&staged)
            .with_context(|| format!("--out {} cannot be written", out.display()))?;
        remove_on_interrupt(&staged, out);
        let staged_plan = EvalPlan {
            out: &staged,
            ..plan.clone()
        };
        let evaluated = self.evaluate_into(methods, &staged_plan, format, invocation);
        match evaluated {
            Ok(()) => Ok(fileio::swap_in_dir(&staged, out)?),
            Err(e) => {
                let _ = std::fs::remove_dir_all(&staged);
                Err(e)
            }
        }
    }

    fn evaluate_into(
        &self,
        methods: &Selected,
        plan: &EvalPlan<'_>,
        format: Format,
        invocation: &Invocation,
    ) -> Result<()> {
        fileio::write_json(&plan.out.join("command.json"), invocation)?;
        match self {
            EvalTarget::Scenarios(scenarios) => {
                let mut report = ScenarioReport::new(format);
                for (name, scenario) in scenarios {
                    let results = evaluate_scenario(name, scenario, methods, plan)?;
                    report.add(name, results, plan);
                }
                report.write(plan.out)
            }
            EvalTarget::Suite(suite) => {
                let results = evaluate_suite_methods(suite, methods, plan)?;
                write_suite(suite, &results, plan, format)
            }
        }
    }
}

/// The lock file of the output folder `out`: a hidden sibling (`out/eval` -> `out/.eval.lock`),
/// so that it survives the folder's replacement.
fn lock_file(out: &Path) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    out.with_file_name(format!(".{name}.lock"))
}

/// On Ctrl-C: removes the staging folder, says that `out` is as it was, exits with 130.
fn remove_on_interrupt(staged: &Path, out: &Path) {
    let staged = staged.to_path_buf();
    let out = out.to_path_buf();
    // Only the first evaluation of a process installs the handler (there is one).
    let _ = ctrlc::set_handler(move || {
        let _ = std::fs::remove_dir_all(&staged);
        eprintln!(
            "nav-eval: interrupted; {} is left as it was before this evaluation",
            out.display()
        );
        std::process::exit(130);
    });
}

/// The name and file of a scenario given by name (looked up in `dir`) or by path.
fn scenario_file(dir: &Path, given: &str) -> Result<(String, PathBuf)> {
    if given.ends_with(".toml") {
        let path = PathBuf::from(given);
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .with_context(|| format!("scenario path {given} has no file name"))?;
        if !path.is_file() {
            bail!("scenario file {} not found", path.display());
        }
        return Ok((name, path));
    }
    let path = dir.join(format!("{given}.toml"));
    if path.is_file() {
        return Ok((given.to_string(), path));
    }
    let mut known: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let p = e.path();
                    if p.extension()? != "toml" {
                        return None;
                    }
                    Some(p.file_stem()?.to_string_lossy().into_owned())
                })
                .collect()
        })
        .unwrap_or_default();
    known.sort();
    bail!(
        "unknown scenario `{given}`: no file {} (known scenarios: {})",
        path.display(),
        if known.is_empty() {
            "none".to_string()
        } else {
            known.join(", ")
        }
    )
}
