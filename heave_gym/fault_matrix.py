"""The fault matrix: every fault kind at two levels × held-out seeds × controllers and agents.

``heave-gym faults`` runs here, on the benchmark's resumable sweep
(:func:`heave_gym.benchmark.run_sweep`): one cell per fault and level (the fault given by the
cell's ``faults.schedule``), the same held-out seeds and waves in every cell, the paper's
controller, its fault-aware option (``supervised``), the stronger baseline, the passive case
and, with models, residual agents (and any registered controller); a cell without a fault
(:data:`HEALTHY`) runs the same seeds healthy, for the controllers' cost and false alarms.
Each run's metrics are the benchmark's and the fault window's
(:func:`heave_gym.metrics.fault_metrics`: RMS and peak ‖e‖ while the fault acts, time above
10 mm, time to recover after it clears, time beyond a joint or a pressure limit) and, for a
fault-detecting controller, its alarms' (:func:`heave_gym.metrics.alarm_metrics`).

:data:`LEVELS` holds the two levels of each kind (a magnitude, or for a kind without one
the fault's duration), at the targets where the paper's controller is weakest: the knuckle's
circuit (cylinder 2, the lightly damped ~10 Hz mode), the boom's encoder and transducer, the
MRU's heave.
"""

from __future__ import annotations

from typing import Any

from heave_gym.faults import parse

__all__ = ["DETECTION", "HEADLINE", "HEALTHY", "LEVELS", "cells", "markdown"]

#: kind → its two levels, (label, fields added to the fault); a kind without a magnitude is
#: run for two durations (a transient and a long fault), the others for ``duration``
LEVELS: dict[str, tuple[tuple[str, dict[str, Any]], tuple[str, dict[str, Any]]]] = {
    "mru_frozen": (("1s", {"duration": 1.0}), ("10s", {})),
    "mru_zero": (("1s", {"duration": 1.0}), ("10s", {})),
    "mru_bias": (("5mm", {"target": "h", "magnitude": 0.005}),
                 ("20mm", {"target": "h", "magnitude": 0.02})),
    "mru_drift": (("1mm/s", {"target": "h", "magnitude": 0.001}),
                  ("4mm/s", {"target": "h", "magnitude": 0.004})),
    "mru_latency": (("10ms", {"magnitude": 10}), ("40ms", {"magnitude": 40})),
    "mru_noise": (("x3", {"magnitude": 2.0}), ("x10", {"magnitude": 9.0})),
    "encoder_stuck": (("1s", {"target": "1", "duration": 1.0}), ("10s", {"target": "1"})),
    "encoder_jump": (("5", {"target": "1", "magnitude": 5}),
                     ("50", {"target": "1", "magnitude": 50})),
    "potentiometer_noise": (("0.2mm", {"magnitude": 2e-4}), ("1mm", {"magnitude": 1e-3})),
    "pressure_stuck": (("1s", {"target": "pA2", "duration": 1.0}), ("10s", {"target": "pA2"})),
    "pressure_offset": (("2bar", {"target": "pA2", "magnitude": 2e5}),
                        ("10bar", {"target": "pA2", "magnitude": 1e6})),
    "pressure_open": (("1s", {"target": "pA2", "duration": 1.0}), ("10s", {"target": "pA2"})),
    "spool_stuck": (("1s", {"target": "2", "duration": 1.0}), ("10s", {"target": "2"})),
    "valve_gain_loss": (("30%", {"target": "2", "magnitude": 0.3}),
                        ("70%", {"target": "2", "magnitude": 0.7})),
    "valve_null_bias": (("2%", {"target": "2", "magnitude": 0.02}),
                        ("10%", {"target": "2", "magnitude": 0.1})),
    "spool_slow": (("x0.5", {"target": "2", "magnitude": 0.5}),
                   ("x0.2", {"target": "2", "magnitude": 0.2})),
    "supply_drop": (("20%", {"magnitude": 0.2}), ("50%", {"magnitude": 0.5})),
    "air_in_oil": (("30%", {"magnitude": 0.3}), ("70%", {"magnitude": 0.7})),
    "leakage": (("2e-12", {"target": "2", "magnitude": 2e-12}),
                ("2e-11", {"target": "2", "magnitude": 2e-11})),
    "friction": (("x1.2", {"magnitude": 1.2}), ("x1.5", {"magnitude": 1.5})),
    "payload": (("+10kg", {"magnitude": 10.0}), ("-10kg", {"magnitude": -10.0})),
}  # fmt: skip

