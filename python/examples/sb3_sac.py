#!/usr/bin/env python3
"""Stable-Baselines3 SAC on ``ec_hrl_nav.NavEnv``: a few thousand steps on the training maps
with the paper's weight distribution (the low level's task), then a learning-curve figure.

    pip install -r python/examples/requirements-sb3.txt    # torch (CPU) and SB3: not in CI
    python python/examples/sb3_sac.py --steps 5000 --out docs/figures/python-sb3-sac

Writes OUT.png (return per episode and its moving mean, over environment steps) and
OUT.json (the episodes' steps, returns, lengths and outcomes, and the wall time).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any, Dict, List, Mapping, SupportsFloat

import numpy as np


class EpisodeLog:
    """Collects every finished episode of a single env."""

    def __init__(self) -> None:
        self.episodes: List[Dict[str, Any]] = []
        self.ret, self.length = 0.0, 0

    def on_step(self, step: int, reward: SupportsFloat, terminated: bool, truncated: bool,
                info: Mapping[str, Any]) -> None:
        """Adds a step's reward; at an episode's end, records the episode."""
        self.ret += float(reward)
        self.length += 1
        if terminated or truncated:
            self.episodes.append({"end_step": step, "return": self.ret, "length": self.length,
                                  "reached_goal": bool(info.get("reached_goal", False)),
                                  "crashed": bool(info.get("crashed", False))})
            self.ret, self.length = 0.0, 0


def main() -> None:
    """Trains, then writes the figure and the record."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="sb3-sac")
    args = p.parse_args()

    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from ec_hrl_nav import NavEnv

    torch.set_num_threads(1)
    # The low level's training setup: training maps, a crash ends the episode, weights drawn
    # per episode and observed; episodes capped at 200 steps to see several in a short run.
    env: gym.Env[Any, Any] = gym.wrappers.FlattenObservation(
        NavEnv(config={"crash": "end_episode", "max_steps": 200}))
    log = EpisodeLog()

    # Where SB3 is not installed (as in CI), BaseCallback is Any, which strict mypy refuses
    # to subclass.
    class Record(BaseCallback):  # type: ignore[misc, unused-ignore]
        """Hands every step to ``log``."""

        def _on_step(self) -> bool:
            info = self.locals["infos"][0]
            log.on_step(self.num_timesteps, self.locals["rewards"][0],
                        bool(self.locals["dones"][0]) and not info.get("TimeLimit.truncated", False),
                        info.get("TimeLimit.truncated", False), info)
            return True

    model = SAC("MlpPolicy", env, seed=args.seed, learning_starts=500, batch_size=128,
                policy_kwargs={"net_arch": [128, 128]}, verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=Record())
    wall = time.perf_counter() - start

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([e["end_step"] for e in log.episodes])
    returns = np.array([e["return"] for e in log.episodes])
    window = max(1, min(10, len(returns)))
    mean = np.convolve(returns, np.ones(window) / window, mode="valid")
    fig, ax = plt.subplots(figsize=(6, 3.2), dpi=120)
    ax.plot(steps, returns, ".", alpha=0.5, label="episode return")
    ax.plot(steps[window - 1:], mean, "-", label=f"mean of {window}")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return (Eq. 4, episode weights)")
    ax.set_title(f"Stable-Baselines3 SAC on ec_hrl_nav.NavEnv, {args.steps} steps")
    ax.legend(loc="lower right")
    fig.tight_layout()
    tmp = args.out + ".tmp.png"
    fig.savefig(tmp)
    os.replace(tmp, args.out + ".png")
    record = {"steps": args.steps, "seed": args.seed, "wall_seconds": round(wall, 1),
              "episodes": log.episodes}
    with open(args.out + ".json.tmp", "w") as f:
        json.dump(record, f, indent=1)
    os.replace(args.out + ".json.tmp", args.out + ".json")
    print(json.dumps({k: record[k] for k in ("steps", "seed", "wall_seconds")} |
                     {"episodes": len(log.episodes),
                      "first_10_mean_return": float(np.mean(returns[:10])) if len(returns) else None,
                      "last_10_mean_return": float(np.mean(returns[-10:])) if len(returns) else None}))


if __name__ == "__main__":
    main()
