# heave-gym default parameters. SI units throughout.
# Every leaf: {value, unit, source[, min, max, gt, lt, choices, plausible]}. "paper" means the
# paper's table; "assumed: <reason>" marks every other value.
# plausible: how well an assumed plant value is known (docs/design.md, "The plant nobody
# measured"): {range: [low, high], why} or {scale: [low, high], why} (a factor on every entry),
# the values nobody can rule out for the rig; {fixed: why} where the value is not uncertain.
# This file is also the schema: user files and overrides may only name keys that are here.
# A number may be written as Python's float() reads it (1e-4, 4.0e8).

sim:
  stepping: {value: adaptive, unit: "-", source: "assumed: RK4 steps sized per controller tick by an embedded error estimate, end-stop contacts located (docs/design.md, 'Physics steps'); fixed: every step dt_phys", choices: [adaptive, fixed]}
  dt_phys: {value: 1.0e-3, unit: s, source: "assumed: the largest physics step (stepping fixed: every step), one controller tick: the commands change only there", min: 1.0e-6, max: 0.01}  # smallest fixed step: 1000 RK4 steps per 1 ms tick
  dt_min: {value: 1.0e-6, unit: s, source: "assumed: the adaptive stepper's smallest step, 1000 per tick: always accepted, far below the fastest hydraulic mode's 1/|lambda| (0.2 ms, hydraulics.eigenvalue_bounds)", gt: 0.0, max: 1.0e-3}
  tolerance: {value: 1.0e-4, unit: "1", source: "assumed: the adaptive stepper's local error allowed per step in the motion states, per 1 rad, 1 m, 1 rad/s, 1 m/s, the spool stroke and omega_v times it; a bound the pressures' tighter one leaves slack (docs/design.md, 'Physics steps')", gt: 0.0, max: 1.0e-2}
  pressure_tolerance: {value: 30.0, unit: Pa, source: "assumed: the adaptive stepper's local error allowed per step in each chamber pressure; sets the step: tool point within 0.1 mm of Radau and of 1/24 ms steps with the cylinders hitting their stops (tests/test_accuracy.py)", gt: 0.0, max: 1.0e+5}
  dt_ctrl: {value: 1.0e-3, unit: s, source: "assumed: 1 kHz controller, as usual for servo-hydraulic motion control", gt: 0.0, max: 0.1}
  dt_agent: {value: 0.02, unit: s, source: "assumed: 50 Hz agent period (docs/design.md)", gt: 0.0, max: 1.0}
  episode_duration: {value: 60.0, unit: s, source: "assumed: long enough for many wave periods at lab scale", gt: 0.0, max: 3600.0}  # longest: 1 h (its 1 kHz error record: 29 MB per environment)
  start_pose: {value: [1.9, 1.59, 0.1], unit: "rad, rad, m", source: "assumed: the centres a_i (16) of the paper's joint limits, where the null-space cost (15) is 0; the base at rest"}

