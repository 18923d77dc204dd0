from pathlib import Path

import pytest

from aerotact.config import Config, ConfigError, build_config, load_config, save_config

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_default_config_equals_code_defaults():
    assert load_config(ROOT / "configs" / "default.yaml") == Config()


def test_yaml_round_trip(tmp_path):
    cfg = Config().with_updates(control={"rate_hz": 500}, mocap={"rate_hz": 100})
    save_config(cfg, tmp_path / "c.yaml")
    assert load_config(tmp_path / "c.yaml") == cfg


def test_errors_name_field_and_value():
    with pytest.raises(ConfigError, match=r"vehicle\.rotors\.k_f.*-1"):
        build_config({"vehicle": {"rotors": {"k_f": -1}}})
    with pytest.raises(ConfigError, match="unknown_field"):
        build_config({"world": {"unknown_field": 1}})
    with pytest.raises(ConfigError, match="does not exist"):
        load_config("/nonexistent/config.yaml")


def test_not_a_mapping(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(p)
