"""Stale compiled code cannot run, and an edit recompiles only what it touches.

numba keys each cached function on its own source file's time and size, while a compiled
function carries the code of the kernels it inlines and of the functions it calls.
heave_gym._jit caches each function under :func:`heave_gym._jit.function_stamp`, a digest of
its code and of every global it reads, the functions it calls by their own stamps. These tests
edit a copy of the package and check, in fresh processes, which stamps change, which
functions compile, and that the next process runs the edited code.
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

#: the stamps of every compiled function of a copy of the package; argv[1]: the copy's folder
STAMPS = """
import json, sys
sys.path.insert(0, sys.argv[1])
import heave_gym, heave_gym.task, heave_gym.enhanced, heave_gym.supervisor
from heave_gym import _jit
from numba.core.dispatcher import Dispatcher
assert heave_gym.__file__.startswith(sys.argv[1]), heave_gym.__file__
stamps = {f"{name}.{k}": _jit.function_stamp(v) for name, module in list(sys.modules.items())
          if name.startswith("heave_gym") for k, v in vars(module).items()
          if isinstance(v, Dispatcher) and v.py_func.__module__ == name}
print(json.dumps({"stamps": stamps, "fallbacks": _jit.FALLBACKS}))
"""

#: one short env episode, its numbers digested, and the functions the process compiled;
#: argv[1]: the copy's folder, argv[2]: overrides, argv[3]: the controller
EPISODE = """
import hashlib, json, sys
sys.path.insert(0, sys.argv[1])
from numba.core import event
compiled = []
class Names(event.Listener):
    def on_start(self, ev):
        fn = ev.data["dispatcher"].py_func
        compiled.append(f"{fn.__module__}.{fn.__qualname__}")
    def on_end(self, ev):
        pass
event.register("numba:compile", Names())
import gymnasium as gym
import numpy as np
import heave_gym
assert heave_gym.__file__.startswith(sys.argv[1]), heave_gym.__file__
env = gym.make("HeaveComp-v0", config=json.loads(sys.argv[2]), controller=sys.argv[3])
obs, _ = env.reset(seed=3)
digest = hashlib.sha256(obs.tobytes())
for _ in range(50):
    obs, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    digest.update(obs.tobytes() + np.float64(reward).tobytes() + info["tool_error"].tobytes())
print(json.dumps({"digest": digest.hexdigest(),
                  "compiled": sorted({c for c in compiled if c.startswith("heave_gym")})}))
