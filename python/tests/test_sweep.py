"""The Ray sweep on a local Ray instance with the smoke config: fresh, killed and finished
runs, the evaluation, and the table across seeds."""

import json
import os
import signal
import subprocess
import time

import pytest

from conftest import ROOT, release_build

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
import ec_hrl_nav.sweep as sweep_module  # noqa: E402 (after the Ray setting)


@pytest.fixture(scope="module")
def binaries():
    return str(release_build())


def test_sweep_trains_resumes_skips_and_tabulates(binaries, tmp_path):
    # The smoke config, long enough that a run can be killed after its first checkpoint.
    text = (ROOT / "configs" / "smoke.toml").read_text().replace("steps = 240", "steps = 1200")
    assert "steps = 1200" in text
    config = tmp_path / "smoke.toml"
    config.write_text(text)
    out = tmp_path / "sweep"
    killed = out / "smoke-seed1"
    proc = subprocess.Popen([os.path.join(binaries, "nav-train"), "--config", str(config),
                             "--seed", "1", "--out", str(killed)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (killed / "checkpoint").exists() and time.time() < deadline:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (killed / "checkpoint").exists() and not (killed / "low_level.policy").exists()

    args = ["--configs", str(config), "--seeds", "0", "1", "--out", str(out),
            "--bin-dir", binaries, "--cwd", str(ROOT), "--eval-runs", "2",
            "--scenario", "corridor", "--num-cpus", "2"]
    results, rows, summary = sweep_module.sweep(sweep_module.parse_args(args))
    states = {r["seed"]: r["state"] for r in results}
    assert states == {0: "new", 1: "killed"}
    resumed = next(r for r in results if r["seed"] == 1)
    assert "--resume" in resumed["commands"][0]
    meta = json.loads((killed / "meta.json").read_text())
    assert meta["seed"] == 1
    for seed in (0, 1):
        assert (out / f"smoke-seed{seed}" / "low_level.policy").is_file()
    assert [(r["seed"], r["scenario"], r["protocol"]) for r in rows] == [
        (0, "corridor", "paper"), (1, "corridor", "paper")]
    assert all(r["runs"] == 2 for r in rows)
    (group,) = summary
    assert group["seeds"] == [0, 1]
    rates = [r["success_rate"] for r in rows]
    assert group["success_rate"]["mean"] == pytest.approx(sum(rates) / 2)
    assert group["success_rate"]["min"] == min(rates)
    table = (out / "sweep.md").read_text()
    assert "| smoke | 0 | corridor | paper | 2 |" in table and "+-" in table
    assert json.loads((out / "sweep.json").read_text())["summary"][0]["seeds"] == [0, 1]

    # A second sweep finds both runs finished and evaluated: nothing is run again.
    results, rows_again, _ = sweep_module.sweep(sweep_module.parse_args(args))
    assert {r["state"] for r in results} == {"finished"}
    assert all(r["commands"] == [] for r in results)
    assert rows_again == rows


def test_shipped_config_names_resolve_from_any_folder(binaries, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = sweep_module.parse_args(["--configs", "smoke", "buildings/ec_hrl", "--seeds", "0",
                                    "--bin-dir", binaries, "--out", str(tmp_path / "out")])
    jobs, _ = sweep_module.jobs_for(args)
    data = sweep_module.shipped.data_root().resolve()
    assert [job["name"] for job in jobs] == ["smoke", "ec_hrl"]
    assert all(job["config"].startswith(str(data)) for job in jobs)
    # nav-eval runs where the shipped scenarios are.
    assert all(job["cwd"] == str(data) for job in jobs)
    assert (data / "configs" / "scenarios" / "corridor.toml").is_file()
    with pytest.raises(FileNotFoundError, match="config: 'no_such'.*shipped: "):
        sweep_module.jobs_for(sweep_module.parse_args(
            ["--configs", "no_such", "--seeds", "0", "--bin-dir", binaries]))