# --- base motion: waves and the platform envelope (heave_gym/waves/) ---
waves:
  kind: {value: mpm, unit: "-", source: "paper, section 3.1 (Modified Pierson-Moskowitz sea); jonswap, sinusoid and csv per docs/design.md", choices: [mpm, jonswap, sinusoid, csv]}
  preset: {value: moderate, unit: "-", source: "assumed: the default sea state for mpm/jonswap", choices: [calm, moderate, rough]}
  # Full-scale sea states, Froude-scaled 1:scale to the lab (lengths / λ, times / √λ).
  # Lab scale at λ = 25 (waves.seastate_summary; MPM, 99 % band, pitch_scale 0.5):
  #   calm      Hs 0.040 m, T1 1.10 s, Tp 1.43 s; std h 10 mm, ḣ 0.059 m/s, φ 0.8 deg
  #   moderate  Hs 0.100 m, T1 1.50 s, Tp 1.94 s; std h 25 mm, ḣ 0.109 m/s, φ 1.0 deg
  #   rough     Hs 0.140 m, T1 1.70 s, Tp 2.20 s; std h 35 mm, ḣ 0.135 m/s, φ 1.1 deg
  presets:
    calm:
      hs: {value: 1.0, unit: m, source: "assumed: full-scale significant wave height H_1/3; WMO sea state 3 (slight, 0.5-1.25 m)", gt: 0.0, max: 30.0}
      t1: {value: 5.5, unit: s, source: "assumed: full-scale mean period T1 of a short, young sea", min: 1.0, max: 30.0}
      scale: {value: 25.0, unit: "-", source: "assumed: Froude scale λ: the 1.8 m lab manipulator as a 1:25 model of a ~45 m offshore crane", min: 1.0, max: 1000.0}
    moderate:
      hs: {value: 2.5, unit: m, source: "assumed: full-scale H_1/3; WMO sea state 4 (moderate, 1.25-2.5 m), a common crane-operation limit", gt: 0.0, max: 30.0}
      t1: {value: 7.5, unit: s, source: "assumed: full-scale mean period T1, typical North Sea for this H_1/3", min: 1.0, max: 30.0}
      scale: {value: 25.0, unit: "-", source: "assumed: Froude scale λ, the same model for every preset", min: 1.0, max: 1000.0}
    rough:
      hs: {value: 3.5, unit: m, source: "assumed: full-scale H_1/3; WMO sea state 5 (rough, 2.5-4 m)", gt: 0.0, max: 30.0}
      t1: {value: 8.5, unit: s, source: "assumed: full-scale mean period T1, typical North Sea for this H_1/3", min: 1.0, max: 30.0}
      scale: {value: 25.0, unit: "-", source: "assumed: Froude scale λ, the same model for every preset", min: 1.0, max: 1000.0}
  n_components: {value: 100, unit: "-", source: "assumed: N of (27)-(28); random frequencies in 100 bins do not repeat within an episode", min: 1, max: 10000}  # most: 10 000 (memory and a per-tick sum)
  band_energy: {value: 0.99, unit: "-", source: "assumed: fraction of m0 inside the synthesis band, tails split equally (about 0.75-4 ω_p for MPM)", gt: 0.5, lt: 1.0}
  ramp_time: {value: 5.0, unit: s, source: "assumed: quintic ramp-in at the episode start, about 3 lab-scale wave periods", min: 0.0}
  pitch_scale: {value: 0.5, unit: "-", source: "assumed: pitch = pitch_scale · ζ̇/c_p (c_p = g/ω_p, a wave-slope estimate): a vessel pitches about half the wave slope", min: 0.0}
  envelope_sigmas: {value: 4.0, unit: "-", source: "assumed: down-scale so that this many standard deviations of h, ḣ, ḧ, φ, φ̇, φ̈ fit the platform envelope", gt: 0.0}
  jonswap_gamma: {value: 3.3, unit: "-", source: "assumed: JONSWAP peak enhancement, the usual North Sea value", min: 1.0, max: 10.0}
  csv_path: {value: "", unit: "-", source: "assumed: recorded motion for kind csv (header t,h,phi in s, m, rad or t,h,phi_deg); empty: none"}
  sinusoid:
    heave_amplitude: {value: 0.05, unit: m, source: "assumed: sinusoid source (tests, frequency sweeps)", min: 0.0}
    heave_frequency: {value: 0.5, unit: Hz, source: "assumed: near the moderate preset's peak (Tp 1.9 s)", gt: 0.0}
    heave_phase: {value: 0.0, unit: rad, source: "assumed: h = A cos(2π f t + phase)"}
    pitch_amplitude: {value: 0.035, unit: rad, source: "assumed: 2 deg", min: 0.0}
    pitch_frequency: {value: 0.5, unit: Hz, source: "assumed: same as heave", gt: 0.0}
    pitch_phase: {value: 1.5707963267948966, unit: rad, source: "assumed: pitch leads heave by 90 deg, as φ ∝ ζ̇ in the sea sources"}

platform:
  heave_max: {value: 0.15, unit: m, source: "assumed: lab Stewart platform heave envelope ±0.15 m", gt: 0.0, plausible: {fixed: "the envelope the platform is asked to reproduce: part of the experiment (which sea, scaled to what), not of the manipulator; the operability map varies the sea"}}
  heave_rate_max: {value: 0.6, unit: m/s, source: "assumed: platform heave speed limit", gt: 0.0, plausible: {fixed: "the envelope the platform is asked to reproduce: part of the experiment (which sea, scaled to what), not of the manipulator; the operability map varies the sea"}}
  heave_accel_max: {value: 6.0, unit: m/s^2, source: "assumed: platform heave acceleration limit, about 0.6 g", gt: 0.0, plausible: {fixed: "the envelope the platform is asked to reproduce: part of the experiment (which sea, scaled to what), not of the manipulator; the operability map varies the sea"}}
  pitch_max: {value: 0.17453292519943295, unit: rad, source: "assumed: platform pitch envelope ±10 deg", gt: 0.0, plausible: {fixed: "the envelope the platform is asked to reproduce: part of the experiment (which sea, scaled to what), not of the manipulator; the operability map varies the sea"}}
  pitch_rate_max: {value: 0.5235987755982988, unit: rad/s, source: "assumed: platform pitch rate limit, 30 deg/s", gt: 0.0, plausible: {fixed: "the envelope the platform is asked to reproduce: part of the experiment (which sea, scaled to what), not of the manipulator; the operability map varies the sea"}}
  pitch_accel_max: {value: 5.235987755982989, unit: rad/s^2, source: "assumed: platform pitch acceleration limit, 300 deg/s^2", gt: 0.0, plausible: {fixed: "the envelope the platform is asked to reproduce: part of the experiment (which sea, scaled to what), not of the manipulator; the operability map varies the sea"}}

