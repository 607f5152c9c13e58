"""Command line: ``heave-gym COMMAND [options]`` (console script, see pyproject.toml).

Commands:
    seastates    plot each sea-state preset's platform heave and pitch (like the paper's
                 Fig. 7) and print the presets' full- and lab-scale figures.
    benchmark    the classical controller, its ablations and the passive case on held-out
                 waves: table, JSON and plots (the main job).
    operability  compensation ratio and joint margin over a grid of Hs × T1 (weather window).
    train        a residual RL agent (SAC, TD3, PPO) on top of the classical controller.
    evaluate     a trained agent beside the classical controller, pure RL and passive.

Each command is a ``_add_<name>(subparsers)`` that registers its parser and a
``_cmd_<name>(args) -> int`` handler; outputs are written atomically (:func:`write_atomic`).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import numpy as np
import yaml

from heave_gym import __version__
from heave_gym._jit import compile_notice
from heave_gym.config import Config, ConfigError, load_config
from heave_gym.controller import ABLATIONS
from heave_gym.evaluation import MAX_SEEDS, episode_steps, split_seeds
from heave_gym.io import write_atomic
from heave_gym.waves import make_base_motion, seastate_summary

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["build_parser", "main", "plot_seastates", "seastate_table"]

PLOT_DT = 0.01  # s, sampling of the plotted motion (the fastest lab-scale wave is ~2 Hz)


class UsageError(Exception):
    """A bad option value found after parsing (it needs the configuration): one line, exit 2."""


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _require(extra: str, *modules: str, why: str = "") -> None:
    """UsageError naming the extra to install when one of ``modules`` is missing."""
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise UsageError(
            f"{', '.join(missing)} not installed{why}: pip install 'heave-gym[{extra}]' "
            f"(from a checkout: pip install -e '.[{extra}]')"
        )


def _checked_steps(config: Config, duration: float | None) -> None:
    """UsageError naming --duration when it leaves nothing after the ramp-in."""
    try:
        episode_steps(config, duration)
    except ValueError as exc:
        raise UsageError(f"argument --duration: {str(exc).removeprefix('duration: ')}") from None


def _positive_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text!r}")
    return value


def _with_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", type=Path, default=None, help="parameter file (YAML) over the defaults"
    )


# --- seastates ---------------------------------------------------------------------------

_TABLE_COLUMNS = [
    ("preset", "preset", "{}"),
    ("H (m)", "hs", "{:.1f}"),
    ("T1 (s)", "t1", "{:.1f}"),
    ("λ", "scale", "{:g}"),
    ("lab H (m)", "hs_lab", "{:.3f}"),
    ("lab T1 (s)", "t1_lab", "{:.2f}"),
    ("lab Tp (s)", "tp_lab", "{:.2f}"),
    ("σ h (mm)", "std_h", "{:.1f}"),
    ("σ ḣ (m/s)", "std_hd", "{:.3f}"),
    ("σ ḧ (m/s²)", "std_hdd", "{:.2f}"),
    ("σ φ (deg)", "std_phi", "{:.2f}"),
    ("σ φ̇ (deg/s)", "std_phid", "{:.1f}"),
    ("σ φ̈ (deg/s²)", "std_phidd", "{:.0f}"),
]


def seastate_table(config: Config) -> str:
    """The presets as a Markdown table (full scale, lab scale, seed-independent std devs)."""
    rows = seastate_summary(config)
    lines = ["| " + " | ".join(title for title, _, _ in _TABLE_COLUMNS) + " |"]
    lines.append("|" + "---|" * len(_TABLE_COLUMNS))
    for row in rows:
        row = dict(row, std_h=1000.0 * float(row["std_h"]))
        cells = [fmt.format(row[key]) for _, key, fmt in _TABLE_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _sea_config(config: Config) -> Config:
    """The config itself if ``waves.kind`` is a sea spectrum, else with kind mpm."""
    if config.waves.kind in ("mpm", "jonswap"):
        return config
    return config.replace({"waves.kind": "mpm"})


def plot_seastates(config: Config, path: Path, seed: int = 0, duration: float = 60.0) -> Path:
    """Plot each preset's heave h_b (m) and pitch φ_b (deg) at lab scale into a PNG at ``path``.

    One row per preset, wave seed ``seed``, ``duration`` seconds; dashed lines mark the
    platform envelope, the dotted line the end of the ramp-in. Written atomically.
    """
    from matplotlib.figure import Figure  # lazy: plotting is optional at import time

    config = _sea_config(config)
    rows = seastate_summary(config)
    fig = Figure(figsize=(12.0, 2.4 * len(rows) + 0.6), layout="constrained")
    axes = fig.subplots(len(rows), 2, sharex=True, squeeze=False)
    n = round(duration / PLOT_DT)
    t = np.arange(n + 1) * PLOT_DT
    limits = (config.platform.heave_max, math.degrees(config.platform.pitch_max))
    for (ax_h, ax_p), row in zip(axes, rows, strict=True):
        name = str(row["preset"])
        base = make_base_motion(config, np.random.default_rng(seed), preset=name).table(
            0.0, PLOT_DT, n
        )
        _panel(ax_h, t, base[:, 0], limits[0], "$h_b$ (m)", config.waves.ramp_time)
        _panel(
            ax_p, t, np.degrees(base[:, 3]), limits[1], r"$\varphi_b$ (deg)", config.waves.ramp_time
        )
        ax_h.set_title(
            f"{name}: full scale $H_s$ {row['hs']:g} m, $T_1$ {row['t1']:g} s; "
            f"1:{row['scale']:g} lab: $H_s$ {row['hs_lab']:.3f} m, $T_1$ {row['t1_lab']:.2f} s",
            loc="left", fontsize=10,
        )  # fmt: skip
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    spectrum = config.waves.kind.upper()
    fig.suptitle(f"Platform heave and pitch per sea-state preset ({spectrum}, seed {seed})")
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))


def _panel(
    ax: Axes, t: np.ndarray, y: np.ndarray, limit: float, label: str, ramp_time: float
) -> None:
    ax.plot(t, y, lw=0.9, color="tab:blue")
    for sign in (-1.0, 1.0):
        ax.axhline(sign * limit, ls="--", lw=0.8, color="0.5")
    if ramp_time > 0.0:
        ax.axvline(ramp_time, ls=":", lw=0.8, color="0.3")
    ax.set_ylim(-1.15 * limit, 1.15 * limit)
    ax.set_xlim(t[0], t[-1])
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def _add_seastates(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "seastates",
        help="plot the sea-state presets' heave and pitch (like the paper's Fig. 7)",
        description="Print the sea-state presets (full and lab scale) and plot each one's "
        "platform heave and pitch into OUT/seastates.png.",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/seastates"),
        help="folder for seastates.png (default results/seastates)",
    )
    p.add_argument("--seed", type=int, default=0, help="wave seed (default 0)")
    p.add_argument(
        "--duration", type=_positive_float, default=None,
        help="seconds of lab-scale motion (default: sim.episode_duration)",
    )  # fmt: skip
    _with_config(p)
    p.set_defaults(func=_cmd_seastates)


def _cmd_seastates(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    _writable(args.out)
    print(seastate_table(_sea_config(config)))
    duration = args.duration or config.sim.episode_duration
    path = plot_seastates(config, args.out / "seastates.png", args.seed, duration)
    print(f"wrote {path}")
    return 0


# --- benchmark and operability ---------------------------------------------------------------


class _OneLineParser(argparse.ArgumentParser):
    """Bad options give one line naming the option (and exit status 2), not the usage."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _names(choices: Sequence[str], what: str) -> Callable[[str], list[str]]:
    def parse(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",") if n.strip()]
        bad = [n for n in names if n not in choices]
        if bad or not names:
            raise argparse.ArgumentTypeError(
                f"{', '.join(bad) or 'nothing'} not among the {what}: {', '.join(choices)}"
            )
        return list(dict.fromkeys(names))

    return parse


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _seed_count(text: str) -> int:
    value = _positive_int(text)
    if value > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"expected 1..{MAX_SEEDS} seeds (one split), got {text!r}")
    return value


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) and v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated positive numbers, got {text!r}")
    return values


