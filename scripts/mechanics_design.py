"""Print the cylinder design check and the mid-pose figures the hydraulics are sized from.

    python scripts/mechanics_design.py [params.yaml]

Per cylinder: lever arm C_ii over the joint range (the criterion: |C_ii| >= 0.5 R_i, constant
sign), lengths at the joint limits, closed length, stroke, dead length (closed - stroke, at
least 0.1 m) and the margins between the joint limits and the stroke ends (0-10 mm). At the
mid pose: reflected masses M_ii / C_ii² and the static piston forces b_i / C_ii (fixed base),
and over the joint box the static forces' range and the smallest reflected masses, with the
other joints locked (M_ii / C_ii²) and free (1 / ((M⁻¹)_ii C_ii²)).
"""

from __future__ import annotations

import sys

import numpy as np

from heave_gym import Manipulator, load_config


def print_cylinders(arm: Manipulator, radii: tuple[float, float, float]) -> None:
    print(
        "cyl  lever min..max [m] (/R)      l(q_min)  l(q_max)  closed  stroke  dead   margins [mm]"
    )
    for i in range(3):
        lengths, levers = arm.cylinder_sweep(i, 2001)
        piston = lengths - arm.closed_lengths[i]
        margins = 1e3 * np.array([piston.min(), arm.strokes[i] - piston.max()])
        low, high = np.abs(levers).min(), np.abs(levers).max()
        sign = "+" if levers.min() > 0 else "-" if levers.max() < 0 else "mixed"
        print(
            f"{i + 1}    {sign}{low:.4f}..{high:.4f} ({low / radii[i]:.2f}..{high / radii[i]:.2f})"
            f"   {lengths[0]:.4f}    {lengths[-1]:.4f}    {arm.closed_lengths[i]:.3f}"
            f"   {arm.strokes[i]:.3f}   {arm.closed_lengths[i] - arm.strokes[i]:.3f}"
            f"  {margins[0]:.1f}, {margins[1]:.1f}"
        )


def print_mid_pose(arm: Manipulator) -> None:
    q = 0.5 * (arm.q_min + arm.q_max)
    c = np.diag(arm.cylinder_jacobian(q))
    mm = arm.mass_matrix(q)
    b = arm.bias_forces(q, np.zeros(3), np.zeros(6))
    print(f"mid pose q = {np.round(q, 3)}: tool at {np.round(arm.tool_position(q), 3)} m")
    print(f"  C_ii            = {np.round(c, 4)} m/rad, m/rad, 1")
    print(f"  M_ii            = {np.round(np.diag(mm), 2)} kg m^2, kg m^2, kg")
    print(f"  M_ii / C_ii^2   = {np.round(np.diag(mm) / c**2, 0)} kg (reflected, others locked)")
    free = 1.0 / (np.diag(np.linalg.inv(mm)) * c**2)
    print(f"  1/((M^-1)_ii C_ii^2) = {np.round(free, 1)} kg (reflected, others free)")
    print(f"  b_i / C_ii      = {np.round(b / c, 0)} N (static piston forces, + pushes)")


def print_box_ranges(arm: Manipulator, n: int = 9) -> None:
    """Ranges over a grid of the joint box: static forces and reflected masses."""
    grids = [np.linspace(lo, hi, n) for lo, hi in zip(arm.q_min, arm.q_max, strict=True)]
    forces, locked, free = [], [], []
    for q in np.stack(np.meshgrid(*grids), axis=-1).reshape(-1, 3):
        c = np.diag(arm.cylinder_jacobian(q))
        mm = arm.mass_matrix(q)
        forces.append(arm.bias_forces(q, np.zeros(3), np.zeros(6)) / c)
        locked.append(np.diag(mm) / c**2)
        free.append(1.0 / (np.diag(np.linalg.inv(mm)) * c**2))
    print("over the joint box:")
    print(f"  static piston forces  min {np.round(np.min(forces, axis=0))} N")
    print(f"                        max {np.round(np.max(forces, axis=0))} N")
    print(f"  M_ii / C_ii^2         min {np.round(np.min(locked, axis=0), 1)} kg (others locked)")
    print(f"  1 / ((M^-1)_ii C_ii^2) min {np.round(np.min(free, axis=0), 1)} kg (others free)")


def main(argv: list[str]) -> None:
    cfg = load_config(argv[0] if argv else None)
    arm = Manipulator(cfg)
    radii = (cfg.manipulator.R1, cfg.manipulator.R2, 1.0)
    print_cylinders(arm, radii)
    print_mid_pose(arm)
    print_box_ranges(arm)


if __name__ == "__main__":
    main(sys.argv[1:])
