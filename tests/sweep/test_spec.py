"""The sweep spec: every path and value checked before a flight, the grid x random expansion,
the config hash."""

from __future__ import annotations

import pytest

from aerotact.sweep.spec import SpecError, config_hash, expand, field_info, flight_metrics_keys, parse_spec

HOVER = {"flight": "hover", "seeds": 2, "set": {"sim.duration_s": 3.0}}


def spec(**kw):
    return parse_spec({**HOVER, **kw})


@pytest.mark.parametrize("data, needles", [
    ({"grid": {"onboard.force.F_ref": [3.0]}}, ("onboard.force.F_ref", "did you mean onboard.force.F_ref_n")),
    ({"grid": {"onbord.force_source": ["ft"]}}, ("onbord", "onboard.force_source")),
    ({"grid": {"onboard.force.F_ref_n.x": [1]}}, ("onboard.force.F_ref_n is a value",)),
    ({"grid": {"sim.seed": [1, 2]}}, ("sim.seed", "seeds:")),
    ({"grid": {"onboard.force_source": []}}, ("grid", "empty")),
    ({"grid": {"onboard.force_source": ["ft", "ft"]}}, ("given twice",)),
    ({"random": {"n": 2, "disturbances.wind_mps": {"uniform": [3.0, 1.0]}}}, ("uniform", "a < b")),
    ({"random": {"n": 2, "disturbances.wind_mps": {"normal": [1.0, 0.0]}}}, ("normal", "sigma > 0")),
    ({"random": {"n": 2, "disturbances.wind_mps": {"uniform": [0, 1], "normal": [0, 1]}}}, ("exactly one",)),
    ({"random": {"n": 2, "disturbances.wind_mps": {"beta": [1, 2]}}}, ("beta", "unknown key")),
    ({"random": {"n": 0, "disturbances.wind_mps": {"uniform": [0, 1]}}}, ("random n",)),
    ({"random": {"n": 2, "onboard.rate_hz": {"uniform": [100, 300]}}}, ("onboard.rate_hz", "choice")),
    ({"random": {"n": 2}}, ("random", "no fields to draw")),
    ({"metrics": ["force_rmse_n"]}, ("force_rmse_n", "hover", "pos_rmse_m")),
    ({"flight": "hoover"}, ("hoover", "did you mean hover")),
    ({"seeds": 0}, ("seeds", "1..")),
    ({"seeds": [1, 1]}, ("given twice",)),
    ({"seeds": [-1]}, ("non-negative",)),
    ({"grid": {"disturbances.wind_mps": [1.0]}, "random": {"n": 1, "disturbances.wind_mps": {"uniform": [0, 1]}}},
     ("given in both",)),
    ({"nosuch": 1}, ("nosuch", "unknown key", "a spec has")),
])
def test_bad_spec_is_refused_naming_what(data, needles):
    with pytest.raises(SpecError) as e:
        spec(**data)
    for n in needles:
        assert n in str(e.value), (n, str(e.value))


@pytest.mark.parametrize("data, needles", [
    ({"grid": {"disturbances.wind_mps": [1.0, -2.0]}}, ("disturbances.wind_mps=-2.0", "wind_mps")),
    ({"grid": {"onboard.force_source": ["ft", "psychic"]}}, ("psychic", "force_source")),
    ({"random": {"n": 3, "disturbances.wind_mps": {"uniform": [-1.0, 2.0]}}}, ("uniform end -1.0",)),
    ({"random": {"n": 50, "disturbances.wind_mps": {"normal": [0.1, 1.0]}}}, ("disturbances.wind_mps=-",)),
    ({"set": {"sim.duration_s": 2.0001}}, ("sim.duration_s",)),
])
def test_a_value_out_of_range_is_refused_before_any_flight(data, needles):
    s = spec(**data)
    with pytest.raises(SpecError) as e:
        expand(s)
    for n in needles:
        assert n in str(e.value), (n, str(e.value))


def test_field_info_walks_the_tree():
    assert "Reference push force" in field_info("onboard.force.F_ref_n").description
    assert field_info("onboard.force").annotation.__name__.endswith("Config")


