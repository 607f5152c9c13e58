"""The committed gain searches and agent evaluations reproduce, at a fraction of their cost.

Each runs here in full, as the README's regeneration command writes it, with most of its
episodes' results taken from the committed files and a sample of them simulated again, which
must give the committed numbers to the last bit; the files written must equal the committed
ones byte for byte.

A search (``scripts/tune_controller.py``) is a deterministic function of its candidates'
scores: which candidates a stage scores follows from the previous stages' scores, and the files
it writes from all of them. So the search runs here in full, as the README's regeneration
command writes it, with every candidate's score taken from the committed ``tuning.json`` (a
candidate the committed search did not score fails the test), except for a sample that is
simulated again and must give the committed score to the last bit: the winner, the worst
candidate of the first stage and the median one of the second. The feed-forward calibration
(``--calibrate-ff``) is simulated in full. The files written must equal the committed ones
byte for byte. A candidate's score does not depend on the others in its batch (the batch's
members are independent, ``tests/test_plant.py``), so scoring the sample alone gives the
numbers the full search gave.

An evaluation (``heave-gym evaluate``) runs each agent (a controller alone, a residual or a
pure-RL agent) on the held-out seeds of each sea state as one batch, and writes the summary
and its plots from the batches' metrics and the first seed's traces. Here the batches of one
sea state (each in turn over the evaluations) that involve a policy, and that of the
controller under the residual, run again, whole (a network's output for one row can differ
in its last bits with the batch's size); the others give their committed metrics, from
``summary.json``, and no trace, so that the error plot of the other sea states is the one
file not compared.
"""

from __future__ import annotations

import importlib.util
import json
import shlex
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the README's regeneration command of each committed search (``tests/test_readme.py`` does
#: not run these, it lists them from here)
SEARCHES = {
    "tuning": "python scripts/tune_controller.py --calibrate-ff --out baselines/results/tuning",
    "tuning_enhanced": "python scripts/tune_controller.py --controller enhanced --out "
    "baselines/results/tuning_enhanced",
}
#: the inputs of a candidate's score: its parameters (the columns before the scores)
SCORES = ("rms_e", "min_margin", "saturation", "feasible")


