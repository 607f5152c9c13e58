"""The RL libraries users pick drive heave-gym unmodified: every snippet of docs/clients.md
runs as written (stable-baselines3, TorchRL's GymEnv and its wrapper over the batched env, a
CleanRL-style loop), and its RL Zoo command trains with a few hundred steps, each in a fresh
process."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "clients.md").read_text(encoding="utf-8")
#: options appended to the doc's training commands to make them small
SMALL = {"python -m rl_zoo3.train": "-n 300 --hyperparams learning_starts:100 n_envs:1 "
         "--eval-freq -1 --seed 0"}  # fmt: skip
#: the module each snippet needs, by the section it is in
NEEDS = {"TorchRL": "torchrl", "RL Baselines3 Zoo": "rl_zoo3"}


def _blocks(language: str) -> list[tuple[str, str]]:
    """(section heading, code) of each fenced block in ``language``."""
    found = []
    for section in re.split(r"^## ", DOC, flags=re.M)[1:]:
        heading = section.splitlines()[0].strip()
        for code in re.findall(rf"^```{language}\n(.*?)^```", section, flags=re.M | re.S):
            found.append((heading, code))
    return found


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    result = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f"{argv}\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    return result


@pytest.mark.parametrize(("heading", "code"), _blocks("python"),
                         ids=[h for h, _ in _blocks("python")])  # fmt: skip
def test_every_client_snippet_runs(heading: str, code: str, tmp_path: Path) -> None:
    if heading in NEEDS:
        pytest.importorskip(NEEDS[heading])
    script = tmp_path / "snippet.py"
    script.write_text(code)
    _run([sys.executable, str(script)], tmp_path)


@pytest.mark.parametrize(("heading", "code"), _blocks("bash"),
                         ids=[h for h, _ in _blocks("bash")])  # fmt: skip
@pytest.mark.slow(seconds=20)
def test_every_client_command_trains(heading: str, code: str, tmp_path: Path) -> None:
    pytest.importorskip(NEEDS[heading])
    for line in code.strip().splitlines():
        prefix = max((p for p in SMALL if line.startswith(p)), key=len)
        argv = shlex.split(f"{line} {SMALL[prefix]}")
        argv[argv.index("-f") + 1] = str(tmp_path / "logs")  # not into the checkout
        _run([sys.executable, *argv[1:]], ROOT)
        assert list((tmp_path / "logs").rglob("HeaveComp-v0.zip")), "no model saved"


@pytest.mark.slow(seconds=15)
def test_torchrl_wraps_the_batched_env_and_resets_it_by_mask() -> None:
    """TorchRL's GymWrapper over the batched env in DISABLED mode (TorchRL's preferred; in
    SAME_STEP the reset's info comes at the top level, as Gymnasium's SyncVectorEnv gives it,
    keys TorchRL's info reader did not see at its first step): its specs check, and a rollout
    through every environment's episode end (20-step episodes, 30 steps) resets them all."""
    pytest.importorskip("torchrl")
    import gymnasium as gym
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    import heave_gym  # noqa: F401

    envs = gym.make_vec("HeaveComp-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        autoreset_mode="DISABLED", sim__episode_duration=0.4)  # fmt: skip
    wrapped = GymWrapper(envs)
    check_env_specs(wrapped)
    rollout = wrapped.rollout(30, break_when_any_done=False)
    done = rollout["next", "done"].squeeze(-1)
    assert done.shape == (3, 30) and bool(done.any(dim=1).all())
    assert done[:, 19].all() and not done[:, 20:].any()  # reset, then a new episode
    assert rollout["next", "observation"].isfinite().all()