def assignment(text: str) -> tuple[str, object]:
    """KEY=VALUE (the value YAML) as (key, value): the ``--set`` option of commands and scripts."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key.strip(), yaml.safe_load(value)
    except (yaml.YAMLError, RecursionError):
        raise argparse.ArgumentTypeError(f"{text!r}: the value is not valid YAML") from None


def _writable(out: Path) -> None:
    """UsageError naming --out unless ``out`` is (or can be made) a folder we can write in:
    checked before any work, so no sweep is computed only to be thrown away."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise UsageError(f"argument --out: {out} is not a folder we can write in "
                         f"({exc.strerror or exc})") from None  # fmt: skip


def _sweep_options(p: argparse.ArgumentParser, seeds: int, out: str) -> None:
    p.add_argument(
        "--seeds",
        type=_seed_count,
        default=seeds,
        help=f"number of held-out wave seeds (the test split 0..N-1; default {seeds})",
    )
    p.add_argument(
        "--duration",
        type=_positive_float,
        default=None,
        help="episode length in s (default: sim.episode_duration)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        type=assignment,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="parameter override, repeatable (e.g. --set hydraulics.supply_pressure=1.2e7)",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help="worker processes (default: one per CPU); results do not depend on it",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path(out),
        help=f"output folder (default {out}); finished runs are kept and resumed",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _with_config(p)  # fmt: skip


def _checked_overrides(args: argparse.Namespace) -> tuple[Config, dict[str, object]]:
    overrides = dict(args.overrides)
    config = load_config(args.config, overrides=overrides or None)
    _checked_steps(config, args.duration)
    _writable(args.out)
    return config, overrides


def _progress(args: argparse.Namespace, label: str) -> tuple[Callable[[int, int], None], Callable]:
    """A bar of runs, opened at the first update (when the total is known)."""
    from tqdm import tqdm

    bars: list[tqdm] = []

    def update(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, unit="run", desc=label, disable=args.no_progress,
                             file=sys.stderr))  # fmt: skip
        bars[0].n = done
        bars[0].refresh()

    def close() -> None:
        for bar in bars:
            bar.close()

    return update, close


