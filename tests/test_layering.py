"""What may import what (docs/design.md, "Architecture"), read from the modules' own imports."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import heave_gym

PACKAGE = Path(heave_gym.__file__).resolve().parent
#: compiled code and what it may lean on: itself, the parameter file and the base-motion tables
COMPILED_MAY_IMPORT = {"_jit", "layout", "kinematics", "dynamics", "hydraulics", "sensors",
                       "faults", "controllers", "controller", "enhanced", "supervisor", "core",
                       "task", "config", "waves"}  # fmt: skip
TOOLS = {"metrics", "evaluation", "results", "executors", "benchmark", "fault_matrix", "rl",
         "sensitivity", "plots", "io", "cli"}  # fmt: skip
ROOT = PACKAGE.parent
BELOW_TOOLS = {"env", "vector", "sb3", "render", "plant", "simulation", "batch", "randomize"}


def _files(module: str) -> list[Path]:
    """The source files of a module or subpackage of heave_gym."""
    single = PACKAGE / f"{module}.py"
    return [single] if single.exists() else sorted((PACKAGE / module).glob("*.py"))


def _imports(module: str) -> set[str]:
    """The heave_gym modules (or subpackages) that ``module`` imports, at any depth."""
    found: set[str] = set()
    for path in _files(module):
        found |= _imports_of(path)
    return found - {module}


def _imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            parts = node.module.split(".")
            if parts[0] == "heave_gym":
                if len(parts) > 1:
                    found.add(parts[1])
                else:  # from heave_gym import core, controller as ctl
                    found |= {a.name for a in node.names if _files(a.name)}
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names
                      if a.name.startswith("heave_gym.")}  # fmt: skip
    return found


def _compiled() -> set[str]:
    marker = re.compile(r"^@(kernel|tick|entry|entry_parallel|njit|intrinsic|compiled)\b", re.M)
    return {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in PACKAGE.rglob("*.py")
            if marker.search(p.read_text(encoding="utf-8"))}  # fmt: skip


def test_the_compiled_modules_are_the_ones_named() -> None:
    compiled = _compiled()
    assert compiled <= COMPILED_MAY_IMPORT and {"core", "controller", "hydraulics"} <= compiled


def test_compiled_code_imports_no_env_cli_or_rl_module() -> None:
    for module in sorted(_compiled() | {"_jit"}):
        extra = _imports(module) - COMPILED_MAY_IMPORT
        assert not extra, f"{module}.py imports {sorted(extra)}"


def test_nothing_below_the_tools_imports_a_tool() -> None:
    for module in sorted(BELOW_TOOLS | _compiled() | {"config", "layout", "waves"}):
        tools = _imports(module) & TOOLS
        assert not tools, f"{module}.py imports the tools {sorted(tools)}"


def test_importing_the_package_its_envs_and_commands_loads_no_rl_framework_nor_ray() -> None:
    code = ("import sys, gymnasium as gym, heave_gym, heave_gym.env, heave_gym.vector, "
            "heave_gym.cli, heave_gym.benchmark, heave_gym.executors; "
            "gym.make('HeaveComp-v0'); rl = ('torch', 'stable_baselines3', 'ray'); "
            "print(sorted(m for m in rl if m in sys.modules))")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=True)  # fmt: skip
    assert done.stdout.strip() == "[]"


def _calls(path: Path) -> set[str]:
    """Names of the functions ``path`` calls (``f(...)`` and ``module.f(...)``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            names.add(f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", ""))
    return names


def test_one_evaluation_path() -> None:
    """The benchmark, the gain search and the agents' evaluation all run their episodes
    through heave_gym.evaluation.evaluate; nothing else steps an evaluation, and the agents
    do not borrow from the benchmark."""
    import heave_gym.evaluation as ev

    public = {n for n in dir(ev) if callable(getattr(ev, n)) and not n.startswith("_")}
    assert {"rollout", "evaluate_policy"}.isdisjoint(public)
    callers = (PACKAGE / "benchmark.py", PACKAGE / "rl" / "evaluation.py",
               PACKAGE / "rl" / "training.py", ROOT / "scripts" / "tune_controller.py")  # fmt: skip
    for path in callers:
        assert "evaluate" in _calls(path), f"{path.name} does not call evaluation.evaluate"
    assert "benchmark" not in _imports("rl")


def _entry_points() -> dict[str, ast.FunctionDef]:
    """The compiled entry points (``@entry``, ``@entry_parallel``) of the package, by name."""
    found = {}
    for path in sorted(p for module in _compiled() for p in _files(module)):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and any(
                getattr(d, "id", "") in ("entry", "entry_parallel") for d in node.decorator_list
            ):
                found[f"{path.stem}.{node.name}"] = node
    return found


def test_entry_points_take_bundles_of_at_most_six_arguments() -> None:
    entries = _entry_points()
    assert "core.advance_closed_loop" in entries and "task._finish" in entries
    for name, node in entries.items():
        n = len(node.args.args)
        assert n <= 6, f"{name} takes {n} arguments: bundle them (heave_gym._jit)"


def test_serial_and_parallel_entry_points_share_one_argument_list() -> None:
    entries = _entry_points()
    pairs = [(n, n + "_parallel") for n in entries if n + "_parallel" in entries]
    assert pairs
    for serial, parallel in pairs:
        a, b = entries[serial].args, entries[parallel].args
        assert ast.dump(a) == ast.dump(b), f"{serial} and {parallel} differ in their arguments"