# --- mechanics: links, bodies, cylinder mounts and strokes (heave_gym/dynamics.py) ---
manipulator:
  L1: {value: 0.93, unit: m, source: "paper, Table (link length L1, joint 1 to the knuckle)", gt: 0.0}
  L2: {value: 0.88, unit: m, source: "paper, Table (link length L2, knuckle to the tool point at q3 = 0)", gt: 0.0}
  R1: {value: 0.28, unit: m, source: "paper, Table (R1 of (18): joint 1 to cylinder 1's boom lug)", gt: 0.0}
  R2: {value: 0.10, unit: m, source: "paper, Table (R2 of (18): knuckle to cylinder 2's outer-boom lug)", gt: 0.0}
  q_min: {value: [1.1, 0.98, 0.0], unit: "rad, rad, m", source: "paper, Table (joint limits y^L)"}
  q_max: {value: [2.7, 2.2, 0.2], unit: "rad, rad, m", source: "paper, Table (joint limits y^U)"}
  qd_min: {value: [-0.6, -0.6, -0.3], unit: "rad/s, rad/s, m/s", source: "assumed: joint speed limits v^L of (11); about 0.12, 0.05 and 0.3 m/s of piston speed at the lever arms", plausible: {fixed: "a controller setting (the speed limits v^L, v^U of the weighting (11)), not a property of the rig"}}
  qd_max: {value: [0.6, 0.6, 0.3], unit: "rad/s, rad/s, m/s", source: "assumed: joint speed limits v^U of (11), symmetric to qd_min", plausible: {fixed: "a controller setting (the speed limits v^L, v^U of the weighting (11)), not a property of the rig"}}
  e: {value: 0.3, unit: m, source: "assumed: joint 1 (point A) sits 0.3 m behind the platform's pitch centre, eq (32), on a ~1 m top plate", plausible: {fixed: "geometry the plant and the controller share, measured on the rig to millimetres (where the arm is bolted to the top plate)"}}
  g: {value: 9.81, unit: m/s^2, source: "assumed: standard gravity", min: 0.0, plausible: {fixed: "a physical constant (standard gravity)"}}
  m_inner: {value: 20.0, unit: kg, source: "assumed: 0.93 m steel box boom (~12 kg) + lugs + knuckle + cylinder 2 and half of cylinder 1 lumped in", min: 0.0, plausible: {scale: [0.75, 1.5], why: "the boom's section and the cylinders lumped into it are guessed: -25 % (a lighter section) to +50 % (heavier lugs, hoses, oil)"}}
  c_inner: {value: 0.50, unit: m, source: "assumed: inner boom COM on its axis, a little past mid-length (knuckle hardware)", plausible: {range: [0.4, 0.6], why: "the centre of mass between mid-length and the knuckle hardware's side"}}
  I_inner: {value: 1.5, unit: kg m^2, source: "assumed: inner boom inertia about its COM, ~ m L1^2 / 12 (slender beam)", min: 0.0, plausible: {scale: [0.5, 2.0], why: "slender-beam estimate; lumped cylinders and lugs off the axis move it by a factor of two"}}
  m_outer: {value: 12.0, unit: kg, source: "assumed: outer boom (telescope's outer tube, knuckle lug) + cylinder 3 lumped in", min: 0.0, plausible: {scale: [0.75, 1.5], why: "as m_inner: a guessed section and the telescope cylinder lumped in"}}
  c_outer: {value: 0.40, unit: m, source: "assumed: outer boom COM on its axis, 0.40 m from the knuckle", plausible: {range: [0.3, 0.5], why: "the centre of mass between a third and over half of L2 from the knuckle"}}
  I_outer: {value: 0.8, unit: kg m^2, source: "assumed: outer boom inertia about its COM, ~ m L2^2 / 12", min: 0.0, plausible: {scale: [0.5, 2.0], why: "slender-beam estimate, as I_inner"}}
  m_tele: {value: 5.0, unit: kg, source: "assumed: telescopic extension, ~0.7 m inner tube", min: 0.0, plausible: {scale: [0.6, 1.6], why: "the inner tube's wall and length are guessed: 3-8 kg"}}
  c_tele: {value: 0.55, unit: m, source: "assumed: extension COM at c_tele + q3 from the knuckle (0.33 m behind its tip)", plausible: {range: [0.45, 0.65], why: "where the extension's mass sits along its 0.7 m tube"}}
  I_tele: {value: 0.2, unit: kg m^2, source: "assumed: extension inertia about its COM, ~ m (0.7 m)^2 / 12", min: 0.0, plausible: {scale: [0.5, 2.0], why: "slender-tube estimate, as I_inner"}}
  m_payload: {value: 15.0, unit: kg, source: "assumed: lab payload, a point mass at the tool point (1)-(2)", min: 0.0, plausible: {range: [0.0, 30.0], why: "no load to the 30 kg a lab crane's tool and load may weigh together"}}
  cyl1_base: {value: [0.78, 0.05], unit: m, source: "assumed: cylinder 1's base lug in {b}, 0.78 m ahead of and 0.05 m above joint 1; sized by scripts/mechanics_design.py (lever >= 0.68 R1, dead length >= 0.14 m)", plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}
  cyl1_bracket: {value: -0.5, unit: rad, source: "assumed: cylinder 1's boom lug at R1 from joint 1, 0.5 rad below the boom axis (a 0.13 m deep bracket); centres the lever-arm curve on the q1 range", plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}
  cyl2_mount: {value: [-0.36, -0.09], unit: m, source: "assumed: cylinder 2's inner-boom lug in the inner boom's frame from the knuckle: 0.36 m back, 0.09 m under the axis (clears the boom)", plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}
  cyl2_bracket: {value: 0.05, unit: rad, source: "assumed: cylinder 2's outer-boom lug at R2 from the knuckle, 0.05 rad off the outer boom axis: equal lever arms (0.082 m) at both q2 limits", plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}
  cyl3_length_at_zero: {value: 0.363, unit: m, source: "assumed: telescope cylinder (in line with the extension) length at q3 = 0: closed length + 3 mm", gt: 0.0, plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}
  cyl_closed_length: {value: [0.556, 0.302, 0.360], unit: m, source: "assumed: fully retracted pin-to-pin lengths, 3 mm short of the lengths at the retracting joint limits", gt: 0.0, plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}
  cyl_stroke: {value: [0.408, 0.121, 0.206], unit: m, source: "assumed: strokes covering the joint ranges with ~3 mm to spare at both ends", gt: 0.0, plausible: {fixed: "cylinder geometry the plant and the controller share (the lever arms of its Jacobian), measured on the rig; a different mounting is a different model, not an uncertainty"}}