#: options that change how a sweep runs or shows, not its numbers (left out of "command")
_PRESENTATION = {"--no-progress": 0, "--no-plots": 0, "--workers": 1}


def _recorded_command(argv: Sequence[str]) -> str:
    """The command line as it determines the results: ``heave-gym`` and ``argv`` without the
    presentation options, so the same results record the same command."""
    words, skip = ["heave-gym"], 0
    for word in argv:
        name = word.split("=", 1)[0]
        if skip:
            skip -= 1
        elif name in _PRESENTATION:
            skip = _PRESENTATION[name] if "=" not in word else 0
        else:
            words.append(word)
    return " ".join(words)


def _add_benchmark(sub: argparse._SubParsersAction) -> None:
    presets = list(load_config().waves.presets)
    p = sub.add_parser(
        "benchmark", help="benchmark the classical controller and its ablations (main job)",
        description="Run the classical controller, each ablation and the passive case (valves "
        "closed) on held-out wave seeds; print a table (mean and 95 % CI over seeds) and write "
        "summary.json, summary.md, per-run JSON (runs/), the traces the plots use (traces/) "
        "and the plots into the output folder.",
    )  # fmt: skip
    p.add_argument(
        "--sea-states",
        type=_names(presets, "sea states"),
        default=None,
        help=f"comma-separated presets (default: waves.preset); of {', '.join(presets)}",
    )
    p.add_argument(
        "--controllers",
        type=_names(list(ABLATIONS), "controllers"),
        default=list(ABLATIONS),
        help=f"comma-separated (default all): {', '.join(ABLATIONS)}; the passive "
        "case always runs (the ratio needs it)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")  # fmt: skip
    _sweep_options(p, seeds=20, out="results/benchmark")
    p.set_defaults(func=_cmd_benchmark)


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from heave_gym.benchmark import run_sweep
    from heave_gym.results import Run, aggregate, summary_markdown, write_summary

    config, overrides = _checked_overrides(args)
    compile_notice(parallel=True)
    presets = args.sea_states or [config.waves.preset]
    controllers = list(dict.fromkeys([*args.controllers, "passive"]))
    seeds = split_seeds("test", args.seeds)
    duration = args.duration or config.sim.episode_duration
    runs = [Run("default", p, c, s) for p in presets for c in controllers for s in seeds]
    traces = [Run("default", p, c, seeds[0]).key for p in presets for c in controllers]
    update, close = _progress(args, "benchmark")
    start = time.perf_counter()
    try:
        records = run_sweep(str(args.config) if args.config else None, {"default": overrides},
                            runs, duration, args.out, workers=args.workers, traces=traces,
                            progress=update)  # fmt: skip
    finally:
        close()
    results = aggregate(records, "default", presets, controllers, seeds)
    markdown = summary_markdown(results, len(seeds), duration)
    summary = {"command": _recorded_command(args.argv),
               "seeds": seeds, "duration": duration, "overrides": overrides,
               "controllers": controllers, "sea_states": presets, "results": results}  # fmt: skip
    write_summary(args.out, summary, markdown)
    print(markdown)
    if not args.no_plots:
        _benchmark_plots(args.out, config, presets, controllers, seeds[0], summary)
    made = "summary.json, summary.md, runs/, traces/" + ("" if args.no_plots else ", plots/")
    print(f"wrote {args.out}/ ({made}) in {time.perf_counter() - start:.0f} s")
    return 0


