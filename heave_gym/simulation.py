"""Closed-loop simulation of N environments: plant, sensors, controller and base motion.

The one place that assembles the compiled closed loop (:func:`heave_gym.core.advance_closed_loop`)
for the environment, the vectorized environment, the benchmark and the agents. Each
environment has its own base-motion source, its own ``numpy.random.Generator`` for sensor
noise, and its own plant and controller parameter rows, so its numbers do not depend on which
other environments share the batch (a batch of N gives the same numbers as N batches of 1).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from heave_gym import core, faults
from heave_gym._jit import compile_notice
from heave_gym.config import Config, steps_per
from heave_gym.controller import N_RES, global_tool_position
from heave_gym.controllers import Controller, Selection, Start, handles, resolve
from heave_gym.kinematics import MECH
from heave_gym.plant import Plant
from heave_gym.randomize import apply_draw, box_overrides, draw, plant_rows, plausible_box
from heave_gym.sensors import N_Y, SS, S, Y, init_sensor_state, pack_sensors, rng_pointers
from heave_gym.waves import BaseMotion, make_base_motion, make_stream

__all__ = ["Simulation", "episode_rngs", "fault_rng", "start_episode"]


def episode_rngs(
    seed: int,
) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """(waves, sensors, randomisation) generators of episode seed ``seed``: independent
    streams, each a function of the seed alone."""
    children = np.random.SeedSequence(int(seed)).spawn(3)
    return tuple(np.random.default_rng(c) for c in children)  # type: ignore[return-value]


def fault_rng(seed: int) -> np.random.Generator:
    """The random fault schedule's generator of episode seed ``seed``: a fourth stream beside
    :func:`episode_rngs`' (SeedSequence's children do not depend on how many are spawned),
    so drawing faults moves neither the waves, the noise nor the randomisation."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(4)[3])


