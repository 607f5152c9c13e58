"""The command line as a new user meets it: one-line errors for bad options and missing
extras, progress bars that open with their total, the compile notice, recorded commands."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import numba
import pytest

import heave_gym
from heave_gym import _jit, cli
from heave_gym.cli import main
from heave_gym.simulation import Simulation

SMALL = ["--seeds", "1", "--duration", "6", "--workers", "1"]


def _one_line_error(capsys: pytest.CaptureFixture, code: int, *needles: str) -> str:
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "Traceback" not in err and all(n in err for n in needles), err
    return err


@pytest.mark.parametrize("command", ["benchmark", "operability", "evaluate"])
def test_a_duration_within_the_ramp_in_names_the_option(command, tmp_path, capsys) -> None:
    extra = ["--model", str(tmp_path / "m.zip")] if command == "evaluate" else []
    code = main([command, *extra, "--duration", "5", "--out", str(tmp_path)])
    _one_line_error(capsys, code, "--duration", "ramp-in")
    assert not list(tmp_path.iterdir())  # found before any work


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["benchmark", "--seeds", "0"], "--seeds"),
        (["benchmark", "--seeds", "20000"], "--seeds"),
        (["benchmark", "--controllers", "nope"], "--controllers"),
        (["benchmark", "--sea-states", "stormy"], "--sea-states"),
        (["evaluate", "--model", "m.zip", "--seeds", "0"], "--seeds"),
        (["train", "--sea-states", ""], "--sea-states"),
        (["operability", "--hs", "0"], "--hs"),
    ],
)
def test_bad_option_values_give_one_argparse_line(args, needle, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(args)
    _one_line_error(capsys, exit_.value.code, needle)


@pytest.mark.parametrize("command", [["train"], ["evaluate", "--model", "m.zip"]])
def test_a_missing_extra_names_it(command, monkeypatch, capsys) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "torch" else real(name, *a))  # fmt: skip
    _one_line_error(capsys, main(command), "torch", "pip install 'heave-gym[rl]'")


@pytest.mark.parametrize("command", ["benchmark", "operability", "faults", "evaluate"])
def test_executor_ray_without_ray_names_the_extra(command, tmp_path, monkeypatch, capsys) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ray" else real(name, *a))  # fmt: skip
    model = ["--model", "agents/models/sac_residual/best_model.zip"] * (command == "evaluate")
    code = main([command, *model, "--executor", "ray", "--out", str(tmp_path)])
    _one_line_error(capsys, code, "ray not installed", "pip install 'heave-gym[ray]'")


def test_the_progress_bar_needs_rich_or_no_progress(monkeypatch, capsys) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "rich" else real(name, *a))  # fmt: skip
    _one_line_error(capsys, main(["train"]), "rich", "--no-progress")


def test_benchmark_progress_opens_with_its_total(tmp_path, capsys) -> None:
    code = main(["benchmark", *SMALL, "--controllers", "classical", "--no-plots",
                 "--out", str(tmp_path)])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0
    assert "benchmark:" in captured.err and "/2 [" in captured.err  # classical + passive
    assert "0run [" not in captured.err  # no empty bar before the total is known
    assert "plots" not in captured.out.splitlines()[-1]  # --no-plots: none reported
    assert not (tmp_path / "plots").exists()
    assert json.loads((tmp_path / "summary.json").read_text())["command"] == (
        f"heave-gym benchmark --seeds 1 --duration 6 --controllers classical --out {tmp_path}"
    )


def test_the_recorded_command_leaves_out_presentation_options() -> None:
    assert cli.options.recorded_command(["benchmark", "--workers", "3", "--no-progress", "--seeds",
                                  "2", "--workers=1", "--no-plots", "--executor", "ray",
                                  "--address=h:6379", "--address", "h:6379"]) == (
        "heave-gym benchmark --seeds 2"
    )  # fmt: skip


def _dispatcher(cached: bool, hooks: bool = False) -> SimpleNamespace:
    """A stand-in entry point whose cache holds a version (``cached``), with the fault hooks
    too (``hooks``): the argument types of a real loop's (:func:`_loop_types`)."""
    signatures = [(_loop_types(None),)] * cached + [(_loop_types(True),)] * (cached and hooks)
    return SimpleNamespace(_cache=SimpleNamespace(holds_any=lambda: cached,
                                                  signatures=lambda: signatures))  # fmt: skip


