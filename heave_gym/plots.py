"""The benchmark's figures (docs/design.md "Evaluation protocol"), like the paper's Figs. 7, 9-11.

Time-series figures take agent-rate traces, float arrays (n_steps, len(TRACE_NAMES)) in SI
units with the columns of :data:`heave_gym.evaluation.TRACE_NAMES`; the summary figures take
the benchmark's result dictionaries. Every figure is a PNG written atomically
(:func:`heave_gym.io.write_atomic`), drawn on a bare :class:`matplotlib.figure.Figure`
(Agg; no pyplot state).

| function              | figure                                                           |
|-----------------------|------------------------------------------------------------------|
| plot_base_motion      | platform heave h (mm) and pitch φ (deg) vs t (Fig. 7)            |
| plot_pressures        | chamber pressures p_A, p_B (bar) per cylinder vs t (Fig. 9)      |
| plot_joints           | joints q1, q2 (deg), q3 (mm) with limits, per controller (Fig. 10) |
| plot_errors           | compensation error e_x, e_y (mm) per controller (Fig. 11)        |
| plot_controllers      | RMS‖e‖ and compensation ratio per controller, 95 % CI bars       |
| plot_operability      | ratio and joint-margin heat maps over Hs × T1, breaking cells    |
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heave_gym.evaluation import TRACE_NAMES
from heave_gym.io import write_atomic
from heave_gym.metrics import mean_ci
from heave_gym.waves import make_base_motion, sea_config, seastate_summary

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from heave_gym.config import Config

__all__ = [
    "BREAK_MARGIN",
    "BREAK_RATIO",
    "BREAK_SATURATION",
    "plot_base_motion",
    "plot_controllers",
    "plot_error_budget",
    "plot_errors",
    "plot_fault_matrix",
    "plot_joints",
    "plot_learning_curve",
    "plot_operability",
    "plot_pressures",
    "plot_seastates",
]

#: A sea state "breaks" the controller where its compensation ratio is below BREAK_RATIO, its
#: smallest joint margin at most BREAK_MARGIN, or its valve-saturation fraction above
#: BREAK_SATURATION.
BREAK_RATIO = 0.9
BREAK_MARGIN = 0.0
BREAK_SATURATION = 0.05

_COL = {name: i for i, name in enumerate(TRACE_NAMES)}
_BAR = 1e-5  # bar per Pa
_COLOURS = {
    "classical": "tab:blue",
    "enhanced": "tab:cyan",
    "no_nullspace": "tab:orange",
    "unweighted": "tab:green",
    "pi_only": "tab:purple",
    "ff_only": "tab:brown",
    "nominal_ff": "tab:red",
    "passive": "0.45",
}
_SPARE = ("tab:pink", "tab:olive", "tab:gray")
_NAN_GREY = "0.85"

_NO_RATIO = {"passive": "reference\n(0 by definition)"}  # a controller's missing-ratio label
_Stat = tuple[float, float, list[float]]  # mean, 95 % CI half-width, per-seed values


def _save(fig: Figure, path: Path) -> Path:
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))


def _figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure  # lazy: plotting is optional at import time

    return Figure(figsize=(width, height), layout="constrained")


def _check_trace(trace: np.ndarray, what: str = "trace") -> np.ndarray:
    """``trace`` as a float array (n_steps >= 1, len(TRACE_NAMES)), else a ValueError."""
    array = np.asarray(trace, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != len(TRACE_NAMES) or array.shape[0] == 0:
        raise ValueError(
            f"{what}: expected shape (n_steps, {len(TRACE_NAMES)}) with the columns of "
            f"TRACE_NAMES, got shape {array.shape}"
        )
    return array


def _check_traces(traces: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    if not traces:
        raise ValueError("traces: expected at least one controller's trace, got none")
    return {name: _check_trace(trace, f"traces[{name!r}]") for name, trace in traces.items()}


def _column(trace: np.ndarray, name: str) -> np.ndarray:
    return trace[:, _COL[name]]


def _colours(names: Sequence[str]) -> dict[str, str]:
    """A fixed colour per known controller (the same in every figure), spare ones after."""
    spare = iter(_SPARE * (len(names) // len(_SPARE) + 1))
    return {name: _COLOURS.get(name) or next(spare) for name in names}


def _time_axes(axes: Sequence[Axes], t: np.ndarray) -> None:
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xlim(t.min(), t.max())
    axes[-1].set_xlabel("t (s)")


# --- time series ---------------------------------------------------------------------------


def plot_base_motion(trace: np.ndarray, path: Path) -> Path:
    """Platform heave h (mm) and pitch φ (deg) vs t, like the paper's Fig. 7, into ``path``."""
    trace = _check_trace(trace)
    t = _column(trace, "t")
    fig = _figure(10.0, 5.0)
    ax_h, ax_p = fig.subplots(2, 1, sharex=True)
    ax_h.plot(t, 1e3 * _column(trace, "h"), lw=0.9, color="tab:blue")
    ax_h.set_ylabel("heave $h_b$ (mm)")
    ax_p.plot(t, np.degrees(_column(trace, "phi")), lw=0.9, color="tab:blue")
    ax_p.set_ylabel(r"pitch $\varphi_b$ (deg)")
    _time_axes((ax_h, ax_p), t)
    fig.suptitle("Platform base motion")
    return _save(fig, path)