def test_grid_times_random_times_seeds():
    s = spec(grid={"disturbances.wind_mps": [0.0, 1.0], "onboard.estimator.accel_process_noise_m_s2": [0.5, 1.0, 2.0]},
             random={"n": 4, "seed": 7, "sensors.mocap.pos_noise_m": {"uniform": [0.0, 0.002]},
                     "onboard.force_source": {"choice": ["ft", "fused"]}})
    flights = expand(s)
    assert len(flights) == 2 * 3 * 4 * 2
    assert len({f.hash for f in flights}) == len(flights)
    # every grid combination, each with its 4 draws and 2 seeds
    combos = {(f.values["disturbances.wind_mps"], f.values["onboard.estimator.accel_process_noise_m_s2"]) for f in flights}
    assert len(combos) == 6
    f0 = flights[0]
    assert f0.config.disturbances.wind_mps == f0.values["disturbances.wind_mps"]
    assert f0.config.sensors.mocap.pos_noise_m == f0.values["sensors.mocap.pos_noise_m"]
    assert {f.seed for f in flights} == {0, 1} and all(f.config.sim.seed == f.seed for f in flights)
    draws = [f.values["sensors.mocap.pos_noise_m"] for f in flights if f.cell == 0 and f.seed == 0]
    assert len(set(draws)) == 4 and all(0.0 <= d < 0.002 for d in draws)
    other = [f.values["sensors.mocap.pos_noise_m"] for f in flights if f.cell == 1 and f.seed == 0]
    assert set(other).isdisjoint(draws)  # each cell its own draws
    # reproducible, and a path's draws do not move when another path is added
    again = expand(s)
    assert [f.hash for f in again] == [f.hash for f in flights]
    s2 = spec(grid=dict(s.grid), random={"n": 4, "seed": 7, "sensors.mocap.pos_noise_m": {"uniform": [0.0, 0.002]}})
    assert [f.values["sensors.mocap.pos_noise_m"] for f in expand(s2) if f.cell == 0 and f.seed == 0] == draws


def test_the_hash_covers_config_seed_and_models_not_model_paths():
    f = expand(spec())[0]
    h = config_hash("hover", f.config, {})
    assert h == f.hash
    assert config_hash("hover", f.config.with_updates(sim={"seed": 5}), {}) != h
    assert config_hash("hover", f.config.with_updates(disturbances={"wind_mps": 0.1}), {}) != h
    assert config_hash("hover", f.config, {"force": "ab"}) != h
    assert config_hash("hover", f.config.with_updates(onboard={"tactile": {"force_model": "/else/where"}}), {}) == h


def test_metric_lists_per_flight():
    assert "force_rmse_n" in flight_metrics_keys("push")
    assert "accuracy_post_contact" in flight_metrics_keys("texture_tour")
    assert "settling_time_s" in flight_metrics_keys("step") and "settling_time_s" not in flight_metrics_keys("hover")


def test_the_committed_example_spec_expands_to_100_push_flights(tmp_path):
    from pathlib import Path

    from aerotact.sweep.spec import load_spec

    s = load_spec(Path(__file__).parents[2] / "configs" / "sweeps" / "push_fref.yaml")
    assert s.flight == "push" and len(s.seed_list) == 10
    assert len(s.grid["onboard.force_source"]) * len(s.grid["onboard.force.F_ref_n"]) == 10


def test_the_spec_in_the_docs_is_valid():
    from pathlib import Path

    import yaml

    text = (Path(__file__).parents[2] / "docs" / "sweeps.md").read_text()
    block = text.split("## The spec", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    s = parse_spec(yaml.safe_load(block))
    assert s.factors == ["onboard.force_source", "onboard.force.F_ref_n", "disturbances.wind_mps",
                         "sensors.ft.bias_walk_n_sqrt_s", "onboard.fusion.bias_states"]


def test_the_realism_flag_fixes_every_flights_profile():
    from aerotact.cli.common import InputError
    from aerotact.cli.sweep import _with_realism

    flights = expand(_with_realism(spec(), "lab"))
    assert [f.config.realism.profile for f in flights] == ["lab", "lab"]
    assert {f.config.realism.profile for f in expand(spec())} == {"ideal"}
    with pytest.raises(InputError, match="grid varies"):
        _with_realism(spec(grid={"realism.profile": ["ideal", "lab"]}), "lab")
