"""The controller interface: plug-in controllers in the compiled loop, chosen by name or path.

The worked example ``examples/pi_controller.py`` runs through the env, the evaluation and the
benchmark; a controller's own behaviour is checked against what its law implies (the valve
residual adds to its command exactly, a target step is reached); selection errors name the
controller; and an edit to a controller's file recompiles it, even one that keeps the file's
size and time stamp.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import heave_gym
from heave_gym import controller as ctl
from heave_gym import core
from heave_gym.config import ConfigError
from heave_gym.controllers import REPORT, RP, Controller, compiled, names, resolve
from heave_gym.evaluation import Episode, evaluate
from heave_gym.layout import Layout, field
from heave_gym.simulation import Simulation, episode_rngs
from heave_gym.task import OBS
from heave_gym.waves import make_base_motion

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = f"{ROOT / 'examples' / 'pi_controller.py'}:PI"
CFG = heave_gym.load_config()
FIXED_BASE = {"waves.kind": "sinusoid", "waves.sinusoid.heave_amplitude": 0.0,
              "waves.sinusoid.pitch_amplitude": 0.0}  # fmt: skip


def test_names_cover_the_paper_controller_and_its_ablations() -> None:
    assert set(ctl.ABLATIONS) <= set(names())
    for name, overrides in ctl.ABLATIONS.items():
        sel = resolve(name)
        assert sel.controller is ctl.CLASSICAL and dict(sel.overrides) == overrides
        np.testing.assert_array_equal(sel.pack(CFG), ctl.pack_controller(CFG.replace(overrides)))


def test_the_example_holds_the_tool_point_on_waves_better_than_passive() -> None:
    eps = [Episode("moderate", s, controller=c) for c in (EXAMPLE, "passive") for s in (0, 1)]
    res = evaluate(CFG, eps, duration=12.0)
    pi, passive = [r.metrics["rms_e"] for r in res[:2]], [r.metrics["rms_e"] for r in res[2:]]
    assert max(pi) < 0.6 * min(passive)  # it compensates (a PI without feed-forward: lags)
    assert all(r.episode.controller == e.controller for r, e in zip(res, eps, strict=True))


def test_the_example_reaches_a_step_of_its_target() -> None:
    """On a still base the joint reference follows a 5 cm step of the global target and the
    PI brings the cylinders there: the true tool error ends below 1 mm."""
    cfg = heave_gym.load_config(overrides=FIXED_BASE)
    sim = Simulation(cfg, 1, controller=EXAMPLE)
    waves, sensors, _ = episode_rngs(0)
    sim.reset(0, make_base_motion(cfg, waves), sensors)
    target = sim.controller.state.index.TARGET
    sim.cs[0, target + 1] += 0.05
    sim.target[0, 1] += 0.05
    log = np.concatenate([sim.run() for _ in range(200)], axis=1)[0]  # 4 s
    err = np.hypot(log[:, core.LOG.E], log[:, core.LOG.E + 1])
    assert err[0] > 0.045
    assert err[3000:].max() < 1e-3, f"{1e3 * err[3000:].max():.3f} mm after 3 s"


def test_a_valve_residual_adds_to_the_example_command_exactly() -> None:
    logs = []
    for a in (0.0, 0.5):
        env = gym.make("HeaveComp-v0", controller=EXAMPLE, residual_mode="valve")
        env.reset(seed=3)
        env.step(np.full(3, a, np.float32))
        logs.append(env.unwrapped.batch.last_log[0, 0, core.LOG.U : core.LOG.U + 3])
    scale = CFG.env.residual_scale.valve
    np.testing.assert_allclose(logs[1] - logs[0], 0.5 * scale, rtol=0, atol=1e-12)


def test_the_observation_shows_the_controller_report() -> None:
    env = gym.make("HeaveComp-v0", controller=EXAMPLE)
    env.reset(seed=1)
    obs = env.step(np.zeros(3, np.float32))[0]
    batch = env.unwrapped.batch
    s = batch.sim.cs[0]
    inv = batch.task.params.inv_scale
    np.testing.assert_allclose(obs[OBS.XERR : OBS.XERR + 2],
                               s[RP.XERR : RP.XERR + 2] * inv[OBS.XERR : OBS.XERR + 2],
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_allclose(obs[OBS.QDREF : OBS.QDREF + 3],
                               s[RP.QDREF : RP.QDREF + 3] * inv[OBS.QDREF : OBS.QDREF + 3],
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_allclose(obs[OBS.U : OBS.U + 3], np.clip(s[RP.U : RP.U + 3], -1, 1),
                               rtol=1e-6)  # fmt: skip


def test_a_bad_controller_name_or_path_names_it() -> None:
    with pytest.raises(ConfigError, match="'nosuch' is not one of classical"):
        resolve("nosuch")
    with pytest.raises(ConfigError, match="cannot import 'no_such_module'"):
        resolve("no_such_module:X")
    with pytest.raises(ConfigError, match="PI2 is missing"):
        resolve(EXAMPLE + "2")
    with pytest.raises(ConfigError, match=r"is Layout, not a heave_gym\.controllers\.Controller"):
        resolve(EXAMPLE.replace(":PI", ":PARAMS"))
    with pytest.raises(ConfigError, match="no file"):
        resolve("missing/file.py:PI")
    with pytest.raises(ConfigError, match="controller 'pi_lengths' takes the residual modes"):
        gym.make("HeaveComp-v0", controller=EXAMPLE, residual_mode="joint_velocity")
    with pytest.raises(ConfigError, match=r"pure RL.*'pi_lengths' cannot"):
        gym.make("HeaveComp-v0", controller=EXAMPLE, classical=False)


def test_a_controller_whose_layout_does_not_fit_is_refused_by_name() -> None:
    step = resolve(EXAMPLE).controller.step
    params = Layout("bad_p", "BP", "p", [field("K", "1", "gain")])
    no_report = Layout("bad_s", "BS", "s", [field("INT", "1", "integrators", size=3)])
    with pytest.raises(ConfigError, match=r"controller 'mine'.*must begin with"):
        Controller("mine", step, params, no_report)
    with pytest.raises(ConfigError, match=r"controller 'mine'.*compiled with"):
        Controller("mine", lambda *a: None, params, Layout("ok_s", "OS", "s", list(REPORT)))
    sel = resolve(EXAMPLE)
    with pytest.raises(ValueError, match=r"cp: expected shape \(1, \d+\) \(controller"):
        Simulation(CFG, 1, cp=np.zeros((1, 3)), controller=sel)


def test_compiled_refuses_a_wrong_signature() -> None:
    with pytest.raises(Exception):  # noqa: B017  (numba's typing error: a 4-argument step)

        @compiled
        def four(y: np.ndarray, res: np.ndarray, p: np.ndarray, s: np.ndarray) -> None:
            pass


STALE = textwrap.dedent("""
    import numpy as np
    from heave_gym.controllers import compiled

    @compiled
    def step(y, res, p, s, u):
        u[0] = VALUE

    u = np.zeros(3)
    step(np.zeros(16), np.zeros(8), np.zeros(1), np.zeros(10), u)
    print(u[0])
