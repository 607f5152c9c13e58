"""The parameter file machinery: schema from the default file, errors that name the key."""

import copy
import math
import pickle

import pytest
import yaml

from heave_gym import Config, ConfigError, default_config_path, load_config


def _leaves(node, path=""):
    for key, child in node.items():
        sub = f"{path}.{key}" if path else key
        if isinstance(child, dict) and "value" in child:
            yield sub, child
        else:
            yield from _leaves(child, sub)


def test_every_default_leaf_has_unit_and_source():
    raw = yaml.safe_load(default_config_path().read_text())
    leaves = list(_leaves(raw))
    assert leaves
    for path, leaf in leaves:
        assert str(leaf.get("unit", "")).strip(), path
        source = str(leaf.get("source", "")).strip()
        kinds = ("paper", "assumed", "derived", "tuned", "calibrated")
        assert source.startswith(kinds), (path, source)


def test_default_loads_and_access_paths_agree():
    cfg = load_config()
    assert isinstance(cfg, Config)
    assert cfg.sim.dt_phys == cfg["sim.dt_phys"] == cfg["sim"]["dt_phys"]
    assert cfg.unit("sim.dt_phys") == "s"
    assert cfg.sim.unit("dt_phys") == "s"
    assert "sim.dt_phys" in cfg.flat()


def test_overrides_dotted_and_nested_are_equal():
    a = load_config(overrides={"sim.episode_duration": 12})
    b = load_config(overrides={"sim": {"episode_duration": 12.0}})
    assert a.sim.episode_duration == b.sim.episode_duration == 12.0
    assert isinstance(a.sim.episode_duration, float)
    assert load_config().replace({"sim.episode_duration": 5.0}).sim.episode_duration == 5.0


def test_user_file_partial_plain_and_leaf_forms(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("sim:\n  episode_duration: 7.5\n  dt_agent: {value: 0.04, unit: s, source: x}\n")
    cfg = load_config(f)
    assert cfg.sim.episode_duration == 7.5 and cfg.sim.dt_agent == 0.04
    assert cfg.sim.dt_phys == load_config().sim.dt_phys


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ({"sim.dt_phs": 1.0}, "sim.dt_phs: unknown key"),
        ({"simulation": {}}, "simulation: unknown key"),
        ({"sim.dt_phys": "fast"}, "sim.dt_phys: expected a number"),
        ({"sim.dt_phys": True}, "sim.dt_phys: expected a number"),
        ({"sim.dt_phys": math.nan}, "sim.dt_phys: value must be finite"),
        ({"sim.dt_phys": math.inf}, "sim.dt_phys: value must be finite"),
        ({"sim.dt_phys": -1.0}, "sim.dt_phys: -1.0 out of range"),
        ({"sim.dt_phys": 1.0}, "sim.dt_phys: 1.0 out of range"),
        ({"sim": 3}, "sim: expected a mapping"),
        ({"sim.dt_ctrl": 1.1e-3}, "sim.dt_ctrl = 0.0011 s must be an integer multiple"),
        ({"sim.dt_agent": 0.0205}, "sim.dt_agent = 0.0205 s must be an integer multiple"),
        ({"sim.dt_phys": 1e-4, "sim.dt_min": 5e-4}, "sim.dt_min = 0.0005 s must not exceed"),
        ({"sim.stepping": "rk4"}, "sim.stepping"),
    ],
)
def test_bad_overrides_name_the_key(override, needle):
    with pytest.raises(
        ConfigError,
    ) as info:
        load_config(overrides=override)
    assert needle in str(info.value)


def test_bad_files_name_the_file(tmp_path):
    missing = tmp_path / "none.yaml"
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(missing)
    broken = tmp_path / "broken.yaml"
    broken.write_text("sim: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(broken)
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("sim:\n  dt_phys2: 1.0\n")
    with pytest.raises(ConfigError, match=r"unknown.yaml: sim.dt_phys2: unknown key"):
        load_config(unknown)


def test_config_is_read_only():
    cfg = load_config()
    with pytest.raises(TypeError):
        cfg["sim"] = 1  # type: ignore[index]
    with pytest.raises(AttributeError):
        cfg.sim.dt_phys = 1.0


def test_config_survives_copy_and_pickle():
    cfg = load_config(overrides={"sim.dt_agent": 0.04})
    for twin in (copy.deepcopy(cfg), pickle.loads(pickle.dumps(cfg))):
        assert twin["sim.dt_agent"] == 0.04
        assert twin.to_dict() == cfg.to_dict()
        assert twin.unit("sim.dt_agent") == cfg.unit("sim.dt_agent") == "s"
    with pytest.raises(AttributeError):
        _ = cfg._not_a_parameter