class Simulation:
    """N closed-loop environments advanced by one compiled call per :meth:`run`.

    ``controller`` (a name, an import path, a :class:`~heave_gym.controllers.Controller` or
    :class:`~heave_gym.controllers.Selection`; default the paper's) runs in every environment.
    ``plant_mech`` (N, MECH_SIZE), ``plant_hyd`` (N, 3, N_HYD), ``sp`` (N, N_SP) and ``cp``
    (N, controller parameters) give per-environment plant, sensor and controller parameters
    (domain randomisation, ablations side by side); by default every row is the
    configuration's (the controller's packed from it, with the selection's overrides).
    ``notice``: say when the closed loop is about to be compiled
    (:func:`heave_gym._jit.compile_notice`).
    """

    def __init__(
        self,
        config: Config,
        n_envs: int = 1,
        *,
        plant_mech: np.ndarray | None = None,
        plant_hyd: np.ndarray | None = None,
        sp: np.ndarray | None = None,
        cp: np.ndarray | None = None,
        controller: str | Controller | Selection = "classical",
        notice: bool = True,
    ) -> None:
        self.config = config
        self.selection = resolve(controller)
        self.controller = ctl = self.selection.controller
        self.plant = Plant(config, n_envs, mech=plant_mech, hyd=plant_hyd)
        self.n_envs = n = self.plant.n_envs
        #: the entry point that advances this simulation (run()'s; an EnvBatch sets its own)
        self.entry = "threaded" if n > 1 else "serial"
        if notice:  # (an EnvBatch gives its own)
            compile_notice(self.entry)
        self.dt_ctrl = self.plant.dt_ctrl
        self.ticks_per_agent = steps_per(
            config.sim.dt_agent, config.sim.dt_ctrl, "sim.dt_agent", "sim.dt_ctrl"
        )
        self.mech_nominal = Plant(config, 1).mech[0]  # where the target is measured from
        self.base_mech = self.plant.mech.copy()  # the plant rows episodes start from
        self.base_hyd = self.plant.hyd.copy()
        self.sp_nominal = pack_sensors(config)
        self.sp = self._rows(sp, self.sp_nominal, "sp")
        self.base_sp = self.sp.copy()
        self.cp = self._rows(cp, self.selection.pack(config), "cp")
        slots = int(self.sp[:, S.LATENCY].max()) + 1
        self.ss = np.zeros((n, SS.RING + 4 * slots))
        self.cs = np.zeros((n, ctl.state.size))
        self.target = np.zeros((n, 2))  # the global target X_T of each episode, m
        self.clock = np.zeros(n)  # controller ticks since each episode's start
        self.faults: list[list[faults.Fault]] = [[] for _ in range(n)]  # each episode's
        self.fp = np.zeros((n, 1, faults.N_FP))  # one empty slot: no fault
        self.fs = np.zeros((n, 1, faults.FS.HEAD + 1))
        self._hooks: bool | None = None  # core.LoopParams.hooks: True once an episode has faults
        self.y = np.zeros((n, N_Y))
        self.res = np.zeros((n, N_RES))
        # each environment's sensor-noise generator, and its pointers the kernel draws through
        self._rngs = [np.random.default_rng(0) for _ in range(n)]
        self._rng_pointers = np.stack([rng_pointers(g) for g in self._rngs])
        self._ctl = handles(ctl, n)
        self._bundle()
        self.motions: list[BaseMotion | None] = [None] * n
        self.stream = None
        self._waves = None  # the stream's arrays when the kernel advances it itself
        self.started = np.zeros(n, bool)  # which environments have an episode
        self.ready = False  # every environment has one: run() may be called
        self._tables = np.empty((n, 0, 6))

    def _bundle(self) -> None:
        """The closed loop's bundles: built again only when the fault slots grow."""
        p = self.plant
        self.loop = core.LoopState(p.x, self.ss, self.cs, self.y, self._rng_pointers,
                                   self.target, self.clock, self.fs, p.st)  # fmt: skip
        self.params = core.LoopParams(p.mech, p.hyd, self.sp, self._ctl, self.cp, self.fp,
                                      self.dt_ctrl, *p.stepping, self._hooks)  # fmt: skip
        self._loop_args, self._param_args = tuple(self.loop), tuple(self.params)

    def _fit_faults(self, slots: int, ring: int) -> None:
        """Room for ``slots`` faults and a latency ring of ``ring`` slots in every environment
        (the others' faults and states are kept)."""
        k, width = self.fp.shape[1], self.fs.shape[2]
        want = faults.FS.HEAD + 1 + 4 * ring
        if slots <= k and want <= width:
            return
        fp = np.zeros((self.n_envs, max(k, slots), faults.N_FP))
        fs = np.zeros((self.n_envs, max(k, slots), max(width, want)))
        fp[:, :k], fs[:, :k, :width] = self.fp, self.fs
        self.fp, self.fs = fp, fs
        self._bundle()

    def _fit_latency(self, slots: int) -> None:
        """Room for an MRU latency ring of ``slots`` slots in every environment's sensor
        state (a plant drawn with a longer latency than the rows it was built with)."""
        if SS.RING + 4 * slots <= self.ss.shape[1]:
            return
        ss = np.zeros((self.n_envs, SS.RING + 4 * slots))
        ss[:, : self.ss.shape[1]] = self.ss
        self.ss = ss
        self._bundle()

    def __getstate__(self) -> dict:
        """The controller travels as its name (its layouts hold functions, its step compiled
        code), resolved again on the other side."""
        state = self.__dict__.copy()
        state["selection"], state["controller"] = self.selection.name, None
        return state

    def __setstate__(self, state: dict) -> None:
        """Unpickled or deep-copied: the generators are new objects, so point the kernel at
        them (the pointers copied along would still name the original's), and the controller
        is resolved by name and its step's addresses taken in this process."""
        self.__dict__.update(state)
        self.selection = resolve(state["selection"])
        self.controller = self.selection.controller
        self._rng_pointers[:] = np.stack([rng_pointers(g) for g in self._rngs])  # the bundle's
        self._ctl[:] = handles(self.controller, self.n_envs)

    def _rows(self, given: np.ndarray | None, nominal: np.ndarray, name: str) -> np.ndarray:
        if given is None:
            return np.repeat(nominal[None], self.n_envs, axis=0)
        rows = np.array(given, dtype=np.float64)
        if rows.shape != (self.n_envs, nominal.size):
            what = f" (controller {self.selection.name!r})" if name == "cp" else ""
            raise ValueError(
                f"{name}: expected shape {(self.n_envs, nominal.size)}{what}, got {rows.shape}"
            )
        return rows

    @property
    def time(self) -> np.ndarray:
        """Simulated time of each environment, s (N,)."""
        return self.stream.t.copy() if self.stream is not None else np.zeros(self.n_envs)

    def reset(
        self,
        env: int,
        motion: BaseMotion,
        rng: np.random.Generator,
        q0: Sequence[float] | None = None,
        episode_faults: Sequence[faults.Fault] = (),
    ) -> None:
        """Start environment ``env`` at rest at ``q0`` (default ``sim.start_pose``) at t = 0 on
        ``motion``; its sensor noise is drawn from ``rng`` from now on; ``episode_faults``
        (:class:`heave_gym.faults.Fault`) happen in it. The target X_T is the tool point's
        true global position at t = 0 (global fixation)."""
        q0 = np.asarray(self.config.sim.start_pose if q0 is None else q0, dtype=np.float64)
        if any(g is rng for i, g in enumerate(self._rngs) if i != env):
            raise ValueError("rng: already the sensor-noise generator of another environment")
        episode_faults = list(episode_faults)
        faults.check_plant(episode_faults, self.plant.mech[env], self.plant.hyd[env], self.config)
        if episode_faults and self._hooks is None:  # from now on the loop runs the fault hooks
            compile_notice(self.entry, hooks=True)
            self._hooks = True
            self._bundle()
        self._fit_faults(len(episode_faults), faults.ring_slots(episode_faults))
        self._fit_latency(int(self.sp[env, S.LATENCY]) + 1)
        self.motions[env] = motion
        self._rngs[env] = rng  # kept alive: the kernel draws through its pointers
        self._rng_pointers[env] = rng_pointers(rng)
        if self.stream is None or not self._stream_fits(motion):
            self._rebuild_stream(env, motion)
        else:
            self.stream.reset(env, motion)
        self.started[env] = True
        self.ready = bool(self.started.all())
        base0 = motion(0.0)
        self.plant.reset(q0, env)
        pressures = self.plant.cylinder_pressures()[env]  # (3, 2): p_A, p_B
        xb, yb = self.plant.manipulator.tool_position(q0)
        self.target[env] = global_tool_position(xb, yb, base0[0], base0[3],
                                                self.mech_nominal[MECH.E])  # fmt: skip
        start = Start(q0.copy(), self.target[env].copy(), np.asarray(base0, np.float64).copy(),
                      pressures[:, 0].copy(), pressures[:, 1].copy())  # fmt: skip
        self.cs[env] = self.controller.start_state(self.cp[env], start)
        ss = init_sensor_state(self.sp[env], q0, np.zeros(3), base0)
        self.ss[env] = 0.0
        self.ss[env, : ss.size] = ss
        self.res[env] = 0.0
        self.clock[env] = 0.0
        self.faults[env] = episode_faults
        self.fp[env] = faults.pack(episode_faults, self.fp.shape[1])
        faults.init_state(self.fs[env], base0)
        # the sensor vector before the first tick: the exact rest state on a level base
        self.y[env] = 0.0
        self.y[env, Y.Q : Y.Q + 3] = self.plant.joint_positions()[env]
        self.y[env, Y.PA : Y.PA + 3] = pressures[:, 0]
        self.y[env, Y.PB : Y.PB + 3] = pressures[:, 1]

    def active_faults(self, env: int) -> list[faults.Fault]:
        """The faults of environment ``env`` active on its last tick."""
        on = faults.active(self.fp[env], self.fs[env])
        return [f for f, a in zip(self.faults[env], on, strict=False) if a]

    def _stream_fits(self, motion: BaseMotion) -> bool:
        probe = make_stream([motion], self.dt_ctrl)
        return type(probe) is type(self.stream) and (
            not hasattr(probe, "omega") or probe.omega.shape[1] <= self.stream.omega.shape[1]
        )

    def _rebuild_stream(self, env: int, motion: BaseMotion) -> None:
        """A new batch stream; the other members keep their sources and current times."""
        sources = [m if m is not None else motion for m in self.motions]
        old = self.stream
        self.stream = make_stream(sources, self.dt_ctrl)
        self._waves = getattr(self.stream, "arrays", None)  # compiled: advanced in the kernel
        if old is not None:
            for e in range(self.n_envs):
                if e != env:
                    self._seek(e, int(old.tick[e]))

    def _seek(self, env: int, tick: int) -> None:
        self.stream.reset(env, self.motions[env], tick * self.dt_ctrl)

    def run(self, n_ticks: int | None = None, res: np.ndarray | None = None) -> np.ndarray:
        """Advance every environment ``n_ticks`` controller ticks (default one agent period)
        with the residual ``res`` (N, N_RES) held; returns the tick log (N, n, N_LOG) of
        :mod:`heave_gym.core` (true global tool error, unclipped commands, q)."""
        args = self.loop_args(n_ticks, res)
        kernel = core.advance_closed_loop_parallel if self.n_envs > 1 else core.advance_closed_loop
        kernel(*args)
        return args[-1]

    def loop_args(self, n_ticks: int | None = None, res: np.ndarray | None = None) -> tuple:
        """The arguments of :meth:`run`'s call of the closed loop (state, params, drive,
        waves, log: :func:`heave_gym.core.advance_closed_loop`), with a fresh log, and the
        base tables filled when the kernel does not advance the wave stream itself."""
        if not self.ready:
            raise RuntimeError("run: reset every environment first")
        n = self.ticks_per_agent if n_ticks is None else int(n_ticks)
        if res is not None:
            self.res[:] = res
        if self._tables.shape[1] != n + 1:
            self._tables = np.empty((self.n_envs, n + 1, 6))
        waves = self._waves
        if waves is None:
            self.stream.next(n, self._tables)
        log = np.empty((self.n_envs, n, core.N_LOG))
        return self._loop_args, self._param_args, (self._tables, self.res), waves, log


