"""``heave-gym seastates``: the sea-state presets as a table, and their heave and pitch as a
plot (like the paper's Fig. 7)."""

from __future__ import annotations

import argparse
from pathlib import Path

from heave_gym.cli.options import positive_float, with_config, writable
from heave_gym.config import Config, load_config
from heave_gym.waves import sea_config, seastate_summary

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


def add(sub: argparse._SubParsersAction) -> None:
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
        "--duration", type=positive_float, default=None,
        help="seconds of lab-scale motion (default: sim.episode_duration)",
    )  # fmt: skip
    with_config(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    writable(args.out)
    print(seastate_table(sea_config(config)))
    duration = args.duration or config.sim.episode_duration
    from heave_gym.plots import plot_seastates

    path = plot_seastates(config, args.out / "seastates.png", args.seed, duration)
    print(f"wrote {path}")
    return 0
