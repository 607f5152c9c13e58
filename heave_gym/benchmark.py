"""Benchmark sweeps of the classical controller: controllers × sea states × held-out seeds.

The main job of the project (``heave-gym benchmark``) and the operability map
(``heave-gym operability``) run here. A sweep is a list of runs (cell, sea state, controller,
wave seed); every run is deterministic by its seed (:func:`heave_gym.simulation.episode_rngs`),
so its numbers do not depend on how runs are batched or spread over worker processes. Each
finished run is written at once, atomically, to ``<out>/runs/...json`` with a digest of the
configuration that produced it: an interrupted sweep resumes where it stopped, and a run made
with other parameters is redone, never mixed in.

The compensation ratio of a run is 1 − RMS‖e‖ / RMS‖e_passive‖ against the passive run (valves
closed) on the same waves, so the passive case is always part of a sweep.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym import __version__
from heave_gym.batch import FAILURE
from heave_gym.config import Config, load_config
from heave_gym.controllers import own_sections, resolve, source_digest
from heave_gym.evaluation import Episode, evaluate
from heave_gym.executors import Local, RayTasks, materialize, shipped
from heave_gym.io import write_atomic, write_json
from heave_gym.metrics import ALARM_METRICS, DETECTION_METRICS, FAULT_METRICS, METRICS
from heave_gym.results import Run, aggregate

__all__ = ["Job", "load_trace", "operability_cell", "operability_grid", "operability_key",
           "operability_markdown", "run_sweep"]  # fmt: skip

CHUNK = 8  # runs per work unit: a batch of environments in one compiled call


@dataclass(frozen=True)
class Job:
    """Runs sharing one configuration: the base file and these overrides; ``plants`` maps a
    run's cell to the plant overrides its episodes run on (the controller's model stays the
    configuration's; :attr:`heave_gym.evaluation.Episode.plant`)."""

    overrides: dict[str, Any]
    runs: tuple[Run, ...]
    plants: dict[str, dict[str, Any]] = field(default_factory=dict)
    tail: float | None = None  # s: the runs' metrics add rms_e_tail (evaluation.Recorder)


def digest(config: Config, duration: float, section: str | None = None) -> str:
    """A hash of everything that determines a run's numbers besides its own fields: the
    parameters, the duration, the package version and, for a recorded sea
    (``waves.csv_path``), the recording's bytes. The ``faults`` section counts only when it
    gives faults (a schedule or random draws): without, its settings change no number. A
    section that a registered controller reads alone (:attr:`Controller.section
    <heave_gym.controllers.Controller.section>`) counts only as the run's ``section``."""
    flat = config.flat()
    if not gives_faults(config):
        flat = {k: v for k, v in flat.items() if not k.startswith("faults.")}
    others = own_sections() - {section}
    flat = {k: v for k, v in flat.items() if k.partition(".")[0] not in others}
    inputs = {"config": flat, "duration": duration, "version": __version__}
    if config.waves.csv_path:
        inputs["csv_sha256"] = _file_sha256(Path(config.waves.csv_path))
    blob = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def gives_faults(config: Config) -> bool:
    """Whether ``config``'s episodes have faults: a schedule or random draws."""
    return bool(config.faults.schedule) or config.faults.random.count > 0


def _array_sha256(array: np.ndarray) -> str:
    """A hash of an array's shape, dtype and numbers (not of its .npy file's header)."""
    head = f"{array.shape}{array.dtype.str}".encode()
    return hashlib.sha256(head + np.ascontiguousarray(array).tobytes()).hexdigest()


def _file_sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None  # unreadable: the run itself reports it


def _episode(config: Config, run: Run, plant: dict[str, Any] | None) -> Episode:
    selection = resolve(run.controller)
    return Episode(run.preset, run.seed, selection.pack(config), run.key, run.controller,
                   plant=plant or None)  # fmt: skip