""")


def test_an_edited_controller_file_recompiles_even_with_its_old_size_and_time(
    tmp_path: Path,
) -> None:
    """numba alone keys a cache on a file's time stamp and size; a controller's cache is also
    keyed on its bytes (and the package's), so this edit cannot run stale code."""
    path = tmp_path / "mine.py"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = []
    for value in ("0.25", "0.75"):
        path.write_text(STALE.replace("VALUE", value))
        os.utime(path, (1.0e9, 1.0e9))
        run = subprocess.run([sys.executable, str(path)], capture_output=True, text=True,
                             env=env, check=True)  # fmt: skip
        out.append(float(run.stdout.split()[-1]))
    assert out == [0.25, 0.75]
    assert any((tmp_path / "cache").rglob("*.nbi"))  # it was cached, not only compiled


def test_benchmark_runs_a_controller_by_path(tmp_path: Path) -> None:
    from heave_gym.cli import main

    out = tmp_path / "b"
    code = main(["benchmark", "--seeds", "1", "--duration", "6", "--controllers",
                 f"classical,{EXAMPLE}", "--out", str(out), "--no-plots", "--workers", "1",
                 "--no-progress"])  # fmt: skip
    assert code == 0
    import json

    table = json.loads((out / "summary.json").read_text())["results"]["moderate"]
    assert set(table) == {"classical", EXAMPLE, "passive"}
    assert table[EXAMPLE]["rms_e"]["mean"] > table["classical"]["rms_e"]["mean"]


def test_a_bad_controller_on_the_command_line_is_one_error(capsys: pytest.CaptureFixture) -> None:
    from heave_gym.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["benchmark", "--controllers", "classical,nosuch"])
    assert exit_.value.code == 2
    assert "'nosuch' is not one of" in capsys.readouterr().err


def test_a_pickled_env_with_a_controller_of_ones_own_goes_on_in_another_process(
    tmp_path: Path,
) -> None:
    """The controller travels by name and its step's addresses are taken again where the
    env is unpickled (the ones of the pickling process would be meaningless there)."""
    import pickle

    env = gym.make("HeaveComp-v0", controller=EXAMPLE).unwrapped
    env.reset(seed=5)
    (tmp_path / "env.pkl").write_bytes(pickle.dumps(env))
    code = textwrap.dedent("""
        import pickle, sys
        import numpy as np
        with open(sys.argv[1], "rb") as f:
            env = pickle.load(f)
        obs = env.step(np.full(3, 0.1, np.float32))[0]
        sys.stdout.write(obs.tobytes().hex())
    """)
    run = subprocess.run([sys.executable, "-c", code, str(tmp_path / "env.pkl")],
                         capture_output=True, text=True, check=True, cwd=ROOT)  # fmt: skip
    obs = env.step(np.full(3, 0.1, np.float32))[0]
    assert run.stdout == obs.tobytes().hex()