def plot_pressures(trace: np.ndarray, path: Path, supply_pressure: float) -> Path:
    """Chamber pressures p_A, p_B (bar) of the three cylinders vs t, one panel per cylinder,
    the supply pressure ``supply_pressure`` (Pa) dashed; like the paper's Fig. 9."""
    trace = _check_trace(trace)
    t = _column(trace, "t")
    fig = _figure(10.0, 7.0)
    axes = fig.subplots(3, 1, sharex=True, sharey=True)
    for i, ax in enumerate(axes, start=1):
        ax.plot(t, _BAR * _column(trace, f"pA{i}"), lw=0.9, color="tab:blue", label="$p_A$")
        ax.plot(t, _BAR * _column(trace, f"pB{i}"), lw=0.9, color="tab:red", label="$p_B$")
        ax.axhline(_BAR * supply_pressure, ls="--", lw=0.9, color="0.3", label="supply $p_S$")
        ax.set_ylabel(f"cylinder {i}\npressure (bar)")
    pressures = trace[:, [_COL[f"p{c}{i}"] for c in "AB" for i in (1, 2, 3)]]
    peak = np.nanmax(pressures, initial=0.0)  # a pressure above supply stays in view
    axes[0].set_ylim(bottom=0.0, top=1.1 * _BAR * max(supply_pressure, peak))
    axes[0].legend(loc="lower right", ncols=3, fontsize=9)
    _time_axes(axes, t)
    fig.suptitle("Cylinder chamber pressures")
    return _save(fig, path)


def plot_joints(
    traces: Mapping[str, np.ndarray],
    path: Path,
    q_min: Sequence[float],
    q_max: Sequence[float],
) -> Path:
    """Joint positions q1, q2 (deg) and q3 (mm) vs t, one panel per joint and one line per
    controller in ``traces`` (name → trace), with the joint limits ``q_min``, ``q_max``
    (rad, rad, m) dashed; like the paper's Fig. 10."""
    traces = _check_traces(traces)
    lo, hi = np.asarray(q_min, dtype=np.float64), np.asarray(q_max, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,):
        raise ValueError(f"q_min, q_max: expected 3 limits each, got shapes {lo.shape}, {hi.shape}")
    scales = (math.degrees(1.0), math.degrees(1.0), 1e3)
    labels = ("$q_1$ (deg)", "$q_2$ (deg)", "$q_3$ (mm)")
    colours = _colours(list(traces))
    fig = _figure(10.0, 7.0)
    axes = fig.subplots(3, 1, sharex=True)
    for j, ax in enumerate(axes):
        for name, trace in traces.items():
            ax.plot(
                _column(trace, "t"), scales[j] * _column(trace, f"q{j + 1}"),
                lw=0.9, color=colours[name], label=name,
            )  # fmt: skip
        for k, limit in enumerate((lo[j], hi[j])):
            ax.axhline(
                scales[j] * limit, ls="--", lw=0.9, color="0.3",
                label="joint limits" if k == 0 else None,
            )  # fmt: skip
        pad = 0.06 * scales[j] * (hi[j] - lo[j])
        ax.set_ylim(scales[j] * lo[j] - pad, scales[j] * hi[j] + pad)
        ax.set_ylabel(labels[j])
    fig.legend(
        *axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=len(traces) + 1
    )
    _time_axes(axes, np.concatenate([_column(trace, "t") for trace in traces.values()]))
    fig.suptitle("Joint positions and limits")
    return _save(fig, path)


