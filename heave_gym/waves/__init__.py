"""Base motion: waves and the moving platform (paper section 3.1, Fig. 7).

Every source gives ``base = (h, ḣ, ḧ, φ, φ̇, φ̈)`` (heave in m, pitch in rad, and their first
and second time derivatives) at any time ``t`` as an array of shape ``t.shape + (6,)``, in the
order of docs/design.md's ``base`` tuple, and ``table(t0, dt, n)``: the (n+1, 6) rows at t0 + k dt.
Sources:

- :func:`sea_motion`: a random sea from the Modified Pierson-Moskowitz spectrum (24)-(26) or
  JONSWAP, synthesised by (27)-(28) at lab scale (Froude scaling of a full-scale sea state),
  pitch from the scaled time derivative of the elevation ("the tangent of the wave").
- :func:`sinusoid_motion`: heave and pitch sinusoids (tests, frequency sweeps).
- :class:`RecordedMotion`: a recorded CSV of t, h, φ, interpolated by a C2 cubic spline.

The first two are a :class:`CosineSeries` (a sum of cosines with complex coefficients, so
derivatives are exact). All start with a C2 ramp-in window (:func:`ramp_window`).

Down-scaling to the platform envelope (``platform:`` in the parameter file), in two stages:

1. Seed-independent (sea sources): heave and pitch are each multiplied by the largest factor
   s <= 1 for which k standard deviations of the quantity and of its first two derivatives
   fit inside the envelope, k = ``waves.envelope_sigmas``. The standard deviations are the
   expected ones of the synthesis, √m0, √m2, √m4 of the synthesis band (m_n = ∫ω^n S dω),
   so every seed of a sea state gets the same factor and the same statistics.
2. Guard (every source, :func:`fit_envelope`): if one realisation still exceeds the envelope
   at a controller tick of the episode (a > k σ peak, or the ramp's product-rule terms), that
   realisation is scaled down to touch it. At the defaults this hits 1-2 % of sea seeds.

The compiled core reads the motion at controller ticks with no Python per tick through
:func:`base_table` (phasors from a table of powers, advanced once per block of ticks), whose
state a :class:`BaseMotionStream` holds per episode and batch member.

Modules, by topic: :mod:`~heave_gym.waves.spectra` (spectra, sea states),
:mod:`~heave_gym.waves.synthesis` (27)-(28), :mod:`~heave_gym.waves.kernels` (compiled),
:mod:`~heave_gym.waves.series` (cosine series, sinusoids), :mod:`~heave_gym.waves.envelope`,
:mod:`~heave_gym.waves.recorded` (CSV), :mod:`~heave_gym.waves.stream`; this module builds a
source from the parameter file and is the package's public API.

Correction to the paper: (27) prints the amplitude as ``sqrt(2 S(ω*) ω* Δω)``; the amplitude
whose variance sums to m0 = ∫S dω (so that 16·m0 = H²) is ``sqrt(2 S(ω*) Δω)`` (Perez 2005),
which is what :func:`synthesize` uses (tested: ensemble variance = H²/16).
"""

from __future__ import annotations

import math

import numpy as np

from heave_gym.config import Config, ConfigError
from heave_gym.waves.envelope import Envelope, envelope_factor, fit_envelope, sea_motion, sea_sigmas
from heave_gym.waves.kernels import StreamArrays, base_table, member_table, ramp_window
from heave_gym.waves.recorded import RecordedMotion
from heave_gym.waves.series import BaseMotion, CosineSeries, SeriesArrays, sinusoid_motion
from heave_gym.waves.spectra import STANDARD_GRAVITY, SeaState, jonswap_spectrum, mpm_spectrum
from heave_gym.waves.stream import BaseMotionStream, TableStream, make_stream
from heave_gym.waves.synthesis import WaveComponents, synthesize

__all__ = [
    "STANDARD_GRAVITY",
    "BaseMotion",
    "BaseMotionStream",
    "CosineSeries",
    "Envelope",
    "RecordedMotion",
    "SeaState",
    "SeriesArrays",
    "StreamArrays",
    "TableStream",
    "WaveComponents",
    "base_table",
    "envelope_factor",
    "fit_envelope",
    "jonswap_spectrum",
    "make_base_motion",
    "make_stream",
    "member_table",
    "mpm_spectrum",
    "preset_sea",
    "ramp_window",
    "sea_config",
    "sea_motion",
    "sea_sigmas",
    "seastate_summary",
    "sinusoid_motion",
    "synthesize",
]