def _benchmark_plots(
    out: Path,
    config: Config,
    presets: list[str],
    controllers: list[str],
    seed: int,
    summary: dict,
) -> None:
    from heave_gym import plots
    from heave_gym.benchmark import load_trace
    from heave_gym.results import Run

    man = config.manipulator
    for preset in presets:
        tr = {c: load_trace(out, Run("default", preset, c, seed)) for c in controllers}
        main = tr.get("classical", tr[controllers[0]])
        folder = out / "plots" / preset
        plots.plot_base_motion(main, folder / "base_motion.png")
        plots.plot_pressures(main, folder / "pressures.png", config.hydraulics.supply_pressure)
        pick = [c for c in ("classical", "no_nullspace") if c in tr] or controllers[:1]
        plots.plot_joints({c: tr[c] for c in pick}, folder / "joints.png", man.q_min, man.q_max)
        pick = [c for c in ("classical", "passive") if c in tr]
        plots.plot_errors({c: tr[c] for c in pick}, folder / "errors.png")
        plots.plot_controllers(summary, folder / "controllers.png", preset)


def _add_operability(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "operability", help="operability map: ratio and joint margin over Hs x T1",
        description="Run the classical controller and the passive case over a grid of "
        "full-scale significant wave height x mean period (Froude-scaled like the presets) "
        "and map the compensation ratio, smallest joint margin and valve saturation: where "
        "the controller holds the tool point and where saturation or joint limits break it.",
    )  # fmt: skip
    p.add_argument(
        "--hs",
        type=_floats,
        default=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        help="full-scale significant wave heights in m (default 1,2,3,4,5,6)",
    )
    p.add_argument(
        "--t1",
        type=_floats,
        default=[5.0, 6.0, 7.0, 8.0, 9.0, 10.0],
        help="full-scale mean periods T1 in s (default 5,6,7,8,9,10)",
    )
    p.add_argument(
        "--envelope",
        choices=["free", "platform"],
        default="free",
        help="free (default): the scaled sea as it is; platform: down-scaled to the "
        "lab platform's envelope like the presets",
    )
    _sweep_options(p, seeds=3, out="results/operability")  # fmt: skip
    p.set_defaults(func=_cmd_operability)


def _cell_overrides(hs: float, t1: float, envelope: str, base: dict) -> dict[str, object]:
    cell: dict[str, object] = {**base, "waves.presets.moderate.hs": hs,
                               "waves.presets.moderate.t1": t1}  # fmt: skip
    if envelope == "free":
        for key in ("heave_max", "heave_rate_max", "heave_accel_max", "pitch_max",
                    "pitch_rate_max", "pitch_accel_max"):  # fmt: skip
            cell[f"platform.{key}"] = 1.0e3
    return cell


def _cmd_operability(args: argparse.Namespace) -> int:
    from heave_gym import plots
    from heave_gym.benchmark import run_sweep
    from heave_gym.results import Run, aggregate, write_summary

    config, overrides = _checked_overrides(args)
    seeds = split_seeds("test", args.seeds)
    duration = args.duration or config.sim.episode_duration
    compile_notice(parallel=True)
    cells = {f"hs{hs:g}_t{t1:g}": _cell_overrides(hs, t1, args.envelope, overrides)
             for hs in args.hs for t1 in args.t1}  # fmt: skip
    for cell in cells.values():
        load_config(args.config, overrides=cell)  # fail early, naming the key
    runs = [
        Run(c, "moderate", k, s) for c in cells for k in ("classical", "passive") for s in seeds
    ]
    update, close = _progress(args, "operability")
    try:
        records = run_sweep(str(args.config) if args.config else None, cells, runs, duration,
                            args.out, workers=args.workers, progress=update)  # fmt: skip
    finally:
        close()
    grid: dict[str, object] = {"hs": args.hs, "t1": args.t1, "seeds": seeds,
                               "duration": duration, "envelope": args.envelope}  # fmt: skip
    for metric in ("ratio", "min_margin", "saturation", "rms_e"):
        grid[metric] = [[aggregate(records, f"hs{hs:g}_t{t1:g}", ["moderate"], ["classical"],
                                   seeds)["moderate"]["classical"][metric]["mean"]
                         for t1 in args.t1] for hs in args.hs]  # fmt: skip
    write_summary(args.out, grid, _operability_markdown(grid))
    plots.plot_operability(grid, args.out / "operability.png")
    print(_operability_markdown(grid))
    print(f"wrote {args.out}/ (summary.json, summary.md, operability.png)")
    return 0


