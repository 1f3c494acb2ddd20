"""Seed sweeps on Ray: ``nav-train`` runs (configs x seeds) fanned out as Ray tasks, each
evaluated with ``nav-eval --format json``, and one table across seeds.

Every run lives in ``OUT/<config stem>-seed<seed>/`` (a ``nav-train`` run folder). A run
whose final policy exists is not trained again; one with a checkpoint but no final policy
(killed) is continued with ``nav-train --resume``; an evaluation already written
(``eval.json``, newer than the policy) is not repeated. The table goes to ``OUT/sweep.md``
and ``OUT/sweep.json``: one row per seed, then the mean and the spread (sample standard
deviation, minimum and maximum) over seeds, per config, scenario and protocol.

Usage::

    python -m ec_hrl_nav.sweep --configs low_level ec_hrl --seeds 0 1 2 --out runs/sweep \\
        [--address auto] [--eval-runs 100]

``--configs`` takes shipped training configs by name (``ec_hrl_nav.shipped.configs()``) or
config files; with names the sweep runs from any folder (the binaries ``nav-train`` and
``nav-eval`` on ``PATH`` or in ``--bin-dir``).

``--address`` is Ray's: none starts a local instance; ``auto`` or ``ray://HEAD:10001`` joins
a cluster. On a cluster, every node needs the binaries at ``--bin-dir`` (or on its
``PATH``), the configs, maps and models at the same paths, and ``--out`` on a file system
that all nodes share.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple, cast

from . import shipped

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python < 3.11
    import tomli as tomllib

if TYPE_CHECKING:
    from .shipped import PathLike

Job = Dict[str, Any]
"""One run's settings (``jobs_for``)."""

Result = Dict[str, Any]
"""One run's summary (``run_one``): config, seed, state, commands and evaluation rows."""

Row = Dict[str, Any]
"""One row of a table (``flatten``, ``aggregate``)."""

HIGH_LEVELS = ("ec_hrl", "hrl")
"""Stages that train a high level over a frozen low level."""

EVAL_METHOD = {"low_level": "low-level", "ec_hrl": "ec-hrl", "hrl": "hrl", "long": "long",
               "gring": "gring"}
"""The ``nav-eval`` method of each training stage."""

METRICS = ("success_rate", "collision_rate", "timeout_rate", "path_length_all_m",
           "crashes_per_run")
"""The numbers of the table, per run and as mean and spread over seeds."""


def write_atomic(path: PathLike, text: str) -> None:
    """Writes ``text`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def find_binary(name: str, bin_dir: Optional[PathLike] = None) -> str:
    """The path of ``nav-train`` or ``nav-eval``: in ``bin_dir``, on ``PATH``, or in the
    checkout's release build folder."""
    candidates = []
    if bin_dir is not None:
        candidates.append(Path(bin_dir) / name)
    on_path = shutil.which(name)
    if on_path:
        candidates.append(Path(on_path))
    root = Path(__file__).resolve().parents[2]
    target = Path(os.environ.get("CARGO_TARGET_DIR", root / "target"))
    candidates.append(target / "release" / name)
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return str(c)
    raise FileNotFoundError(
        f"{name} not found (looked in {', '.join(str(c) for c in candidates)}); build it with "
        f"`cargo build --release --bin {name}` or give --bin-dir")


def read_stage(config: PathLike) -> str:
    """The training stage a config file names."""
    with open(config, "rb") as f:
        data = tomllib.load(f)
    stage = data.get("stage")
    if stage not in EVAL_METHOD:
        raise ValueError(f"{config}: field `stage`: {stage!r} is not one of {sorted(EVAL_METHOD)}")
    return cast(str, stage)  # one of EVAL_METHOD's keys


def run_state(run_dir: PathLike, stage: str) -> str:
    """``finished``, ``killed`` (a checkpoint, no final policy) or ``new``."""
    run_dir = Path(run_dir)
    if (run_dir / f"{stage}.policy").is_file() and (run_dir / f"{stage}.card.json").is_file():
        return "finished"
    if (run_dir / "checkpoint").exists():
        return "killed"
    return "new"


def train_command(nav_train: str, config: PathLike, seed: int, run_dir: PathLike, stage: str,
                  state: str, low_level: Optional[PathLike] = None) -> List[str]:
    """The ``nav-train`` command that brings the run to its end."""
    if state == "killed":
        return [nav_train, "--resume", str(run_dir)]
    cmd = [nav_train, "--config", str(config), "--seed", str(seed), "--out", str(run_dir)]
    if stage in HIGH_LEVELS and low_level is not None:
        cmd += ["--low-level", str(low_level)]
    return cmd