#: the metrics the tables show: (column, metric, digits)
HEADLINE = (("RMS‖e‖ in the fault (mm)", "fault_rms_e", 2),
            ("peak ‖e‖ in the fault (mm)", "fault_max_e", 1),
            ("time > 10 mm (s)", "above_10mm", 2), ("recovery (s)", "recovery", 2),
            ("joint limit (s)", "joint_violation", 2),
            ("pressure limit (s)", "pressure_violation", 2))  # fmt: skip


def cells(kinds: list[str], onset: float, duration: float) -> dict[str, dict[str, Any]]:
    """The matrix's cells, name → overrides (``faults.schedule`` with one fault), for each
    of ``kinds`` at its two :data:`LEVELS`, starting at ``onset`` s and lasting ``duration``
    s unless the level sets its own."""
    out: dict[str, dict[str, Any]] = {}
    for kind in kinds:
        for label, fields in LEVELS[kind]:
            spec = {"kind": kind, "onset": onset, "duration": duration, **fields}
            parse(spec, f"fault matrix, {kind} {label}")
            out[f"{kind}_{label}"] = {"faults.schedule": [spec]}
    return out


#: the detection tables of a fault-detecting controller: (column, metric, digits)
DETECTION = (("detected (fraction of seeds)", "detected", 2),
             ("detection delay (s)", "detection_delay", 3),
             ("false alarms (before the onset)", "false_alarms", 2))  # fmt: skip

#: the cell without a fault: the same seeds healthy (the controllers' cost, false alarms)
HEALTHY = "healthy"


def markdown(summary: dict[str, Any]) -> str:
    """The healthy episodes' table, then one table per headline metric (a row per fault and
    level, a column per controller) and, for each fault-detecting controller, its detection
    table; mean ± 95 % CI over the seeds."""
    from heave_gym.results import cell_text

    controllers, preset = summary["controllers"], summary["sea_state"]
    n = len(summary["seeds"])
    lines = [f"Fault matrix, {preset} sea, {n} held-out seed{'' if n == 1 else 's'}, "
             f"{summary['duration']:g} s episodes; each fault from {summary['onset']:g} s for "
             f"{summary['fault_duration']:g} s unless its level says otherwise. Mean ± 95 % "
             "confidence half-width over the seeds.", ""]  # fmt: skip
    healthy = summary["healthy"][preset]
    lines += ["### Healthy episodes (the same seeds, no fault)", "",
              "| controller | RMS‖e‖ (mm) | max ‖e‖ (mm) | false alarms |", "|---|---|---|---|"]
    for c in controllers:
        row = [cell_text(healthy[c].get(m), d)
               for m, d in (("rms_e", 2), ("max_e", 1), ("false_alarms", 2))]  # fmt: skip
        lines.append(f"| {c} | " + " | ".join(row) + " |")
    lines.append("")
    for title, metric, digits in HEADLINE:
        lines += [f"### {title}", "", "| fault | " + " | ".join(controllers) + " |",
                  "|---|" + "---|" * len(controllers)]  # fmt: skip
        for cell, table in summary["results"].items():
            row = [cell_text(table[preset][c].get(metric), digits) for c in controllers]
            lines.append(f"| {cell} | " + " | ".join(row) + " |")
        lines.append("")
    detecting = [c for c in controllers if "false_alarms" in healthy[c]]
    for c in detecting:
        lines += [f"### Detection: {c}", "",
                  "| fault | " + " | ".join(t for t, _, _ in DETECTION) + " |",
                  "|---|" + "---|" * len(DETECTION)]  # fmt: skip
        for cell, table in summary["results"].items():
            row = [cell_text(table[preset][c].get(metric), digits)
                   for _, metric, digits in DETECTION]  # fmt: skip
            lines.append(f"| {cell} | " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)
