#!/usr/bin/env python3
"""Steps per second through Python, for docs/BENCHMARKS.md.

- ``single``: ``ec_hrl_nav.NavEnv`` (the Gymnasium env) with the loop of the Rust example
  ``step_rate`` (the same command cycle, a reset with the next seed at every episode end,
  weights 0.1): its rate divided by the Rust one is what Python costs per step;
- ``vector``: ``NavVectorEnv`` with ``--worlds`` worlds on 1 and on 2 threads (world steps
  per second; random commands, next-step autoreset);
- ``pairs``: ``--pairs`` runs of ``single`` and of the Rust ``step_rate`` binary
  (``--rust-bin``), each in its own process, alternating which goes first; prints both median
  rates and their ratio (on a shared machine single pairs vary by tens of percent).

    python bench_steps.py single --steps 20000 [--scenario configs/scenarios/corridor.toml]
    python bench_steps.py vector --worlds 16 --steps 2000 [--scenario ...]
    python bench_steps.py pairs --pairs 16 --steps 30000 --rust-bin target/release/examples/step_rate [--scenario ...]

Prints one JSON line per measurement.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from typing import Any, Callable, Dict, List

import numpy as np

from ec_hrl_nav import NavEnv, NavVectorEnv

# The command cycle of step_rate.rs.
COMMANDS = np.array([[0.5, 0.0], [0.4, 0.3], [0.3, -0.3], [0.5, 0.1]], dtype=np.float32)


def single(args: argparse.Namespace) -> None:
    """The ``single`` measurement: ``NavEnv`` with the command cycle of ``step_rate``."""
    env = NavEnv(scenario=args.scenario, weights=[0.1] * 5)
    seed = 0
    env.reset(seed=seed)
    resets, total = 0, 0.0
    commands = [COMMANDS[k % len(COMMANDS)] for k in range(len(COMMANDS))]
    start = time.perf_counter()
    for k in range(args.steps):
        _, reward, terminated, truncated, _ = env.step(commands[k % len(commands)])
        total += float(reward)
        if terminated or truncated:
            seed += 1
            resets += 1
            env.reset(seed=seed)
    seconds = time.perf_counter() - start
    print(json.dumps({"runner": "python NavEnv", "source": str(args.scenario or "training_maps"),
                      "steps": args.steps, "resets": resets, "seconds": round(seconds, 4),
                      "steps_per_s": round(args.steps / seconds), "reward_sum": round(total, 3)}))


def vector(args: argparse.Namespace) -> None:
    """The ``vector`` measurement: ``NavVectorEnv`` on each of ``--threads``."""
    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform(0, 0.5, (64, args.worlds)),
                        rng.uniform(-0.64, 0.64, (64, args.worlds))], axis=2).astype(np.float32)
    for threads in args.threads:
        venv = NavVectorEnv(num_envs=args.worlds, threads=threads, scenario=args.scenario)
        venv.reset(seed=0)
        for k in range(50):  # warm-up
            venv.step(actions[k % 64])
        start = time.perf_counter()
        for k in range(args.steps):
            venv.step(actions[k % 64])
        seconds = time.perf_counter() - start
        print(json.dumps({"runner": "python NavVectorEnv", "worlds": args.worlds,
                          "threads": threads, "source": str(args.scenario or "training_maps"),
                          "calls": args.steps, "seconds": round(seconds, 4),
                          "world_steps_per_s": round(args.steps * args.worlds / seconds)}))
        del venv


def pairs(args: argparse.Namespace) -> None:
    """The ``pairs`` measurement: ``single`` against the Rust ``step_rate``, in turns."""
    scenario = ["--scenario", args.scenario] if args.scenario else []
    rust_cmd = [args.rust_bin, "--steps", str(args.steps), *scenario]
    python_cmd = [sys.executable, __file__, "single", "--steps", str(args.steps), *scenario]
    run: Callable[[List[str]], Dict[str, Any]] = lambda cmd: json.loads(subprocess.run(
        cmd, check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1])
    rust, python = [], []
    for k in range(args.pairs):
        first, second = (rust_cmd, python_cmd) if k % 2 == 0 else (python_cmd, rust_cmd)
        a, b = run(first), run(second)
        r, p = (a, b) if k % 2 == 0 else (b, a)
        if r["reward_sum"] != p["reward_sum"]:
            raise SystemExit(f"pair {k}: the runners stepped different episodes")
        rust.append(r["steps_per_s"])
        python.append(p["steps_per_s"])
    ratios = [p / r for r, p in zip(rust, python)]
    print(json.dumps({"source": str(args.scenario or "training_maps"), "pairs": args.pairs,
                      "steps": args.steps, "rust_median": statistics.median(rust),
                      "python_median": statistics.median(python),
                      "ratio_of_medians": round(statistics.median(python)
                                                / statistics.median(rust), 3),
                      "median_ratio": round(statistics.median(ratios), 3),
                      "ratios": [round(x, 2) for x in ratios]}))


def main() -> None:
    """Runs the measurement the command line names."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("mode", choices=["single", "vector", "pairs"])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--worlds", type=int, default=16)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--scenario")
    p.add_argument("--pairs", type=int, default=16)
    p.add_argument("--rust-bin", default="target/release/examples/step_rate")
    args = p.parse_args()
    {"single": single, "vector": vector, "pairs": pairs}[args.mode](args)


if __name__ == "__main__":
    main()