def plot_errors(traces: Mapping[str, np.ndarray], path: Path) -> Path:
    """Compensation errors e_x and e_y (mm) vs t, two panels, one line per controller in
    ``traces`` (name → trace); like the paper's Fig. 11. With "passive" and others given, a
    right-hand column repeats the panels without it, zoomed on the compensated errors."""
    traces = _check_traces(traces)
    colours = _colours(list(traces))
    active = {name: trace for name, trace in traces.items() if name != "passive"}
    zoom = len(active) not in (0, len(traces))
    fig = _figure(15.0 if zoom else 10.0, 5.5)
    grid = fig.subplots(2, 2 if zoom else 1, sharex=True, sharey="col", squeeze=False)
    columns = [(grid[:, 0], traces)] + ([(grid[:, 1], active)] if zoom else [])
    for axes, shown in columns:
        for ax, column in zip(axes, ("e_x", "e_y"), strict=True):
            for name, trace in shown.items():
                ax.plot(
                    _column(trace, "t"), 1e3 * _column(trace, column),
                    lw=0.9, color=colours[name], label=name, zorder=1 if name == "passive" else 2,
                )  # fmt: skip
            ax.axhline(0.0, lw=0.6, color="0.3")
            ax.set_ylabel(f"$e_{column[-1]}$ (mm)")
        _time_axes(axes, np.concatenate([_column(trace, "t") for trace in shown.values()]))
    if zoom:
        grid[0, 0].set_title("all controllers", fontsize=10)
        grid[0, 1].set_title("zoom: without passive", fontsize=10)
    fig.legend(
        *grid[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=len(traces)
    )
    fig.suptitle("Tool-point compensation error")
    return _save(fig, path)


# --- summaries -----------------------------------------------------------------------------


def _stat(entry: Mapping[str, Any] | None) -> _Stat:
    """(mean, CI half-width, per-seed values) of a summary entry, NaN where absent."""
    if entry is None:
        return math.nan, math.nan, []
    values = [float(v) for v in entry.get("values", [])]
    return float(entry.get("mean", math.nan)), float(entry.get("ci", math.nan)), values


def _bars(
    ax: Axes, names: Sequence[str], stats: Sequence[_Stat], fmt: str, missing: Sequence[str]
) -> None:
    """Bars of the means with CI whiskers (none where the CI is NaN), seeds as dots, and the
    value written over each bar (``missing[i]`` where bar i's mean is NaN)."""
    colours = _colours(names)
    x = np.arange(len(names))
    means = np.array([s[0] for s in stats])
    cis = np.array([s[1] for s in stats])
    ok = np.isfinite(means)
    ax.bar(x[ok], means[ok], color=[colours[n] for n, o in zip(names, ok, strict=True) if o])
    whisk = ok & np.isfinite(cis)
    ax.errorbar(x[whisk], means[whisk], yerr=cis[whisk], fmt="none", ecolor="k", capsize=5)
    for i, (_, _, values) in enumerate(stats):
        if values:
            jitter = np.linspace(-0.18, 0.18, len(values)) if len(values) > 1 else np.zeros(1)
            ax.plot(i + jitter, values, "o", ms=3, mfc="white", mec="k", mew=0.7, zorder=3)
    for i, (mean, ci, values) in enumerate(stats):
        if not math.isfinite(mean):
            ax.text(
                i, 0.02, missing[i], transform=ax.get_xaxis_transform(), ha="center",
                va="bottom", fontsize=9,
            )  # fmt: skip
            continue
        text = fmt.format(mean) + ("\n± " + fmt.format(ci) if math.isfinite(ci) else "")
        top = max([mean + (ci if math.isfinite(ci) else 0.0), *values])
        ax.annotate(
            text, (i, max(top, 0.0)), xytext=(0, 3), textcoords="offset points",
            ha="center", va="bottom", fontsize=9,
        )  # fmt: skip
    ax.set_xticks(x, names)
    ax.set_xlim(-0.6, len(names) - 0.4)
    ax.grid(axis="y", alpha=0.3)


def plot_controllers(summary: Mapping[str, Any], path: Path, preset: str) -> Path:
    """The controllers of ``summary["results"][preset]`` side by side: RMS‖e‖ (mm) and the
    compensation ratio, means with 95 % CI whiskers and the per-seed values as dots."""
    results = summary["results"]
    if preset not in results:
        raise ValueError(f"preset: {preset!r} is not in the summary ({', '.join(results)})")
    controllers = results[preset]
    if not controllers:
        raise ValueError(f"summary: no controllers for preset {preset!r}")
    names = list(controllers)
    rms = [_stat(controllers[name].get("rms_e")) for name in names]
    ratio = [_stat(controllers[name].get("ratio")) for name in names]
    seeds = max(len(s[2]) for s in rms + ratio)
    fig = _figure(max(9.0, 1.9 * len(names) + 1.5), 4.2)
    ax_e, ax_r = fig.subplots(1, 2)
    _bars(ax_e, names, rms, "{:.2f}", ["failed"] * len(names))
    ax_e.set_ylabel("RMS ‖e‖ (mm)")
    if _spread(rms) > 10.0:  # passive dwarfs the compensated errors: log scale, plain labels
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

        ax_e.set_yscale("log")
        ax_e.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax_e.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax_e.yaxis.set_minor_formatter(NullFormatter())
        low, high = ax_e.get_ylim()
        ax_e.set_ylim(low, high * 1.6)
    else:
        ax_e.set_ylim(0.0, 1.2 * ax_e.get_ylim()[1])
    ax_e.set_title("tool-point error (lower is better)", fontsize=10)
    _bars(ax_r, names, ratio, "{:.3f}", [_NO_RATIO.get(name, "n/a") for name in names])
    ax_r.set_ylim(min(0.0, ax_r.get_ylim()[0]), 1.2)
    ax_r.set_ylabel("1 − RMS‖e‖ / RMS‖e$_{passive}$‖")
    ax_r.set_title("compensation ratio (1 = perfect, 0 = passive)", fontsize=10)
    for ax in (ax_e, ax_r):
        ax.tick_params(axis="x", labelrotation=20 if len(names) > 4 else 0)
    spread = f"mean ± 95 % CI over {seeds} seeds" if seeds > 1 else "one seed, no CI"
    fig.suptitle(f"Controllers on sea state '{preset}': {spread}")
    return _save(fig, path)


def _spread(stats: Sequence[_Stat]) -> float:
    """Ratio of the largest to the smallest positive finite mean (1 if fewer than two)."""
    means = [s[0] for s in stats if math.isfinite(s[0]) and s[0] > 0.0]
    return max(means) / min(means) if len(means) > 1 else 1.0


def _grid_array(grid: Mapping[str, Any], key: str, shape: tuple[int, int]) -> np.ndarray:
    array = np.asarray(grid[key], dtype=np.float64)
    if array.shape != shape:
        raise ValueError(
            f"grid[{key!r}]: expected shape {shape} (len(hs), len(t1)), got {array.shape}"
        )
    return array


def _heat_map(
    ax: Axes,
    values: np.ndarray,
    notes: np.ndarray,
    breaks: np.ndarray,
    limits: tuple[float, float, float],
    fmts: tuple[str, str],
) -> Any:
    """One heat map: cells coloured by ``values`` (NaN grey) red below and green above the
    break threshold, ``limits`` = (low, threshold, high), annotated with the value and a second
    line from ``notes``, breaking cells hatched; returns the image (for a colour bar)."""
    import matplotlib as mpl
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Rectangle

    colour_map = mpl.colormaps["RdYlGn"].with_extremes(bad=_NAN_GREY)
    norm = TwoSlopeNorm(limits[1], vmin=limits[0], vmax=limits[2])
    image = ax.imshow(
        np.ma.masked_invalid(values), cmap=colour_map, norm=norm, origin="lower", aspect="auto"
    )
    for (r, c), value in np.ndenumerate(values):
        if math.isfinite(value):
            rgb = colour_map(norm(value))[:3]
            dark = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2] < 0.5
            text = fmts[0].format(value)
            if math.isfinite(notes[r, c]):
                text += "\n" + fmts[1].format(notes[r, c])
        else:
            dark, text = False, "no data"
        ax.text(c, r, text, ha="center", va="center", fontsize=8, color="w" if dark else "k")
        if breaks[r, c]:
            ax.add_patch(
                Rectangle(
                    (c - 0.5, r - 0.5), 1.0, 1.0, fill=False, hatch="//", edgecolor="k",
                    lw=1.2, alpha=0.35,
                )
            )  # fmt: skip
    return image


