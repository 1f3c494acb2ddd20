"""Registers ``EcHrlNav-v0`` with Gymnasium as soon as Gymnasium is imported, so that
``gymnasium.make("EcHrlNav-v0")`` works without importing ``ec_hrl_nav`` first (Gymnasium
1.x loads no plugins itself). ``ec_hrl_nav_gymnasium.pth`` imports this module at start-up;
it imports nothing heavy: it waits for Gymnasium's import and then registers the env by its
entry point's name, so ``ec_hrl_nav`` itself loads only when an env is made."""

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType
from typing import Any, Dict, Optional, Sequence

ENV_ID = "EcHrlNav-v0"
"""The id of the registered env."""

REGISTERED_KWARGS: Dict[str, Any] = {"config": {"crash": "end_episode"}}
"""The keyword arguments of the registered env: an episode ends at the first crash, as
Gymnasium's and Stable-Baselines3's users expect of a terminal state. The simulator's own
default (the paper's: the robot is put back and the episode goes on) is
``gymnasium.make("EcHrlNav-v0", config={"crash": "restore_pose"})`` or ``NavEnv()``."""


def register(gymnasium: ModuleType) -> None:
    """Registers ``EcHrlNav-v0`` with the imported ``gymnasium`` (once)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="ec_hrl_nav.env:NavEnv",
            vector_entry_point="ec_hrl_nav.vector:NavVectorEnv",
            kwargs={key: dict(value) for key, value in REGISTERED_KWARGS.items()},
        )


class _AfterGymnasium(importlib.abc.MetaPathFinder):
    """Finds nothing itself: on the first import of ``gymnasium`` it steps aside, lets the
    other finders find it, and registers the env once the module has run."""

    def find_spec(self, fullname: str, path: Optional[Sequence[str]],
                  target: Optional[ModuleType] = None) -> Optional[importlib.machinery.ModuleSpec]:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        loader = None if spec is None else spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            run(module)
            register(module)

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def install() -> None:
    """Registers the env now if Gymnasium is loaded, else once it is."""
    if "gymnasium" in sys.modules:
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _AfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasium())


install()