# --- hydraulics: cylinders' areas and volumes, valves, supply, friction, end stops ---
# Per-cylinder lists are [boom (joint 1), knuckle (joint 2), telescope (joint 3)]. Pressures
# are absolute. Stability bounds against a fixed RK4 step: heave_gym/hydraulics.py docstring.
hydraulics:
  supply_pressure: {value: 1.0e+7, unit: Pa, source: "assumed: 100 bar lab power unit; boom holding pressure ~30-65 % of it for 0-6 kN loads", gt: 0.0, plausible: {range: [8.5e+6, 1.1e+7], why: "the pressure at the valves: the unit's setting less line losses and a pressure-compensated pump's droop under flow (-15 %), or set 10 % higher"}}
  tank_pressure: {value: 2.0e+5, unit: Pa, source: "assumed: return line with filter back-pressure, ~1 bar above atmosphere (absolute)", gt: 0.0, plausible: {range: [1.5e+5, 5.0e+5], why: "return-line back pressure from half a bar to 4 bar above atmosphere (a loaded filter, a cooler), above the anti-cavitation floor"}}
  bulk_modulus: {value: 8.0e+8, unit: Pa, source: "assumed: mineral oil ~1.5 GPa lowered by hose compliance and entrained air", gt: 0.0, plausible: {range: [3.0e+8, 1.6e+9], why: "effective: 1.4-1.8 GPa for air-free mineral oil, lowered to a few hundred MPa by rubber hoses' compliance and entrained air"}}
  cylinder:
    bore_diameter: {value: [0.040, 0.040, 0.025], unit: m, source: "assumed: lab-crane cylinders; 40 mm bore gives ~12 kN push for the few-kN boom loads", gt: 0.0, plausible: {fixed: "catalogue sizes the plant and the controller share (its feed-forward's areas), measured on the rig"}}
    rod_diameter: {value: [0.020, 0.020, 0.012], unit: m, source: "assumed: thin rods (area ratio ~0.75) keep holding pressures inside 20-70 % of supply", gt: 0.0, plausible: {fixed: "catalogue sizes the plant and the controller share (its feed-forward's areas), measured on the rig"}}
    dead_volume_a: {value: [1.2e-4, 1.4e-4, 8.0e-5], unit: m^3, source: "assumed: 1.5-2.5 m of 3/8 in or 1/4 in hose plus end-cap and manifold volume", gt: 0.0, plausible: {scale: [0.5, 2.0], why: "hose runs from 1 m to twice the assumed 1.5-2.5 m, plus manifold blocks"}}
    dead_volume_b: {value: [1.2e-4, 1.4e-4, 8.0e-5], unit: m^3, source: "assumed: same hose runs as chamber A", gt: 0.0, plausible: {scale: [0.5, 2.0], why: "the same hose runs as chamber A"}}
    leakage_coefficient: {value: [1.0e-13, 1.0e-13, 5.0e-14], unit: m^3/(s Pa), source: "assumed: worn-in piston seals, ~0.006 L/min at 10 bar", min: 0.0, plausible: {scale: [0.0, 10.0], why: "new seals leak nothing measurable; worn ones up to ten times the assumed"}}
  valve:
    nominal_flow: {value: [3.3333333e-4, 1.6666667e-4, 1.6666667e-4], unit: m^3/s, source: "assumed: 20/10/10 L/min servo valves, >= 1.5x the flow for 0.5 rad/s and 0.2 m/s", gt: 0.0, plausible: {scale: [0.85, 1.15], why: "catalogue tolerance (+-10 %) and the oil's temperature; the controller's feed-forward keeps the nominal"}}
    nominal_pressure_drop: {value: 3.5e+6, unit: Pa, source: "assumed: catalogue rating at 70 bar valve drop, i.e. 35 bar per metering edge (eq 20)", gt: 0.0, plausible: {fixed: "the catalogue's rating convention under which nominal_flow is given; the flow's spread is nominal_flow's range"}}
    bandwidth: {value: [50.0, 60.0, 60.0], unit: Hz, source: "assumed: servo-proportional valves, natural frequency of the spool model", gt: 0.0, plausible: {scale: [0.5, 1.5], why: "servo-proportional valves span 25-90 Hz at small signals; the -90 deg frequency falls with amplitude and pilot pressure"}}
    damping: {value: [0.7, 0.7, 0.7], unit: "1", source: "assumed: typical spool damping ratio", gt: 0.0, max: 1.0, plausible: {scale: [0.6, 1.4], why: "spool damping ratios 0.4-1 read off catalogue Bode plots"}}
    laminar_pressure: {value: 2.0e+5, unit: Pa, source: "assumed: laminar-turbulent transition ~2 bar; keeps the laminar slope explicit-stable", gt: 0.0, max: 1.0e+7, plausible: {fixed: "the orifice model's regularisation near zero drop (a numerical setting), not a measured property"}}  # at most the supply pressure
    feedforward_min_drop: {value: 1.0e+6, unit: Pa, source: "assumed: guard of the feed-forward inverse (22) as the edge drop goes to 0", gt: 0.0, plausible: {fixed: "a setting of the controller's feed-forward inverse (22)"}}
  friction:
    coulomb: {value: [150.0, 150.0, 50.0], unit: N, source: "assumed: seal friction ~1 % of the maximum cylinder force", min: 0.0, plausible: {scale: [0.0, 3.0], why: "down to none (low-friction seals, the limit the paper's controller meets) up to three times for new, tight or dry seals"}}
    static: {value: [200.0, 200.0, 70.0], unit: N, source: "assumed: breakaway ~1.3x Coulomb (used only when stribeck is true)", min: 0.0, plausible: {fixed: "read only with friction.stribeck true (off): give it a range when the Stribeck peak is on"}}
    stribeck: {value: false, unit: "1", source: "assumed: Stribeck peak off by default (smooth Coulomb + viscous)", plausible: {fixed: "a choice of friction model"}}
    stribeck_velocity: {value: [0.01, 0.01, 0.01], unit: m/s, source: "assumed: typical Stribeck velocity of hydraulic seals", gt: 0.0, plausible: {fixed: "read only with friction.stribeck true (off): give it a range when the Stribeck peak is on"}}
    viscous: {value: [1000.0, 1000.0, 300.0], unit: N s/m, source: "assumed: ~100 N at 0.1 m/s", min: 0.0, plausible: {scale: [0.0, 3.0], why: "down to none up to three times (cold oil, tight seals)"}}
    smoothing_velocity: {value: [2.0e-3, 2.0e-3, 5.0e-3], unit: m/s, source: "assumed: smooth-sign width; slope F/v_eps stays explicit-stable with min_reflected_mass", gt: 0.0, plausible: {fixed: "a numerical smoothing of sign(v)"}}
  end_stop:
    stiffness: {value: [1.0e+7, 1.0e+7, 5.0e+6], unit: N/m, source: "assumed: ~1 mm penetration under full hydraulic force", gt: 0.0, plausible: {fixed: "the contact model of the end stops, which a working compensation never reaches"}}
    damping: {value: [3.0e+4, 3.0e+4, 5.0e+3], unit: N s/m, source: "assumed: damping ratio ~0.5 at min_reflected_mass", min: 0.0, plausible: {fixed: "the contact model of the end stops, which a working compensation never reaches"}}
    damping_ramp: {value: 2.0e-4, unit: m, source: "assumed: penetration over which the stop damping ramps in (force continuous at contact)", gt: 0.0, plausible: {fixed: "the contact model of the end stops, which a working compensation never reaches"}}
  limits:
    relief_pressure: {value: 1.3e+7, unit: Pa, source: "assumed: cylinder port relief 30 % above supply", gt: 0.0, plausible: {fixed: "settings of the relief and anti-cavitation valves, reached only under overload"}}
    floor_pressure: {value: 1.0e+5, unit: Pa, source: "assumed: anti-cavitation check valves from the return line crack 1 bar below it", gt: 0.0, plausible: {fixed: "settings of the relief and anti-cavitation valves, reached only under overload"}}
    relief_gain: {value: [2.5e-10, 2.5e-10, 2.0e-10], unit: m^3/(s Pa), source: "assumed: ~15 L/min per bar of override, limited by |lambda| dt < 1.5 at a fixed 1/3 ms step", gt: 0.0, plausible: {fixed: "a numerical model of the relief and anti-cavitation valves' opening, reached only under overload"}}
    cavitation_gain: {value: [2.5e-10, 2.5e-10, 2.0e-10], unit: m^3/(s Pa), source: "assumed: anti-cavitation check valve, limited like the relief gain", gt: 0.0, plausible: {fixed: "a numerical model of the relief and anti-cavitation valves' opening, reached only under overload"}}
    ramp_width: {value: 5.0e+4, unit: Pa, source: "assumed: 0.5 bar C1 transition of relief and anti-cavitation opening", gt: 0.0, plausible: {fixed: "a numerical model of the relief and anti-cavitation valves' opening, reached only under overload"}}
    guard_band: {value: 1.0e+6, unit: Pa, source: "assumed: integrator clamp 10 bar outside [floor, relief], beyond the ODE's own overshoot Q/G", gt: 0.0, plausible: {fixed: "a numerical model of the relief and anti-cavitation valves' opening, reached only under overload"}}
  check:
    min_reflected_mass: {value: [100.0, 100.0, 5.0], unit: kg, source: "assumed: lower bound of the mass the mechanics reflects to each cylinder; the stability bounds use it", gt: 0.0, plausible: {fixed: "a bound the stability checks use, not a property of the rig"}}