def _low(values: np.ndarray, floor: float) -> float:
    """The colour scale's lower end: ``floor`` or the smallest finite value below it."""
    finite = values[np.isfinite(values)]
    return min(floor, float(finite.min())) if finite.size else floor


def plot_operability(grid: Mapping[str, Any], path: Path) -> Path:
    """Heat maps over full-scale Hs (rows) × T1 (columns): compensation ratio (annotated with
    RMS‖e‖) and smallest joint margin (annotated with the valve saturation); grey cells have no
    data, hatched ones break the controller (see BREAK_RATIO, BREAK_MARGIN, BREAK_SATURATION)."""
    hs = np.asarray(grid["hs"], dtype=np.float64)
    t1 = np.asarray(grid["t1"], dtype=np.float64)
    if hs.ndim != 1 or t1.ndim != 1 or hs.size == 0 or t1.size == 0:
        raise ValueError(f"grid: expected non-empty 1-D hs and t1, got {hs.shape}, {t1.shape}")
    shape = (hs.size, t1.size)
    ratio, margin, sat, rms = (
        _grid_array(grid, key, shape) for key in ("ratio", "min_margin", "saturation", "rms_e")
    )
    with np.errstate(invalid="ignore"):
        breaks = (ratio < BREAK_RATIO) | (margin <= BREAK_MARGIN) | (sat > BREAK_SATURATION)
    fig = _figure(max(10.0, 2.0 * 1.1 * t1.size + 3.0), max(4.0, 0.75 * hs.size + 2.0))
    ax_r, ax_m = fig.subplots(1, 2)
    low = _low(ratio, BREAK_RATIO - 0.1)
    image = _heat_map(ax_r, ratio, rms, breaks, (low, BREAK_RATIO, 1.0), ("{:.3f}", "{:.1f} mm"))
    fig.colorbar(image, ax=ax_r, label="compensation ratio (cell: ratio, RMS ‖e‖)")
    low = _low(margin, BREAK_MARGIN - 0.1)
    limits = (low, BREAK_MARGIN, 0.5)
    image = _heat_map(ax_m, margin, 100.0 * sat, breaks, limits, ("{:.2f}", "sat {:.1f} %"))
    fig.colorbar(image, ax=ax_m, label="smallest joint margin (cell: margin, saturation)")
    for ax, title in ((ax_r, "compensation ratio"), (ax_m, "smallest joint-limit margin")):
        ax.set_xticks(range(t1.size), [f"{v:g}" for v in t1])
        ax.set_yticks(range(hs.size), [f"{v:g}" for v in hs])
        ax.set_xlabel("full-scale mean period $T_1$ (s)")
        ax.set_ylabel("full-scale significant wave height $H_s$ (m)")
        ax.set_title(title, fontsize=10)
    who = grid.get("controller", "classical")
    fig.suptitle(
        f"Operability{'' if who == 'classical' else ' of ' + who}: hatched cells break the "
        f"controller (ratio < {BREAK_RATIO:g}, "
        f"margin ≤ {BREAK_MARGIN:g} or saturation > {100 * BREAK_SATURATION:g} %); "
        "grey: no data"
    )
    return _save(fig, path)


