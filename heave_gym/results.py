"""Results over seeds: runs as keys, aggregation with confidence intervals, summary files.

The benchmark, the operability map and the agents' evaluation record each episode's metrics
under its :class:`Run` key and aggregate them here alike: mean and 95 % confidence interval
(Student t) over the seeds, and the compensation ratio per seed against the passive run on the
same waves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from heave_gym.io import write_json, write_text
from heave_gym.metrics import (
    ALARM_METRICS,
    DETECTION_METRICS,
    FAULT_METRICS,
    METRICS,
    compensation_ratio,
    mean_ci,
)

__all__ = ["Run", "aggregate", "cell_text", "summary_markdown", "write_summary"]


@dataclass(frozen=True)
class Run:
    """One episode of a sweep; ``cell`` names the parameter overrides it runs under."""

    cell: str
    preset: str
    controller: str
    seed: int

    @property
    def key(self) -> str:
        """The run's file path under a sweep's ``runs/``: a controller's import path becomes
        one folder name (no colon, no separator, so nothing climbs out of the folder)."""
        name = self.controller.replace(":", ".")  # an import path: no colon in a file name
        name = name.replace("/", "_").replace("\\", "_")
        return f"{self.cell}/{self.preset}/{name}/seed_{self.seed:06d}"


def aggregate(
    records: dict[str, dict[str, Any]],
    cell: str,
    presets: Sequence[str],
    controllers: Sequence[str],
    seeds: Sequence[int],
) -> dict[str, dict[str, dict[str, dict[str, Any]]]]:
    """preset → controller → metric → {"mean", "ci", "values"} over seeds (the benchmark's
    metrics, and a fault's and a fault-detecting controller's where the runs have them); the
    ratio is per seed against the passive run on the same waves."""
    out: dict[str, dict[str, dict[str, dict[str, Any]]]] = {}
    for preset in presets:
        passive = [records[Run(cell, preset, "passive", s).key]["metrics"]["rms_e"] for s in seeds]
        table: dict[str, dict[str, dict[str, Any]]] = {}
        for controller in controllers:
            ms = [records[Run(cell, preset, controller, s).key]["metrics"] for s in seeds]
            names = [m for m in (*METRICS, *FAULT_METRICS, *ALARM_METRICS, *DETECTION_METRICS)
                     if m != "ratio" and m in ms[0]]  # fmt: skip
            values = {m: [r[m] for r in ms] for m in names}
            if controller != "passive":
                values["ratio"] = [compensation_ratio(r["rms_e"], p)
                                   for r, p in zip(ms, passive, strict=True)]  # fmt: skip
            table[controller] = {}
            for m, v in values.items():
                mean, ci = mean_ci(v)
                table[controller][m] = {"mean": mean, "ci": ci, "values": v}
                failed = sum(1 for x in v if x is None or not math.isfinite(x))
                if failed:  # episodes that failed numerically: NaN, counted
                    table[controller][m]["failed"] = failed
        out[preset] = table
    return out


_COLUMNS = (("RMS‖e‖ (mm)", "rms_e", 2), ("RMS e_x (mm)", "rms_ex", 2),
            ("RMS e_y (mm)", "rms_ey", 2), ("p95 ‖e‖ (mm)", "p95_e", 2),
            ("max ‖e‖ (mm)", "max_e", 2), ("ratio", "ratio", 3),
            ("min margin", "min_margin", 3), ("valve sat.", "saturation", 3))  # fmt: skip


def cell_text(stat: dict[str, Any] | None, digits: int) -> str:
    """A table cell: mean ± CI of ``stat`` (from :func:`aggregate`) with ``digits``."""
    if stat is None:
        return "–"
    if stat.get("failed"):
        return f"failed {stat['failed']}/{len(stat['values'])}"
    ci = stat["ci"]
    half = "" if ci is None or not math.isfinite(ci) else f" ± {ci:.{digits}f}"
    return f"{stat['mean']:.{digits}f}{half}"


def summary_markdown(results: dict[str, Any], n_seeds: int, duration: float) -> str:
    """One Markdown table per sea state: mean ± 95 % CI over the seeds."""
    seeds = f"{n_seeds} held-out wave seed{'' if n_seeds == 1 else 's'}"
    lines = [f"Mean ± 95 % confidence half-width over {seeds}, "
             f"{duration:g} s episodes, metrics after the ramp-in.", ""]  # fmt: skip
    for preset, table in results.items():
        header = "| controller | " + " | ".join(c[0] for c in _COLUMNS) + " |"
        lines += [f"### {preset}", "", header, "|---|" + "---|" * len(_COLUMNS)]
        for controller, stats in table.items():
            cells = [cell_text(stats.get(key), digits) for _, key, digits in _COLUMNS]
            lines.append(f"| {controller} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def write_summary(out: Path, summary: dict[str, Any], markdown: str) -> None:
    """``summary.json`` and ``summary.md`` in ``out``, atomically."""
    write_json(out / "summary.json", _finite(summary))
    write_text(out / "summary.md", markdown)


def _finite(node: Any) -> Any:
    """NaN → None, so the JSON is valid."""
    if isinstance(node, dict):
        return {k: _finite(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_finite(v) for v in node]
    if isinstance(node, float) and not math.isfinite(node):
        return None
    return node
