"""Record one episode of the classical controller as an animated GIF and its last frame.

``python scripts/record_episode.py [--preset moderate] [--seed 0] [--duration 20] [--fps 25]
[--out results/episode]``: runs the closed loop with :class:`heave_gym.simulation.Simulation`
(no residual), draws a frame with :class:`heave_gym.render.Renderer` every 1/fps s of
simulated time, and writes ``episode.gif`` and the last frame, ``episode_frame.png``, into
the ``--out`` folder atomically (the documentation's pair: ``--out docs``). The GIF has one
palette and stores in each frame only the pixels that changed (the others transparent), about
2.8 MB for the defaults;
``--width``/``--height``, ``--fps`` and ``--colors`` are the knobs for the file size.
"""

from __future__ import annotations

import argparse
from collections import deque
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image
from tqdm import tqdm

from heave_gym import core, load_config
from heave_gym.config import Config
from heave_gym.io import write_atomic
from heave_gym.render import Renderer
from heave_gym.simulation import Simulation, start_episode

OUT = Path("results/episode")


def frames(
    config: Config, preset: str, seed: int, n_steps: int, every: int, renderer: Renderer
) -> Iterator[np.ndarray]:
    """Frames of episode ``seed`` on sea state ``preset``: one at t = 0, then one after every
    ``every`` of the ``n_steps`` agent steps. The error trace is the true global tool-point
    error at the end of each agent step (the env's ``info["tool_error"]``)."""
    sim = Simulation(config, 1)
    start_episode(sim, 0, seed, preset)
    window = round(10.0 / config.sim.dt_agent)
    errors: deque[np.ndarray] = deque(maxlen=window)

    def draw() -> np.ndarray:
        t = float(sim.time[0])
        return renderer.frame(
            sim.plant.joint_positions()[0], sim.motions[0](t),
            sim.target[0], np.array(errors).reshape(-1, 2), t,
        )  # fmt: skip

    yield draw()
    for k in range(1, n_steps + 1):
        log = sim.run()
        errors.append(log[0, -1, core.LOG.E : core.LOG.E + 2])
        if k % every == 0:
            yield draw()


class DeltaPalette:
    """RGB frames to palette images for a small GIF: one palette of ``colors`` - 1 entries
    from the first frame, no dithering, and in every later frame the pixels that did not
    change set to the last index, which is transparent (drawn over the previous frame)."""

    def __init__(self, colors: int) -> None:
        self.transparent = colors - 1
        self._palette: Image.Image | None = None
        self._previous: np.ndarray | None = None

    def __call__(self, frame: np.ndarray) -> Image.Image:
        image = Image.fromarray(frame)
        if self._palette is None:
            self._palette = image.quantize(self.transparent, method=Image.Quantize.FASTOCTREE)
        index = np.asarray(image.quantize(palette=self._palette, dither=Image.Dither.NONE))
        delta = index.copy()
        if self._previous is not None:
            delta[index == self._previous] = self.transparent
        self._previous = index
        out = Image.fromarray(delta, mode="P")
        out.putpalette([*self._palette.getpalette()[: 3 * self.transparent], 255, 0, 255])
        return out


def save_gif(path: Path, images: list[Image.Image], transparent: int, frame_ms: float) -> None:
    """``images`` of :class:`DeltaPalette` as a looping GIF at ``frame_ms`` per frame,
    atomically."""

    def write(tmp: str) -> None:
        images[0].save(
            tmp, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms,
            loop=0, optimize=False, disposal=1, transparency=transparent,
        )  # fmt: skip

    write_atomic(path, write)


def main(argv: list[str] | None = None) -> int:
    """Command line entry point (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="moderate", choices=["calm", "moderate", "rough"])
    parser.add_argument("--seed", type=int, default=0, help="episode (wave and sensor) seed")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--fps", type=float, default=25.0, help="GIF frames per simulated s")
    parser.add_argument(
        "--out", type=Path, default=OUT, help=f"folder for episode.gif, episode_frame.png ({OUT})"
    )
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--colors", type=int, default=64, help="GIF palette size, 2..256")
    args = parser.parse_args(argv)

    config = load_config()
    dt = config.sim.dt_agent
    every = max(1, round(1.0 / (args.fps * dt)))
    n_steps = round(args.duration / dt)
    renderer = Renderer(config, args.width, args.height)
    encode = DeltaPalette(args.colors)
    images: list[Image.Image] = []
    try:
        stream = frames(config, args.preset, args.seed, n_steps, every, renderer)
        for frame in tqdm(stream, total=n_steps // every + 1, unit="frame"):
            images.append(encode(frame))
    finally:
        renderer.close()
    gif, png = args.out / "episode.gif", args.out / "episode_frame.png"
    save_gif(gif, images, encode.transparent, every * dt * 1000.0)
    print(f"{gif}: {len(images)} frames, {gif.stat().st_size / 1e6:.2f} MB")
    final = Image.fromarray(frame)
    write_atomic(png, lambda tmp: final.save(tmp, format="PNG"))
    print(f"{png}: frame at t = {args.duration:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
