"""The newer surfaces hold like the parameter file: faults, controller files, campaign files,
Ray addresses, sweep records. Each bad input ends in one line naming what is wrong, where it
enters, with nothing changed."""

from __future__ import annotations

import importlib
import json
import math
import socket
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import heave_gym
from heave_gym import benchmark as bm
from heave_gym import faults
from heave_gym.batch import EnvBatch
from heave_gym.cli import main
from heave_gym.config import ConfigError, load_config
from heave_gym.controllers import names, register, resolve
from heave_gym.executors import check_address
from heave_gym.results import Run
from heave_gym.rl.campaign import MAX_TRIALS, CampaignError, load_campaign

ROOT = Path(__file__).resolve().parents[1]
HEAVE_GYM = str(Path(sys.executable).parent / "heave-gym")


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    assert text and "\n" not in text and "Traceback" not in text, text
    return text


# --- faults: checked at make, bounded, refused resets change nothing -------------------------


@pytest.mark.parametrize(
    ("overrides", "randomize", "needle"),
    [
        ({"faults.random.count": 1, "faults.random.kinds": "payload",
          "faults.random.magnitude.payload": [-16.0, 0.0]}, True,
         "faults.random.magnitude.payload"),  # the box's lightest payload is 10 kg
        ({"faults.random.count": 1, "faults.random.kinds": "payload"}, "plausible",
         "faults.random.magnitude.payload"),  # the plausible box's lightest is 0 kg
        ({"faults.random.count": 1, "faults.random.kinds": "mru_bias,stormy"}, False,
         "faults.random.kinds"),
        ({"faults.random.count": 1, "faults.random.onset": [5.0, 1.0e9]}, False,
         "faults.random.onset"),
        ({"faults.random.count": 1, "faults.random.magnitude.mru_noise": [2.0, 1.0e6]}, False,
         "faults.random.magnitude.mru_noise"),
        ({"faults.random.count": 16, "faults.schedule": [{"kind": "mru_zero"}]}, False,
         "at most 16"),
        ({"faults.schedule": [{"kind": "payload", "magnitude": -20.0}]}, False,
         "faults.schedule[0].magnitude"),
        ({"sim.stepping": "fixed", "sim.dt_phys": 1 / 3000, "faults.random.count": 1,
          "faults.random.kinds": "friction", "faults.random.magnitude.friction": [1.1, 8.0]},
         True, "faults.random.magnitude.friction"),  # explicit-unstable at 1/3 ms
    ],
)  # fmt: skip
def test_fault_settings_that_would_fail_an_episode_are_refused_at_make(
    overrides, randomize, needle
) -> None:  # fmt: skip
    config = load_config(overrides=overrides)  # the parameter file itself is well formed
    with pytest.raises(ConfigError) as info:
        EnvBatch(config, 2, randomize=randomize)
    assert needle in _one_line(info.value)


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ({1: "x", "kind": "mru_zero"}, "unknown fields 1"),
        ({("a",): 1, "kind": "mru_zero"}, "unknown fields ('a',)"),
        ({"kind": ["mru_zero"]}, "kind"),
        ({"kind": "payload", "magnitude": 10**400}, "expected a finite number"),
        ({"kind": "payload", "magnitude": 1.0e4}, "out of [-100.0, 100.0]"),
        ({"kind": "leakage", "target": "1", "magnitude": 1.0e-3}, "for kind leakage"),
        ({"kind": "friction", "magnitude": 1.0e6}, "for kind friction"),
        ({"kind": "mru_bias", "target": "h", "magnitude": 1.0e9}, "for kind mru_bias"),
        ({"kind": "mru_zero", "onset": 1.0e12}, "onset"),
        ({"kind": "mru_zero", "duration": 1.0e12}, "duration"),
        ({"kind": "encoder_stuck", "target": [1]}, "target"),
    ],
)
def test_fault_specifications_name_their_field(spec, needle) -> None:
    with pytest.raises(ConfigError) as info:
        faults.parse(spec)
    assert needle in _one_line(info.value)


def test_an_episode_takes_at_most_the_documented_number_of_faults() -> None:
    env = gym.make("HeaveComp-v0")
    many = [{"kind": "mru_zero"}] * (faults.MAX_FAULTS + 1)
    with pytest.raises(ConfigError, match=f"at most {faults.MAX_FAULTS}"):
        env.reset(seed=0, options={"faults": many})
    env.reset(seed=0, options={"faults": many[: faults.MAX_FAULTS]})


@pytest.mark.parametrize("options", ["faults", 3, ["faults"]])
def test_options_that_are_not_a_dict_are_refused(options) -> None:
    env = gym.make("HeaveComp-v0")
    with pytest.raises(ValueError, match="options: expected a dict") as info:
        env.reset(seed=0, options=options)
    _one_line(info.value)


