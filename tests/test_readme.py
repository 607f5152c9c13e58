"""Every command and snippet in the README and the documentation runs as written, and leaves
the checkout clean.

The README and the pages of ``docs/`` (:data:`PAGES`; ``docs/clients.md``'s snippets run in
``tests/test_clients.py``) are parsed, not copied: their fenced ``bash`` blocks and inline
``heave-gym ...`` /
``python ...`` spans are the commands, its ``python`` blocks the snippets, its ``yaml`` blocks
the files they read (the first line names the file). Each command runs in a scratch copy of
the checkout (a git repository of its own), with the options that make it small appended
(:data:`SMALL`); commands that regenerate committed results with ``--out`` run as written
(:data:`REGENERATE`), but for the trainings, listed with the reason in :data:`NOT_RUN`.
After each command ``git status --porcelain`` of the copy must be empty: the commands write
into ``results/`` (ignored), and a regeneration reproduces the committed bytes. One test per
command, so that pytest-xdist spreads them over the workers (each worker has its copy).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_committed import SAMPLED

from heave_gym.controllers import names

ROOT = Path(__file__).resolve().parents[1]
#: the documentation's pages, the README first (docs/clients.md: tests/test_clients.py)
PAGES = [ROOT / "README.md",
         *sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "clients.md")]
README = "\n".join(p.read_text(encoding="utf-8") for p in PAGES)
BIN = Path(sys.executable).parent

#: options appended to a command (matched by its longest prefix) to make it small
SMALL = {
    "heave-gym benchmark": "--seeds 1 --duration 6 --controllers classical",
    "heave-gym benchmark --controllers": "--seeds 1 --duration 6",
    "python baselines/benchmark.py": "--seeds 1 --duration 6 --controllers classical",
    "heave-gym operability": "--hs 2 --t1 8 --seeds 1 --duration 6",
    "python baselines/benchmark.py operability": "--hs 2 --t1 8 --seeds 1 --duration 6",
    "heave-gym train": "--steps 300 --eval-freq 200 --eval-seeds 1 --checkpoint-freq 200",
    "python agents/train.py": "--steps 300 --eval-freq 200 --eval-seeds 1 --checkpoint-freq 0",
    "heave-gym evaluate": "--seeds 1 --duration 6 --sea-states moderate",
    "heave-gym seastates": "--duration 10",
    "python scripts/record_episode.py": "--duration 1 --fps 5",
    "python scripts/tune_controller.py": "--seeds 1 --duration 6",
    "python scripts/heave_response.py": "--latency 0",
    "python scripts/bench_plant.py": "--quick",
    "python scripts/bench_env.py": "--steps 40 --repeats 1 --reacher-n 2",
    "heave-gym faults": "--kinds mru_zero --seeds 1 --duration 8 --onset 6 --fault-duration 1",
    "heave-gym faults --kinds": "--seeds 1 --duration 8 --onset 6 --fault-duration 1",
    "heave-gym sweep agents/campaigns/residual.yaml --list": "",
    "python scripts/bench_cluster.py": "--repeats 1 --seeds 1 --duration 6 --hs 2 --t1 6,8",
    "heave-gym robustness": "--samples 3 --seeds 1 --duration 8",
}

#: commands that regenerate committed results with their ``--out``: run as written (the
#: committed bytes must come back); the sweeps resume from their committed runs, but for a
#: sample of them (:func:`_forget_runs`), which they simulate again
REGENERATE = {
    "heave-gym benchmark --out baselines/results/benchmark",
    "heave-gym operability --out baselines/results/operability",
    "heave-gym seastates --out docs",
    "python scripts/layout_tables.py --out docs/design.md",
    "python scripts/error_budget.py --out baselines/results/error_budget",  # ~1 min
    "python scripts/record_episode.py --out docs",  # a 20 s episode, about 10 s
    "python scripts/error_budget.py --controller enhanced --out "
    "baselines/results/error_budget_enhanced",  # ~1.5 min
    "heave-gym operability --controller enhanced --out baselines/results/operability_enhanced",
    "heave-gym faults --model agents/models/sac_residual/best_model.zip --model "
    "residual_faults=agents/models/sac_residual_faults/best_model.zip --out "
    "baselines/results/faults",
}

#: commands the README shows that this test does not run, and why
NOT_RUN = {
    **{
        command: "2-4 min; tests/test_committed.py runs it with most of its episodes' results "
        "taken from the committed files and a sample simulated again"
        for command in SAMPLED
    },
    "pip install -e .": "CI's install is the checkout's, with the dev extra; "
    "tests/test_wheel.py installs the package in a fresh venv",
    "pip install -e \".[rl]\"": "tests/test_wheel.py installs the rl extra in a fresh venv",
    "heave-gym train --config FILE --set KEY=VALUE": "the options' form (docs/design.md)",
    "heave-gym sweep": "names the command (docs/design.md); tests/test_campaign.py runs small "
    "campaigns",
    "python scripts/bench_startup.py": "compiles the kernels on an empty cache for each entry "
    "point and edit, about 4 min on 2 CPUs; tests/test_cache.py checks its edits apply",
    "heave-gym train --warmup 5000 --out agents/models/sac_residual": "25 min of training",
    "heave-gym train --pure --out agents/models/sac_pure": "25 min of training",
    "heave-gym train --controller enhanced --warmup 5000 --out "
    "agents/models/sac_residual_enhanced": "30 min of training",
    "heave-gym train --warmup 5000 --set faults.random.count=1 --set faults.random.kinds="
    "mru_bias,mru_drift,mru_latency,mru_noise,encoder_jump,potentiometer_noise,pressure_stuck,"
    "pressure_offset,pressure_open,valve_gain_loss,valve_null_bias,spool_slow,supply_drop,"
    "air_in_oil,leakage,friction,payload --out agents/models/sac_residual_faults": "30-55 min "
    "of training",
    "heave-gym sweep agents/campaigns/residual.yaml": "30 trainings, 8 h on 2 CPUs; "
    "tests/test_campaign.py runs small campaigns",
    "heave-gym benchmark --executor ray": "tests/test_ray.py runs it small (a Ray started and "
    "stopped for the command, beside a running cluster) and compares its files with the "
    "local executor's",
    "ray start --head --port 6379": "starts a Ray node that outlives the command; "
    "tests/test_ray.py starts a two-node cluster",
    "ray start --address HEAD:6379": "needs a head node at HEAD",
    "heave-gym operability --executor ray --address HEAD:6379 --out results/operability_map": (
        "needs a cluster at HEAD; tests/test_ray.py runs it on one"
    ),
    "RAY_ADDRESS=HEAD:6379 heave-gym faults --executor ray": "needs a cluster at HEAD",
    "heave-gym sweep agents/campaigns/residual.yaml --address HEAD:6379 --storage /shared/tune": (
        "needs a cluster at HEAD"
    ),
    "ray stop": "stops every Ray node of the machine, another test's included",
    "heave-gym sensitivity": "tests/test_sensitivity.py runs it as typed with the small "
    "options used here (a fresh process, progress bars on), and resumes it",
    "heave-gym sensitivity --out baselines/results/sensitivity": "25 min on 2 CPUs; "
    "tests/test_sensitivity.py runs a small study through the same command and resumes it",
    "heave-gym robustness --out baselines/results/robustness/plausible": "2 min; "
    "tests/test_sensitivity.py maps both boxes small through the same command",
    "heave-gym robustness --box randomization --out baselines/results/robustness/"
    "randomization": "2 min; tests/test_sensitivity.py maps both boxes small",
}

#: the quick start installs: CI's own install runs the second, the wheel test the first
QUICK_START = (
    "python3 -m venv .venv && .venv/bin/pip install --no-compile -c constraints.txt "
    "-e \".[dev]\" && .venv/bin/python -m pytest -q"
)


def _blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, flags=re.M | re.S)


def _commands() -> list[str]:
    """Shell commands of the README: bash block lines and inline command spans."""
    found = []
    for block in _blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip()
            if line and not line.startswith("#"):
                found.append(line)
    prose = re.sub(r"^```.*?^```", "", README, flags=re.M | re.S)
    for span in re.findall(r"`([^`]+)`", prose):
        span = " ".join(span.split())
        if re.match(r"(heave-gym|python) \S", span):
            found.append(span)
    return list(dict.fromkeys(found))


def _small(command: str) -> str:
    if command in REGENERATE or "--help" in command:
        return command
    prefix = max((p for p in SMALL if command.startswith(p)), key=len, default=None)
    assert prefix is not None, f"README command with no small options in SMALL: {command}"
    return f"{command} {SMALL[prefix]}"


@pytest.fixture(scope="module")
def copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The checkout's files (tracked and untracked, not ignored) as a fresh git repository."""
    dest = tmp_path_factory.mktemp("checkout")
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                            check=True, capture_output=True).stdout  # fmt: skip
    for name in listed.decode().split("\0"):
        if name and (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    # numba's cache of the checkout's kernels, keyed on their source's bytes: a Ray worker,
    # which imports the package from its driver's working folder (the copy), loads them too
    for cached in (ROOT / "heave_gym").rglob("__pycache__/*.nb[ic]"):
        target = dest / cached.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(cached, target)
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    subprocess.run(["git", "add", "-A"], cwd=dest, check=True)
    subprocess.run([*git, "commit", "-qm", "copy"], cwd=dest, check=True)
    return dest


def _run(command: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}", "MPLBACKEND": "Agg"}
    shell = f'python() {{ {shlex.quote(sys.executable)} "$@"; }}; {command}'
    return subprocess.run(["bash", "-c", shell], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900)  # fmt: skip


def test_the_quick_start_is_what_ci_runs() -> None:
    assert QUICK_START in _commands()
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'pip install -q --no-compile -c constraints.txt -e ".[dev]"' in ci
    assert "python -m pytest -q" in ci


#: a command that reads what another writes: it runs that one first, in the same copy
NEEDS = {"heave-gym evaluate --model results/agents/sac_residual/model.zip --seeds 2 "
         "--duration 10": "heave-gym train"}  # fmt: skip


def _to_run() -> list[str]:
    listed = set(NOT_RUN) | {QUICK_START}
    return [c for c in _commands() if c not in listed]


def test_the_lists_here_name_readme_commands() -> None:
    commands = set(_commands())
    stale = set(NOT_RUN) | {QUICK_START} | REGENERATE | set(NEEDS) | set(NEEDS.values())
    assert not stale - commands, f"listed here but not in the README: {stale - commands}"


def _forget_runs(command: str, copy: Path) -> list[Path]:
    """Delete, in the copy, the first, middle and last run file of a regeneration's committed
    sweep that a controller ran (a policy's episodes, simulated again in a smaller batch,
    could differ in their last bits): the command simulates them again, and the copy is clean
    only if they come back byte for byte."""
    words = shlex.split(command)
    runs = copy / words[words.index("--out") + 1] / "runs"
    known = {*names(), "passive"}
    found = sorted(p for p in runs.rglob("*.json") if p.parent.name in known)
    picked = list(dict.fromkeys([found[0], found[len(found) // 2], found[-1]])) if found else []
    for path in picked:
        path.unlink()
    return picked


def _run_checked(command: str, copy: Path) -> None:
    if "pip install" in command:  # the first quick start: the wheel test installs it
        command = command.split("&&")[-1].strip().removeprefix(".venv/bin/")
    result = _run(_small(command), copy)
    tail = f"{command}\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    assert result.returncode == 0, tail
    assert "Traceback" not in result.stderr, f"{command}\n{result.stderr[-3000:]}"


#: README commands that take longer than most, about how many seconds in the suite (the
#: suite starts them first: tests/conftest.py), besides the regenerations (10 s each)
LONG = {"python scripts/bench_cluster.py": 35, "python scripts/bench_plant.py": 17,
        "python scripts/tune_controller.py --calibrate-ff": 12}  # fmt: skip


def _seconds(command: str) -> float | None:
    if command in LONG:
        return LONG[command]
    return 25 if command in NEEDS else 10 if command in REGENERATE else None


@pytest.mark.parametrize(
    "command",
    [
        c if _seconds(c) is None else pytest.param(c, marks=pytest.mark.slow(seconds=_seconds(c)))
        for c in _to_run()
    ],
)
def test_every_readme_command_runs_and_leaves_the_checkout_clean(command: str, copy: Path) -> None:
    if command in NEEDS:
        _run_checked(NEEDS[command], copy)
    forgotten = _forget_runs(command, copy) if command in REGENERATE else []
    _run_checked(command, copy)
    assert all(path.exists() for path in forgotten), "a deleted run was not simulated again"
    status = subprocess.run(["git", "status", "--porcelain"], cwd=copy, check=True,
                            capture_output=True, text=True).stdout  # fmt: skip
    assert status == "", f"{command} changed committed files:\n{status}"


@pytest.mark.slow(seconds=28)
def test_every_readme_snippet_runs(copy: Path) -> None:
    files = []
    for block in _blocks("yaml"):
        files.append(copy / block.splitlines()[0].removeprefix("#").split(":")[0].strip())
        files[-1].write_text(block)
    try:
        for i, block in enumerate(_blocks("python")):
            script = copy / f"snippet_{i}.py"
            script.write_text(block)
            files.append(script)
            result = _run(f"python {script.name}", copy)
            assert result.returncode == 0, f"snippet {i}:\n{block}\n{result.stderr[-3000:]}"
    finally:
        for path in files:
            path.unlink(missing_ok=True)