def models_folder(run_dir: PathLike, stage: str, low_level: Optional[PathLike],
                  resolved_cwd: PathLike) -> Path:
    """A folder laid out as ``nav-eval --models`` expects, with the run's policy (and, for a
    high level, the low level it was trained over)."""
    run_dir = Path(run_dir)
    models = run_dir / "eval-models"
    models.mkdir(exist_ok=True)
    copies = {run_dir / f"{stage}.policy": f"{stage}.policy",
              run_dir / f"{stage}.card.json": f"{stage}.card.json"}
    if stage in HIGH_LEVELS:
        resolved = tomllib.loads((run_dir / "config.toml").read_text())
        low = Path(low_level or resolved["high_level"]["low_level_policy"])
        if not low.is_absolute():
            low = Path(resolved_cwd) / low
        copies[low] = "low_level.policy"
        copies[low.with_suffix(".card.json")] = "low_level.card.json"
    for source, name in copies.items():
        shutil.copyfile(source, models / name)
    return models


def run_one(job: Job) -> Result:
    """Trains (or resumes, or skips) one run and evaluates it; returns its summary rows."""
    run_dir = Path(job["run_dir"])
    stage = job["stage"]
    state = run_state(run_dir, stage)
    log = []
    if state != "finished":
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        cmd = train_command(job["nav_train"], job["config"], job["seed"], run_dir, stage, state,
                            job.get("low_level"))
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=job["cwd"])
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
        log.append(" ".join(cmd))
    policy = run_dir / f"{stage}.policy"
    evaluation = run_dir / "eval.json"
    if not (evaluation.is_file() and evaluation.stat().st_mtime >= policy.stat().st_mtime):
        models = models_folder(run_dir, stage, job.get("low_level"), job["cwd"])
        cmd = [job["nav_eval"], "--models", str(models), "--method", EVAL_METHOD[stage],
               "--runs", str(job["eval_runs"]), "--seed", str(job["eval_seed"]),
               "--protocol", job["protocol"], "--format", "json", "--figure-runs", "0",
               "--out", str(run_dir / "eval")]
        if job.get("scenario"):
            cmd += ["--scenario", job["scenario"]]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=job["cwd"])
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
        rows = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
        if not rows:
            raise RuntimeError(f"{' '.join(cmd)} printed no JSON results")
        write_atomic(evaluation, json.dumps(rows, indent=1) + "\n")
        log.append(" ".join(cmd))
    rows = json.loads(evaluation.read_text())
    return {"config": job["name"], "seed": job["seed"], "state": state, "commands": log,
            "rows": rows}


def flatten(result: Result, row: Dict[str, Any]) -> Row:
    """One table row of a run's summary."""
    out = {"config": result["config"], "seed": result["seed"], "scenario": row["scenario"],
           "protocol": row["protocol"], "runs": row["runs"]}
    for key in ("success", "collision", "timeout"):
        out[f"{key}_rate"] = row[key]["rate"]
    out["path_length_all_m"] = row["path_length_all_m"]
    out["crashes_per_run"] = row["crashes_per_run"]
    return out


def aggregate(results: Sequence[Result]) -> Tuple[List[Row], List[Row]]:
    """Per-seed rows and, per config, scenario and protocol, mean and spread over seeds."""
    rows = sorted((flatten(r, row) for r in results for row in r["rows"]),
                  key=lambda r: (r["config"], r["scenario"], r["protocol"], r["seed"]))
    groups: Dict[Tuple[str, str, str], List[Row]] = {}
    for r in rows:
        groups.setdefault((r["config"], r["scenario"], r["protocol"]), []).append(r)
    summary = []
    for (config, scenario, protocol), members in groups.items():
        entry: Row = {"config": config, "scenario": scenario, "protocol": protocol,
                      "seeds": [m["seed"] for m in members]}
        for metric in METRICS:
            values = [float(m[metric]) for m in members]
            mean = sum(values) / len(values)
            var = (sum((v - mean) ** 2 for v in values) / (len(values) - 1)
                   if len(values) > 1 else 0.0)
            entry[metric] = {"mean": mean, "std": math.sqrt(var), "min": min(values),
                             "max": max(values)}
        summary.append(entry)
    return rows, summary


