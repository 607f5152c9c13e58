"""Command line: ``heave-gym COMMAND [options]`` (console script, see pyproject.toml).

Commands:
    seastates   plot each sea-state preset's platform heave and pitch (like the paper's
                Fig. 7) and print the presets' full- and lab-scale figures.

Each command is a ``_add_<name>(subparsers)`` that registers its parser and a
``_cmd_<name>(args) -> int`` handler; outputs are written atomically (:func:`write_atomic`).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from heave_gym import __version__
from heave_gym.config import Config, ConfigError, load_config
from heave_gym.io import write_atomic
from heave_gym.waves import make_base_motion, seastate_summary

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["build_parser", "main", "plot_seastates", "seastate_table"]

PLOT_DT = 0.01  # s, sampling of the plotted motion (the fastest lab-scale wave is ~2 Hz)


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
        default=Path("."),
        help="folder for seastates.png (default: the current one)",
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
    print(seastate_table(_sea_config(config)))
    duration = args.duration or config.sim.episode_duration
    path = plot_seastates(config, args.out / "seastates.png", args.seed, duration)
    print(f"wrote {path}")
    return 0


# --- entry point -------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The ``heave-gym`` parser with one subparser per command."""
    parser = argparse.ArgumentParser(
        prog="heave-gym",
        description="Heave-compensated redundant hydraulic manipulator on a wave-driven base.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_seastates(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``heave-gym`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"heave-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
