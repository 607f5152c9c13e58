"""Training campaigns on Ray Tune: a grid of trainings from one YAML file (``heave-gym sweep``).

A campaign file::

    name: residual              # the experiment's name (default: the file's stem)
    train:                      # every trial's settings: heave-gym train's options
      algo: sac
      warmup: 5000
    algorithms:                 # settings of one algorithm's trials, over train's
      ppo: {warmup: 0}
    grid:                       # one trial per combination of these lists
      seed: [0, 1, 2]
      algo: [sac, td3, ppo]
      sea_states: [[moderate, rough], [moderate]]
      hp.learning_rate: [3.0e-4, 1.0e-4]      # a hyperparameter over the algorithm's file
      set.faults.random.count: [0, 1]         # a parameter override (train's --set)
    resources: {cpus: 1}        # CPUs per trial
    evaluate: {seeds: 20, sea_states: [moderate, rough], duration: 60.0}

Each trial is :func:`heave_gym.rl.training.train` in a Tune trial: it reports every
validation (``timesteps``, ``rms_e_mm``) and every checkpoint (the latest checkpoint zip, its
replay buffer, the curve and the best model, as a Tune checkpoint), and when done its held-out
error: RMS‖e‖ of ``best_model.zip`` and of the controller under it on the test seeds of
each evaluated sea state. An interrupted campaign resumes where it stopped: finished trials
are kept, the others continue from their latest checkpoint. The summary
(:func:`summarize`): per trial its settings and held-out error, learning curves with 95 %
confidence bands across seeds (a figure), and the best trial's model.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.config import ConfigError, load_config, parse_yaml, read_text
from heave_gym.controllers import resolve
from heave_gym.evaluation import MAX_SEEDS, Episode, episode_steps, split_seeds
from heave_gym.executors import check_address
from heave_gym.io import write_atomic, write_json
from heave_gym.plots import plot_campaign_curves
from heave_gym.randomize import randomize_mode
from heave_gym.results import write_summary
from heave_gym.rl.hyperparameters import ALGOS, load_hyperparams
from heave_gym.rl.training import HYPERPARAMETERS

__all__ = ["Campaign", "CampaignError", "load_campaign", "run_campaign", "summarize"]

#: a trial's settings: heave-gym train's options (their defaults) and what they set
SETTINGS: dict[str, Any] = {
    "algo": "sac", "steps": None, "seed": 0, "sea_states": ["moderate", "rough"],
    "eval_freq": 10_000, "eval_seeds": 4, "warmup": 0, "checkpoint_freq": 50_000,
    "residual_mode": None, "pure": False, "randomize": "on", "controller": None,
    "config": None,
}  # fmt: skip
SECTIONS = ("name", "train", "algorithms", "grid", "resources", "evaluate")
EVALUATE = {"seeds": 20, "sea_states": ["moderate", "rough"], "duration": None}


class CampaignError(ValueError):
    """A campaign file that cannot run: the message names the key path."""


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign file: its name, the shared settings, the per-algorithm settings, the
    grid (key → values, in the file's order), CPUs per trial and the held-out evaluation."""

    name: str
    train: dict[str, Any]
    algorithms: dict[str, dict[str, Any]]
    grid: dict[str, list[Any]]
    cpus: float
    evaluate: dict[str, Any]
    digest: str

    def points(self) -> list[dict[str, Any]]:
        """The grid's points, one per trial, in a fixed order (the last key varies fastest)."""
        keys = list(self.grid)
        return [dict(zip(keys, values, strict=True))
                for values in itertools.product(*self.grid.values())]  # fmt: skip

    def settings(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """A trial's settings: the defaults, ``train``, its algorithm's, then its point."""
        algo = point.get("algo", self.train.get("algo", SETTINGS["algo"]))
        return {**SETTINGS, **self.train, **self.algorithms.get(algo, {}), **point}


def load_campaign(path: Path) -> Campaign:
    """Read and check a campaign file: every key, every trial's parameter overrides and
    hyperparameters (a :class:`CampaignError` naming the key path), before anything runs."""
    path = Path(path)
    try:  # UTF-8, YAML's safe loader, a key given twice refused (as in parameter files)
        text = read_text(path, "the campaign file")
        data = parse_yaml(text, str(path))
    except ConfigError as exc:
        raise CampaignError(str(exc)) from None
    if not isinstance(data, dict):
        raise CampaignError(f"{path}: expected a mapping with {', '.join(SECTIONS)}")
    _known(data, SECTIONS, "", path)
    name = data.get("name")
    if name is not None and not (isinstance(name, str) and _NAME.fullmatch(name)):
        raise CampaignError(f"{path}: name: {name!r} must be a plain folder name (letters, "
                            "digits, '.', '_', '-'; not '.' or '..'): it names the results' "
                            "folder")  # fmt: skip
    train = _mapping(data.get("train", {}), "train", path)
    _known(train, SETTINGS, "train.", path, prefixes=True)
    algorithms = _mapping(data.get("algorithms", {}), "algorithms", path)
    for algo, extra in algorithms.items():
        if algo not in ALGOS:
            raise CampaignError(f"{path}: algorithms.{algo}: not one of {', '.join(ALGOS)}")
        _known(_mapping(extra, f"algorithms.{algo}", path), SETTINGS, f"algorithms.{algo}.",
               path, prefixes=True)  # fmt: skip
    grid = _grid(data.get("grid", {}), path)
    for where, node in (("train", train), *((f"algorithms.{a}", e) for a, e in
                                            algorithms.items())):  # fmt: skip
        for key, value in node.items():
            _check_value(key, value, f"{where}.{key}", path)
    resources = _mapping(data.get("resources", {}), "resources", path)
    _known(resources, ("cpus",), "resources.", path)
    cpus = resources.get("cpus", 1)
    if not isinstance(cpus, int | float) or isinstance(cpus, bool) or cpus <= 0:
        raise CampaignError(f"{path}: resources.cpus: expected a positive number, got {cpus!r}")
    evaluate = {**EVALUATE, **_mapping(data.get("evaluate", {}), "evaluate", path)}
    _known(evaluate, EVALUATE, "evaluate.", path)
    _check_evaluate(evaluate, path)
    campaign = Campaign(str(data.get("name") or path.stem), train, algorithms,
                        {k: list(v) for k, v in grid.items()}, float(cpus), evaluate,
                        hashlib.sha256(text.encode()).hexdigest()[:16])  # fmt: skip
    checked: dict[str, Any] = {}  # what the trials share, checked once
    for point in campaign.points():
        _check_trial(campaign.settings(point), point, path, checked)
    return campaign


#: the most trials of one campaign: its grid is checked and listed trial by trial
MAX_TRIALS = 10_000
_NAME = re.compile(r"(?!\.{1,2}$)[A-Za-z0-9._-]{1,100}")
_INT = (int,)


def _whole(lo: int, hi: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi


#: each setting's check and what it expects (a trial's values, before anything runs)
SCHEMA: dict[str, tuple[Callable[[Any], bool], str]] = {
    "algo": (lambda v: v in ALGOS, f"one of {', '.join(ALGOS)}"),
    "steps": (lambda v: v is None or _whole(1, 10**9)(v), "null or a whole number 1..1e9"),
    "seed": (_whole(0, 2**32 - 1), "a whole number 0..2**32-1"),
    "sea_states": (lambda v: isinstance(v, list) and bool(v) and all(isinstance(x, str)
                                                                    for x in v),
                   "a non-empty list of sea-state names"),
    "eval_freq": (_whole(1, 10**9), "a whole number >= 1"),
    "eval_seeds": (_whole(1, MAX_SEEDS), f"a whole number 1..{MAX_SEEDS}"),
    "warmup": (_whole(0, 10**9), "a whole number >= 0"),
    "checkpoint_freq": (_whole(0, 10**9), "a whole number >= 0 (0: none)"),
    "residual_mode": (lambda v: v in (None, "valve", "joint_velocity", "task_velocity"),
                      "null, valve, joint_velocity or task_velocity"),
    "pure": (lambda v: isinstance(v, bool), "true or false"),
    "randomize": (lambda v: v in ("on", "off", "plausible") or isinstance(v, bool),
                  "on, off, plausible, true or false"),
    "controller": (lambda v: v is None or (isinstance(v, str) and bool(v)),
                   "null or a controller's name or import path"),
    "config": (lambda v: v is None or (isinstance(v, str) and bool(v)),
               "null or a parameter file's path"),
}  # fmt: skip


def _plain_value(value: Any) -> bool:
    """A value a hyperparameter or a parameter override may take in a campaign file: a
    number, a string, true/false, null, or a list of those (a mapping is a string there:
    ``policy_kwargs: "dict(net_arch=[64, 64])"``)."""
    scalar = (int, float, str, bool, type(None))
    return isinstance(value, scalar) or (
        isinstance(value, list) and all(isinstance(v, scalar) for v in value))


def _check_value(key: str, value: Any, where: str, path: Path) -> None:
    """CampaignError naming ``where`` unless ``value`` fits the setting ``key``."""
    if str(key).startswith(("hp.", "set.")):
        if not _plain_value(value):
            raise CampaignError(f"{path}: {where}: {value!r} is not a number, a string, true/"
                                "false, null or a list of those")  # fmt: skip
        return
    ok, expected = SCHEMA[key]
    try:
        good = ok(value)
    except TypeError:  # an unhashable value where a choice is expected
        good = False
    if not good:
        raise CampaignError(f"{path}: {where}: expected {expected}, got {value!r}")


def _grid(node: Any, path: Path) -> dict[str, list[Any]]:
    """The ``grid`` section checked: known keys, each a non-empty list of values that fit
    the setting, and at most :data:`MAX_TRIALS` points."""
    grid = _mapping(node, "grid", path)
    _known(grid, SETTINGS, "grid.", path, prefixes=True)
    trials = 1
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise CampaignError(f"{path}: grid.{key}: expected a non-empty list of values")
        for j, value in enumerate(values):
            _check_value(key, value, f"grid.{key}[{j}]", path)
        trials *= len(values)
    if trials > MAX_TRIALS:
        raise CampaignError(f"{path}: grid: {trials} trials, more than {MAX_TRIALS} in one "
                            "campaign (split it)")  # fmt: skip
    return grid


def _check_evaluate(evaluate: Mapping[str, Any], path: Path) -> None:
    """CampaignError naming the ``evaluate`` key a trial's held-out evaluation would fail
    on, after its training."""
    seeds, presets, duration = evaluate["seeds"], evaluate["sea_states"], evaluate["duration"]
    if not isinstance(seeds, int) or isinstance(seeds, bool) or not 1 <= seeds <= MAX_SEEDS:
        raise CampaignError(f"{path}: evaluate.seeds: expected 1..{MAX_SEEDS}, got {seeds!r}")
    known = list(load_config().waves.presets)
    if not (isinstance(presets, list) and presets
            and all(isinstance(p, str) and p in known for p in presets)):  # fmt: skip
        raise CampaignError(f"{path}: evaluate.sea_states {presets!r}: expected a list of "
                            f"{', '.join(known)}")  # fmt: skip
    try:
        episode_steps(load_config(), None if duration is None else float(duration))
    except (TypeError, ValueError) as exc:
        raise CampaignError(f"{path}: evaluate.duration: {exc}") from None


def _mapping(node: Any, where: str, path: Path) -> dict[str, Any]:
    if not isinstance(node, dict):
        raise CampaignError(f"{path}: {where}: expected a mapping, got {node!r}")
    return node


def _known(
    node: Mapping[str, Any], names: Any, where: str, path: Path, prefixes: bool = False
) -> None:
    """CampaignError for a key of ``node`` not among ``names`` (nor hp./set. keys)."""
    for key in node:
        if key in names or (prefixes and str(key).startswith(("hp.", "set."))):
            continue
        extra = ", hp.NAME, set.KEY" if prefixes else ""
        raise CampaignError(f"{path}: {where}{key}: unknown key (known: "
                            f"{', '.join(names)}{extra})")  # fmt: skip


def _check_trial(
    settings: dict[str, Any], point: Mapping[str, Any], path: Path, checked: dict[str, Any]
) -> None:
    """CampaignError naming the trial when its settings cannot train; ``checked`` keeps
    what trials share (parameter files, hyperparameter files, controllers) across calls."""
    name = trial_label(point) or "the trial"
    algo = settings["algo"]
    for key, value in settings.items():
        if key in SCHEMA:
            _check_value(key, value, f"{name}: {key}", path)
    if settings["warmup"] and algo == "ppo":
        raise CampaignError(f"{path}: {name}: warmup needs an off-policy algorithm (sac, td3); "
                            "set algorithms.ppo.warmup: 0")  # fmt: skip
    try:
        config = _cached(checked, ("config", settings["config"]),
                         lambda: load_config(settings["config"]))  # fmt: skip
        presets = settings["sea_states"]
        if not set(presets) <= set(config.waves.presets):
            raise CampaignError(f"{path}: {name}: sea_states {presets!r}: expected a list of "
                                f"{', '.join(config.waves.presets)}")  # fmt: skip
        overrides = overrides_of(settings)
        if overrides:
            config.replace(overrides)
        if settings["controller"]:
            _cached(checked, ("controller", settings["controller"]),
                    lambda: resolve(settings["controller"]))  # fmt: skip
    except ConfigError as exc:
        raise CampaignError(f"{path}: {name}: {exc}") from None
    hp = _cached(checked, ("hp", algo), lambda: load_hyperparams(algo))
    for key in hyperparameters_of(settings):
        if key not in hp and key not in HYPERPARAMETERS:
            raise CampaignError(f"{path}: {name}: hp.{key} is not a hyperparameter of {algo}")


def _cached(store: dict[Any, Any], key: Any, make: Callable[[], Any]) -> Any:
    if key not in store:
        store[key] = make()
    return store[key]


def overrides_of(settings: Mapping[str, Any]) -> dict[str, Any]:
    """The parameter overrides of a trial's ``set.KEY`` settings."""
    return {k.removeprefix("set."): v for k, v in settings.items() if k.startswith("set.")}


def hyperparameters_of(settings: Mapping[str, Any]) -> dict[str, Any]:
    """The hyperparameters of a trial's ``hp.NAME`` settings."""
    return {k.removeprefix("hp."): v for k, v in settings.items() if k.startswith("hp.")}


def env_kwargs_of(settings: Mapping[str, Any]) -> dict[str, Any]:
    """The environment arguments a trial trains with: ``heave-gym train``'s for its options."""
    kw: dict[str, Any] = {}
    if settings["residual_mode"]:
        kw["residual_mode"] = settings["residual_mode"]
    if settings["pure"]:
        kw["classical"] = False
    kw["randomize"] = randomize_mode(settings["randomize"], "randomize")
    if settings["controller"]:
        kw["controller"] = settings["controller"]
    return kw | {"sea_state": list(settings["sea_states"])}


def train_arguments(settings: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`heave_gym.rl.training.train`'s keyword arguments for a trial (its ``out``,
    ``resume``, ``progress`` and ``hooks`` aside): what ``heave-gym train`` passes for the
    same options."""
    return {"env_kwargs": env_kwargs_of(settings), "total_steps": settings["steps"],
            "seed": int(settings["seed"]), "eval_freq": int(settings["eval_freq"]),
            "eval_seeds": int(settings["eval_seeds"]), "warmup": int(settings["warmup"]),
            "checkpoint_freq": int(settings["checkpoint_freq"]),
            "config_file": Path(settings["config"]) if settings["config"] else None,
            "overrides": overrides_of(settings),
            "hyperparameters": hyperparameters_of(settings) or None}  # fmt: skip


def trial_label(point: Mapping[str, Any]) -> str:
    """A trial's grid point as ``key=value, ...`` (lists joined with '+')."""
    return ", ".join(f"{k}={_text(v)}" for k, v in point.items())


def _text(value: Any) -> str:
    return "+".join(map(str, value)) if isinstance(value, list) else f"{value}"


# --- the trial ---------------------------------------------------------------------------


def trial(space: dict[str, Any]) -> None:
    """A Tune trial: one training (resumed from the trial's checkpoint if it has one), its
    validations and checkpoints reported, then its held-out error."""
    _quiet_ray()
    campaign = Campaign(**space["campaign"])
    point = {k: space[k] for k in campaign.grid}
    settings = campaign.settings(point)
    # the training's own folder: scratch outside Tune's trial folder, which Tune copies to its
    # storage as it goes (what resumes or shows the trial goes there in its checkpoints)
    work = Path(tempfile.mkdtemp(prefix="heave-gym-trial-"))
    try:
        _train_and_report(campaign, settings, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _train_and_report(campaign: Campaign, settings: dict[str, Any], work: Path) -> None:
    """The trial's training in ``work``, its reports and its held-out error."""
    from ray import tune

    from heave_gym.rl.training import Hooks, train

    resume = _restore(work)
    last: dict[str, Any] = {}

    def on_validation(timesteps: int, rms: float) -> None:
        last.update(timesteps=timesteps, rms_e_mm=rms)
        tune.report(dict(last))

    def on_checkpoint(zip_path: Path) -> None:
        with tempfile.TemporaryDirectory() as tmp:
            _pack(work, Path(tmp), zip_path)
            tune.report(dict(last), checkpoint=tune.Checkpoint.from_directory(tmp))
        for old in zip_path.parent.iterdir():  # Tune holds it now: the older ones can go
            if f"_{_steps_of(zip_path)}_steps" not in old.name:
                old.unlink()

    kwargs = train_arguments(settings)
    train(settings["algo"], work, resume=resume, progress=False,
          hooks=Hooks(on_validation, on_checkpoint), **kwargs)  # fmt: skip
    heldout = heldout_errors(work / "best_model.zip", kwargs, campaign.evaluate)
    meta = json.loads((work / "model.json").read_text(encoding="utf-8"))
    final = {**last, **heldout, "timesteps": meta["timesteps"], "done": True}
    with tempfile.TemporaryDirectory() as tmp:
        _pack(work, Path(tmp), None)
        tune.report(final, checkpoint=tune.Checkpoint.from_directory(tmp))


#: a trial's files carried in its Tune checkpoints (the latest training checkpoint beside)
_CARRIED = ("curve.csv", "best_model.zip", "model.zip", "model.json")


def _pack(work: Path, into: Path, zip_path: Path | None) -> None:
    """Copy what resumes or shows a trial into a checkpoint folder: the curve, the best
    (and final) model, and the latest training checkpoint with its replay buffer."""
    for name in _CARRIED:
        if (work / name).exists():
            shutil.copy2(work / name, into / name)
    if zip_path is not None:
        (into / "checkpoints").mkdir()
        for path in zip_path.parent.glob(f"*_{_steps_of(zip_path)}_steps*"):
            shutil.copy2(path, into / "checkpoints" / path.name)


def _restore(work: Path) -> Path | None:
    """The trial's Tune checkpoint unpacked into ``work``; the training checkpoint zip to
    resume from, or None (a new trial)."""
    from ray import tune

    checkpoint = tune.get_checkpoint()
    if checkpoint is None:
        return None
    with checkpoint.as_directory() as folder:
        shutil.copytree(folder, work, dirs_exist_ok=True)
    zips = sorted((work / "checkpoints").glob("model_*_steps.zip"), key=_steps_of)
    return zips[-1] if zips else None


def _steps_of(checkpoint: Path) -> int:
    """The steps of a training checkpoint's name (``model_<n>_steps.zip``)."""
    return int(checkpoint.stem.split("_")[-2])


def heldout_errors(
    model_path: Path, kwargs: Mapping[str, Any], evaluate: Mapping[str, Any]
) -> dict[str, float]:
    """RMS‖e‖ (mm, mean over the test seeds) of the agent and of the controller under it on
    each evaluated sea state, with the parameters it trained on: ``heldout_mm`` and
    ``classical_mm`` (means over the sea states) and ``heldout_<preset>_mm`` and
    ``classical_<preset>_mm``."""
    from heave_gym import evaluation
    from heave_gym.rl.models import load_model, trained_env_kwargs
    from heave_gym.rl.training import healthy, policy_fn

    config = healthy(load_config(kwargs["config_file"], overrides=kwargs["overrides"] or None))
    env = trained_env_kwargs(model_path, None)
    under = {k: env[k] for k in ("randomize", "controller") if k in env}
    policy = policy_fn(load_model(model_path))
    seeds = split_seeds("test", int(evaluate["seeds"]))
    out: dict[str, float] = {}
    for preset in evaluate["sea_states"]:
        episodes = [Episode(preset, s) for s in seeds]
        for name, fn, kw in (("heldout", policy, env), ("classical", None, under)):
            results = evaluation.evaluate(config, episodes, fn, duration=evaluate["duration"],
                                          **kw)  # fmt: skip
            out[f"{name}_{preset}_mm"] = float(np.mean([r.metrics["rms_e"] for r in results]))
    for name in ("heldout", "classical"):
        out[f"{name}_mm"] = float(np.mean([out[f"{name}_{p}_mm"] for p in evaluate["sea_states"]]))
    return out


# --- the driver --------------------------------------------------------------------------


def run_campaign(
    campaign: Campaign,
    out: Path,
    *,
    address: str | None = None,
    storage: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) ``campaign`` on the Ray cluster at ``address`` (None: a Ray started on
    this machine); Tune's experiment is kept under ``storage`` (default ``out/tune``; on a
    cluster of several machines a folder every node sees, or a cloud URI). Writes the
    summary into ``out`` (:func:`summarize`) and returns it."""
    import logging

    import ray
    from ray import tune

    from heave_gym.rl.tune_progress import Progress

    out = Path(out).resolve()
    storage = storage or str(out / "tune")
    if "://" not in storage:  # a folder: Tune wants it absolute
        storage = str(Path(storage).resolve())
    address = address or os.environ.get("RAY_ADDRESS")
    if address:
        try:
            check_address(address)
        except ValueError as exc:
            raise CampaignError(f"address: {exc}") from None
    _check_same_campaign(out, campaign)
    _quiet_ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address or "local", logging_level=logging.WARNING,
                 **({} if address else {"include_dashboard": False}))  # fmt: skip
    try:
        trainable = tune.with_resources(trial, {"cpu": campaign.cpus})
        experiment = f"{storage.rstrip('/')}/{campaign.name}"
        total = sum(_steps(campaign.settings(p)) for p in campaign.points())
        Progress.show(campaign.name, total, progress)  # a resumed run's callback shows it too
        if tune.Tuner.can_restore(experiment):
            tuner = tune.Tuner.restore(experiment, trainable, resume_errored=True,
                                       param_space=_space(campaign))  # fmt: skip
        else:
            tuner = tune.Tuner(trainable, param_space=_space(campaign),
                               run_config=tune.RunConfig(
                                   name=campaign.name, storage_path=storage, verbose=0,
                                   checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                                   failure_config=tune.FailureConfig(max_failures=2),
                                   callbacks=[Progress()]))  # fmt: skip
        grid = tuner.fit()
    finally:
        Progress.close()
        if started:
            ray.shutdown()
    return summarize(campaign, grid, out)


def _quiet_ray() -> None:
    """Ray Train and Tune's per-checkpoint notices and hints off (warnings stay)."""
    import logging

    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    for name in ("ray.train", "ray.tune"):
        logging.getLogger(name).setLevel(logging.WARNING)


def _space(campaign: Campaign) -> dict[str, Any]:
    from ray import tune

    return {"campaign": asdict(campaign),
            **{k: tune.grid_search(v) for k, v in campaign.grid.items()}}  # fmt: skip


def _check_same_campaign(out: Path, campaign: Campaign) -> None:
    """CampaignError when ``out`` holds another campaign's results (resuming one that was
    changed would mix trials of two files)."""
    marker = out / "campaign.json"
    if marker.exists():
        found = json.loads(marker.read_text(encoding="utf-8"))
        if found.get("digest") != campaign.digest or found.get("name") != campaign.name:
            raise CampaignError(f"{out}: holds the results of another campaign file "
                                f"({found.get('name')}, digest {found.get('digest')}); give "
                                "another --out, or delete that folder to start over")  # fmt: skip
    else:
        write_json(marker, {"name": campaign.name, "digest": campaign.digest})


def _steps(settings: Mapping[str, Any]) -> int:
    """A trial's steps, as :func:`heave_gym.rl.training.train` counts them."""
    hp = load_hyperparams(settings["algo"]) | hyperparameters_of(settings)
    return int(settings["steps"] or hp["n_timesteps"])


# --- the summary -------------------------------------------------------------------------


def summarize(campaign: Campaign, grid: Any, out: Path) -> dict[str, Any]:
    """From Tune's results: ``summary.json`` and ``summary.md`` (per trial its grid point,
    held-out error, best validation error, steps and status), ``learning_curves.png``
    (validation RMS‖e‖ against steps, mean and 95 % band across seeds per setting) and the
    best trial's model in ``best/`` (best_model.zip, model.json, curve.csv)."""
    trials, curves, best = [], {}, None
    for result in grid:
        point = {k: result.config[k] for k in campaign.grid}
        label = trial_label(point)
        metrics = result.metrics or {}
        presets = campaign.evaluate["sea_states"]
        row = {"trial": label, "point": point, "status": _status(metrics, result.error),
               **{k: metrics.get(k) for k in ("timesteps", "heldout_mm", "classical_mm")},
               "heldout": {p: metrics.get(f"heldout_{p}_mm") for p in presets},
               "classical": {p: metrics.get(f"classical_{p}_mm") for p in presets}}  # fmt: skip
        if result.checkpoint is not None:
            with result.checkpoint.as_directory() as folder:
                curve = _curve(Path(folder) / "curve.csv")
                row["best_validation_mm"] = float(curve[:, 1].min()) if len(curve) else None
                curves[label] = curve
                if row["status"] == "done" and (best is None or
                                                row["heldout_mm"] < best[0]["heldout_mm"]):
                    best = (row, _copy_best(Path(folder), out))
        trials.append(row)
    order = {trial_label(p): i for i, p in enumerate(campaign.points())}
    trials.sort(key=lambda r: order.get(r["trial"], len(order)))
    summary = {"campaign": campaign.name, "digest": campaign.digest,
               "evaluate": campaign.evaluate, "trials": trials,
               "best": best[0]["trial"] if best else None}  # fmt: skip
    write_summary(out, summary, summary_markdown(summary))
    if curves:
        plot_campaign_curves(curve_groups(campaign, curves),
                             f"Campaign {campaign.name}: mean and 95 % band across seeds",
                             out / "learning_curves.png")  # fmt: skip
    return summary


def _status(metrics: Mapping[str, Any], error: Any) -> str:
    return "done" if metrics.get("done") else ("error" if error else "unfinished")


def _copy_best(folder: Path, out: Path) -> Path:
    best = out / "best"
    for name in ("best_model.zip", "model.json", "curve.csv"):
        if (folder / name).exists():
            data = (folder / name).read_bytes()
            write_atomic(best / name, lambda tmp, d=data: Path(tmp).write_bytes(d))
    return best


def _curve(path: Path) -> np.ndarray:
    if not path.exists():
        return np.zeros((0, 2))
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)[:, :2]


def summary_markdown(summary: Mapping[str, Any]) -> str:
    """The campaign's table: one row per trial, the best marked."""
    presets = list(summary["evaluate"]["sea_states"])
    n = summary["evaluate"]["seeds"]
    lines = [f"Campaign {summary['campaign']}: held-out RMS‖e‖ (mm, mean over {n} test seeds) "
             "of each trial's best_model.zip, and of the controller under it on the same "
             "seeds and plants.", "",
             "| trial | " + " | ".join(f"agent {p}" for p in presets)
             + " | " + " | ".join(f"controller {p}" for p in presets)
             + " | best validation | steps | status |",
             "|---|" + "---|" * (2 * len(presets) + 3)]  # fmt: skip
    for row in summary["trials"]:
        mark = " (best)" if row["trial"] == summary["best"] else ""
        cells = [_mm(row["heldout"][p]) for p in presets] + [
            _mm(row["classical"][p]) for p in presets]
        cells += [_mm(row.get("best_validation_mm")), f"{row['timesteps'] or 0:,}",
                  row["status"]]  # fmt: skip
        lines.append(f"| {row['trial']}{mark} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _mm(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def curve_groups(
    campaign: Campaign, curves: Mapping[str, np.ndarray]
) -> dict[str, list[np.ndarray]]:
    """The trials' validation curves (timesteps, RMS‖e‖) by setting: the grid point without
    its seed (``all trials`` when the seed is all the grid varies)."""
    groups: dict[str, list[np.ndarray]] = {}
    for point in campaign.points():
        curve = curves.get(trial_label(point))
        if curve is not None and len(curve):
            rest = {k: v for k, v in point.items() if k != "seed"}
            groups.setdefault(trial_label(rest) or "all trials", []).append(curve)
    return groups
