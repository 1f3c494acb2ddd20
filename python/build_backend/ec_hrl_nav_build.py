"""The package's PEP 517 build backend: maturin's, after one check. Building from source
compiles the Rust extension and needs a Rust toolchain (cargo); where none is on PATH the
build stops with a message saying so, instead of maturin's fallback of downloading a
toolchain into a temporary folder and compiling for many minutes. The portable wheel
(``scripts/build-wheel.sh``) installs without a toolchain."""

from __future__ import annotations

import os
import shutil
from typing import Any, Callable

import maturin

OPT_IN = "EC_HRL_NAV_INSTALL_RUST"
"""Set to 1 to let maturin download a temporary Rust toolchain after all."""

HOOKS = ("get_requires_for_build_wheel", "get_requires_for_build_editable",
         "get_requires_for_build_sdist", "prepare_metadata_for_build_wheel",
         "prepare_metadata_for_build_editable", "build_wheel", "build_editable", "build_sdist")
"""The PEP 517 and PEP 660 hooks, each maturin's behind the check."""


def need_cargo() -> None:
    """Raises, saying what to do, where no Rust toolchain is on PATH (and none may be
    fetched)."""
    if shutil.which("cargo") is None and os.environ.get(OPT_IN) != "1":
        raise RuntimeError(
            "ec-hrl-nav: building from source needs a Rust toolchain, and no `cargo` is on "
            "PATH. Install the prebuilt wheel instead (scripts/build-wheel.sh builds it; "
            "`pip install ec_hrl_nav-*.whl` needs no toolchain), or install Rust "
            f"(https://rustup.rs) and retry, or set {OPT_IN}=1 to let maturin fetch a "
            "temporary toolchain (a download of about 1.8 GB and a long build).")


def _checked(name: str) -> Callable[..., Any]:
    hook = getattr(maturin, name)

    def checked(*args: Any, **kwargs: Any) -> Any:
        need_cargo()
        return hook(*args, **kwargs)

    checked.__name__ = name
    checked.__doc__ = f"maturin's ``{name}``, once a Rust toolchain is there."
    return checked


globals().update({name: _checked(name) for name in HOOKS})
