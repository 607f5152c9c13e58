"""The package as a user installs it: a wheel in a fresh virtual environment, run outside the
checkout, first without and then with the ``rl`` extra (progress bars on, as typed), with the
lowest Gymnasium the package declares (the suite's own environment has the newest).

Slow (an install of numba, and later of torch and stable-baselines3, from pip's cache or the
registry, and a cold compile of the kernels), so it runs once, in CI, as one test.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the lowest Gymnasium the package declares, from its dependencies (``gymnasium>=X``)
LOWEST_GYMNASIUM = re.search(r'"gymnasium>=([\d.]+)', (ROOT / "pyproject.toml").read_text())[1]


def _run(args: list[str], cwd: Path, env: dict[str, str], timeout: float = 900):
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)  # fmt: skip


def _ok(result: subprocess.CompletedProcess) -> str:
    tail = f"{result.args}\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    assert result.returncode == 0, tail
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    return result.stdout + result.stderr


@pytest.mark.slow(seconds=110)
@pytest.mark.cold_cache
def test_wheel_in_a_fresh_venv(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    wheels, venv, work = tmp_path / "dist", tmp_path / "venv", tmp_path / "work"
    work.mkdir()
    _ok(_run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
              "-w", str(wheels), str(ROOT)], tmp_path, env))  # fmt: skip
    (wheel,) = wheels.glob("heave_gym-*.whl")
    _ok(_run([sys.executable, "-m", "venv", str(venv)], tmp_path, env))
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    # --no-compile: the modules it runs are byte-compiled as they are imported (tests/conftest.py)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-compile"]
    _ok(_run([*pip, str(wheel), f"gymnasium=={LOWEST_GYMNASIUM}"], work, env))

    where = _ok(_run(["python", "-c", "import gymnasium, heave_gym; print(heave_gym.__file__, "
                      "gymnasium.__version__)"], work, env))  # fmt: skip
    assert str(venv) in where and str(ROOT) not in where and LOWEST_GYMNASIUM in where
    out = _ok(_run(["heave-gym", "benchmark", "--seeds", "1", "--duration", "6",
                    "--controllers", "classical"], work, env))  # fmt: skip
    assert out.count("heave-gym: compiling the closed loop") == 1  # the cold cache says so
    assert "| classical |" in out and (work / "results/benchmark/summary.json").exists()

    missing = _run(["heave-gym", "train", "--steps", "300"], work, env)
    assert missing.returncode == 2 and len(missing.stderr.strip().splitlines()) == 1
    assert "pip install 'heave-gym[rl]'" in missing.stderr

    _ok(_run([*pip, "-c", str(ROOT / "constraints.txt"), f"{wheel}[rl]"], work, env))  # CI's torch
    out = _ok(_run(["heave-gym", "train", "--steps", "300", "--eval-freq", "200",
                    "--eval-seeds", "1", "--checkpoint-freq", "200"], work, env))  # fmt: skip
    model = work / "results/agents/sac_residual/model.zip"
    assert model.exists() and "100%" in out  # the progress bar ran to its end
    out = _ok(_run(["heave-gym", "evaluate", "--model", str(model), "--seeds", "1",
                    "--duration", "6", "--sea-states", "moderate"], work, env))  # fmt: skip
    assert "| residual |" in out and (work / "results/evaluate/summary.json").exists()
    assert "compiling" not in out  # both entry points are in the install's cache by now