def _loop_types(hooks: bool | None):
    """numba's type of a batch's :class:`heave_gym.core.LoopParams` as an entry point takes it."""
    sim = Simulation(heave_gym.load_config(), 1, notice=False)
    return numba.typeof(tuple(sim.params._replace(hooks=hooks)))


def test_the_fault_hooks_have_their_own_notice(monkeypatch, capsys) -> None:
    """A batch's first episode with faults calls the loop with the fault hooks: noticed once
    per process when the cache lacks it, whatever the notice of the loop without them."""
    monkeypatch.setattr(_jit, "_notice", {"given": True, "hooks": False})
    monkeypatch.setattr(_jit, "entry_points", lambda: {"step": _dispatcher(True, hooks=True),
                                                       "threaded": _dispatcher(True)})  # fmt: skip
    _jit.compile_notice("step", hooks=True)
    assert capsys.readouterr().err == ""  # cached with the hooks
    _jit.compile_notice("step", "threaded", hooks=True)
    err = capsys.readouterr().err
    seconds = _jit.COMPILE_SECONDS["hooks"]
    assert f"compiling the fault hooks into the threaded batch loop, about {seconds} s" in err
    _jit.compile_notice("threaded", hooks=True)
    assert capsys.readouterr().err == ""  # once per process
    assert not _jit.kernels_cached(("threaded",), hooks=True) and _jit.kernels_cached(("step",))


def _entries(monkeypatch, stages: bool = False, **cached: bool) -> None:
    """Stand-ins for the closed loop's entry points and for the stages under them, cached or
    not (:func:`_jit.entry_points`, :func:`_jit.stages`)."""
    monkeypatch.setattr(_jit, "entry_points",
                        lambda: {name: _dispatcher(c) for name, c in cached.items()})  # fmt: skip
    monkeypatch.setattr(_jit, "stages", lambda: _dispatcher(stages))


def test_the_compile_notice_is_given_once_and_only_when_needed(monkeypatch, capsys) -> None:
    monkeypatch.setattr(_jit, "_notice", {"given": False})
    _entries(monkeypatch, stages=True, step=True, threaded=False, serial=False)
    _jit.compile_notice("step")
    assert capsys.readouterr().err == ""  # the env's entry is cached
    _jit.compile_notice("step", "threaded")
    err = capsys.readouterr().err  # the threaded entry alone: the per-tick stages are cached
    assert f"compiling the threaded batch loop, about {_jit.COMPILE_SECONDS['second']} s" in err
    assert "once per install" in err
    _entries(monkeypatch, step=False, threaded=False, serial=False)
    _jit.compile_notice("step", "threaded")
    assert capsys.readouterr().err == ""  # once per process
    monkeypatch.setattr(_jit, "_notice", {"given": False})
    _jit.compile_notice("step", "threaded")  # nothing cached: the stages and both entries
    seconds = _jit.COMPILE_SECONDS["first"] + _jit.COMPILE_SECONDS["second"]
    err = capsys.readouterr().err
    assert f"about {seconds} s" in err and "the closed loop" in err
    assert "for the single env's step and the threaded batch loop" in err
    monkeypatch.setattr(_jit, "_notice", {"given": False})
    _entries(monkeypatch, stages=True, step=False, threaded=False, serial=True)
    _jit.compile_notice("step")  # the stages are cached: the entry alone
    assert f"about {_jit.COMPILE_SECONDS['second']} s" in capsys.readouterr().err
    monkeypatch.setattr(_jit, "_notice", {"given": False})
    _entries(monkeypatch, stages=False, step=False, threaded=False, serial=True)
    _jit.compile_notice("step")  # another entry cached, the stages not (another version's)
    assert f"about {_jit.COMPILE_SECONDS['first']} s" in capsys.readouterr().err


