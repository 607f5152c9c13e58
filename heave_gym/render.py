"""Side view of the environment for Gymnasium's ``rgb_array`` and ``human`` render modes.

:class:`Renderer` draws one frame in the global frame {0} (x horizontal, y up, the origin the
platform's pitch centre at rest) with matplotlib's Agg canvas, no pyplot: the figure and its
artists are created once, and each frame only updates their data and blits them onto a cached
background (full redraws happen only when the error panel's scale changes).

What the picture shows (everything from the configuration, nothing hard-coded in metres but
the drawing offset of cylinder 3):

- Stewart platform: the top plate, a rectangle under the plate line through the pitch centre
  (0, h), pitched by φ, as wide as needed to carry joint 1 (point A, e behind the centre) and
  cylinder 1's base lug; four legs in two V pairs to a fixed floor three heave envelopes below.
- Sea: stylised, not physical. Its surface is a line halfway down the legs that rises and
  falls with h and tilts by φ (as if the plate were a deck riding the wave's slope), plus a
  small decorative ripple travelling with t.
- Manipulator: inner boom (A to the knuckle K), outer boom tube (K to 2 c_outer along the
  outer boom), telescopic extension (length 2 (L2 - c_tele), ending at the tool point), the
  three cylinders (barrel and rod) between their mount points, with thin brackets from the
  off-axis lugs to their bodies, joints A and K as dots, cylinder pins as small dots.
- The global target as a red cross and the true tool point as a dot; a panel on the right with
  the recent tool-point error trace (e_x, e_y in mm against time before now) and a text with
  t, h, φ and ‖e‖ = ‖target − tool‖. The trace lines are not antialiased: crisp at 50 Hz
  sample density, and they keep frame-to-frame changes (GIF size) small.

Axis limits are fixed per renderer: they hold every drawn point of the manipulator over its
whole joint box and every platform pose inside the heave and pitch envelope.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.ticker import MultipleLocator

from heave_gym.config import Config
from heave_gym.kinematics import MECH, pack_mechanics

__all__ = ["CYL3_OFFSET", "Renderer", "cylinder_points"]

#: Cylinder 3 is drawn parallel to the telescope, this far (m) above its axis; the model fixes
#: only its length l_3 = l_3(0) + q3 (in line with the telescope), rod end at the tool end.
CYL3_OFFSET = 0.05

_DPI = 100
_BARREL_FRACTION = 0.85  # drawn barrel length / closed length (stylised)
_NICE_STEPS = (1.0, 2.0, 5.0)  # error-panel limits and grid spacing: step·10^k

# Rows of _pose_points (all in {b}).
_A, _K, _TUBE_END, _EXT_START, _TOOL = 0, 1, 2, 3, 4
_CYL = 5  # 5..10: cylinder i end j at _CYL + 2 i + j (j = 0 base/barrel, 1 rod)
_FOOT = 11  # 11..15: where the brackets of the lugs meet their bodies (see _pose_points)


def _rot(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of ``angle``."""
    return np.cos(angle), np.sin(angle)


