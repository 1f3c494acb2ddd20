"""The data that travels in the package: the reference scenarios with their maps (and the
maps' licence), the training configs and suites, and the deployable policy sets, found with
``importlib.resources`` from any working folder.

The data folder mirrors the project's checkout (``configs/``, ``maps/``, ``models/``), so a
scenario's map and a config's low level resolve as they do there. Names:

- scenarios: the stems of ``configs/scenarios/*.toml`` (``corridor``, ``mall``, ...);
- model sets: ``default`` (the paper's reproduction, the top of ``models/``) and the sets
  ``buildings``, ``route``, ``memory`` and ``crowds`` (see ``models/README.md``);
- configs: paths under ``configs/`` without ``.toml`` (``low_level``, ``buildings/ec_hrl``).

Every lookup takes a shipped name or an existing path; anything else is a
``FileNotFoundError`` that says where it looked and which names are shipped.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path
from typing import List, Union, cast

PathLike = Union[str, "os.PathLike[str]"]
"""A file system path or a shipped name."""

DEFAULT_SET = "default"
"""The name of the model set at the top of ``models/`` (the paper's reproduction)."""


def data_root() -> Path:
    """The folder of the shipped data (it mirrors a checkout: ``configs/``, ``maps/``,
    ``models/``); a working folder for the command-line tools that read those paths."""
    root = importlib.resources.files("ec_hrl_nav") / "data"
    # An installed wheel is a folder on disk: ``root`` is a path (typed as a Traversable).
    path = Path(os.fspath(cast("os.PathLike[str]", root)))
    if not path.is_dir():
        raise FileNotFoundError(f"the package's data folder {path} is missing: the package was "
                                "built without it (reinstall the wheel)")
    return path


def scenarios() -> List[str]:
    """The names of the shipped scenarios."""
    return sorted(p.stem for p in (data_root() / "configs" / "scenarios").glob("*.toml"))


def model_sets() -> List[str]:
    """The names of the shipped model sets."""
    models = data_root() / "models"
    return [DEFAULT_SET] + sorted(p.name for p in models.iterdir() if p.is_dir())


def configs() -> List[str]:
    """The names of the shipped training configs (no scenarios, suites or replays)."""
    root = data_root() / "configs"
    skip = {"scenarios", "suites", "replays", "eval"}
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.toml")
                  if p.relative_to(root).parts[0] not in skip)


def _resolve(argument: str, what: str, given: PathLike, shipped: Path, names: List[str],
             is_dir: bool = False) -> Path:
    path = Path(os.fspath(given))
    exists = path.is_dir() if is_dir else path.is_file()
    if exists:
        return path
    if shipped.is_dir() if is_dir else shipped.is_file():
        return shipped
    raise FileNotFoundError(
        f"{argument}: {os.fspath(given)!r} is neither a {what} (looked at {path.absolute()}) "
        f"nor a shipped name; shipped: {', '.join(names)} (in {shipped.parent})")


def scenario(name: PathLike) -> Path:
    """The scenario file ``name``: an existing path, or a shipped scenario's name."""
    text = os.fspath(name)
    return _resolve("scenario", "scenario file", name,
                    data_root() / "configs" / "scenarios" / f"{text}.toml", scenarios())


def models(name: PathLike) -> Path:
    """The models folder ``name``: an existing folder, or a shipped set's name."""
    text = os.fspath(name)
    rel = "." if text == DEFAULT_SET else text
    return _resolve("models", "models folder", name, data_root() / "models" / rel,
                    model_sets(), is_dir=True)


def config(name: PathLike) -> Path:
    """The training config ``name``: an existing path, or a shipped config's name."""
    text = os.fspath(name)
    return _resolve("config", "config file", name, data_root() / "configs" / f"{text}.toml",
                    configs())