# --- sensors: encoders, potentiometer, pressure transducers, motion reference unit ---
# Sampled once per controller tick (sim.dt_ctrl); noise from the caller's seeded generator.
sensors:
  clean: {value: false, unit: "1", source: "assumed: realistic sensors by default; true gives exact values and true velocities", plausible: {fixed: "a choice of the simulation"}}
  encoder_resolution: {value: [9.5873799e-5, 9.5873799e-5], unit: rad, source: "assumed: 16-bit absolute encoders on joints 1 and 2 (2 pi / 2^16)", gt: 0.0, plausible: {fixed: "the encoders' catalogue resolution (16 bit)"}}
  potentiometer_noise: {value: 2.0e-5, unit: m, source: "assumed: telescope potentiometer read by a 16-bit ADC, ~0.01 % of its 0.2 m range", min: 0.0, plausible: {scale: [0.5, 5.0], why: "ADC noise up to a worn wiper's"}}
  pressure_noise: {value: 1.0e+4, unit: Pa, source: "assumed: 250 bar transducers, 0.04 % of full scale noise", min: 0.0, plausible: {scale: [0.5, 5.0], why: "transducer grades (0.02-0.2 % of full scale) and cable pick-up"}}
  mru_heave_noise: {value: 1.0e-3, unit: m, source: "assumed: lab MRU heave noise of 1 mm", min: 0.0, plausible: {scale: [0.3, 3.0], why: "from a survey-grade motion reference unit to an IMU-based one"}}
  mru_heave_rate_noise: {value: 3.0e-3, unit: m/s, source: "assumed: lab MRU heave-rate noise", min: 0.0, plausible: {scale: [0.3, 3.0], why: "from a survey-grade motion reference unit to an IMU-based one"}}
  mru_pitch_noise: {value: 5.0e-4, unit: rad, source: "assumed: MRU pitch noise ~0.03 deg", min: 0.0, plausible: {scale: [0.3, 3.0], why: "from a survey-grade motion reference unit to an IMU-based one"}}
  mru_pitch_rate_noise: {value: 1.0e-3, unit: rad/s, source: "assumed: MRU angular-rate noise", min: 0.0, plausible: {scale: [0.3, 3.0], why: "from a survey-grade motion reference unit to an IMU-based one"}}
  mru_latency: {value: 5, unit: ticks, source: "assumed: 5 ms MRU filtering and transport delay at 1 kHz", min: 0, max: 1000, plausible: {range: [2, 12], why: "the MRU's filter delay and a serial link at 1 kHz: 2-12 ms"}}
  velocity_cutoff: {value: [20.0, 20.0, 20.0], unit: Hz, source: "assumed: low-pass of the differenced positions, well above the 0.1-1 Hz wave motion", gt: 0.0, plausible: {fixed: "a setting of the controller's signal processing"}}