def _pose_points(q: np.ndarray, mech: np.ndarray) -> np.ndarray:
    """Every drawn point of the manipulator in {b}, shape (..., 16, 2) for q (..., 3).

    Cylinder 1: base lug P1 in {b} to the boom lug R1 (cos(q1 + δ1), sin(q1 + δ1)).
    Cylinder 2: the inner-boom lug K + R(q1) P2 to the outer-boom lug K + R2 (cos(q1 - q2 + δ2),
    sin(q1 - q2 + δ2)). Cylinder 3: parallel to the outer boom's direction u, CYL3_OFFSET
    along its normal n, from K + (L2 - l_3(0)) u to the tool end K + (L2 + q3) u.
    Brackets (feet): P1 to the plate line y = 0, the boom lug to the inner boom's axis, P2 to
    the inner boom's axis, both cylinder 3 ends to the outer boom's axis.
    """
    q = np.asarray(q, dtype=np.float64)
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    l1, l2 = mech[MECH.L1], mech[MECH.L2]
    c1, s1 = _rot(q1)
    cu, su = _rot(q1 - q2)
    d1 = math.atan2(mech[MECH.CYL1_SIN], mech[MECH.CYL1_COS])
    d2 = math.atan2(mech[MECH.CYL2_SIN], mech[MECH.CYL2_COS])
    reach = l2 + q3
    tube = min(2.0 * mech[MECH.C_OUTER], l2)
    ext = min(max(2.0 * (l2 - mech[MECH.C_TELE]), 0.0), l2)
    p2x, p2y = mech[MECH.CYL2_X], mech[MECH.CYL2_Y]
    l3_back = l2 - mech[MECH.CYL3_L0]
    off = CYL3_OFFSET
    kx, ky = l1 * c1, l1 * s1
    zero = np.zeros_like(q1)
    a1x, a1y = _rot(q1 + d1)
    a2x, a2y = _rot(q1 - q2 + d2)
    r1cos = mech[MECH.R1] * math.cos(d1)
    xs = [
        zero,  # A
        kx,  # K
        kx + tube * cu,
        kx + (reach - ext) * cu,
        kx + reach * cu,  # tool
        zero + mech[MECH.CYL1_X],
        mech[MECH.R1] * a1x,
        kx + c1 * p2x - s1 * p2y,
        kx + mech[MECH.R2] * a2x,
        kx + l3_back * cu - off * su,
        kx + reach * cu - off * su,
        zero + mech[MECH.CYL1_X],  # foot of P1 on the plate line
        r1cos * c1,  # foot of cylinder 1's boom lug
        kx + c1 * p2x,  # foot of P2
        kx + l3_back * cu,
        kx + reach * cu,
    ]
    ys = [
        zero,
        ky,
        ky + tube * su,
        ky + (reach - ext) * su,
        ky + reach * su,
        zero + mech[MECH.CYL1_Y],
        mech[MECH.R1] * a1y,
        ky + s1 * p2x + c1 * p2y,
        ky + mech[MECH.R2] * a2y,
        ky + l3_back * su + off * cu,
        ky + reach * su + off * cu,
        zero,
        r1cos * s1,
        ky + s1 * p2x,
        ky + l3_back * su,
        ky + reach * su,
    ]
    return np.stack([np.stack(xs, axis=-1), np.stack(ys, axis=-1)], axis=-1)


def cylinder_points(q: np.ndarray, mech: np.ndarray) -> np.ndarray:
    """The cylinders' end points in {b}, shape (3, 2, 2): [cylinder, end, (x, y)], end 0 the
    barrel's (base) pin, end 1 the rod's pin; ‖end 1 − end 0‖ is l_i(q) of
    :func:`heave_gym.dynamics.cylinder_kernel`. q: (3,), mech: packed (MECH_SIZE,)."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (3,):
        raise ValueError(f"q: expected shape (3,), got {q.shape}")
    return _pose_points(q, np.asarray(mech, dtype=np.float64))[_CYL : _CYL + 6].reshape(3, 2, 2)


def _segments(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x, y data of one Line2D drawing the segments starts[i] -> ends[i] (NaN-separated)."""
    n = len(starts)
    data = np.full((n, 3, 2), np.nan)
    data[:, 0] = starts
    data[:, 1] = ends
    flat = data.reshape(-1, 2)
    return flat[:, 0], flat[:, 1]


def _fit_aspect(
    limits: tuple[float, float, float, float], width: float, height: float
) -> tuple[float, float, float, float]:
    """``limits`` (x0, x1, y0, y1) widened to the box's aspect width / height (equal scales):
    extra width split evenly, extra height added on top (sky)."""
    x0, x1, y0, y1 = limits
    span_x, span_y = x1 - x0, y1 - y0
    if span_x / span_y > width / height:
        return x0, x1, y0, y0 + span_x * height / width
    extra = 0.5 * (span_y * width / height - span_x)
    return x0 - extra, x1 + extra, y0, y1


def _nice_limit(value: float, floor: float = 1.0) -> float:
    """The smallest step·10^k (steps 1, 2, 5) at or above ``value``, at least ``floor``."""
    if not value > floor:  # also NaN
        return floor
    decade = 10.0 ** math.floor(math.log10(value))
    for step in _NICE_STEPS:
        if step * decade >= value:
            return step * decade
    return 10.0 * decade


