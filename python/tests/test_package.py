"""The package as a user installs it: shipped names (scenarios, model sets, configs) from any
folder, Gymnasium finding the env without an import, and the wheel in a fresh virtual
environment with no Rust toolchain on PATH.

Every test here but the last uses the installed package alone (no checkout paths), so the
last one runs this very file inside the fresh environment, from an empty folder."""

import copy
import os
import pickle
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from ec_hrl_nav import NavEnv, NavVectorEnv, Navigator, Policy, shipped

INSIDE = "EC_HRL_NAV_FRESH_VENV"
"""Set (to 1) where this file runs inside the fresh environment."""

WHEEL = "EC_HRL_NAV_WHEEL"
"""The built wheel's path (``scripts/test-python.sh`` sets it)."""


@pytest.fixture(autouse=True)
def empty_folder(tmp_path, monkeypatch):
    """Every test runs in an empty working folder: nothing may come from a checkout."""
    monkeypatch.chdir(tmp_path)


def test_every_shipped_scenario_runs_by_its_name():
    names = shipped.scenarios()
    assert {"corridor", "mall", "corridor-nonreactive", "mall-nonreactive", "office"} <= set(names)
    for name in names:
        env = NavEnv(scenario=name, weights=[0.1] * 5)
        obs, info = env.reset(seed=0)
        assert info["source"] == name or name in info["source"]
        obs, *_ = env.step(np.float32([0.3, 0.0]))
        assert np.isfinite(obs["scan"]).all()


def test_every_shipped_model_set_drives_under_every_method_it_holds():
    sets = shipped.model_sets()
    assert sets[0] == "default" and {"buildings", "route", "memory", "crowds"} <= set(sets)
    env = NavEnv(scenario="corridor", weights=[0.1] * 5)
    obs, _ = env.reset(seed=1)
    odometry = env.pose
    for models in sets:
        folder = shipped.models(models)
        files = {p.name for p in folder.glob("*.policy")}
        for method, file in (("ec-hrl", "ec_hrl.policy"), ("hrl", "hrl.policy"),
                             ("ec-hrl-t", "ec_hrl_t.policy"), ("low-level", "low_level.policy"),
                             ("long", "long.policy"), ("gring", "gring.policy")):
            if file not in files:
                continue
            for memory in ((False, True) if method not in ("long", "gring") else (False,)):
                navigator = Navigator.from_models(method, models, memory=memory)
                action = navigator.act(obs, odometry=odometry)
                assert action.shape == (2,) and np.isfinite(action).all(), (models, method)
    assert Policy.shipped("low_level").stage == "low_level"
    assert Policy.shipped("ec_hrl_t", "crowds").stage == "ec_hrl_t"


def test_names_that_are_not_shipped_are_errors_listing_what_is():
    with pytest.raises(FileNotFoundError, match=r"scenario: 'atrium'.*shipped: corridor"):
        NavEnv(scenario="atrium")
    with pytest.raises(FileNotFoundError, match=r"models: 'warehouse'.*shipped: default, "):
        Navigator.from_models("ec-hrl", "warehouse")
    with pytest.raises(FileNotFoundError, match=r"name: no policy 'ec_hrl_t' in .*there: "):
        Policy.shipped("ec_hrl_t")
    with pytest.raises(FileNotFoundError, match=r"config: 'nope'.*shipped: .*low_level"):
        shipped.config("nope")


def test_the_shipped_training_configs_name_files_that_are_shipped():
    names = shipped.configs()
    assert {"low_level", "ec_hrl", "hrl", "buildings/low_level", "crowds/ec_hrl_t"} <= set(names)
    # A config's low level is named relative to the config, as in the checkout.
    text = shipped.config("ec_hrl").read_text()
    assert '"../models/low_level.policy"' in text
    assert (shipped.config("ec_hrl").parent / "../models/low_level.policy").resolve().is_file()


def test_gymnasium_finds_the_env_by_its_bare_id_without_an_import():
    code = ("import sys, gymnasium; before = 'ec_hrl_nav' in sys.modules; "
            "env = gymnasium.make('EcHrlNav-v0'); env.reset(seed=0); "
            "print(before, 'ec_hrl_nav' in sys.modules, env.spec.kwargs['config']['crash'])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split() == ["False", "True", "end_episode"]


def test_the_registered_env_passes_gymnasiums_checker():
    env = gym.make("EcHrlNav-v0", render_mode="rgb_array")
    check_env(env.unwrapped)


def test_copies_and_pickles_rebuild_the_same_env():
    env = NavEnv(scenario="corridor", weights=[0.1] * 5)
    first, _ = env.reset(seed=5)
    for twin in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        obs, _ = twin.reset(seed=5)
        assert np.array_equal(obs["scan"], first["scan"])


def test_a_reset_mask_starts_the_next_episode_of_the_masked_worlds_only():
    venv_ = NavVectorEnv(num_envs=3, scenario="corridor")
    obs, _ = venv_.reset(seed=11)
    obs, *_ = venv_.step(np.tile(np.float32([0.4, 0.2]), (3, 1)))
    mask = np.array([True, False, True])
    after, _ = venv_.reset(options={"reset_mask": mask})
    # The unmasked world shows its last observation; the masked ones their next episode's
    # first, as a lone env reset with that episode's seed gives it.
    assert np.array_equal(after["scan"][1], obs["scan"][1])
    from ec_hrl_nav import episode_seed

    for world in (0, 2):
        lone, _ = NavEnv(scenario="corridor").reset(seed=episode_seed(11, world, 1))
        assert np.array_equal(after["scan"][world], lone["scan"])
    with pytest.raises(ValueError, match="reset_mask"):
        venv_.reset(options={"reset_mask": np.zeros(3, dtype=bool)})
    with pytest.raises(ValueError, match="reset_mask"):
        venv_.reset(options={"reset_mask": [True, False, True]})


def test_the_wheel_installs_and_runs_in_a_fresh_venv_without_a_rust_toolchain(tmp_path):
    if os.environ.get(INSIDE) == "1":
        # This file's run inside the fresh environment: no toolchain there to fall back on.
        assert shutil.which("cargo") is None and shutil.which("rustc") is None
        assert "site-packages" in str(Path(shipped.data_root()))
        return
    wheel = os.environ.get(WHEEL)
    assert wheel, f"{WHEEL}: the path of the built wheel (scripts/test-python.sh sets it)"
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "--quiet"]
    subprocess.run([*pip, wheel, "pytest>=7"], check=True)
    run_dir = tmp_path / "empty"
    run_dir.mkdir()
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("CARGO", "RUSTUP"))}
    clean.update(PATH=os.pathsep.join([str(env_dir / "bin"), "/usr/bin", "/bin"]),
                 **{INSIDE: "1"}, RAY_USAGE_STATS_ENABLED="0")
    clean.pop("PYTHONPATH", None)
    done = subprocess.run([str(python), "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "--rootdir", str(run_dir), str(Path(__file__).resolve())],
                          cwd=run_dir, env=clean, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert " passed" in done.stdout