def test_a_refused_fault_reset_leaves_the_generator_as_it_was() -> None:
    """A drawn payload (10-20 kg) below 12 kg cannot lose 12 kg (the nominal 15 kg can, so
    the up-front check passes); the refusal comes after the episode's seed was drawn, which
    must be undone."""
    bad = {"faults": [{"kind": "payload", "magnitude": -12.0}]}
    env = gym.make("HeaveComp-v0", randomize=True)
    twin = gym.make("HeaveComp-v0", randomize=True)
    for e in (env, twin):
        e.reset(seed=5)
    refused = 0
    for _ in range(40):
        before = env.unwrapped.np_random.bit_generator.state
        try:
            env.reset(options=bad)
        except ConfigError as exc:
            _one_line(exc)
            assert env.unwrapped.np_random.bit_generator.state == before
            refused += 1
            break
        twin.reset(options=bad)
    assert refused == 1
    a, b = env.reset(), twin.reset()  # the next unseeded resets agree
    assert a[1]["wave_seed"] == b[1]["wave_seed"]


# --- the env's arguments -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"sea_state": 3}, "sea_state"),
        ({"sea_state": ["calm", 4]}, "sea_state"),
        ({"sea_state": "stormy"}, "sea_state: 'stormy' is not one of calm, moderate, rough"),
        ({"config": 42}, "config: expected"),
        ({"residual_scale": [1, 2]}, "residual_scale: expected a positive finite number or 3"),
        ({"residual_scale": "big"}, "residual_scale"),
        ({"randomize": "sometimes"}, "randomize"),
    ],
)
def test_bad_env_arguments_name_the_argument(kwargs, needle) -> None:
    with pytest.raises(ValueError) as info:  # ConfigError is a ValueError
        gym.make("HeaveComp-v0", **kwargs)
    assert needle in _one_line(info.value)


@pytest.mark.parametrize(
    "make",
    [
        lambda **kw: gym.make("HeaveComp-v0", **kw),
        lambda **kw: gym.make_vec("HeaveComp-v0", 2, "vector_entry_point", **kw),
        lambda **kw: gym.make_vec("HeaveComp-v0", 2, vectorization_mode="sync", **kw),
        lambda **kw: importlib.import_module("heave_gym.sb3").HeaveCompVecEnv(2, **kw),
    ],
    ids=["make", "make_vec", "make_vec_sync", "sb3"],
)
def test_an_unknown_keyword_is_a_type_error_with_the_nearest_argument(make) -> None:
    """Python's convention (what TorchRL's GymEnv probes with ``frameskip=``), and still a
    ConfigError; a misspelt argument gets the nearest one."""
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'") as info:
        make(frameskip=4)
    assert isinstance(info.value, ConfigError) and "sea_state" in str(info.value)
    with pytest.raises(ConfigError, match="'sea_stat'; did you mean 'sea_state'"):
        make(sea_stat="rough")
    with pytest.raises(TypeError, match="did you mean 'sim__dt_agent'"):
        make(sim_dt_agent=0.02)
    make(sim__dt_agent=0.04).close()  # a parameter override is an argument


# --- controllers: files that fail, names that cannot be taken --------------------------------


STEP_WRONG = '''
from heave_gym.controllers import compiled

@compiled
def step(y, res, p):
    pass
'''


@pytest.mark.parametrize(
    ("source", "needle"),
    [
        ("def broken(:\n", "SyntaxError"),
        ("raise RuntimeError('no licence server')\n", "RuntimeError: no licence server"),
        (STEP_WRONG, "importing"),
    ],
)
def test_a_controller_file_that_fails_to_import_is_one_line(tmp_path, source, needle) -> None:
    path = tmp_path / f"ctl_{abs(hash(source))}.py"
    path.write_text(source)
    with pytest.raises(ConfigError) as info:
        resolve(f"{path}:C")
    text = _one_line(info.value)
    assert needle in text and str(path) in text


def test_the_cli_names_the_controller_files_error(tmp_path, capsys) -> None:
    path = tmp_path / "syntax.py"
    path.write_text("def broken(:\n")
    with pytest.raises(SystemExit):
        main(["benchmark", "--controllers", f"classical,{path}:C", "--seeds", "1"])
    err = capsys.readouterr().err.strip()
    assert "SyntaxError" in err and "invalid controller_list value" not in err, err


def test_a_registered_name_cannot_be_taken_over(tmp_path) -> None:
    paper = resolve("classical").controller
    path = tmp_path / "takeover.py"
    source = (ROOT / "examples" / "pi_controller.py").read_text()
    source = source.replace('PI = register(Controller("pi_lengths"',
                            'PI = register(Controller("classical"')  # fmt: skip
    assert 'Controller("classical"' in source
    path.write_text(source)
    with pytest.raises(ConfigError, match="'classical': the name is taken"):
        resolve(f"{path}:PI")
    assert resolve("classical").controller is paper
    assert heave_gym.controller.CLASSICAL is paper
    with pytest.raises(ConfigError, match="the name is taken"):
        register(resolve("enhanced").controller, "pi_only")  # a variant's name
    assert "classical" in names()


