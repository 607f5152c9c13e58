"""The physical system of a batch of environments, with named accessors (dm_control's Physics).

:class:`Plant` owns the packed parameters and the state array of :mod:`heave_gym.core` for N
environments and advances them with one compiled call per agent period. Every accessor
returns a copy, so what a caller keeps never changes under it.
"""

from __future__ import annotations

import numpy as np

from heave_gym import core
from heave_gym.config import Config, ConfigError, steps_per
from heave_gym.dynamics import Manipulator
from heave_gym.hydraulics import HYD, fastest_mode, pack_hydraulics

__all__ = ["Plant", "check_fixed_step", "holding_pressures"]


def holding_pressures(force: np.ndarray, hyd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chamber pressures (p_A, p_B) that hold piston forces ``force[3]`` at rest.

    Besides the force balance p_A A_A − p_B A_B = F they satisfy the flow balance of a
    critically lapped valve about to move, (p_S − p_A)/A_A² = (p_B − p_T)/A_B² (eq (20) on
    both metering edges at the same speed): the pressures the circuit settles to at rest.
    With α = A_B/A_A: p_A = (F/A_A + α p_T + α³ p_S)/(1 + α³), p_B = p_T + α² (p_S − p_A).
    """
    a_a, a_b = hyd[:, HYD.AREA_A], hyd[:, HYD.AREA_B]
    p_s, p_t = hyd[:, HYD.P_SUPPLY], hyd[:, HYD.P_TANK]
    alpha = a_b / a_a
    p_a = (force / a_a + alpha * p_t + alpha**3 * p_s) / (1.0 + alpha**3)
    p_b = p_t + alpha**2 * (p_s - p_a)
    return p_a, p_b


def check_fixed_step(config: Config, hyd: np.ndarray) -> None:
    """ConfigError unless fixed RK4 steps of ``sim.dt_phys`` are stable for every fast mode
    of the hydraulics rows ``hyd`` (each |λ| dt of
    :func:`heave_gym.hydraulics.eigenvalue_bounds` below 2; RK4's limit is 2.8)."""
    dt, masses = float(config.sim.dt_phys), config.hydraulics.check.min_reflected_mass
    for i in range(3):
        mode, lam = fastest_mode(hyd[i], masses[i])
        if lam * dt >= 2.0:
            raise ConfigError(
                f"sim.dt_phys: {dt:.3g} s with sim.stepping fixed is unstable for cylinder "
                f"{i + 1}'s {mode} mode (|λ| dt = {lam * dt:.2f} >= 2): use at most "
                f"{2.0 / lam:.2e} s, or sim.stepping adaptive"
            )


class Plant:
    """N copies of the manipulator on its moving base (state layout in :mod:`heave_gym.core`).

    ``mech`` (N, MECH_SIZE) and ``hyd`` (N, 3, N_HYD) default to the configuration's packed
    parameters for every environment; pass per-environment rows for domain randomisation.
    """

    def __init__(
        self,
        config: Config,
        n_envs: int = 1,
        mech: np.ndarray | None = None,
        hyd: np.ndarray | None = None,
    ) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs: expected at least 1, got {n_envs}")
        self.config = config
        self.manipulator = Manipulator(config)
        self.n_envs = int(n_envs)
        sim = config.sim
        self.n_sub = steps_per(sim.dt_ctrl, sim.dt_phys, "sim.dt_ctrl", "sim.dt_phys")
        self.dt_ctrl = float(sim.dt_ctrl)
        #: the physics steps' sizing (:class:`heave_gym.core.StepParams`): adaptive to
        #: ``sim.tolerance`` between ``sim.dt_min`` and ``sim.dt_phys``, or fixed at dt_phys
        adaptive = sim.stepping == "adaptive"
        self.stepping = core.StepParams(self.n_sub, float(sim.dt_min),
                                        float(sim.tolerance) if adaptive else 0.0,
                                        float(sim.pressure_tolerance),
                                        None if adaptive else self.n_sub)  # fmt: skip
        nominal_hyd = pack_hydraulics(config, self.manipulator.strokes)
        if not adaptive:
            check_fixed_step(config, nominal_hyd)
        self.mech = self._rows(mech, self.manipulator.mech, "mech")
        self.hyd = self._rows(hyd, nominal_hyd, "hyd")
        #: the live (N, NX) state the compiled loops advance in place (the stepping stack's
        #: one state vector); the accessors below return copies
        self.x = np.zeros((self.n_envs, core.NX))
        #: the physics stepper's (N, N_ST) state (:data:`heave_gym.core.STEPPER`): its next
        #: step and its counts since each environment's reset (:meth:`step_counts`)
        self.st = np.zeros((self.n_envs, core.N_ST))
        self._restart_stepper(slice(None))

    def _rows(self, given: np.ndarray | None, nominal: np.ndarray, name: str) -> np.ndarray:
        if given is None:
            return np.repeat(nominal[None], self.n_envs, axis=0)  # C order: one compiled layout
        rows = np.ascontiguousarray(given, dtype=np.float64)
        if rows.shape != (self.n_envs, *nominal.shape):
            raise ValueError(
                f"{name}: expected shape {(self.n_envs, *nominal.shape)}, got {rows.shape}"
            )
        return rows

    # --- state -----------------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """Copy of the (N, 18) state array."""
        return self.x.copy()

    def set_state(self, x: np.ndarray) -> None:
        """Replace the whole state (shape (N, 18), finite); the stepper starts afresh from it
        (its first step ``sim.dt_phys``, as after a reset; the counts go on)."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != self.x.shape:
            raise ValueError(f"x: expected shape {self.x.shape}, got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("x: state must be finite")
        self.x[:] = x
        self._restart_stepper(slice(None))

    def _restart_stepper(self, envs: int | slice) -> None:
        """The stepper of environments ``envs`` starts afresh: its next step the largest
        (``sim.dt_phys``), no stored derivative (its counts are kept)."""
        self.st[envs, core.ST.FRESH] = 0.0
        self.st[envs, core.ST.H] = self.dt_ctrl / self.n_sub

    def rest_state(self, q: np.ndarray, env: int = 0) -> np.ndarray:
        """State row at rest at joint positions ``q`` on a level base: spools closed and the
        pressures of :func:`holding_pressures` for the static joint torques."""
        q = np.asarray(q, dtype=np.float64)
        tau = self.manipulator.bias_forces(q, np.zeros(3), np.zeros(6))
        c = np.diag(self.manipulator.cylinder_jacobian(q))
        p_a, p_b = holding_pressures(tau / c, self.hyd[env])
        row = np.zeros(core.NX)
        row[core.X.Q : core.X.Q + 3] = q
        row[core.X.PA : core.X.PA + 3] = p_a
        row[core.X.PB : core.X.PB + 3] = p_b
        return row

    def reset(self, q: np.ndarray, env: int | None = None) -> None:
        """Put environment ``env`` (all when None) at rest at ``q``."""
        for e in range(self.n_envs) if env is None else (env,):
            self.x[e] = self.rest_state(q, e)
            self.st[e] = 0.0  # the counts too
            self._restart_stepper(e)

    def step_counts(self) -> np.ndarray:
        """(N, 3) physics steps taken, steps rejected by the error estimate and steps cut to
        land on an end-stop contact, each since the environment's reset (fixed stepping:
        ``n_sub`` steps a tick, no rejections, no cuts)."""
        st = core.ST
        return self.st[:, [st.STEPS, st.REJECTED, st.EVENTS]].copy()

    # --- stepping --------------------------------------------------------------------------

    def params(self) -> core.PlantParams:
        """The plant's rows and rates, the open-loop kernels' bundle."""
        return core.PlantParams(self.mech, self.hyd, self.dt_ctrl, *self.stepping)

    def advance(self, tables: np.ndarray, u: np.ndarray) -> None:
        """Advance every environment over ``n`` controller ticks with valve commands held per
        tick: ``tables`` (N, n+1, 6) base motion at the ticks, ``u`` (N, n, 3) in [-1, 1]."""
        n = u.shape[1]
        if u.shape != (self.n_envs, n, 3) or tables.shape != (self.n_envs, n + 1, 6):
            raise ValueError(
                f"advance: u {u.shape} and tables {tables.shape} do not fit N = {self.n_envs}"
            )
        kernel = core.advance_open_loop_parallel if self.n_envs > 1 else core.advance_open_loop
        tables = np.ascontiguousarray(tables, dtype=np.float64)  # one compiled layout only
        u = np.ascontiguousarray(u, dtype=np.float64)
        kernel(self.x, self.st, tables, u, tuple(self.params()))

    # --- named readouts (copies) -----------------------------------------------------------

    def joint_positions(self) -> np.ndarray:
        """q (N, 3): q1, q2 in rad, q3 in m."""
        return self.x[:, core.X.Q : core.X.Q + 3].copy()

    def joint_velocities(self) -> np.ndarray:
        """q̇ (N, 3): rad/s, rad/s, m/s."""
        return self.x[:, core.X.QD : core.X.QD + 3].copy()

    def cylinder_pressures(self) -> np.ndarray:
        """(N, 3, 2) chamber pressures [p_A, p_B] per cylinder, Pa."""
        return np.stack(
            [self.x[:, core.X.PA : core.X.PA + 3], self.x[:, core.X.PB : core.X.PB + 3]], axis=-1
        )

    def spool_positions(self) -> np.ndarray:
        """(N, 3) normalised valve spool positions."""
        return self.x[:, core.X.S : core.X.S + 3].copy()

    def piston_positions(self) -> np.ndarray:
        """(N, 3) piston positions x ∈ [0, stroke], m."""
        m = self.manipulator
        return np.array([m.cylinder_lengths(q) - m.closed_lengths for q in self.joint_positions()])

    def tool_positions(self) -> np.ndarray:
        """(N, 2) tool point in the base frame {b}, m (eqs (1)-(2))."""
        return np.array([self.manipulator.tool_position(q) for q in self.joint_positions()])