def _work(
    config_path: str | None,
    job: Job,
    duration: float,
    traces: frozenset[str],
    policies: dict[str, dict[str, Any]],
) -> list[tuple[Run, dict[str, float], np.ndarray | None]]:
    """Worker: run one job's episodes, the controllers' in one batch, each policy's in one;
    traces for the runs named in ``traces``."""
    config = load_config(config_path, overrides=job.overrides or None)
    groups: dict[str, list[Run]] = {}
    for run in job.runs:
        groups.setdefault(run.controller if run.controller in policies else "", []).append(run)
    out: dict[str, tuple[dict[str, float], np.ndarray]] = {}
    for name, runs in groups.items():
        keep = any(run.key in traces for run in runs)
        if name:
            policy, kwargs = _policy(policies[name])
            episodes = [Episode(r.preset, r.seed, label=r.key, plant=job.plants.get(r.cell))
                        for r in runs]  # fmt: skip
            results = evaluate(config, episodes, policy, duration=duration, keep_trace=keep,
                               tail=job.tail, **kwargs)  # fmt: skip
        else:
            episodes = [_episode(config, run, job.plants.get(run.cell)) for run in runs]
            results = evaluate(config, episodes, duration=duration, keep_trace=keep,
                               tail=job.tail)
        out |= {r.key: (res.metrics, res.trace) for r, res in zip(runs, results, strict=True)}
    return [(run, out[run.key][0], out[run.key][1] if run.key in traces else None)
            for run in job.runs]  # fmt: skip