class Renderer:
    """Side-view frames of one environment (module docstring: what is drawn).

    ``frame(q, base, target, errors, t)`` returns an RGB uint8 array (height, width, 3);
    ``show(frame)`` puts a frame in a matplotlib window (``human`` mode; a no-op with one
    warning when no interactive backend or display is available); ``close()`` frees both.
    ``trace_window`` (s) is the error panel's time span; the error samples are taken to be
    ``trace_dt`` apart (default ``sim.dt_agent``), the last one at t.
    """

    def __init__(
        self,
        config: Config,
        width: int = 640,
        height: int = 480,
        *,
        trace_window: float = 10.0,
        trace_dt: float | None = None,
    ) -> None:
        if width < 64 or height < 48:
            raise ValueError(f"width, height: expected at least 64 x 48, got {width} x {height}")
        self.width, self.height = int(width), int(height)
        self._mech = pack_mechanics(config)
        self._trace_window = float(trace_window)
        self._trace_dt = float(config.sim.dt_agent if trace_dt is None else trace_dt)
        self._heave_max = float(config.platform.heave_max)
        self._pitch_max = float(config.platform.pitch_max)
        self._layout_platform()
        self._limits = self._scene_limits()
        self._grid = _nice_limit((self._limits[1] - self._limits[0]) / 8.0, 0.0)
        # Fonts and line widths scale with the frame (640 x 480 at 100 dpi); the 0.01 px keeps
        # Agg's truncation of the canvas size from losing a pixel.
        dpi = _DPI * min(self.width / 640.0, self.height / 480.0)
        self._figure = Figure(
            figsize=((self.width + 0.01) / dpi, (self.height + 0.01) / dpi), dpi=dpi
        )
        self._canvas = FigureCanvasAgg(self._figure)
        self._animated: list[Artist] = []
        self._build_scene()
        self._build_panel()
        self._background: Any = None
        self._error_limit = 0.0
        self._window: tuple[Any, Any] | None = None
        self._no_window = False

    @property
    def limits(self) -> tuple[float, float, float, float]:
        """The scene's fixed axis limits (x0, x1, y0, y1) in {0}, m."""
        return self._limits

    # --- geometry -------------------------------------------------------------------------

    def _layout_platform(self) -> None:
        """Plate, legs, floor and sea level in the plate frame (origin the pitch centre)."""
        mech = self._mech
        e = mech[MECH.E]
        self._b_in_plate = np.array([-e, 0.0])  # {b}'s origin A in the plate frame
        reach = mech[MECH.L1] + mech[MECH.L2]
        half = 1.2 * max(e, abs(mech[MECH.CYL1_X] - e), 0.1 * reach)
        thick = 0.025 * reach
        self._plate = np.array([[-half, 0.0], [half, 0.0], [half, -thick], [-half, -thick]])
        self._floor = -thick - 3.0 * self._heave_max
        top = np.array([-0.85, -0.3, 0.3, 0.85]) * half
        bottom = np.array([-0.6, -0.6, 0.6, 0.6]) * half
        self._leg_top = np.stack([top, np.full(4, -thick)], axis=1)
        self._leg_bottom = np.stack([bottom, np.full(4, self._floor)], axis=1)
        self._sea_level = 0.5 * (self._floor - thick)

    def _scene_limits(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) holding the manipulator over its joint box and the plate over the
        platform envelope, plus the floor, with a 4 % margin."""
        mech = self._mech
        grids = [
            np.linspace(mech[MECH.Q_MIN + i], mech[MECH.Q_MAX + i], n)
            for i, n in enumerate((25, 25, 3))
        ]
        q = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, 3)
        body = _pose_points(q, mech).reshape(-1, 2)
        body = np.concatenate([body + self._b_in_plate, self._plate, self._leg_top])
        poses = [
            self._plate_to_global(body, h, phi)
            for h in (-self._heave_max, self._heave_max)
            for phi in np.linspace(-self._pitch_max, self._pitch_max, 9)
        ]
        points = np.concatenate(poses)
        x0, x1 = points[:, 0].min(), points[:, 0].max()
        y0, y1 = min(points[:, 1].min(), self._floor), points[:, 1].max()
        pad = 0.04 * max(x1 - x0, y1 - y0)
        return x0 - pad, x1 + pad, y0 - pad, y1 + pad

    def _plate_to_global(self, points: np.ndarray, h: float, phi: float) -> np.ndarray:
        """Points (n, 2) of the plate frame (origin at the pitch centre) to {0}."""
        c, s = math.cos(phi), math.sin(phi)
        x, y = points[..., 0], points[..., 1]
        return np.stack([c * x - s * y, h + s * x + c * y], axis=-1)

    def to_global(self, points_b: np.ndarray, h: float, phi: float) -> np.ndarray:
        """Points (n, 2) given in {b} to {0}: x_A + A(φ)ᵀ x_b with x_A = (−e cos φ, h − e sin φ)."""
        return self._plate_to_global(np.asarray(points_b) + self._b_in_plate, h, phi)

    # --- figure ---------------------------------------------------------------------------

    def _line(self, ax: Any, **style: Any) -> Line2D:
        """An empty animated line on ``ax``, registered for blitting."""
        (line,) = ax.plot([], [], animated=True, solid_capstyle="round", **style)
        self._animated.append(line)
        return line

    def _build_scene(self) -> None:
        """The side-view axes: fixed limits, floor (static) and the animated bodies."""
        fig = self._figure
        box = (0.005, 0.01, 0.7, 0.98)
        ax = fig.add_axes(box)
        x0, x1, y0, y1 = self._limits = _fit_aspect(
            self._limits, box[2] * self.width, box[3] * self.height
        )
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        ax.set_facecolor("#f4f7fb")
        ax.xaxis.set_major_locator(MultipleLocator(self._grid))
        ax.yaxis.set_major_locator(MultipleLocator(self._grid))
        ax.tick_params(labelbottom=False, labelleft=False, length=0)
        ax.grid(True, color="#dde3ea", linewidth=0.6)
        ax.axhspan(y0 - 1.0, self._floor, color="#9c9484", zorder=0.5)
        ax.axhline(self._floor, color="#5b554b", linewidth=1.5, zorder=0.6)
        self._sea_x = np.linspace(x0 - 1.0, x1 + 1.0, 80)
        self._sea_fill = Polygon(
            np.zeros((3, 2)), closed=True, facecolor="#8fc1e3", edgecolor="none",
            alpha=0.55, zorder=1, animated=True,
        )  # fmt: skip
        ax.add_patch(self._sea_fill)
        self._animated.append(self._sea_fill)
        self._sea_line = self._line(ax, color="#2f79b5", linewidth=1.5, zorder=1.1)
        self._legs = self._line(ax, color="#6d6d6d", linewidth=4, zorder=2)
        self._plate_patch = Polygon(
            self._plate, closed=True, facecolor="#8a8f96", edgecolor="#3b3f44",
            linewidth=1.0, zorder=3, animated=True,
        )  # fmt: skip
        ax.add_patch(self._plate_patch)
        self._animated.append(self._plate_patch)
        self._brackets = self._line(ax, color="#3b3f44", linewidth=2.5, zorder=3.5)
        self._extension = self._line(ax, color="#c9ced6", linewidth=3.5, zorder=4)
        self._tube = self._line(ax, color="#e0a526", linewidth=7, zorder=4.5)
        self._inner = self._line(ax, color="#d2691e", linewidth=9, zorder=5)
        self._rods = self._line(ax, color="#b8bcc2", linewidth=1.8, zorder=6)
        self._barrels = self._line(ax, color="#2e4a7d", linewidth=4.5, zorder=6.5)
        self._pins = self._line(
            ax, linestyle="none", marker="o", markersize=2.5, color="#111111", zorder=7
        )
        self._joints = self._line(
            ax, linestyle="none", marker="o", markersize=7, markerfacecolor="white",
            markeredgecolor="#111111", markeredgewidth=1.5, zorder=7.5,
        )  # fmt: skip
        self._target = self._line(
            ax, linestyle="none", marker="x", markersize=11, markeredgewidth=2.2,
            color="#d62728", zorder=8, label="target",
        )  # fmt: skip
        self._tool = self._line(
            ax, linestyle="none", marker="o", markersize=5, color="#111111", zorder=8.5,
            label="tool point",
        )  # fmt: skip
        self._figure.legend(
            handles=[self._target, self._tool], loc="lower left", bbox_to_anchor=(0.725, 0.03),
            fontsize=7, frameon=False,
        )  # fmt: skip

    def _build_panel(self) -> None:
        """The error-trace axes and the status text on the right."""
        fig = self._figure
        ax = fig.add_axes((0.785, 0.52, 0.2, 0.42))
        ax.set_xlim(-self._trace_window, 0.0)
        ax.set_title("tool error (mm)", fontsize=8)
        ax.set_xlabel("t − now (s)", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.axhline(0.0, color="#999999", linewidth=0.6)
        ax.grid(True, color="#e5e5e5", linewidth=0.5)
        self._panel = ax
        self._ex = self._line(ax, color="#1f77b4", linewidth=1.0, label="e_x", antialiased=False)
        self._ey = self._line(ax, color="#ff7f0e", linewidth=1.0, label="e_y", antialiased=False)
        ax.legend(loc="lower left", fontsize=6, ncol=2, framealpha=0.8)
        self._text = fig.text(
            0.735, 0.40, "", fontsize=8, family="monospace", va="top", animated=True
        )
        self._animated.append(self._text)

    # --- frames ---------------------------------------------------------------------------

    def _set_errors(self, errors: np.ndarray) -> None:
        """Error traces (mm) against time before now; rescales the panel when needed."""
        n = len(errors)
        times = (np.arange(n) - (n - 1)) * self._trace_dt
        mm = errors * 1000.0
        self._ex.set_data(times, mm[:, 0])
        self._ey.set_data(times, mm[:, 1])
        recent = mm[times >= -self._trace_window]
        finite = recent[np.isfinite(recent)]
        limit = _nice_limit(1.1 * float(np.abs(finite).max()) if finite.size else 0.0)
        if limit != self._error_limit:
            self._error_limit = limit
            self._panel.set_ylim(-limit, limit)
            self._background = None

    def frame(
        self,
        q: np.ndarray,
        base: np.ndarray,
        target: np.ndarray,
        errors: np.ndarray,
        t: float,
    ) -> np.ndarray:
        """RGB uint8 frame (height, width, 3) of joint positions q (3,), base motion
        (h, ḣ, ḧ, φ, φ̇, φ̈) (6,), global target (2,) and the recent global tool-point errors
        (n, 2) in m (oldest first, may be empty) at time t (s)."""
        q = np.asarray(q, dtype=np.float64).reshape(3)
        base = np.asarray(base, dtype=np.float64).reshape(6)
        target = np.asarray(target, dtype=np.float64).reshape(2)
        errors = np.asarray(errors, dtype=np.float64).reshape(-1, 2)
        h, phi = float(base[0]), float(base[3])

        pts = self.to_global(_pose_points(q, self._mech), h, phi)
        self._set_errors(errors)
        self._update_platform(h, phi, float(t))
        self._inner.set_data(*pts[[_A, _K]].T)
        self._tube.set_data(*pts[[_K, _TUBE_END]].T)
        self._extension.set_data(*pts[[_EXT_START, _TOOL]].T)
        self._update_cylinders(pts)
        self._joints.set_data(*pts[[_A, _K]].T)
        self._target.set_data([target[0]], [target[1]])
        self._tool.set_data([pts[_TOOL, 0]], [pts[_TOOL, 1]])
        norm = float(np.hypot(*(target - pts[_TOOL]))) * 1000.0
        self._text.set_text(
            f"t   {t:8.2f} s\nh   {h * 1000.0:+8.1f} mm\nφ   {math.degrees(phi):+8.2f} °\n"
            f"‖e‖ {norm:8.1f} mm\n\ngrid {self._grid:g} m"
        )
        return self._blit()

    def _update_platform(self, h: float, phi: float, t: float) -> None:
        """Plate, legs and the stylised sea (module docstring) at heave h, pitch phi, time t."""
        self._plate_patch.set_xy(self._plate_to_global(self._plate, h, phi))
        tops = self._plate_to_global(self._leg_top, h, phi)
        self._legs.set_data(*_segments(self._leg_bottom, tops))
        x = self._sea_x
        span = self._limits[1] - self._limits[0]
        k = 2.0 * math.pi / (0.35 * span)
        ripple = 0.12 * self._heave_max * np.sin(k * x - 2.0 * t)
        y = np.maximum(self._sea_level + h + math.tan(phi) * x + ripple, self._floor)
        self._sea_line.set_data(x, y)
        self._sea_fill.set_xy(
            np.concatenate([np.stack([x, y], axis=1), [[x[-1], self._floor], [x[0], self._floor]]])
        )

    def _update_cylinders(self, pts: np.ndarray) -> None:
        """Barrels, rods, pins and lug brackets from the global pose points."""
        ends = pts[_CYL : _CYL + 6].reshape(3, 2, 2)
        base, rod = ends[:, 0], ends[:, 1]
        length = np.linalg.norm(rod - base, axis=1)
        closed = self._mech[MECH.L_CLOSED : MECH.L_CLOSED + 3]
        barrel = np.minimum(_BARREL_FRACTION * closed, length)
        direction = (rod - base) / np.maximum(length, 1e-12)[:, None]
        self._rods.set_data(*_segments(base, rod))
        self._barrels.set_data(*_segments(base, base + barrel[:, None] * direction))
        self._pins.set_data(*ends.reshape(-1, 2).T)
        bracket_from = pts[[_CYL, _CYL + 1, _CYL + 2, _CYL + 4, _CYL + 5]]
        self._brackets.set_data(*_segments(bracket_from, pts[_FOOT : _FOOT + 5]))

    def _blit(self) -> np.ndarray:
        """Draw the animated artists over the cached background; the RGB copy of the canvas."""
        canvas = self._canvas
        if self._background is None:
            canvas.draw()  # animated artists are left out of a full draw
            self._background = canvas.copy_from_bbox(self._figure.bbox)
        else:
            canvas.restore_region(self._background)
        for artist in self._animated:
            self._figure.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        return rgba[: self.height, : self.width, :3].copy()

    # --- human mode -----------------------------------------------------------------------

    def _open_window(self, frame: np.ndarray) -> tuple[Any, Any] | None:
        """A pyplot window showing ``frame``, or None (warned once) without a usable GUI."""
        reason = ""
        try:
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=(self.width / _DPI, self.height / _DPI))
        except Exception as err:  # no display, broken GUI toolkit: render headless
            reason = f"{type(err).__name__}: {err}"
        else:
            if type(fig.canvas).required_interactive_framework is not None:
                ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
                ax.set_axis_off()
                image = ax.imshow(frame, interpolation="nearest")
                plt.show(block=False)
                return fig, image
            plt.close(fig)
            reason = f"matplotlib backend {plt.get_backend()!r} is not interactive"
        self._no_window = True
        warnings.warn(
            f"render_mode='human': no window can be opened ({reason}); frames are not shown",
            RuntimeWarning,
            stacklevel=3,
        )
        return None

    @property
    def showing(self) -> bool:
        """Whether a window shows the frames (human mode with a display)."""
        return self._window is not None

    def show(self, frame: np.ndarray) -> None:
        """Display ``frame`` (from :meth:`frame`) in a matplotlib window, opened on first use
        and reopened if closed; a no-op (one RuntimeWarning) when no window can be opened."""
        if self._no_window:
            return
        if self._window is not None:
            import matplotlib.pyplot as plt

            if not plt.fignum_exists(self._window[0].number):
                self._window = None
        if self._window is None:
            self._window = self._open_window(frame)
            if self._window is None:
                return
        fig, image = self._window
        image.set_data(frame)
        fig.canvas.draw_idle()
        fig.canvas.start_event_loop(0.001)

    def close(self) -> None:
        """Close the window (if any) and release the figure; the renderer is unusable after."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None
        self._figure.clear()
        self._animated.clear()
        self._background = None