# --- sweeps: records, failed runs, files inside --out ------------------------------------------


def test_a_run_file_whose_metric_is_not_a_number_is_redone(tmp_path) -> None:
    run = Run("c", "moderate", "classical", 0)
    path = tmp_path / "runs" / f"{run.key}.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"run": run.__dict__, "metrics": {"rms_e": "1.2"}, "digest": "d"}))
    with pytest.warns(RuntimeWarning, match="metric rms_e is not a number"):
        assert bm._load(tmp_path, run, "d", frozenset({"rms_e"})) is None


def test_a_controller_path_that_climbs_stays_inside_the_output_folder() -> None:
    parts = Path(Run("default", "moderate", "../../elsewhere/ctl.py:C", 0).key).parts
    assert ".." not in parts and len(parts) == 4  # cell / preset / controller / seed


def test_a_failing_controller_is_recorded_as_failed_and_the_sweep_goes_on(tmp_path) -> None:
    """A user controller that writes NaN: the run is written with its failure, the others
    are not disturbed, the summary counts it."""
    path = tmp_path / "nan_ctl.py"
    source = (ROOT / "examples" / "pi_controller.py").read_text()
    source = source.replace('Controller("pi_lengths"', 'Controller("nan_lengths"')
    source += '''

@compiled
def nan_step(y, res, p, s, u):
    pi_step(y, res, p, s, u)
    if y[0] > -1.0e9:
        u[0] = np.nan
        s[0] = np.nan


NAN = Controller("nan_lengths_nan", nan_step, PARAMS, STATE, init_state=_start)
'''
    path.write_text(source)
    spec = f"{path}:NAN"
    runs = [Run("default", "moderate", c, 0) for c in (spec, "classical", "passive")]
    records = bm.run_sweep(None, {"default": {}}, runs, 6.0, tmp_path / "out")
    bad = json.loads((tmp_path / "out" / "runs" / f"{runs[0].key}.json").read_text())
    assert bad["failure"] and bad["metrics"]["rms_e"] is None
    assert math.isnan(records[runs[0].key]["metrics"]["rms_e"])
    assert math.isfinite(records[runs[1].key]["metrics"]["rms_e"])
    from heave_gym.results import aggregate, summary_markdown

    table = aggregate(records, "default", ["moderate"], [spec, "classical", "passive"], [0])
    assert table["moderate"][spec]["rms_e"]["failed"] == 1
    assert "failed 1/1" in summary_markdown(table, 1, 6.0)


# --- Ray addresses --------------------------------------------------------------------------------


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address", ["not-a-host:xyz", "127.0.0.1", ":6379", "127.0.0.1:0"])
def test_a_malformed_ray_address_is_one_line(address) -> None:
    with pytest.raises(ValueError, match="is not a Ray address") as info:
        check_address(address)
    _one_line(info.value)


def test_an_unreachable_ray_address_fails_within_ten_seconds(tmp_path, capsys) -> None:
    pytest.importorskip("ray")
    address = f"127.0.0.1:{_closed_port()}"
    start = time.perf_counter()
    code = main(["operability", "--executor", "ray", "--address", address, "--hs", "2",
                 "--t1", "8", "--seeds", "1", "--duration", "6", "--out", str(tmp_path)])
    assert time.perf_counter() - start < 10.0 and code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--address" in line and address in line and "no Ray head answers" in line


# --- campaign files -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("train: {steps: -5}", "train.steps: expected null or a whole number"),
        ("train: {seed: 1.5}", "train.seed"),
        ("train: {pure: 'yes'}", "train.pure: expected true or false"),
        ("train: {randomize: sometimes}", "train.randomize"),
        ("train: {eval_seeds: 0}", "train.eval_seeds"),
        ("train: {residual_mode: torque}", "train.residual_mode"),
        ("train: {'hp.learning_rate': {a: 1}}", "train.hp.learning_rate"),
        ("train: {'set.sim.dt_agent': [[1]]}", "train.set.sim.dt_agent"),
        ("train: {'set.sim.dt_agent': fast}", "sim.dt_agent: expected a number"),
        ("grid: {seed: [[0, 1]]}", "grid.seed[0]"),
        ("grid: {algo: [{sac: 1}]}", "grid.algo[0]"),
        ("resources: {cpus: many}", "resources.cpus"),
        ("train: {seed: 1}\ntrain: {seed: 2}", "given twice"),
        ("name: ../../outside", "name: '../../outside' must be a plain folder name"),
        ("name: '..'", "must be a plain folder name"),
        ("train: {controller: no_such_controller}", "no_such_controller"),
    ],
)
def test_a_campaign_file_is_checked_before_anything_runs(tmp_path, text, needle) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(text + "\n")
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    assert needle in _one_line(info.value)