def _shipment(config_path: str | None, policies: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """What a remote worker needs from the driver's disk, by value: the parameter file and
    each agent's model zip with its ``model.json``."""
    if policies:
        from heave_gym.rl.models import model_files
    return {"config": shipped(config_path) if config_path else None,
            "policies": {name: (model_files(Path(spec["model"])), spec.get("env"),
                                bool(spec.get("trust")))
                         for name, spec in policies.items()}}  # fmt: skip


def _shipped_work(
    shipment: dict[str, Any], duration: float, traces: frozenset[str], job: Job
) -> list[tuple[Run, dict[str, float], np.ndarray | None]]:
    """:func:`_work` on a remote worker, its files written there from ``shipment``."""
    config = shipment["config"]
    config_path = str(materialize(config) / next(iter(config))) if config else None
    policies = {name: {"model": str(materialize(files) / zip_name), "env": env, "trust": trust}
                for name, ((zip_name, files), env, trust) in shipment["policies"].items()}
    return _work(config_path, job, duration, traces, policies)


def _policy(spec: dict[str, Any]) -> tuple[Callable[[np.ndarray], np.ndarray], dict[str, Any]]:
    """A trained agent's policy and its environment's arguments, from ``{"model": path,
    "env": overrides of them, "trust": load the pickled model in full}`` (the rl extra)."""
    from heave_gym.rl.models import load_model, trained_env_kwargs
    from heave_gym.rl.training import policy_fn

    path = Path(spec["model"])
    kwargs = trained_env_kwargs(path, spec.get("env"))
    kwargs.pop("sea_state", None)  # the episode's
    return policy_fn(load_model(path, trust=bool(spec.get("trust")))), kwargs


def _chunks(runs: Sequence[Run], size: int) -> Iterable[tuple[Run, ...]]:
    for start in range(0, len(runs), size):
        yield tuple(runs[start : start + size])


def run_sweep(
    config_path: str | None,
    cells: dict[str, dict[str, Any]],
    runs: Sequence[Run],
    duration: float,
    out: Path,
    *,
    workers: int = 1,
    traces: Iterable[str] = (),
    progress: Callable[[int, int], None] | None = None,
    policies: dict[str, dict[str, Any]] | None = None,
    executor: Local | RayTasks | None = None,
    plants: dict[str, dict[str, Any]] | None = None,
    chunk: int = CHUNK,
    tail: float | None = None,
) -> dict[str, dict[str, Any]]:
    """Run (or resume) ``runs``; returns run key → {"run", "metrics", "digest"} for all of
    them. ``cells`` maps each run's cell to its overrides. ``progress(done, total)`` is called
    as runs finish (those found on disk count as done at once). ``policies`` names trained
    agents a run's controller may be: name → {"model": zip path, "env": overrides of its
    environment's arguments} (keyed on the model file's bytes). A cell whose overrides give
    faults adds :data:`heave_gym.metrics.FAULT_METRICS` to its runs' metrics. ``executor``:
    where the work units (:data:`CHUNK` runs of one cell) run (default :class:`Local`
    with ``workers``); their results come back here, and only this process writes files.
    ``plants`` maps a cell to plant overrides (the plant differs from the controller's model,
    :attr:`heave_gym.evaluation.Episode.plant`); its cells' runs are then batched across
    cells that share their overrides, ``chunk`` runs a work unit. A run whose episode fails
    numerically is recorded with its metrics NaN (``null`` in its file) and its
    ``"failure"`` named; the sweep goes on. ``tail`` (s): the metrics add ``rms_e_tail``,
    the RMS error over each episode's last ``tail`` seconds."""
    policies, plants = policies or {}, plants or {}
    executor = executor or Local(workers)
    configs = _configs(config_path, cells)
    expected = {name: _metrics_of(c) | ({"rms_e_tail"} if tail else set())
                for name, c in configs.items()}  # fmt: skip
    digests = _run_digests(configs, runs, duration, policies, plants)
    wanted = {run.key: expected[run.cell] | _alarm_metrics(run.controller, policies,
                                                          configs[run.cell])
              for run in runs}  # fmt: skip
    want_traces = frozenset(traces)
    done: dict[str, dict[str, Any]] = {}
    pending: list[Run] = []
    for run in runs:
        record = _load(out, run, digests[run.key], wanted[run.key])
        trace_ok = run.key not in want_traces or (
            record is not None and _trace_ok(out, run, record)
        )
        if record is not None and trace_ok:
            done[run.key] = record
        else:
            pending.append(run)
    total = len(runs)
    if progress:
        progress(len(done), total)
    jobs = [replace(j, tail=tail) for j in _jobs(cells, pending, plants, chunk)]

    def finish(results: list[tuple[Run, dict[str, float], np.ndarray | None]]) -> None:
        for run, metrics, trace in results:
            record = {"run": run.__dict__, "metrics": _json_metrics(metrics),
                      "digest": digests[run.key]}  # fmt: skip
            if not all(math.isfinite(v) for v in metrics.values()):
                record["failure"] = FAILURE  # the episode ended early: its metrics NaN
            if trace is not None:
                write_atomic(_trace_path(out, run), lambda tmp, tr=trace: np.save(tmp, tr))
                record["trace_sha256"] = _array_sha256(trace)  # the run owns its trace
            write_json(_run_path(out, run), record)
            done[run.key] = record | {"metrics": metrics}
        if progress:
            progress(len(done), total)

    if executor.remote:
        shared = (_shipment(config_path, policies), duration, want_traces)
        results = executor.run(_shipped_work, [(job,) for job in jobs], shared)
    else:
        results = executor.run(_work, [(config_path, job, duration, want_traces, policies)
                                       for job in jobs])  # fmt: skip
    for result in results:
        finish(result)
    return done


def _configs(config_path: str | None, cells: dict[str, dict[str, Any]]) -> dict[str, Config]:
    """Each cell's configuration, loaded once for the cells that share their overrides."""
    by_overrides: dict[str, Config] = {}
    configs = {}
    for name, o in cells.items():
        key = json.dumps(o or {}, sort_keys=True, default=str)
        if key not in by_overrides:
            by_overrides[key] = load_config(config_path, overrides=o or None)
        configs[name] = by_overrides[key]
    return configs


def _jobs(
    cells: dict[str, dict[str, Any]], pending: Sequence[Run],
    plants: dict[str, dict[str, Any]], chunk: int,
) -> list[Job]:  # fmt: skip
    """The work units: ``chunk`` runs of one cell each; with ``plants``, of the cells that
    share their overrides (the plants differ, the configuration does not)."""
    if not plants:
        return [Job(cells[cell], part)
                for cell in cells
                for part in _chunks([r for r in pending if r.cell == cell], chunk)]  # fmt: skip
    groups: dict[str, list[Run]] = {}
    for run in pending:
        groups.setdefault(json.dumps(cells[run.cell] or {}, sort_keys=True, default=str),
                          []).append(run)  # fmt: skip
    return [Job(cells[part[0].cell], part, {r.cell: plants[r.cell] for r in part
                                            if plants.get(r.cell)})
            for members in groups.values() for part in _chunks(members, chunk)]  # fmt: skip


def _json_metrics(metrics: dict[str, float]) -> dict[str, float | None]:
    """Metrics as JSON takes them: a failed episode's NaN as null."""
    return {k: (float(v) if math.isfinite(v) else None) for k, v in metrics.items()}


def _run_digests(
    configs: dict[str, Config], runs: Sequence[Run], duration: float,
    policies: dict[str, dict[str, Any]], plants: dict[str, dict[str, Any]],
) -> dict[str, str]:  # fmt: skip
    """Run key → digest: its cell's parameters (with its controller's own section) and plant
    overrides, then its controller's source or its agent's model."""
    cells: dict[tuple[str, str | None], str] = {}
    by_config: dict[tuple[int, str | None], str] = {}
    out = {}
    for run in runs:
        policy = policies.get(run.controller)
        section = None if policy else resolve(run.controller).controller.section
        if (run.cell, section) not in cells:
            config = configs[run.cell]
            if (id(config), section) not in by_config:
                by_config[id(config), section] = digest(config, duration, section)
            cells[run.cell, section] = by_config[id(config), section] + _plant_digest(
                plants.get(run.cell)
            )
        own = _policy_digest(policy) if policy else source_digest(run.controller)
        out[run.key] = cells[run.cell, section] + own
    return out


def _plant_digest(plant: dict[str, Any] | None) -> str:
    """A cell's plant overrides' part of its runs' digest ("" without: the digests of runs on
    the model's plant are what they were)."""
    if not plant:
        return ""
    blob = json.dumps(plant, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _alarm_metrics(
    controller: str, policies: dict[str, dict[str, Any]], config: Config
) -> frozenset[str]:
    """The alarm metrics a run of a fault-detecting controller adds."""
    if controller in policies or resolve(controller).controller.alarms is None:
        return frozenset()
    return frozenset(ALARM_METRICS + (DETECTION_METRICS if gives_faults(config) else ()))


def _run_path(out: Path, run: Run) -> Path:
    return out / "runs" / f"{run.key}.json"


def _trace_path(out: Path, run: Run) -> Path:
    return out / "traces" / f"{run.key}.npy"


def _metrics_of(config: Config) -> frozenset[str]:
    """The metrics a run of ``config`` records: the benchmark's, and a fault's with faults."""
    names = set(METRICS) - {"ratio"}
    if gives_faults(config):
        names |= set(FAULT_METRICS)
    return frozenset(names)


def _policy_digest(spec: dict[str, Any]) -> str:
    """A trained agent's part of a run's digest: its model file's bytes and env overrides."""
    blob = json.dumps(spec.get("env") or {}, sort_keys=True, default=str).encode()
    model = _file_sha256(Path(spec["model"])) or "missing"
    return hashlib.sha256(model.encode() + blob).hexdigest()[:16]


def _load(out: Path, run: Run, want: str, metrics: frozenset[str]) -> dict[str, Any] | None:
    """A finished run's record if it exists, is whole and has the wanted digest; a damaged
    file is reported (a warning) and the run redone."""
    path = _run_path(out, run)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        return _damaged(path, str(exc))
    try:
        record = json.loads(text)
    except ValueError as exc:
        return _damaged(path, f"not JSON: {exc}")
    if not isinstance(record, dict) or not isinstance(record.get("metrics"), dict):
        return _damaged(path, "not a run record (no metrics)")
    if set(record["metrics"]) != metrics:
        return _damaged(path, "its metrics are not the sweep's")
    bad = [k for k, v in record["metrics"].items()
           if v is not None and (isinstance(v, bool) or not isinstance(v, int | float))]
    if bad:
        return _damaged(path, f"metric {bad[0]} is not a number")
    if record.get("digest") != want:
        return None
    record["metrics"] = {k: math.nan if v is None else v for k, v in record["metrics"].items()}
    return record


def _damaged(path: Path, why: str) -> None:
    warnings.warn(f"{path}: damaged ({why}); the run is redone", RuntimeWarning, stacklevel=3)


def _trace_ok(out: Path, run: Run, record: dict[str, Any]) -> bool:
    """The run's trace exists and is the one its record was written with (same numbers)."""
    path = _trace_path(out, run)
    if not path.exists():
        return False
    try:
        found = _array_sha256(load_trace(out, run))
    except (OSError, ValueError, EOFError):  # a torn or foreign file
        found = None
    if found != record.get("trace_sha256"):
        if "trace_sha256" in record:
            warnings.warn(f"{path}: not the trace its run wrote; the run is redone",
                          RuntimeWarning, stacklevel=3)  # fmt: skip
        return False
    return True


def load_trace(out: Path, run: Run) -> np.ndarray:
    """The agent-rate trace of a run (:data:`heave_gym.evaluation.TRACE_NAMES`)."""
    with open(_trace_path(out, run), "rb") as handle:
        return np.load(handle, allow_pickle=False)


# --- the operability map: the benchmark over a grid of sea states -----------------------


def operability_key(hs: float, t1: float) -> str:
    """The operability map's cell name of full-scale Hs (m) and T1 (s)."""
    return f"hs{hs:g}_t{t1:g}"


def operability_cell(hs: float, t1: float, envelope: str, base: dict) -> dict[str, object]:
    """The overrides of an operability cell: the moderate preset at full-scale ``hs`` and
    ``t1`` on top of ``base``; ``envelope`` free lifts the platform's envelope, platform keeps
    it (the sea then down-scaled to it like the presets)."""
    cell: dict[str, object] = {**base, "waves.presets.moderate.hs": hs,
                               "waves.presets.moderate.t1": t1}  # fmt: skip
    if envelope == "free":
        for key in ("heave_max", "heave_rate_max", "heave_accel_max", "pitch_max",
                    "pitch_rate_max", "pitch_accel_max"):  # fmt: skip
            cell[f"platform.{key}"] = 1.0e3
    return cell


def operability_grid(
    records: dict[str, dict[str, Any]],
    hs: Sequence[float],
    t1: Sequence[float],
    seeds: Sequence[int],
    duration: float,
    envelope: str,
    controller: str = "classical",
) -> dict[str, Any]:
    """The operability map: per metric, the ``controller``'s mean over ``seeds`` on the grid
    hs × t1 (rows: hs), with the sweep's settings."""
    grid: dict[str, Any] = {"controller": controller, "hs": list(hs), "t1": list(t1),
                            "seeds": list(seeds), "duration": duration,
                            "envelope": envelope}  # fmt: skip
    for metric in ("ratio", "min_margin", "saturation", "rms_e"):
        grid[metric] = [[aggregate(records, operability_key(h, t), ["moderate"], [controller],
                                   seeds)["moderate"][controller][metric]["mean"]
                         for t in t1] for h in hs]  # fmt: skip
    return grid


def operability_markdown(grid: dict) -> str:
    """The operability map as a Markdown table: ratio / smallest joint margin / saturation."""
    n = len(grid["seeds"])
    who = grid.get("controller", "classical")
    who = "Classical controller" if who == "classical" else f"Controller {who}"
    lines = [f"{who}, mean over {n} held-out seed{'' if n == 1 else 's'}, "
             f"{grid['duration']:g} s, envelope {grid['envelope']}: compensation ratio / "
             "smallest joint margin / valve saturation.", ""]  # fmt: skip
    lines += ["| Hs (m) \\ T1 (s) | " + " | ".join(f"{t:g}" for t in grid["t1"]) + " |",
              "|---|" + "---|" * len(grid["t1"])]  # fmt: skip
    for i, hs in enumerate(grid["hs"]):
        cells = [f"{grid['ratio'][i][j]:.3f} / {grid['min_margin'][i][j]:.2f} / "
                 f"{grid['saturation'][i][j]:.2f}" for j in range(len(grid["t1"]))]  # fmt: skip
        lines.append(f"| {hs:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
