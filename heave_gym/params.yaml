# heave-gym default parameters. SI units throughout.
# Every leaf: {value, unit, source[, min, max, gt, lt, choices]}. "paper" means the paper's
# table (seed/000_925d349de463ac25.txt); "assumed: <reason>" marks every other value.
# This file is also the schema: user files and overrides may only name keys that are here.
# Floats with exponents need a dot (1.0e-4): YAML 1.1 reads 1e-4 as a string.

sim:
  dt_phys: {value: 2.5e-4, unit: s, source: "assumed: fixed integrator step, small against the fastest hydraulic mode", gt: 0.0, max: 0.01}
  dt_ctrl: {value: 1.0e-3, unit: s, source: "assumed: 1 kHz controller, as usual for servo-hydraulic motion control", gt: 0.0, max: 0.1}
  dt_agent: {value: 0.02, unit: s, source: "assumed: 50 Hz agent period (DESIGN.md)", gt: 0.0, max: 1.0}
  episode_duration: {value: 60.0, unit: s, source: "assumed: long enough for many wave periods at lab scale", gt: 0.0}