"""

#: code edits, and the parameter overrides that give the unedited code the same numbers
EDITS = {
    "hydraulics.py": (
        "    level = row[HYD.F_COULOMB]\n",
        "    level = 1.25 * row[HYD.F_COULOMB]\n",
    ),
    "sensors.py": ("    if sp[S.CLEAN] != 0.0:\n", "    if sp[S.CLEAN] == 0.0:\n"),
    "waves/kernels.py": (  # a compiled module in a subpackage
        "    if ramp_time <= 0.0 or t >= ramp_time:\n",
        "    ramp_time = 2.0 * ramp_time\n    if ramp_time <= 0.0 or t >= ramp_time:\n",
    ),
}

#: edits numba does not see: a comment, a docstring, and lines added above every function
COSMETIC = {
    "hydraulics.py": (
        '    """Smoothed Coulomb + viscous friction (optional Stribeck peak), N, opposing ẋ."""\n',
        '    """Coulomb and viscous friction, smoothed, N, against ẋ."""  # reworded\n',
    ),
    "core.py": ("import numpy as np\n", "import numpy as np\n\n# a comment\n# and another\n"),
}

#: an edit to the paper's controller's code that keeps its numbers (a product commuted, in
#: one kernel of controller.py)
CONTROLLER_EDIT = ("controller.py", "    v_hat = c_i * y[Y.QD + i]\n",
                   "    v_hat = y[Y.QD + i] * c_i\n")  # fmt: skip


def _same_numbers() -> dict[str, object]:
    config = heave_gym.load_config()
    coulomb = config.hydraulics.friction.coulomb
    return {"hydraulics.friction.coulomb": [1.25 * c for c in coulomb], "sensors.clean": True,
            "waves.ramp_time": 2.0 * config.waves.ramp_time}  # fmt: skip


def _copy(dest: Path) -> Path:
    root = dest / "pkg"
    shutil.copytree(PACKAGE, root / "heave_gym", ignore=shutil.ignore_patterns("__pycache__"))
    return root


def _run(script: str, *args: str) -> dict:
    done = subprocess.run([sys.executable, "-c", script, *args], capture_output=True,
                          text=True, timeout=900, cwd=args[0])  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _stamps(root: Path) -> dict[str, str]:
    found = _run(STAMPS, str(root))
    assert found["fallbacks"] == []  # every global a kernel reads is digested by value
    return found["stamps"]


def _episode(root: Path, overrides: dict[str, object], controller: str = "classical") -> dict:
    return _run(EPISODE, str(root), json.dumps(overrides), controller)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) == 1, f"{path.name}: the line to edit is not there once: {old!r}"
    path.write_text(text.replace(old, new), encoding="utf-8")


def test_a_stamp_follows_the_code_and_what_it_calls(tmp_path: Path) -> None:
    """Comments, docstrings and moved lines change no stamp; an edit to the friction kernel
    changes its stamp and those of the functions that call it, directly or not, and no
    other: not the controllers (called through their addresses), not the waves."""
    root = _copy(tmp_path)
    before = _stamps(root)
    assert len(before) > 90 and len(set(before.values())) == len(before)
    for name, (old, new) in COSMETIC.items():
        _edit(root / "heave_gym" / name, old, new)
    assert _stamps(root) == before
    _edit(root / "heave_gym" / "hydraulics.py", *EDITS["hydraulics.py"])
    after = _stamps(root)
    changed = {name for name in before if after[name] != before[name]}
    assert {"heave_gym.hydraulics.friction_force", "heave_gym.hydraulics.cylinder_rates",
            "heave_gym.core.plant_rhs", "heave_gym.core.physics_tick",
            "heave_gym.core.closed_loop_member", "heave_gym.task.advance_step"} <= changed
    assert not any(name.startswith(("heave_gym.controller.", "heave_gym.enhanced.",
                                    "heave_gym.supervisor.", "heave_gym.waves.",
                                    "heave_gym.kinematics.", "heave_gym.sensors."))
                   for name in changed), sorted(changed)  # fmt: skip
    assert "heave_gym.hydraulics.valve_flows" not in changed  # friction's neighbour


def test_the_startup_benchmark_edits_lines_that_are_there() -> None:
    """scripts/bench_startup.py times the first step after edits like these: each edits one
    line that is in the package once."""
    import importlib.util

    path = PACKAGE.parent / "scripts" / "bench_startup.py"
    spec = importlib.util.spec_from_file_location("bench_startup", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for module_name, old, new, _ in module.EDITS.values():
        text = (PACKAGE / module_name).read_text(encoding="utf-8")
        assert text.count(old) == 1 and new not in text, (module_name, old)


def test_the_package_functions_are_cached_under_their_stamps() -> None:
    from heave_gym import core, waves
    from heave_gym.controller import CLASSICAL

    for dispatcher in (core.advance_closed_loop, waves.kernels.base_table, CLASSICAL.step):
        cache = dispatcher._cache
        assert isinstance(cache, _jit.StampedCache)
        assert _jit.function_stamp(dispatcher)[:16] in cache._index()._index_name


@pytest.mark.slow(seconds=80)
@pytest.mark.cold_cache
def test_an_edit_recompiles_what_it_touches_and_reaches_the_next_process(tmp_path: Path) -> None:
    """A copy of the package compiles and caches. Comments and docstrings edited: the next
    process compiles nothing. hydraulics.py (friction × 1.25), sensors.py (the clean switch
    inverted) and waves/kernels.py (the ramp twice as long) edited: a fresh process gives
    the numbers the unedited code gives with those parameters, not the cached ones, and does
    not recompile the controller. The paper's controller edited: only it recompiles."""
    root = _copy(tmp_path)
    first = _episode(root, {})
    assert "heave_gym.core.closed_loop_member" in first["compiled"]
    # an episode without faults compiles none of the fault hooks (core.LoopParams.hooks)
    assert not any(c.startswith("heave_gym.faults.") for c in first["compiled"])
    expected = _episode(root, _same_numbers())
    assert expected["digest"] != first["digest"] and expected["compiled"] == []
    assert list((root / "heave_gym" / "__pycache__").glob("core.*.nbi")), "nothing was cached"
    for name, (old, new) in COSMETIC.items():
        _edit(root / "heave_gym" / name, old, new)
    again = _episode(root, {})
    assert again == {"digest": first["digest"], "compiled": []}
    for name, (old, new) in EDITS.items():
        _edit(root / "heave_gym" / name, old, new)
    edited = _episode(root, {})
    assert edited["digest"] == expected["digest"]
    assert "heave_gym.core.closed_loop_member" in edited["compiled"]
    assert not any(c.startswith("heave_gym.controller.") for c in edited["compiled"])
    _edit(root / "heave_gym" / CONTROLLER_EDIT[0], *CONTROLLER_EDIT[1:])
    tuned = _episode(root, {})
    assert tuned["digest"] == expected["digest"]
    assert {"heave_gym.controller.actuator", "heave_gym.controller.classical_step"} <= set(
        tuned["compiled"]) and all(c.startswith("heave_gym.controller.") for c in tuned["compiled"])