def markdown(rows: Sequence[Row], summary: Sequence[Row]) -> str:
    """The table as Markdown: per-seed rows, then mean +- std [min, max] per group."""
    head = "| config | seed | scenario | protocol | runs | " + " | ".join(METRICS) + " |"
    lines = ["## Per seed", "", head, "|" + "---|" * (5 + len(METRICS))]
    for r in rows:
        cells = [r["config"], str(r["seed"]), r["scenario"], r["protocol"], str(r["runs"])]
        cells += [f"{r[m]:.3f}" for m in METRICS]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Over seeds (mean +- sample std [min, max])", "",
              "| config | seeds | scenario | protocol | " + " | ".join(METRICS) + " |",
              "|" + "---|" * (4 + len(METRICS))]
    for s in summary:
        cells = [s["config"], ",".join(str(x) for x in s["seeds"]), s["scenario"], s["protocol"]]
        cells += [f"{s[m]['mean']:.3f} +- {s[m]['std']:.3f} [{s[m]['min']:.3f}, {s[m]['max']:.3f}]"
                  for m in METRICS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def jobs_for(args: argparse.Namespace) -> Tuple[List[Job], Path]:
    """One job per (config, seed)."""
    nav_train = find_binary("nav-train", args.bin_dir)
    nav_eval = find_binary("nav-eval", args.bin_dir)
    out = Path(args.out).resolve()
    jobs = []
    for name in args.configs:
        config = shipped.config(name).resolve()
        stage = read_stage(config)
        for seed in args.seeds:
            jobs.append({
                "name": config.stem, "config": str(config), "stage": stage, "seed": seed,
                "run_dir": str(out / f"{config.stem}-seed{seed}"), "nav_train": nav_train,
                "nav_eval": nav_eval, "eval_runs": args.eval_runs, "eval_seed": args.eval_seed,
                "protocol": args.protocol, "scenario": args.scenario,
                "low_level": str(Path(args.low_level).resolve()) if args.low_level else None,
                "cwd": str(Path(args.cwd or shipped.data_root()).resolve()),
            })
    return jobs, out


def sweep(args: argparse.Namespace) -> Tuple[List[Result], List[Row], List[Row]]:
    """Runs the sweep; returns ``(results, rows, summary)`` and writes the tables."""
    import ray

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    jobs, out = jobs_for(args)
    out.mkdir(parents=True, exist_ok=True)
    started_here = not ray.is_initialized()
    if started_here:
        kwargs: Dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if args.address:
            kwargs["address"] = args.address
        else:
            kwargs["num_cpus"] = args.num_cpus
        ray.init(**kwargs)
    try:
        task = ray.remote(num_cpus=args.cpus_per_run)(run_one)
        results = ray.get([task.remote(job) for job in jobs])
    finally:
        if started_here:
            ray.shutdown()
    rows, summary = aggregate(results)
    write_atomic(out / "sweep.json", json.dumps(
        {"runs": [{k: r[k] for k in ("config", "seed", "state", "commands")} for r in results],
         "rows": rows, "summary": summary}, indent=1) + "\n")
    write_atomic(out / "sweep.md", markdown(rows, summary))
    return results, rows, summary


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    """The command line (see the module docs)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--configs", nargs="+", required=True,
                   help="training config files, or names of shipped ones (low_level, "
                        "buildings/ec_hrl, ...: ec_hrl_nav.shipped.configs())")
    p.add_argument("--seeds", nargs="+", type=int, required=True, help="training seeds")
    p.add_argument("--out", default="runs/sweep", help="folder of the run folders and tables")
    p.add_argument("--low-level", help="low-level policy for high-level configs (else the config's)")
    p.add_argument("--eval-runs", type=int, default=100, help="nav-eval --runs")
    p.add_argument("--eval-seed", type=int, default=0, help="nav-eval --seed")
    p.add_argument("--scenario", help="nav-eval --scenario (default: corridor and mall)")
    p.add_argument("--protocol", default="paper", choices=["paper", "strict", "both"])
    p.add_argument("--bin-dir", help="folder holding nav-train and nav-eval")
    p.add_argument("--cwd", default=None,
                   help="working folder of the runs, where nav-eval finds configs/scenarios "
                        "(default: the package's data folder, which mirrors a checkout)")
    p.add_argument("--address", help="Ray cluster address (default: a local instance)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of a local Ray instance")
    p.add_argument("--cpus-per-run", type=float, default=1.0, help="CPUs Ray reserves per run")
    return p.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Runs the sweep of the command line ``argv`` and prints the table."""
    args = parse_args(argv)
    results, rows, summary = sweep(args)
    for r in results:
        print(f"{r['config']} seed {r['seed']}: {r['state']}", file=sys.stderr)
    print(markdown(rows, summary))


if __name__ == "__main__":
    main()
