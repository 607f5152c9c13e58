"""Benchmark sweeps: independent of the number of workers, resumable, atomic, and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from heave_gym import benchmark as bm
from heave_gym.cli import main
from heave_gym.results import Run

RUNS = [Run("default", "moderate", c, s) for c in ("classical", "passive") for s in (0, 1)]
DURATION = 6.0  # 1 s after the 5 s ramp-in


def sweep(out: Path, workers: int = 1) -> dict:
    return bm.run_sweep(None, {"default": {}}, RUNS, DURATION, out, workers=workers,
                        traces=[RUNS[0].key])  # fmt: skip


def metrics(records: dict) -> dict:
    return {k: v["metrics"] for k, v in records.items()}


@pytest.mark.slow(seconds=14)
def test_results_do_not_depend_on_the_number_of_workers(tmp_path: Path) -> None:
    one = sweep(tmp_path / "one", workers=1)
    two = sweep(tmp_path / "two", workers=2)
    assert metrics(one) == metrics(two)
    np.testing.assert_array_equal(bm.load_trace(tmp_path / "one", RUNS[0]),
                                  bm.load_trace(tmp_path / "two", RUNS[0]))  # fmt: skip


def test_resume_redoes_only_missing_corrupt_or_stale_runs(tmp_path: Path) -> None:
    first = sweep(tmp_path)
    files = {r.key: tmp_path / "runs" / f"{r.key}.json" for r in RUNS}
    stamps = {k: f.stat().st_mtime_ns for k, f in files.items()}
    files[RUNS[1].key].unlink()  # missing
    files[RUNS[2].key].write_text('{"metrics": {"rms_e": 1')  # torn file
    stale = json.loads(files[RUNS[3].key].read_text())
    stale["digest"] = "other-parameters"
    files[RUNS[3].key].write_text(json.dumps(stale))
    with pytest.warns(RuntimeWarning, match="damaged"):  # the torn file, not the stale one
        again = sweep(tmp_path)
    assert metrics(again) == metrics(first)
    assert files[RUNS[0].key].stat().st_mtime_ns == stamps[RUNS[0].key]  # kept, not redone
    for run in RUNS[1:]:
        assert json.loads(files[run.key].read_text())["digest"] == first[run.key]["digest"]


def test_interrupted_sweep_leaves_no_corrupt_file(tmp_path: Path, monkeypatch) -> None:
    real = bm.write_json
    calls = {"n": 0}

    def flaky(path: Path, data: object) -> Path:
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # the user presses Ctrl-C while the third file is written
        return real(path, data)

    monkeypatch.setattr(bm, "write_json", flaky)
    with pytest.raises(KeyboardInterrupt):
        sweep(tmp_path)
    written = list((tmp_path / "runs").rglob("*.json"))
    assert len(written) == 2 and all(json.loads(f.read_text())["metrics"] for f in written)
    assert not list(tmp_path.rglob(".*"))  # no temporary file left behind
    monkeypatch.setattr(bm, "write_json", real)
    assert len(sweep(tmp_path)) == len(RUNS)


def test_cli_benchmark_writes_table_json_and_plots(tmp_path: Path, capsys) -> None:
    code = main(["benchmark", "--seeds", "2", "--duration", "6", "--controllers",
                 "classical,no_nullspace", "--workers", "1", "--no-progress",
                 "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    table = capsys.readouterr().out
    assert "| classical |" in table and "| passive |" in table
    summary = json.loads((tmp_path / "summary.json").read_text())
    stats = summary["results"]["moderate"]["classical"]
    assert len(stats["rms_e"]["values"]) == 2 and 0.0 < stats["ratio"]["mean"] < 1.0
    for name in ("base_motion", "pressures", "joints", "errors", "controllers"):
        assert (tmp_path / "plots" / "moderate" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--seeds", "-3"], "--seeds: expected a positive integer"),
        (["--sea-states", "storm"], "--sea-states: storm not among the sea states"),
        (["--duration", "abc"], "--duration"),
        (["--set", "nokey"], "--set: expected KEY=VALUE"),
        (["--set", "sim.dt_agnt=1"], "sim.dt_agnt: unknown key"),
    ],
)
def test_cli_bad_options_give_one_line(argv: list[str], message: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        code = main(["benchmark", *argv])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
