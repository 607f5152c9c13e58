"""Sweeps on Ray (the ray extra): a real two-node cluster on this machine gives the local
executor's files byte for byte, compiles the kernels once with a cold cache, and survives a
worker killed mid-sweep; the commands take --executor ray."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from heave_gym import benchmark as bm
from heave_gym.cli import main
from heave_gym.executors import RayTasks
from heave_gym.results import Run

ray = pytest.importorskip("ray")
psutil = pytest.importorskip("psutil")

#: one two-node cluster per worker that runs these tests: the suite keeps them in one worker
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray-cluster")]

DURATION = 8.0  # 3 s after the ramp-in
RUNS = [Run("default", "moderate", c, s) for c in ("classical", "passive") for s in range(12)]
TRACES = [RUNS[0].key, RUNS[-1].key]


def files(folder: Path) -> dict[str, bytes]:
    """Every file of a sweep's output folder, by path."""
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


def sweep(out: Path, executor=None) -> dict:
    return bm.run_sweep(None, {"default": {}}, RUNS, DURATION, out, workers=1, traces=TRACES,
                        executor=executor)  # fmt: skip


def kill_first_task(killed: list[int], stop: threading.Event) -> None:
    """Kill (SIGKILL) the first Ray worker seen running a sweep task."""
    while not stop.is_set() and not killed:
        for proc in psutil.process_iter(["pid", "cmdline"]):
            if "ray::_ray_task" in " ".join(proc.info["cmdline"] or ()):
                os.kill(proc.info["pid"], signal.SIGKILL)
                killed.append(proc.info["pid"])
                return
        time.sleep(0.02)


@pytest.fixture(scope="module")
def cluster():
    from ray.cluster_utils import Cluster

    nodes = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    nodes.add_node(num_cpus=1)
    nodes.wait_for_nodes()
    yield nodes
    nodes.shutdown()


@pytest.mark.slow(seconds=180)
def test_two_nodes_give_the_local_files_compile_once_and_survive_a_killed_worker(
    cluster, tmp_path: Path
) -> None:
    sweep(tmp_path / "local")
    local = files(tmp_path / "local")
    # a cold kernel cache on both nodes: one task compiles, the others wait and load
    ray.init(address=cluster.address,
             runtime_env={"env_vars": {"NUMBA_CACHE_DIR": str(tmp_path / "numba")}})  # fmt: skip
    try:
        cold = RayTasks()
        sweep(tmp_path / "cold", cold)
    finally:
        ray.shutdown()
    assert files(tmp_path / "cold") == local
    assert len({s.node for s in cold.stats}) == 2  # both nodes ran tasks
    assert len(cold.stats) == -(-len(RUNS) // bm.CHUNK)
    assert [s.compiled > 0 for s in cold.stats].count(True) == 1, cold.summary()

    # resumed on Ray: only the runs whose files are gone are run again
    gone = [tmp_path / "cold" / "runs" / f"{run.key}.json" for run in RUNS[3:13]]
    for path in gone:
        path.unlink()
    again = RayTasks(address=cluster.address)
    sweep(tmp_path / "cold", again)
    assert len(again.stats) == 2  # 10 runs: two work units of at most 8
    assert files(tmp_path / "cold") == local

    killed: list[int] = []
    stop = threading.Event()
    killer = threading.Thread(target=kill_first_task, args=(killed, stop))
    killer.start()
    try:
        sweep(tmp_path / "killed", RayTasks(address=cluster.address))
    finally:
        stop.set()
        killer.join()
    assert killed, "no sweep task was seen running"
    assert files(tmp_path / "killed") == local  # its runs were retried; nothing lost


def run_in(folder: Path, monkeypatch, argv: list[str]) -> dict[str, bytes]:
    """``heave-gym ARGV --out out`` run in ``folder`` (so that the recorded command, which
    names the output folder, is the same wherever it runs); the files it wrote."""
    folder.mkdir()
    monkeypatch.chdir(folder)
    assert main([*argv, "--out", "out"]) == 0
    return files(folder / "out")


@pytest.mark.slow(seconds=40)
def test_the_commands_take_executor_ray(cluster, tmp_path: Path, monkeypatch, capsys) -> None:
    args = ["benchmark", "--seeds", "2", "--duration", "7", "--controllers", "classical"]
    local = run_in(tmp_path / "a", monkeypatch, [*args, "--workers", "1"])
    on_ray = run_in(tmp_path / "b", monkeypatch,
                    [*args, "--executor", "ray", "--address", cluster.address])  # fmt: skip
    assert "ray: 1 tasks on 1 node(s)" in capsys.readouterr().err
    assert on_ray == local  # summary.json's recorded command and the plots included
    ops = ["operability", "--hs", "2", "--t1", "6,8", "--seeds", "1", "--duration", "7"]
    local = run_in(tmp_path / "c", monkeypatch, ops)
    monkeypatch.setenv("RAY_ADDRESS", cluster.address)  # joined through the environment
    assert run_in(tmp_path / "d", monkeypatch, [*ops, "--executor", "ray"]) == local


@pytest.mark.slow(seconds=20)
def test_a_local_ray_is_started_and_stopped_for_a_command(
    cluster, tmp_path: Path, monkeypatch
) -> None:
    """Without an address a Ray of its own, even beside a running cluster."""
    args = ["benchmark", "--seeds", "1", "--duration", "7", "--controllers", "classical",
            "--no-plots", "--workers", "2"]  # fmt: skip
    local = run_in(tmp_path / "a", monkeypatch, args)
    assert run_in(tmp_path / "b", monkeypatch, [*args, "--executor", "ray"]) == local
    assert not ray.is_initialized()


def test_address_without_ray_is_refused(tmp_path: Path, capsys) -> None:
    code = main(["benchmark", "--address", "10.0.0.1:6379", "--out", str(tmp_path)])
    assert code == 2
    assert "--address" in capsys.readouterr().err


@pytest.mark.slow(seconds=10)
def test_a_worker_with_another_heave_gym_refuses_to_run(cluster, tmp_path: Path,
                                                         monkeypatch) -> None:  # fmt: skip
    """Ray workers import the package from the driver's working folder when it has one: an
    edited copy there is found out, not run."""
    import shutil

    import heave_gym

    copy = tmp_path / "heave_gym"
    shutil.copytree(Path(heave_gym.__file__).parent, copy,
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    with open(copy / "core.py", "a") as handle:
        handle.write("\n# an edit\n")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(RuntimeError, match="is not the driver's"):
        sweep(tmp_path / "out", RayTasks(address=cluster.address))
    assert not list((tmp_path / "out").rglob("*.json"))