def plot_fault_matrix(summary: Mapping[str, Any], path: Path) -> Path:
    """The fault matrix as a heat map: a row per fault and level, a column per controller,
    the colour the RMS‖e‖ while the fault acts (log scale), each cell annotated with it and
    the time above 10 mm; grey cells have no data (a run that failed numerically)."""
    preset, controllers = summary["sea_state"], list(summary["controllers"])
    rows = list(summary["results"])
    if not rows or not controllers:
        raise ValueError("summary: expected results for at least one fault and controller")

    def values(metric: str) -> np.ndarray:
        return np.array([[summary["results"][r][preset][c][metric]["mean"] for c in controllers]
                         for r in rows], dtype=np.float64)  # fmt: skip

    rms, above = values("fault_rms_e"), values("above_10mm")
    fig = _figure(2.2 + 1.6 * len(controllers), 1.5 + 0.28 * len(rows))
    ax = fig.subplots()
    from matplotlib.colors import LogNorm

    finite = rms[np.isfinite(rms) & (rms > 0)]
    norm = LogNorm(vmin=float(finite.min()), vmax=float(finite.max())) if finite.size else None
    image = ax.imshow(np.ma.masked_invalid(rms), cmap="viridis_r", norm=norm, aspect="auto")
    image.cmap.set_bad("0.8")
    for i in range(len(rows)):
        for j in range(len(controllers)):
            text = "–" if not np.isfinite(rms[i, j]) else f"{rms[i, j]:.2g} mm"
            if np.isfinite(above[i, j]) and above[i, j] > 0:
                text += f"\n{above[i, j]:.1f} s>10"
            dark = norm is not None and np.isfinite(rms[i, j]) and norm(rms[i, j]) > 0.6
            ax.text(j, i, text, ha="center", va="center", fontsize=6.5,
                    color="white" if dark else "black")  # fmt: skip
    ax.set_xticks(range(len(controllers)), controllers)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    fig.colorbar(image, ax=ax, label="RMS ‖e‖ while the fault acts (mm)")
    ax.set_title(f"Faults, {preset} sea: RMS ‖e‖ in the fault window (cell: it, and the time "
                 "above 10 mm)", fontsize=9)  # fmt: skip
    return _save(fig, path)


