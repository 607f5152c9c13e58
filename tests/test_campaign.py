"""Training campaigns (heave-gym sweep): the example file holds the committed agent's training,
bad files name the key, and a campaign on Ray Tune runs, summarises and resumes."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from heave_gym.cli import build_parser, main
from heave_gym.cli.train import settings_of
from heave_gym.rl.campaign import load_campaign, train_arguments
from heave_gym.rl.hyperparameters import load_hyperparams

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "agents" / "campaigns" / "residual.yaml"
COMMITTED = ROOT / "agents" / "models" / "sac_residual" / "model.json"

TINY = """\
name: tiny
train:
  steps: {steps}
  eval_freq: 200
  eval_seeds: 1
  checkpoint_freq: {checkpoint}
  hp.learning_starts: 100
  hp.buffer_size: 5000
  hp.n_envs: 2
grid:
  seed: {seeds}
evaluate: {{seeds: 2, sea_states: [moderate], duration: 8.0}}
"""


def test_the_committed_agent_is_a_trial_of_the_example_campaign() -> None:
    campaign = load_campaign(EXAMPLE)
    points = campaign.points()
    assert len(points) == 30
    point = {"algo": "sac", "seed": 0, "sea_states": ["moderate", "rough"]}
    assert point in points
    trial = train_arguments(campaign.settings(point))
    args = build_parser().parse_args(["train", "--warmup", "5000"])  # the README's command
    assert trial == train_arguments(settings_of(args))
    meta = json.loads(COMMITTED.read_text())
    assert meta["algo"] == campaign.settings(point)["algo"]
    assert meta["env_kwargs"] == trial["env_kwargs"]
    assert meta["seed"] == trial["seed"] and "config" not in meta
    hp = load_hyperparams("sac")
    assert meta["timesteps"] == hp["n_timesteps"] and trial["total_steps"] is None
    assert meta["hyperparams"]["learning_rate"] == hp["learning_rate"]
    assert trial["hyperparameters"] is None and trial["warmup"] == 5000


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("grids: {}", "grids: unknown key"),
        ("grid: {seeds: [0]}", "grid.seeds: unknown key"),
        ("grid: {seed: 0}", "grid.seed: expected a non-empty list"),
        ("grid: {algo: [sac, ppo]}\ntrain: {warmup: 10}", "algo=ppo: warmup needs"),
        ("grid: {set.waves.hs_typo: [1.0]}", "waves.hs_typo"),
        ("grid: {hp.learning_rat: [0.1]}", "hp.learning_rat is not a hyperparameter"),
        ("train: {sea_states: [stormy]}", "sea_states ['stormy']"),
        ("resources: {cpus: 0}", "resources.cpus: expected a positive number"),
        ("evaluate: {seed: 3}", "evaluate.seed: unknown key"),
        ("evaluate: {seeds: 0}", "evaluate.seeds: expected 1..10000"),
        ("evaluate: {sea_states: [stormy]}", "evaluate.sea_states ['stormy']"),
        ("evaluate: {duration: 2.0}", "evaluate.duration"),
        ("[1, 2]", "expected a mapping"),
    ],
)
def test_a_bad_campaign_file_names_the_key(text, needle, tmp_path, capsys) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["sweep", str(path), "--list"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and str(path) in err, err


def curve_of(trial_dir: Path) -> list[tuple[int, float, float]]:
    with open(trial_dir / "curve.csv", newline="") as handle:
        return [(int(r[0]), float(r[1]), float(r[2])) for r in list(csv.reader(handle))[1:]]


@pytest.mark.slow(seconds=130)
def test_a_campaign_is_interrupted_resumes_summarises_and_is_kept(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    """Two trials on Ray Tune, stopped with Ctrl-C after a checkpoint; the same command again
    resumes them from their checkpoints and summarises; once more, it trains nothing."""
    pytest.importorskip("ray")
    (tmp_path / "tiny.yaml").write_text(TINY.format(steps=800, seeds="[0, 1]", checkpoint=200))
    command = [str(Path(sys.executable).parent / "heave-gym"), "sweep", "tiny.yaml", "--out", "out",
               "--no-progress"]  # fmt: skip
    driver = subprocess.Popen(command, cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not list((tmp_path / "out" / "tune").rglob("checkpoint_000001")):  # at 400 steps
        assert driver.poll() is None and time.monotonic() < deadline, "no checkpoint made"
        time.sleep(0.2)
    stopped = time.time()
    driver.send_signal(signal.SIGINT)  # Ctrl-C
    driver.communicate(timeout=120)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    interrupted = [r["trial"] for r in summary["trials"] if r["status"] == "unfinished"]
    assert interrupted, summary["trials"]

    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "tiny.yaml", "--out", "out"]) == 0  # progress bar on
    captured = capsys.readouterr()
    # the resumed run's bar, though the run that started the campaign showed none
    assert "sweep tiny" in captured.err and captured.err.count(" done: held-out") == 2
    assert "Traceback" not in captured.err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [r["status"] for r in summary["trials"]] == ["done", "done"]
    assert [r["timesteps"] for r in summary["trials"]] == [800, 800]
    assert [r["point"] for r in summary["trials"]] == [{"seed": 0}, {"seed": 1}]
    # each trial's last checkpoint: one curve, no step twice; an interrupted trial's curve
    # begun before the interruption and ended after it
    trial_dirs = {c.parent for c in (tmp_path / "out" / "tune").rglob("checkpoint_*")}
    spanning = 0
    for trial_dir in sorted(trial_dirs):
        rows = curve_of(max(trial_dir.glob("checkpoint_*")))
        steps = [r[0] for r in rows]
        assert steps == sorted(set(steps)) and steps[-1] >= 600, steps
        # a validation at the first step (2 environments) and every 200 steps after
        assert steps == list(range(2, 800, 200)), steps
        spanning += rows[0][2] < stopped < rows[-1][2]
    assert len(trial_dirs) == 2 and spanning >= len(interrupted)
    best = min(summary["trials"], key=lambda r: r["heldout_mm"])
    assert summary["best"] == best["trial"]
    assert (tmp_path / "out" / "learning_curves.png").stat().st_size > 0
    # the best model's held-out error, recomputed here, is the trial's (same seeds, any process)
    from heave_gym.rl.campaign import heldout_errors

    campaign = load_campaign(tmp_path / "tiny.yaml")
    kwargs = train_arguments(campaign.settings(best["point"]))
    again = heldout_errors(tmp_path / "out" / "best" / "best_model.zip", kwargs,
                           campaign.evaluate)  # fmt: skip
    assert again["heldout_mm"] == best["heldout_mm"]
    assert again["classical_moderate_mm"] == best["classical"]["moderate"]
    # the same command again: every trial is found done, nothing is trained again
    before = (tmp_path / "out" / "summary.json").read_bytes()
    assert main(["sweep", "tiny.yaml", "--out", "out", "--no-progress"]) == 0
    assert (tmp_path / "out" / "summary.json").read_bytes() == before
    # another campaign file into the same folder is refused
    (tmp_path / "other.yaml").write_text(TINY.format(steps=400, seeds="[2]", checkpoint=400))
    assert main(["sweep", "other.yaml", "--out", "out"]) == 2
    assert "another campaign" in capsys.readouterr().err