def test_the_notice_names_the_entry_points_that_are_called(monkeypatch) -> None:
    """An environment notices the entry its steps call, a bare simulation its own."""
    import heave_gym.batch
    import heave_gym.simulation
    from heave_gym.batch import EnvBatch
    from heave_gym.config import load_config
    from heave_gym.simulation import Simulation

    asked: list[tuple[str, ...]] = []
    for module in (heave_gym.batch, heave_gym.simulation):
        monkeypatch.setattr(module, "compile_notice", lambda *names: asked.append(names))
    config = load_config()
    EnvBatch(config, 1)
    EnvBatch(config, 2)
    Simulation(config, 1)
    Simulation(config, 2)
    assert asked == [("step",), ("threaded",), ("serial",), ("threaded",)]
    assert set(_jit.ENV_ENTRIES) == {"step", "threaded"} <= set(_jit.entry_points())


def test_warming_the_kernels_calls_what_environments_call(monkeypatch) -> None:
    """A Ray worker warms the kernels until kernels_cached() holds: the evaluations it runs
    call exactly the entry points that checks (ENV_ENTRIES)."""
    from heave_gym import core, task
    from heave_gym.executors import warm_kernels

    monkeypatch.setattr(_jit, "_notice", {"given": True, "hooks": True})  # the stand-ins have
    called: set[str] = set()  # no cache for the notice to look at
    where = {"step": (task, "advance_step"), "serial": (core, "advance_closed_loop"),
             "threaded": (core, "advance_closed_loop_parallel")}  # fmt: skip
    assert set(where) == set(_jit.entry_points())
    for name, (module, attr) in where.items():
        entry = getattr(module, attr)
        monkeypatch.setattr(module, attr,
                            lambda *a, _e=entry, _n=name: called.add(_n) or _e(*a))  # fmt: skip
    warm_kernels()
    assert called == set(_jit.ENV_ENTRIES)
    called.clear()
    warm_kernels(faults=True)  # and their versions with the fault hooks (the faults sweep's)
    assert called == set(_jit.ENV_ENTRIES)
    monkeypatch.undo()
    assert _jit.kernels_cached(hooks=True)


def test_the_readme_quotes_the_notice_of_a_first_run(monkeypatch, capsys) -> None:
    root = Path(__file__).resolve().parents[1]
    readme = " ".join((root / "README.md").read_text(encoding="utf-8").split())
    notes = " ".join((root / "docs" / "development.md").read_text(encoding="utf-8").split())
    monkeypatch.setattr(_jit, "_notice", {"given": False})
    _entries(monkeypatch, step=False, threaded=True, serial=True)
    _jit.compile_notice("step")
    notice = capsys.readouterr().err.removeprefix("heave-gym: ").strip()
    assert notice.split(" (later runs")[0] in readme
    first = _jit.COMPILE_SECONDS["first"]
    assert f"about {first} s for the first closed-loop entry point" in notes


def test_a_worker_gives_no_notice(monkeypatch, capsys) -> None:
    monkeypatch.setattr(_jit, "_notice", {"given": False})
    _entries(monkeypatch, step=False, threaded=False, serial=False)
    _jit.quiet_compile_notice()
    _jit.compile_notice("step")
    assert capsys.readouterr().err == ""


def test_the_train_message_names_what_was_written(tmp_path: Path, capsys) -> None:
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    code = main(["train", "--steps", "100", "--eval-freq", "1000", "--eval-seeds", "1",
                 "--checkpoint-freq", "0", "--no-progress", "--out", str(out)])  # fmt: skip
    message = capsys.readouterr().out.splitlines()[-1]
    assert code == 0 and not (out / "checkpoints").exists()
    assert "checkpoints" not in message and "curve.csv" in message and "tb/" in message