# --- classical controller: tool-point control (paper section 2.3, Figs. 5-6) ---
# Gains from scripts/tune_controller.py on training seeds (results in baselines/results/tuning/).
controller:
  kp: {value: 3.0, unit: 1/s, source: "assumed: task-space position gain K_p (Fig. 6); tuned", min: 0.0}
  kd: {value: 0.0, unit: "1", source: "assumed: task-space velocity gain K_d (Fig. 6); tuned", min: 0.0}
  k0: {value: 1.4, unit: 1/s, source: "assumed: null-space gain k_0 of q0_dot = -k_0 dh/dq, (13)-(15); tuned", min: 0.0}
  valve_kp: {value: [0.3154, 0.6308, 0.2464], unit: s/m, source: "assumed: PI proportional gain on cylinder velocity error (Fig. 5), 0.1x the feed-forward slope (22) at half supply; tuned"}
  valve_ki: {value: [1.5771, 3.1541, 1.2321], unit: 1/m, source: "assumed: PI integral gain on cylinder velocity error (Fig. 5), valve_kp / (0.2 s); tuned"}
  pressure_cutoff: {value: 2.0, unit: Hz, source: "assumed: low-pass of the measured p_A in the feed-forward (22); far below the 8-12 Hz hydraulic modes, above the 0.3-1 Hz waves", gt: 0.0}
  ff_flow_scale: {value: [1.1, 1.075, 1.052], unit: "1", source: "calibrated: the valve flow the feed-forward (22) inverts, as a factor on the nominal (1: the catalogue flow, the ablation nominal_ff). scripts/tune_controller.py --calibrate-ff measures it as the pistons' speed per commanded speed under the feed-forward of the base motion alone on training seeds: at heave compensation's small openings the chambers' compliance adds to the orifice flow (docs/controllers.md, The classical controller)", gt: 0.5, max: 2.0}
  weighted: {value: true, unit: "1", source: "paper (11)-(12): weighted pseudo-inverse; false = unweighted ablation"}
  nullspace: {value: true, unit: "1", source: "paper (13)-(16): null-space joint-limit avoidance; false = ablation"}
  feedforward: {value: true, unit: "1", source: "paper (22), Fig. 5: valve feed-forward; false = PI-only ablation"}
  feedback: {value: true, unit: "1", source: "paper Fig. 5: PI feedback; false = feed-forward-only ablation"}
  passive: {value: false, unit: "1", source: "assumed: true holds the valves closed (the passive reference case)"}

# --- the stronger classical baseline (heave_gym/enhanced.py): the paper's controller above with
#     the base motion predicted over the MRU latency, dynamic pressure feedback and its own gains ---
enhanced:
  kp: {value: 45.0, unit: 1/s, source: "tuned (scripts/tune_controller.py --controller enhanced): task-space position gain K_p", min: 0.0}
  kd: {value: 0.0, unit: "1", source: "tuned: task-space velocity gain K_d", min: 0.0}
  lead: {value: 0.0005, unit: s, source: "tuned: the actuator chain's lag, added to the MRU latency (sensors.mru_latency) in the prediction horizon", min: -0.05, max: 0.1}
  accel_cutoff: {value: 5.0, unit: Hz, source: "assumed: low-pass of the differentiated MRU rates (the base accelerations of the prediction): above the 0.3-1 Hz waves, below the MRU noise", gt: 0.0}
  pressure_feedback: {value: 1.0e-8, unit: m/(s Pa), source: "tuned: dynamic pressure feedback, the piston speed commanded per Pa of high-passed load pressure (an equivalent leak across the piston that damps the 8-12 Hz modes)", min: 0.0}
  pressure_highpass: {value: 1.0, unit: Hz, source: "assumed: high-pass of the load pressure fed back: the static load and the waves' slow load swing are not, the 8-12 Hz modes are", gt: 0.0}