def _spectrum_kind(config: Config) -> str:
    kind = config.waves.kind
    return kind if kind in ("mpm", "jonswap") else "mpm"


def preset_sea(config: Config, preset: str | None = None) -> SeaState:
    """The lab-scale sea state of ``preset`` (default ``waves.preset``), Froude-scaled by 1:λ."""
    name = preset or config.waves.preset
    try:
        p = config.waves.presets[name]
    except KeyError:
        known = ", ".join(config.waves.presets)
        raise ConfigError(f"waves.preset: {name!r} is not one of {known}") from None
    full = SeaState(p.hs, p.t1, _spectrum_kind(config), config.waves.jonswap_gamma)
    return full.froude(p.scale)


def make_base_motion(
    config: Config, rng: np.random.Generator, preset: str | None = None
) -> BaseMotion:
    """The base-motion source of the ``waves:`` section (``waves.kind``: mpm, jonswap,
    sinusoid or csv), down-scaled to the ``platform:`` envelope and guarded by
    :func:`fit_envelope` over one episode (``sim.episode_duration``) at ``sim.dt_ctrl``."""
    w = config.waves
    envelope = Envelope.from_config(config)
    if w.kind in ("mpm", "jonswap"):
        motion: BaseMotion = sea_motion(
            preset_sea(config, preset), rng, envelope, n_components=w.n_components,
            band_energy=w.band_energy, pitch_scale=w.pitch_scale, ramp_time=w.ramp_time,
        )  # fmt: skip
    elif w.kind == "sinusoid":
        motion = sinusoid_motion(**w.sinusoid, ramp_time=w.ramp_time)
    else:
        motion = _csv_motion(config)
    return fit_envelope(motion, envelope, config.sim.episode_duration, config.sim.dt_ctrl)


def _csv_motion(config: Config) -> RecordedMotion:
    path = config.waves.csv_path
    if not path:
        raise ConfigError("waves.csv_path: empty; name a CSV of t,h,phi for waves.kind csv")
    motion = RecordedMotion.from_csv(path, config.waves.ramp_time)
    if motion.duration < config.sim.episode_duration:
        raise ConfigError(
            f"waves.csv_path: {path} lasts {motion.duration} s, shorter than "
            f"sim.episode_duration = {config.sim.episode_duration} s"
        )
    return motion


def seastate_summary(config: Config) -> list[dict[str, float | str]]:
    """Per preset: full-scale H, T1, λ; lab-scale H, T1, T_p; down-scaling factors; and the
    seed-independent standard deviations of the platform motion (h, ḣ, ḧ in m, m/s, m/s²;
    φ, φ̇, φ̈ in deg, deg/s, deg/s²)."""
    w = config.waves
    envelope = Envelope.from_config(config)
    rows: list[dict[str, float | str]] = []
    for name, p in w.presets.items():
        lab = preset_sea(config, name)
        sig_h, sig_p = sea_sigmas(lab, w.band_energy, w.pitch_scale)
        s_h = envelope_factor(sig_h, envelope.heave, envelope.sigmas)
        s_p = envelope_factor(sig_p, envelope.pitch, envelope.sigmas)
        row: dict[str, float | str] = {"preset": name, "hs": p.hs, "t1": p.t1, "scale": p.scale}
        row |= {"hs_lab": lab.hs, "t1_lab": lab.t1, "tp_lab": 2 * math.pi / lab.peak_frequency()}
        row |= {"heave_factor": s_h, "pitch_factor": s_p}
        row |= dict(zip(("std_h", "std_hd", "std_hdd"), map(float, s_h * sig_h), strict=True))
        deg = np.degrees(s_p * sig_p)
        row |= dict(zip(("std_phi", "std_phid", "std_phidd"), map(float, deg), strict=True))
        rows.append(row)
    return rows


def sea_config(config: Config) -> Config:
    """The config itself if ``waves.kind`` is a sea spectrum, else with kind mpm."""
    if config.waves.kind in ("mpm", "jonswap"):
        return config
    return config.replace({"waves.kind": "mpm"})