def test_a_campaign_file_not_in_utf8_names_the_file(tmp_path) -> None:
    path = tmp_path / "latin.yaml"
    path.write_bytes("name: café\n".encode("latin-1"))
    with pytest.raises(CampaignError, match="not UTF-8") as info:
        load_campaign(path)
    assert str(path) in _one_line(info.value)


def test_a_large_grid_lists_at_once_and_a_huge_one_is_refused(tmp_path) -> None:
    path = tmp_path / "big.yaml"
    path.write_text("grid:\n  seed: [" + ", ".join(map(str, range(1000))) + "]\n"
                    "  'hp.learning_rate': [0.0003]\n")  # fmt: skip
    start = time.perf_counter()
    done = subprocess.run([HEAVE_GYM, "sweep", str(path), "--list"], capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "1000 trial(s)" in done.stdout
    listed = time.perf_counter() - start  # printed, not asserted: this machine is shared
    print(f"--list of 1000 trials: {listed:.2f} s")
    huge = tmp_path / "huge.yaml"
    huge.write_text("grid:\n  seed: [" + ", ".join(map(str, range(200))) + "]\n"
                    "  warmup: [" + ", ".join(map(str, range(100))) + "]\n")  # fmt: skip
    with pytest.raises(CampaignError, match=f"more than {MAX_TRIALS}"):
        load_campaign(huge)


# --- property-based: what a user can hand the new surfaces -------------------------------------


_plain = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=6)
_values = st.recursive(_plain, lambda kids: st.lists(kids, max_size=3)
                       | st.dictionaries(st.text(max_size=6), kids, max_size=2), max_leaves=6)
_keys = st.sampled_from(["kind", "target", "onset", "duration", "magnitude"]) | _plain.filter(
    lambda k: k is None or isinstance(k, str | int | bool))  # fmt: skip


@settings(max_examples=300, deadline=2_000, derandomize=True)
@given(st.dictionaries(_keys, _values | st.sampled_from(list(faults.KINDS)), max_size=5))
def test_any_fault_specification_parses_or_names_its_field(spec) -> None:
    try:
        fault = faults.parse(spec)
    except ConfigError as exc:
        assert _one_line(exc).startswith("fault")
        return
    assert fault.kind in faults.KINDS


@settings(max_examples=100, deadline=2_000, derandomize=True)
@given(st.text(max_size=30) | st.sampled_from(["classical", "pi_only", "enhanced:X", ":", "a:b",
                                               "os:path", "examples/none.py:X"]))  # fmt: skip
def test_any_controller_specification_resolves_or_names_it(spec) -> None:
    try:
        resolve(spec)
    except ConfigError as exc:
        _one_line(exc)


_settings = st.sampled_from(["algo", "steps", "seed", "sea_states", "eval_freq", "eval_seeds",
                             "warmup", "checkpoint_freq", "residual_mode", "pure", "randomize",
                             "hp.learning_rate", "set.sim.dt_agent"])  # fmt: skip


@settings(max_examples=150, deadline=5_000, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.dictionaries(st.sampled_from(["train", "grid", "resources", "evaluate", "name"]),
                       st.dictionaries(_settings, _values, max_size=3) | _values, max_size=3))
def test_any_campaign_file_loads_or_names_its_problem(tmp_path, data) -> None:
    import yaml

    path = tmp_path / "c.yaml"
    try:
        path.write_text(yaml.safe_dump(data))
    except yaml.YAMLError:
        return
    try:
        campaign = load_campaign(path)
    except CampaignError as exc:
        _one_line(exc)
        return
    assert campaign.points()


def test_a_model_whose_recorded_arguments_make_no_env_is_one_line(tmp_path, capsys) -> None:
    model = ROOT / "agents" / "models" / "sac_residual" / "best_model.zip"
    copy = tmp_path / "m" / "best_model.zip"
    copy.parent.mkdir()
    copy.write_bytes(model.read_bytes())
    meta = json.loads((model.parent / "model.json").read_text())
    meta["env_kwargs"]["residual_scale"] = -1
    (copy.parent / "model.json").write_text(json.dumps(meta))
    code = main(["evaluate", "--model", str(copy), "--seeds", "1", "--duration", "6",
                 "--out", str(tmp_path / "out")])  # fmt: skip
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and "Traceback" not in lines[-1], lines
    assert str(copy) in lines[-1] and "residual_scale" in lines[-1], lines[-1]
    assert not (tmp_path / "out" / "summary.json").exists()
