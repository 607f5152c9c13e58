"""Option helpers shared by the commands: option types, the common sweep and environment
options, output-folder and parameter checks, the progress bar, the recorded command line."""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import yaml

from heave_gym.config import Config, load_config
from heave_gym.evaluation import MAX_SEEDS, episode_steps

if TYPE_CHECKING:
    from heave_gym.executors import Local, RayTasks

__all__ = ["OneLineParser", "UsageError", "assignment"]


class UsageError(Exception):
    """A bad option value found after parsing (it needs the configuration): one line, exit 2."""


def plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def require(extra: str, *modules: str, why: str = "") -> None:
    """UsageError naming the extra to install when one of ``modules`` is missing."""
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise UsageError(
            f"{', '.join(missing)} not installed{why}: pip install 'heave-gym[{extra}]' "
            f"(from a checkout: pip install -e '.[{extra}]')"
        )


def checked_steps(config: Config, duration: float | None) -> None:
    """UsageError naming --duration when it leaves nothing after the ramp-in."""
    try:
        episode_steps(config, duration)
    except ValueError as exc:
        raise UsageError(f"argument --duration: {str(exc).removeprefix('duration: ')}") from None


def positive_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text!r}")
    return value


def with_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", type=Path, default=None, help="parameter file (YAML) over the defaults"
    )


class OneLineParser(argparse.ArgumentParser):
    """Bad options give one line naming the option (and exit status 2), not the usage."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def name_list(choices: Sequence[str], what: str) -> Callable[[str], list[str]]:
    def parse(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",") if n.strip()]
        bad = [n for n in names if n not in choices]
        if bad or not names:
            raise argparse.ArgumentTypeError(
                f"{', '.join(bad) or 'nothing'} not among the {what}: {', '.join(choices)}"
            )
        return list(dict.fromkeys(names))

    return parse


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def seed_count(text: str) -> int:
    value = positive_int(text)
    if value > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"expected 1..{MAX_SEEDS} seeds (one split), got {text!r}")
    return value


def floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) and v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated positive numbers, got {text!r}")
    return values


def assignment(text: str) -> tuple[str, object]:
    """KEY=VALUE (the value YAML) as (key, value): the ``--set`` option of commands and scripts."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key.strip(), yaml.safe_load(value)
    except (yaml.YAMLError, RecursionError):
        raise argparse.ArgumentTypeError(f"{text!r}: the value is not valid YAML") from None


def writable(out: Path) -> None:
    """UsageError naming --out unless ``out`` is (or can be made) a folder we can write in:
    checked before any work, so no sweep is computed only to be thrown away."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise UsageError(f"argument --out: {out} is not a folder we can write in "
                         f"({exc.strerror or exc})") from None  # fmt: skip


def seeds_and_duration(p: argparse.ArgumentParser, seeds: int,
                       duration: float | None = None) -> None:  # fmt: skip
    """``--seeds`` (held-out, the test split) and ``--duration``, for every evaluating command."""
    p.add_argument(
        "--seeds",
        type=seed_count,
        default=seeds,
        help=f"number of held-out wave seeds (the test split 0..N-1; default {seeds})",
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        default=duration,
        help="episode length in s (default: "
        + (f"{duration:g} s)" if duration else "sim.episode_duration)"),
    )


def set_option(p: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE``, repeatable: parameter overrides (``args.overrides``)."""
    p.add_argument(
        "--set",
        dest="overrides",
        type=assignment,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="parameter override, repeatable (e.g. --set hydraulics.supply_pressure=1.2e7)",
    )