def _operability_markdown(grid: dict) -> str:
    lines = [f"Classical controller, mean over {_plural(len(grid['seeds']), 'held-out seed')}, "
             f"{grid['duration']:g} s, envelope {grid['envelope']}: compensation ratio / "
             "smallest joint margin / valve saturation.", ""]  # fmt: skip
    lines += ["| Hs (m) \\ T1 (s) | " + " | ".join(f"{t:g}" for t in grid["t1"]) + " |",
              "|---|" + "---|" * len(grid["t1"])]  # fmt: skip
    for i, hs in enumerate(grid["hs"]):
        cells = [f"{grid['ratio'][i][j]:.3f} / {grid['min_margin'][i][j]:.2f} / "
                 f"{grid['saturation'][i][j]:.2f}" for j in range(len(grid["t1"]))]  # fmt: skip
        lines.append(f"| {hs:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# --- train and evaluate ---------------------------------------------------------------------


def _env_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--residual-mode",
        choices=["valve", "joint_velocity", "task_velocity"],
        default=None,
        help="where the action enters (default: env.residual_mode)",
    )
    p.add_argument(
        "--pure",
        action="store_true",
        help="pure RL: classical=False, the action is the whole command",
    )
    p.add_argument(
        "--randomize",
        choices=["on", "off"],
        default=None,
        help="domain randomisation (train default on; evaluate default as trained)",
    )


def _add_train(sub: argparse._SubParsersAction) -> None:
    from heave_gym.agents import ALGOS

    presets = list(load_config().waves.presets)
    p = sub.add_parser(
        "train", help="train a residual RL agent on top of the classical controller",
        description="Train SAC (default), TD3 or PPO with stable-baselines3 on HeaveComp-v0; "
        "hyperparameters from heave_gym/hyperparams/<algo>.yml (RL Zoo layout; --hyperparams "
        "for your own). Progress bar, TensorBoard logs (<out>/tb), checkpoints with the "
        "replay buffer, validation-seed evaluation (<out>/curve.csv, best_model.zip); "
        "resumable with --resume. Needs the rl extra: pip install 'heave-gym[rl]'.",
    )  # fmt: skip
    p.add_argument("--algo", choices=ALGOS, default="sac", help="algorithm (default sac)")
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=None,
        help="environment steps (default: the YAML's n_timesteps)",
    )
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument(
        "--sea-states",
        type=_names(presets, "sea states"),
        default=["moderate", "rough"],
        help="trained on, one drawn per episode (default moderate,rough)",
    )
    p.add_argument("--hyperparams", type=Path, default=None, help="folder of <algo>.yml files")
    p.add_argument(
        "--eval-freq",
        type=_positive_int,
        default=10_000,
        help="steps between validation evaluations (default 10000)",
    )
    p.add_argument(
        "--eval-seeds",
        type=_positive_int,
        default=4,
        help="validation seeds per evaluation (default 4)",
    )
    p.add_argument(
        "--warmup",
        type=int,
        default=0,
        help="critic warm-up: steps with the actor frozen (off-policy only)",
    )
    p.add_argument(
        "--checkpoint-freq",
        type=int,
        default=50_000,
        help="steps between checkpoints (0: none; default 50000)",
    )
    p.add_argument("--resume", type=Path, default=None, help="checkpoint zip to continue from")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default results/agents/<algo>_residual, <algo>_pure with --pure)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _env_options(p)  # fmt: skip
    p.set_defaults(func=_cmd_train)


def _env_kwargs(args: argparse.Namespace, train: bool) -> dict[str, object]:
    kw: dict[str, object] = {}
    if args.residual_mode:
        kw["residual_mode"] = args.residual_mode
    if args.pure:
        kw["classical"] = False
    if args.randomize is not None or train:
        kw["randomize"] = args.randomize != "off"
    return kw