def start_episode(
    sim: Simulation,
    env: int,
    seed: int,
    preset: str | None = None,
    randomize: bool | str = False,
    episode_faults: Sequence[dict | faults.Fault] | None = None,
) -> dict[str, Any] | None:
    """Start environment ``env`` of ``sim`` on episode ``seed``: its waves (sea state
    ``preset``, default ``waves.preset``), its sensor noise, its plant and sensor parameters
    (``randomize``: False the nominal ones, True drawn from ``env.randomize``, "plausible"
    every leaf of the plausible box drawn from its range, :mod:`heave_gym.randomize`), and
    its faults: ``episode_faults`` (fault mappings) or else the parameter file's
    ``faults.schedule`` and ``faults.random`` draws (:func:`heave_gym.faults.episode_faults`).
    Returns the draw, if any, as a dict: the :class:`~heave_gym.randomize.Draw`'s factors,
    or the plausible box's leaf values. The plant rows start from the ones the simulation
    was built with (``plant_mech``, ``plant_hyd``, ``sp``; the configuration's by default;
    a plausible draw replaces them). The env, the vectorized env and the evaluation all start
    episodes here. A bad fault changes nothing (ConfigError naming it).
    """
    waves, sensors, rand = episode_rngs(seed)
    motion = make_base_motion(sim.config, waves, preset)  # may refuse: before any change
    chosen = faults.episode_faults(sim.config, fault_rng(seed), episode_faults)
    d: dict[str, Any] | None = None
    if randomize == "plausible":
        box = plausible_box(sim.config)
        d = box_overrides(box, rand.random(len(box)))
        mech, hyd, sp = plant_rows(sim.config, d)
    elif randomize:
        factors = draw(sim.config, rand)
        d = factors._asdict()
        mech, hyd, sp = apply_draw(factors, sim.base_mech[env], sim.base_hyd[env],
                                   sim.base_sp[env])  # fmt: skip
    else:
        mech, hyd, sp = sim.base_mech[env], sim.base_hyd[env], sim.base_sp[env]
    faults.check_plant(chosen, mech, hyd, sim.config)
    sim.plant.mech[env], sim.plant.hyd[env], sim.sp[env] = mech, hyd, sp
    sim.reset(env, motion, sensors, episode_faults=chosen)
    return d