def sweep_options(p: argparse.ArgumentParser, seeds: int, out: str,
                  duration: float | None = None) -> None:  # fmt: skip
    seeds_and_duration(p, seeds, duration)
    set_option(p)
    p.add_argument(
        "--workers",
        type=positive_int,
        default=os.cpu_count() or 1,
        help="worker processes (default: one per CPU); results do not depend on it",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path(out),
        help=f"output folder (default {out}); finished runs are kept and resumed",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    executor_options(p)
    with_config(p)  # fmt: skip


def executor_options(p: argparse.ArgumentParser) -> None:
    """``--executor`` and ``--address``: where the runs go (:mod:`heave_gym.executors`)."""
    p.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="local (default): worker processes on this machine; ray: Ray tasks on a cluster "
        "(the ray extra); the numbers are the same",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --executor ray: the cluster to join, e.g. HEAD:6379 (default $RAY_ADDRESS; "
        "neither: a Ray on this machine, started for the command)",
    )


def executor_of(args: argparse.Namespace) -> Local | RayTasks:
    """The executor the options ask for (UsageError for --address without Ray, or no Ray)."""
    from heave_gym.executors import Local, RayTasks

    if args.executor == "local":
        if args.address:
            raise UsageError("argument --address: joins a Ray cluster; give --executor ray too")
        return Local(getattr(args, "workers", 1))
    require("ray", "ray", why=" (--executor ray)")
    address = args.address or os.environ.get("RAY_ADDRESS")
    if address:
        from heave_gym.executors import check_address

        try:
            check_address(address)
        except ValueError as exc:
            where = "--address" if args.address else "RAY_ADDRESS"
            raise UsageError(f"argument {where}: {exc}") from None
    return RayTasks(address=args.address, num_cpus=getattr(args, "workers", None))


def executor_report(executor: Local | RayTasks) -> None:
    """After a Ray sweep: its tasks, nodes and compilations, one line on stderr."""
    if executor.remote and executor.stats:
        print(executor.summary(), file=sys.stderr)


def checked_overrides(args: argparse.Namespace) -> tuple[Config, dict[str, object]]:
    overrides = dict(args.overrides)
    config = load_config(args.config, overrides=overrides or None)
    checked_steps(config, args.duration)
    writable(args.out)
    return config, overrides


def compile_first(
    executor: Local | RayTasks, controllers: Sequence[str] = (), faults: bool = False
) -> None:
    """Compile what a sweep's runs call, in this process, before its bar starts: the closed
    loop's entry points (with the notice, :func:`heave_gym._jit.compile_notice`; with
    ``faults``, their versions with the fault hooks too) and the ``controllers``' steps, when
    the cache lacks them and the runs are on this machine (:class:`~heave_gym.executors.Local`).
    The bar's clock then starts with the runs, and the workers load what this process wrote
    instead of each compiling it."""
    from heave_gym._jit import ENV_ENTRIES, compile_notice, kernels_cached
    from heave_gym.controllers import resolve
    from heave_gym.executors import warm_kernels

    compile_notice(*ENV_ENTRIES)
    if faults:
        compile_notice(*ENV_ENTRIES, hooks=True)
    if executor.remote:
        return
    if not kernels_cached() or (faults and not kernels_cached(hooks=True)):
        warm_kernels(faults)
    for name in controllers:
        resolve(name).controller.handle()


def progress_bar(
    args: argparse.Namespace, label: str
) -> tuple[Callable[[int, int], None], Callable[[], None]]:
    """A bar of runs, opened at the first update (when the total is known)."""
    from tqdm import tqdm

    bars: list[tqdm] = []

    def update(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, unit="run", desc=label, disable=args.no_progress,
                             file=sys.stderr))  # fmt: skip
        bars[0].n = done
        bars[0].refresh()

    def close() -> None:
        for bar in bars:
            bar.close()

    return update, close


#: options that change how a sweep runs or shows, not its numbers (left out of "command")
_PRESENTATION = {"--no-progress": 0, "--no-plots": 0, "--workers": 1, "--executor": 1,
                 "--address": 1}


def recorded_command(argv: Sequence[str]) -> str:
    """The command line as it determines the results: ``heave-gym`` and ``argv`` without the
    presentation options, so the same results record the same command."""
    words, skip = ["heave-gym"], 0
    for word in argv:
        name = word.split("=", 1)[0]
        if skip:
            skip -= 1
        elif name in _PRESENTATION:
            skip = _PRESENTATION[name] if "=" not in word else 0
        else:
            words.append(word)
    return " ".join(words)


def env_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--residual-mode",
        choices=["valve", "joint_velocity", "task_velocity"],
        default=None,
        help="where the action enters (default: env.residual_mode)",
    )
    p.add_argument(
        "--pure",
        action="store_true",
        help="pure RL: classical=False, the action is the whole command",
    )
    p.add_argument(
        "--randomize",
        choices=["on", "off", "plausible"],
        default=None,
        help="domain randomisation: on (the env.randomize box), off, or plausible (every "
        "plant leaf drawn from its plausible range) (train default on; evaluate default as "
        "trained)",
    )
    p.add_argument(
        "--controller",
        type=controller_name,
        default=None,
        help="the controller under the residual: a name (default classical) or an import "
        "path module:Controller (evaluate: default as trained)",
    )


def controller_name(text: str) -> str:
    """A controller name or import path that resolves (argparse's error names it)."""
    from heave_gym.config import ConfigError
    from heave_gym.controllers import resolve

    try:
        resolve(text.strip())
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text.strip()


def controller_list(text: str) -> list[str]:
    """Comma-separated controller names or import paths, each resolving."""
    names = [controller_name(n) for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("no controller named")
    return list(dict.fromkeys(names))


def trust_option(p: argparse.ArgumentParser) -> None:
    """``--trust-model``: load a model zip's pickled objects in full (by default only the
    policy's weights are read, so a crafted file cannot run code)."""
    p.add_argument("--trust-model", action="store_true",
                   help="load the model zips in full with stable-baselines3, unpickling "
                   "their objects (which can run code: only for files you trust); by default "
                   "only the policy's weights are read, into a policy rebuilt from model.json")