# --- sea states and training --------------------------------------------------------------

PLOT_DT = 0.01  # s, sampling of the plotted sea-state motion (the fastest lab wave is ~2 Hz)


def plot_seastates(config: Config, path: Path, seed: int = 0, duration: float = 60.0) -> Path:
    """Plot each preset's heave h_b (m) and pitch φ_b (deg) at lab scale into a PNG at ``path``.

    One row per preset, wave seed ``seed``, ``duration`` seconds; dashed lines mark the
    platform envelope, the dotted line the end of the ramp-in. Written atomically.
    """
    config = sea_config(config)
    rows = seastate_summary(config)
    fig = _figure(12.0, 2.4 * len(rows) + 0.6)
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
    return _save(fig, path)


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


def plot_learning_curve(curve: Path, path: Path) -> Path:
    """Validation RMS‖e‖ against training steps, the classical controller as a line: the first
    evaluation, made before any update, is the zero-initialised residual, i.e. the classical
    controller on the same validation seeds."""
    rows = np.loadtxt(curve, delimiter=",", skiprows=1, ndmin=2)
    fig = _figure(7.0, 4.0)
    ax = fig.subplots()
    ax.plot(rows[:, 0], rows[:, 1], "o-", color="tab:green", label="residual agent (validation)")
    ax.axhline(rows[0, 1], color="tab:blue", ls="--", label="classical controller (step 0)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("RMS ‖e‖ (mm)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Learning curve: validation seeds, moderate sea, 30 s episodes")
    return _save(fig, path)


def plot_campaign_curves(
    groups: Mapping[str, Sequence[np.ndarray]], title: str, path: Path
) -> Path:
    """Validation RMS‖e‖ against environment steps, one line per group of trials (a
    campaign's setting, its seeds the members, each an array of rows (timesteps, RMS‖e‖)):
    the mean over the members and, with two or more, a 95 % band (Student t)."""
    fig = _figure(7.5, 4.5)
    ax = fig.subplots()
    for label, members in groups.items():
        n = min(len(c) for c in members)
        steps = members[0][:n, 0]
        stats = [mean_ci([float(c[i, 1]) for c in members]) for i in range(n)]
        mean = np.array([m for m, _ in stats])
        seeds = f"{len(members)} seed{'' if len(members) == 1 else 's'}"
        line = ax.plot(steps, mean, label=f"{label} ({seeds})")[0]
        if len(members) > 1:
            ci = np.array([c for _, c in stats])
            ax.fill_between(steps, mean - ci, mean + ci, color=line.get_color(), alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("validation RMS ‖e‖ (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def plot_error_budget(
    budget: Mapping[str, Mapping[str, Any]], path: Path, preset: str, controller: str = "classical"
) -> Path:
    """The classical controller's RMS‖e‖ with one effect switched off per bar (the rows of
    ``scripts/error_budget.py``), 95 % CI whiskers, the default as a dashed line."""
    if "default" not in budget:
        raise ValueError("budget: no 'default' row to compare with")
    names = list(budget)
    mean = np.array([float(budget[n]["rms_e"]) for n in names])
    ci = np.array([float(budget[n]["rms_e_ci"]) for n in names])
    fig = _figure(8.0, 0.45 * len(names) + 1.4)
    ax = fig.subplots()
    y = np.arange(len(names))[::-1]
    base = float(budget["default"]["rms_e"])
    colours = ["tab:blue" if n == "default" else "tab:green" if m <= base else "tab:red"
               for n, m in zip(names, mean, strict=True)]  # fmt: skip
    ax.barh(y, mean, xerr=ci, color=colours, alpha=0.8, capsize=3)
    ax.axvline(base, ls="--", lw=0.9, color="0.3")
    ax.set_yticks(y, names)
    ax.set_xlabel("RMS ‖e‖ (mm)")
    ax.set_xlim(0.0, 1.15 * float(np.max(mean + ci)))
    ax.grid(axis="x", alpha=0.3)
    seeds = len(next(iter(budget.values()))["values"])
    who = "the classical controller" if controller == "classical" else controller
    ax.set_title(f"Error budget of {who}, '{preset}' sea, {seeds} seeds\n"
                 "one effect off per bar (green: it costs the gap; red: removing it hurts)",
                 fontsize=10)  # fmt: skip
    return _save(fig, path)


def _short(key: str) -> str:
    """A parameter's key without its section (labels of the sensitivity plots)."""
    return key.split(".", 1)[1] if "." in key else key


def plot_tornado(result: Mapping[str, Any], path: Path, top: int = 15) -> Path:
    """Per controller, RMS‖e‖ with each factor alone at its low and high end against the
    nominal plant, the ``top`` widest bars (a sensitivity study's ``tornado``)."""
    controllers = list(result)
    fig = _figure(5.2 * len(controllers), 0.32 * top + 1.6)
    for ax, c in zip(np.atleast_1d(fig.subplots(1, len(controllers))), controllers, strict=True):
        nominal = result[c]["nominal"]["rms_e"]
        ends = {k: (v["low"]["rms_e"], v["high"]["rms_e"]) for k, v in result[c]["factors"].items()}
        keys = sorted(ends, key=lambda k: -max(abs(e - nominal) for e in ends[k]))[:top][::-1]
        y = np.arange(len(keys))
        for i, key in enumerate(keys):
            low, high = ends[key]
            ax.barh(i + 0.2, low - nominal, left=nominal, color="tab:blue", height=0.4,
                    label="low end" if i == 0 else None)  # fmt: skip
            ax.barh(i - 0.2, high - nominal, left=nominal, color="tab:red", height=0.4,
                    label="high end" if i == 0 else None)  # fmt: skip
        ax.axvline(nominal, color="k", lw=0.8)
        ax.set_yticks(y, [_short(k) for k in keys], fontsize=8)
        spread = max(max(ends[k]) for k in ends) / max(min(min(ends[k]) for k in ends), 1e-9)
        if spread > 20.0:
            ax.set_xscale("log")
        ax.set_xlabel("RMS ‖e‖ (mm), one factor at an end of its range")
        ax.set_title(f"{c} (nominal {nominal:.2f} mm)")
        ax.legend(fontsize=8, loc="lower right")
    return _save(fig, path)


def plot_morris(result: Mapping[str, Any], controllers: Sequence[str], path: Path,
                output: str = "rms_e", labels: int = 8) -> Path:  # fmt: skip
    """Morris μ* against σ of ``output`` per controller, the ``labels`` largest named."""
    fig = _figure(5.0 * len(controllers), 4.4)
    for ax, c in zip(np.atleast_1d(fig.subplots(1, len(controllers))), controllers, strict=True):
        table = result[c][output]
        keys = list(table)
        mu = np.array([table[k]["mu_star"] or 0.0 for k in keys])
        sigma = np.array([table[k]["sigma"] or 0.0 for k in keys])
        conf = np.array([table[k]["mu_star_conf"] or 0.0 for k in keys])
        ax.errorbar(mu, sigma, xerr=conf, fmt="o", ms=4, color="tab:blue", ecolor="0.7", lw=1)
        for i in np.argsort(-mu)[:labels]:
            ax.annotate(_short(keys[i]), (mu[i], sigma[i]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")  # fmt: skip
        ax.set_xlabel(f"μ* ({output})")
        ax.set_ylabel(f"σ ({output})")
        ax.set_title(f"Morris, {c}")
    return _save(fig, path)


def plot_sobol(result: Mapping[str, Any], controllers: Sequence[str], path: Path,
               output: str = "rms_e") -> Path:  # fmt: skip
    """Sobol S1 and ST of ``output`` with their 95 % intervals per controller."""
    fig = _figure(5.2 * len(controllers), 4.6)
    for ax, c in zip(np.atleast_1d(fig.subplots(1, len(controllers))), controllers, strict=True):
        table = result[c][output]
        if "constant" in table:
            ax.text(0.5, 0.5, f"{output} constant ({table['constant']:g})", ha="center",
                    transform=ax.transAxes)  # fmt: skip
            ax.set_title(f"Sobol, {c}")
            continue
        keys = result[c]["factors"]
        x = np.arange(len(keys))
        for shift, name, colour in ((-0.2, "S1", "tab:blue"), (0.2, "ST", "tab:orange")):
            val = [table[k][name] or 0.0 for k in keys]
            err = [table[k][f"{name}_conf"] or 0.0 for k in keys]
            ax.bar(x + shift, val, 0.4, yerr=err, color=colour, label=name, capsize=2)
        ax.set_xticks(x, [_short(k) for k in keys], rotation=60, ha="right", fontsize=7)
        ax.set_ylabel(f"Sobol index ({output})")
        ax.set_title(f"Sobol, {c}")
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_robustness(result: Mapping[str, Any], controllers: Sequence[str], path: Path) -> Path:
    """Per controller, the distribution of the compensation ratio over the box's samples
    (empirical CDF) with its nominal value and stable fraction."""
    fig = _figure(7.0, 4.2)
    ax = fig.subplots()
    colours = _colours(list(controllers))
    for c in controllers:
        ratio = np.sort(np.asarray(result[c]["samples"]["ratio"]))
        frac = result[c]["stable_fraction"]
        ax.step(ratio, np.arange(1, ratio.size + 1) / ratio.size, where="post",
                color=colours[c], label=f"{c}: {100 * frac:.0f} % stable")  # fmt: skip
        ax.axvline(result[c]["nominal"]["ratio"], color=colours[c], ls=":", lw=1)
    ax.set_xlabel("compensation ratio (1 − RMS‖e‖ / RMS‖e_passive‖)")
    ax.set_ylabel("fraction of sampled plants at or below")
    ax.set_title(f"{result['samples']} plants of the {result['box']} box (dotted: nominal)")
    ax.set_xlim(max(-0.1, min(float(np.min(result[c]["samples"]["ratio"]))
                              for c in controllers) - 0.02), 1.0)  # fmt: skip
    ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)