# --- the fault-aware option of the paper's controller (heave_gym/supervisor.py): detectors on the
#     sensor signals and the reactions; thresholds set from healthy training seeds ---
supervisor:
  mru_frozen: {value: 10, unit: ticks, source: "assumed: 10 ms of bit-identical MRU frames (a noisy healthy MRU never repeats one)", min: 1, max: 100000}
  mru_observer: {value: 1.0, unit: s, source: "assumed: time constant of the observers that integrate the MRU's rates and follow its positions slowly: a step of the position stays in the innovation, the rates' noise integrates to < 0.1 mm", gt: 0.0}
  mru_filter: {value: 0.02, unit: s, source: "assumed: low-pass of the observers' innovations: 20 ms, a sixth of the position noise's spread passes, a step is seen within a few ticks", gt: 0.0}
  mru_jump: {value: [0.004, 0.002], unit: "m, rad", source: "assumed: alarm level of the filtered innovations of heave and pitch", gt: 0.0}
  reckon_time: {value: 20.0, unit: s, source: "assumed: the longest dead reckoning on the MRU's rates (their noise integrates to ~0.3 mm in it); a lasting position fault is then accepted", gt: 0.0}
  pressure_range: {value: [5.0e+4, 1.5e+7], unit: Pa, source: "assumed: plausible transducer readings: half the anti-cavitation floor (an open circuit reads 0) up to 15 % above the relief pressure"}
  pressure_frozen: {value: 10, unit: ticks, source: "assumed: 10 ms of bit-identical readings (noisy healthy transducers never repeat one)", min: 1, max: 100000}
  valve_error: {value: 0.005, unit: m, source: "assumed: alarm level of a cylinder's tracking error integral", gt: 0.0}
  valve_window: {value: 0.2, unit: s, source: "assumed: leak time constant of the tracking error integral: a few valve time constants, a fraction of a wave period", gt: 0.0}
  hold_time: {value: 2.0, unit: s, source: "assumed: a reaction lasts this long after its detector last fired (a transient fault clears, a lasting one fires again)", min: 0.0}
  limit_margin: {value: 0.05, unit: "1", source: "assumed: a joint within 5 % of its range's ends counts as at its limit (half the joint-limit term's margin, env.reward.margin_threshold)", gt: 0.0, max: 0.5}
  hold_gain: {value: 3.0, unit: 1/s, source: "assumed: joint gain of the pose hold, the paper's task-space K_p (controller.kp)", gt: 0.0}
  ramp_time: {value: 0.2, unit: s, source: "assumed: the valve commands ramp to zero (and back) over this time, not slammed: no pressure spike", gt: 0.0}

# --- the Gymnasium environment: action, observation, reward, randomisation ---
env:
  residual_mode: {value: valve, unit: "-", source: "assumed: where the agent's action enters (docs/design.md): valve commands, joint-velocity reference or task-space velocity command", choices: [valve, joint_velocity, task_velocity]}
  classical: {value: true, unit: "1", source: "assumed: true adds the action to the classical controller (residual); false makes it the whole signal at that level (pure RL)"}
  residual_scale:
    valve: {value: 0.2, unit: "1", source: "assumed: residual valve opening at |a| = 1, a fifth of the stroke: room to correct, too little to wreck the classical loop", gt: 0.0}
    joint_velocity: {value: [0.1, 0.1, 0.05], unit: "rad/s, rad/s, m/s", source: "assumed: residual joint speeds at |a| = 1, about a sixth of the joint speed limits"}
    task_velocity: {value: 0.05, unit: m/s, source: "assumed: residual tool speed at |a| = 1, about a third of the moderate sea's RMS heave rate", gt: 0.0}
  pure_scale:
    valve: {value: 1.0, unit: "1", source: "assumed: classical = false, valve mode: the action is the valve command itself", gt: 0.0}
    joint_velocity: {value: [0.6, 0.6, 0.3], unit: "rad/s, rad/s, m/s", source: "assumed: classical = false: the joint speed limits qd_max"}
    task_velocity: {value: 0.4, unit: m/s, source: "assumed: classical = false: tool speed at |a| = 1, above the rough sea's peak heave rate", gt: 0.0}
  reward:
    error_scale: {value: 0.005, unit: m, source: "assumed: e_scale of -(|e|/e_scale)^2; 5 mm, a few times the classical controller's RMS error", min: 1.0e-6, max: 1.0}
    action_weight: {value: 0.01, unit: "1", source: "assumed: weight of -mean(a^2), small against tracking", min: 0.0}
    margin_weight: {value: 1.0, unit: "1", source: "assumed: weight of the joint-limit proximity term -sum max(0, 1 - m_i/m_0)^2", min: 0.0}
    margin_threshold: {value: 0.1, unit: "1", source: "assumed: m_0, the joint margin (fraction of the range) under which the proximity term starts", gt: 0.0, max: 0.5}
    failure_penalty: {value: 100.0, unit: "1", source: "assumed: reward -failure_penalty on the step that fails numerically (terminated)", min: 0.0}
  render_trace: {value: 10.0, unit: s, source: "assumed: length of the error trace drawn by render()", gt: 0.0, max: 600.0}
  # The ranges are the mismatch left after calibrating the model on the rig (the paper's
  # model is "experimentally calibrated"); the gain search keeps its margin on their corners.
  randomize:
    enabled: {value: false, unit: "1", source: "assumed: domain randomisation off by default; ranges below, drawn per episode from the episode's seed"}
    payload: {value: [10.0, 20.0], unit: kg, source: "assumed: payload mass range, nominal 15 kg +- a third (an unknown tool or load)"}
    friction_scale: {value: [0.7, 1.5], unit: "1", source: "assumed: factor on Coulomb, Stribeck and viscous friction: seal wear and oil temperature"}
    bulk_modulus_scale: {value: [0.85, 1.15], unit: "1", source: "assumed: factor on the effective bulk modulus: air content and hose ageing, after calibration"}
    valve_gain_scale: {value: [0.9, 1.1], unit: "1", source: "assumed: factor on the valves' flow gains, the catalogue tolerance (+-10 %)"}
    sensor_noise_scale: {value: [0.5, 2.0], unit: "1", source: "assumed: factor on every sensor noise standard deviation (potentiometer, pressures, MRU)"}