def _script() -> Any:
    path = ROOT / "scripts" / "tune_controller.py"
    spec = importlib.util.spec_from_file_location("tune_controller", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _key(candidate: dict[str, Any]) -> tuple:
    return tuple(sorted((k, v) for k, v in candidate.items() if k not in SCORES))


@pytest.mark.slow(seconds=12)
@pytest.mark.parametrize("name", list(SEARCHES))
def test_a_committed_search_reproduces_from_its_scores(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = ROOT / "baselines" / "results" / name
    committed = json.loads((folder / "tuning.json").read_text())
    scored = {_key(row): row for stage in committed["stages"] for row in stage}
    second = sorted(committed["stages"][1], key=_rms)
    sample = {_key(committed["best"]), _key(max(committed["stages"][0], key=_rms)),
              _key(second[len(second) // 2])}  # fmt: skip
    tune = _script()
    real_score = tune.score
    checked: list[tuple] = []

    def from_committed(config, cands, seeds, duration, margin, controller="classical"):
        for c in cands:
            assert _key(c) in scored, f"{name}: a candidate the committed search did not score: {c}"
        again = [c for c in cands if _key(c) in sample and _key(c) not in checked]
        for row in real_score(config, again, seeds, duration, margin, controller) if again else []:
            assert row == scored[_key(row)], (
                f"{name}: simulated again {row}, committed {scored[_key(row)]}"
            )
            checked.append(_key(row))
        return [dict(scored[_key(c)]) for c in cands]

    monkeypatch.setattr(tune, "score", from_committed)
    argv = shlex.split(SEARCHES[name])[2:]
    argv[argv.index("--out") + 1] = str(tmp_path)
    monkeypatch.chdir(ROOT)
    assert tune.main(argv) == 0
    assert sorted(checked) == sorted(sample), "the sample was not all scored again"
    for file in ("tuning.json", "tuning.md"):
        assert (tmp_path / file).read_bytes() == (folder / file).read_bytes(), file


def _rms(row: dict[str, Any]) -> float:
    return row["rms_e"]


#: the README's regeneration command of each committed evaluation
EVALUATIONS = {
    "sac_residual/evaluation": "heave-gym evaluate --model agents/models/sac_residual/"
    "best_model.zip --pure-model agents/models/sac_pure/best_model.zip --controllers enhanced "
    "--out agents/models/sac_residual/evaluation",
    "sac_residual/evaluation_nominal": "heave-gym evaluate --model agents/models/sac_residual/"
    "best_model.zip --randomize off --controllers enhanced --out "
    "agents/models/sac_residual/evaluation_nominal",
    "sac_residual_faults/evaluation": "heave-gym evaluate --model agents/models/"
    "sac_residual_faults/best_model.zip --controllers classical --out "
    "agents/models/sac_residual_faults/evaluation",
    "sac_residual_enhanced/evaluation": "heave-gym evaluate --model agents/models/"
    "sac_residual_enhanced/best_model.zip --controllers classical --out "
    "agents/models/sac_residual_enhanced/evaluation",
}
#: the README's commands that regenerate committed results and run here
SAMPLED = (*SEARCHES.values(), *EVALUATIONS.values())


@pytest.mark.slow(seconds=18)
@pytest.mark.parametrize("name", list(EVALUATIONS))
def test_a_committed_evaluation_reproduces_from_its_batches(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("stable_baselines3")
    from heave_gym import plots
    from heave_gym.cli import main
    from heave_gym.rl import evaluation

    folder = ROOT / "agents" / "models" / name
    committed = json.loads((folder / "summary.json").read_text())
    presets = list(committed["results"])
    sampled = presets[list(EVALUATIONS).index(name) % len(presets)]  # each sea state in turn
    real_group, real_plot = evaluation._group, plots.plot_errors
    # the evaluation runs its batches sea state by sea state, its agents in its table's order
    order = iter([(p, row) for p, rows in committed["results"].items() for row in rows])
    again: list[str] = []

    def from_committed(config, preset, policy, kw, seeds, duration, tick=None):
        expected, row = next(order)
        assert preset == expected, (preset, expected)
        values = committed["results"][preset][row]
        metrics = [{m: v["values"][i] for m, v in values.items() if m != "ratio"}
                   for i in range(len(seeds))]  # fmt: skip
        if preset != sampled or (policy is None and row != _row(committed)):
            return list(zip(seeds, metrics, strict=True)), None
        fresh, trace = real_group(config, preset, policy, kw, seeds, duration, tick)
        for (seed, mine), theirs in zip(fresh, metrics, strict=True):
            assert {m: mine[m] for m in theirs} == theirs, f"{name}: {preset} {row} seed {seed}"
        again.append(row)
        return fresh, trace

    def plot_errors(traces, path):
        if all(trace is not None for trace in traces.values()):
            return real_plot(traces, path)
        return path

    monkeypatch.setattr(evaluation, "_group", from_committed)
    monkeypatch.setattr(plots, "plot_errors", plot_errors)
    argv = shlex.split(EVALUATIONS[name])[1:]
    argv[argv.index("--out") + 1] = str(tmp_path)
    monkeypatch.chdir(ROOT)
    assert main(argv) == 0
    assert "residual" in again and len(again) >= 2, again
    others = {f"errors_{p}.png" for p in committed["results"] if p != sampled}
    for file in sorted(p.name for p in folder.iterdir()):
        if file not in others:
            assert (tmp_path / file).read_bytes() == (folder / file).read_bytes(), file


def _row(summary: dict[str, Any]) -> str:
    """The row of the controller the residual was trained on (``classical`` for the paper's,
    else its name)."""
    controller = summary["env_kwargs"].get("controller", "classical")
    return controller.rpartition(":")[2] if ":" in controller else controller
