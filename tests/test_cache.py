"""Stale compiled code cannot run: numba's on-disk cache is keyed on the whole compiled package.

numba keys each cached function on its own source file, while the closed loop in core.py
inlines and calls the functions of hydraulics.py, sensors.py and the others. heave_gym._jit
stamps every cached function of the package with :func:`heave_gym._jit.package_stamp`; these
tests edit a copy of the package and check that the next process runs the edited code.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import heave_gym
from heave_gym import _jit

PACKAGE = Path(heave_gym.__file__).resolve().parent

#: one short env episode, its numbers digested; argv[1]: the copy's folder, argv[2]: overrides
EPISODE = """
import hashlib, json, sys
sys.path.insert(0, sys.argv[1])
import gymnasium as gym
import numpy as np
import heave_gym
assert heave_gym.__file__.startswith(sys.argv[1]), heave_gym.__file__
env = gym.make("HeaveComp-v0", config=json.loads(sys.argv[2]))
obs, _ = env.reset(seed=3)
digest = hashlib.sha256(obs.tobytes())
for _ in range(50):
    obs, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    digest.update(obs.tobytes() + np.float64(reward).tobytes() + info["tool_error"].tobytes())
print(digest.hexdigest())
"""

#: the edits, and the parameter overrides that give the unedited code the same numbers
EDITS = {
    "hydraulics.py": (
        "    level = row[HYD.F_COULOMB]\n",
        "    level = 1.25 * row[HYD.F_COULOMB]\n",
    ),
    "sensors.py": ("    if sp[S.CLEAN] != 0.0:\n", "    if sp[S.CLEAN] == 0.0:\n"),
    "waves/kernels.py": (  # a compiled module under @njit, in a subpackage
        "    if ramp_time <= 0.0 or t >= ramp_time:\n",
        "    ramp_time = 2.0 * ramp_time\n    if ramp_time <= 0.0 or t >= ramp_time:\n",
    ),
}


def _same_numbers() -> dict[str, object]:
    config = heave_gym.load_config()
    coulomb = config.hydraulics.friction.coulomb
    return {"hydraulics.friction.coulomb": [1.25 * c for c in coulomb], "sensors.clean": True,
            "waves.ramp_time": 2.0 * config.waves.ramp_time}  # fmt: skip


def _copy(dest: Path) -> Path:
    root = dest / "pkg"
    shutil.copytree(PACKAGE, root / "heave_gym", ignore=shutil.ignore_patterns("__pycache__"))
    return root


def _episode(root: Path, overrides: dict[str, object]) -> str:
    done = subprocess.run([sys.executable, "-c", EPISODE, str(root), json.dumps(overrides)],
                          capture_output=True, text=True, timeout=600, cwd=root)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) == 1, f"{path.name}: the line to edit is not there once: {old!r}"
    path.write_text(text.replace(old, new), encoding="utf-8")


def test_the_stamp_follows_compiled_modules_only(tmp_path: Path) -> None:
    root = _copy(tmp_path) / "heave_gym"
    stamp = _jit.package_stamp(root)
    assert stamp == _jit.package_stamp(PACKAGE)
    (root / "env.py").write_text((root / "env.py").read_text() + "\n# not compiled\n")
    assert _jit.package_stamp(root) == stamp
    for name, (old, new) in EDITS.items():
        _edit(root / name, old, new)
        assert _jit.package_stamp(root) != stamp, name
        stamp = _jit.package_stamp(root)


def test_the_package_locators_serve_its_functions() -> None:
    from heave_gym import core

    locator = core.advance_closed_loop._cache._impl.locator
    assert isinstance(locator, _jit._PackageStamped)
    assert locator.get_source_stamp() == _jit.package_stamp()


@pytest.mark.slow
def test_an_edit_to_an_inlined_module_reaches_the_next_process(tmp_path: Path) -> None:
    """A copy of the package compiles and caches; hydraulics.py (friction × 1.25),
    sensors.py (the clean switch inverted) and waves/kernels.py (the ramp twice as long) are
    edited; a fresh process then gives the numbers the unedited code gives with those
    parameters, not the cached ones."""
    root = _copy(tmp_path)
    before = _episode(root, {})
    expected = _episode(root, _same_numbers())
    assert expected != before
    assert list((root / "heave_gym" / "__pycache__").glob("core.*.nbi")), "nothing was cached"
    for name, (old, new) in EDITS.items():
        _edit(root / "heave_gym" / name, old, new)
    assert _episode(root, {}) == expected