# --- faults (heave_gym/faults.py): sensors, valves, hydraulics and the load going wrong ---
# A fault: {kind, target, onset (s), duration (s; absent: permanent), magnitude (the kind's
# unit)}; kinds, targets and units in docs/design.md, "Faults". reset(options={"faults": [...]})
# replaces schedule and random draws for one episode.
faults:
  schedule: {value: [], unit: "-", source: "assumed: no fault by default; the faults of every episode", entries: fault}
  random:
    count: {value: 0, unit: "1", source: "assumed: faults drawn per episode from the episode's seed (0: none)", min: 0, max: 16}
    kinds: {value: all, unit: "-", source: "assumed: the kinds drawn from (uniformly): all, or a comma-separated list"}
    onset: {value: [5.0, 40.0], unit: s, source: "assumed: after the waves' 5 s ramp-in, leaving time to see the recovery in a 60 s episode"}
    duration: {value: [2.0, 15.0], unit: s, source: "assumed: transient faults of a few wave periods up to a quarter of an episode"}
    permanent: {value: 0.0, unit: "1", source: "assumed: probability that a drawn fault never clears", min: 0.0, max: 1.0}
    magnitude:
      mru_bias: {value: [0.01, 0.02, 0.01, 0.02], unit: "m, m/s, rad, rad/s", source: "assumed: largest |bias| of h, hd, phi, phid (sign drawn): ten times the noise, a miscalibrated or re-levelled MRU"}
      mru_drift: {value: [0.002, 0.004, 0.002, 0.004], unit: "m/s, m/s^2, rad/s, rad/s^2", source: "assumed: largest |drift rate| of h, hd, phi, phid (sign drawn): an integrator running away"}
      mru_latency: {value: [5.0, 50.0], unit: ticks, source: "assumed: extra delay of a congested serial link, 5-50 ms at 1 kHz"}
      mru_noise: {value: [2.0, 10.0], unit: "1", source: "assumed: extra noise as a multiple of the MRU's own (vibration, a loose mount)"}
      encoder_jump: {value: [-20.0, 20.0], unit: counts, source: "assumed: lost or extra counts of a disturbed encoder line (rounded to whole counts)"}
      potentiometer_noise: {value: [1.0e-4, 1.0e-3], unit: m, source: "assumed: a worn wiper, 5-50 times the nominal noise"}
      pressure_offset: {value: [-1.0e+6, 1.0e+6], unit: Pa, source: "assumed: +-10 bar zero shift of a transducer"}
      valve_gain_loss: {value: [0.2, 0.8], unit: "1", source: "assumed: fraction of the orifice gain lost (silting, a weak pilot stage)"}
      valve_null_bias: {value: [-0.05, 0.05], unit: "1", source: "assumed: null shift of the torque motor, up to 5 % of the stroke"}
      spool_slow: {value: [0.2, 0.6], unit: "1", source: "assumed: the spool's remaining bandwidth fraction (a sticky spool, low pilot pressure)"}
      supply_drop: {value: [0.1, 0.4], unit: "1", source: "assumed: fraction of the supply margin over tank lost (a pump or accumulator fault)"}
      air_in_oil: {value: [0.3, 0.8], unit: "1", source: "assumed: fraction of the bulk modulus lost to entrained air"}
      leakage: {value: [1.0e-12, 2.0e-11], unit: m^3/(s Pa), source: "assumed: extra internal leakage of a damaged piston seal, 10-200 times the nominal; explicit-stable at a fixed 1/3 ms step"}
      friction: {value: [1.1, 1.5], unit: "1", source: "assumed: friction factor of a dry or scored seal; on a randomised plant (friction_scale up to 1.5) it stays explicit-stable at a fixed 1/3 ms step"}
      payload: {value: [-10.0, 10.0], unit: kg, source: "assumed: payload picked up (> 0) or released (< 0); the randomised payload (>= 10 kg) stays >= 0"}