def train_folder(algo: str, pure: bool) -> Path:
    """``train``'s default output folder: one per algorithm and kind (residual or pure)."""
    return Path("results/agents") / f"{algo}_{'pure' if pure else 'residual'}"


def _cmd_train(args: argparse.Namespace) -> int:
    _require("rl", "stable_baselines3", "torch")
    if not args.no_progress:
        _require("rl", "rich", why=" (the progress bar needs it; or --no-progress)")
    from heave_gym.agents import ModelError, train

    kw = _env_kwargs(args, train=True) | {"sea_state": args.sea_states}
    out = args.out or train_folder(args.algo, args.pure)
    _writable(out)
    try:
        path = train(args.algo, out, env_kwargs=kw, total_steps=args.steps, seed=args.seed,
                     hyperparams=args.hyperparams, eval_freq=args.eval_freq,
                     eval_seeds=args.eval_seeds, warmup=args.warmup,
                     checkpoint_freq=args.checkpoint_freq, resume=args.resume,
                     progress=not args.no_progress)  # fmt: skip
    except (ModelError, ValueError) as exc:
        print(f"heave-gym train: error: {exc}", file=sys.stderr)
        return 2
    beside = [p.name + ("/" if p.is_dir() else "") for p in sorted(out.iterdir()) if p != path]
    print(f"wrote {path} (and {', '.join(beside)} beside it)")
    return 0


def _add_evaluate(sub: argparse._SubParsersAction) -> None:
    presets = list(load_config().waves.presets)
    p = sub.add_parser(
        "evaluate", help="compare a trained agent with the classical controller",
        description="Evaluate a trained residual agent beside the classical controller, a "
        "pure-RL agent (--pure-model) and the passive case on held-out wave seeds: the "
        "benchmark's metrics and table, mean and 95 % CI, per sea state. Needs the rl extra: "
        "pip install 'heave-gym[rl]'.",
    )  # fmt: skip
    p.add_argument("--model", type=Path, required=True, help="the residual agent's model.zip")
    p.add_argument("--pure-model", type=Path, default=None, help="a pure-RL agent's model.zip")
    p.add_argument(
        "--sea-states",
        type=_names(presets, "sea states"),
        default=["moderate", "rough"],
        help="default moderate,rough",
    )
    p.add_argument(
        "--seeds",
        type=_seed_count,
        default=20,
        help="held-out seeds (test split 0..N-1; default 20)",
    )
    p.add_argument(
        "--duration",
        type=_positive_float,
        default=None,
        help="episode length in s (default: sim.episode_duration)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/evaluate"),
        help="output folder (default results/evaluate)",
    )
    p.add_argument("--randomize", choices=["on", "off"], default=None,
                   help="domain randomisation (default: as trained)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    _require("rl", "stable_baselines3", "torch")
    from heave_gym.agents import ModelError, evaluate
    from heave_gym.env import make_config

    _checked_steps(make_config(None, {}), args.duration)
    overrides = {} if args.randomize is None else {"randomize": args.randomize == "on"}
    out = args.out
    _writable(out)  # before any model is loaded
    models = " and ".join(str(m) for m in (args.model, args.pure_model) if m)
    print(f"heave-gym evaluate: loading {models} (stable-baselines3 zips hold pickled objects, "
          "which can run code: load only files you trust)", file=sys.stderr)  # fmt: skip
    try:
        summary = evaluate(args.model, out, presets=args.sea_states, n_seeds=args.seeds,
                           duration=args.duration, pure_path=args.pure_model,
                           env_overrides=overrides, progress=not args.no_progress)  # fmt: skip
    except ModelError as exc:
        print(f"heave-gym evaluate: error: {exc}", file=sys.stderr)
        return 2
    print((out / "summary.md").read_text())
    seeds = _plural(len(summary["seeds"]), "seed")
    print(f"wrote {out}/ (summary.json, summary.md, plots) for {seeds}")
    return 0


# --- entry point -------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The ``heave-gym`` parser with one subparser per command."""
    parser = argparse.ArgumentParser(
        prog="heave-gym",
        description="Heave-compensated redundant hydraulic manipulator on a wave-driven base.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_OneLineParser
    )
    _add_seastates(sub)
    _add_benchmark(sub)
    _add_operability(sub)
    _add_train(sub)
    _add_evaluate(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``heave-gym`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return args.func(args)
    except (ConfigError, UsageError) as exc:
        print(f"heave-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
