"""The run's ``shadow`` section: validated with the other sections before anything starts, off unless enabled,
its belief the simulator's reading of the same description."""

import pytest
import yaml
from spinner_common.params import ConfigError
from spinner_lab.run_config import default_run_path, from_dict
from spinner_lab.run_nodes import node_parameters, start_subscribers
from spinner_sim.shadow_params import OWN_PARAMS, PARAMS, shadow_of


def _run(**changes) -> dict:
    raw = yaml.safe_load(default_run_path().read_text())
    raw.update(changes)
    return raw


def test_the_shadow_is_off_unless_the_description_enables_it():
    cfg = from_dict(_run())
    assert cfg.shadow_params == {} and "shadow" not in node_parameters(cfg)
    hardware_like = from_dict(_run(shadow={"horizon_s": 60}))  # a section without enabled: still off
    assert hardware_like.shadow_params == {}


def test_an_enabled_shadow_is_started_believing_the_simulated_rig_and_awaited_by_the_clock():
    spinners = _run()["spinners"]
    spinners[1] = {**spinners[1], "free_speed_rad_s": 0.2}
    cfg = from_dict(_run(spinners=spinners, sim={"output": "model", "tau_nu_s": 0.6},
                         shadow={"enabled": True, "horizon_s": 45, "fit": False}))
    package, executable, params = node_parameters(cfg)["shadow"]
    assert (package, executable) == ("spinner_sim", "shadow_node")
    assert params["free_speeds_rad_s"] == [0.19, 0.2] and params["tau_nu_s"] == 0.6
    assert params["horizon_s"] == 45.0 and params["fit"] is False and "enabled" not in params
    assert set(params) <= {p.name for p in PARAMS}  # only what the node declares
    shadow = shadow_of(params)
    assert shadow.settings.horizon_s == 45.0 and shadow.params.tau_nu_s == 0.6
    assert "spinners/state@shadow" in start_subscribers(cfg)
    assert {"shadow/prediction@recorder", "shadow/error@recorder"} <= set(start_subscribers(cfg))


def test_a_bad_shadow_section_is_refused_with_the_others_naming_key_value_and_range():
    horizon = next(p for p in OWN_PARAMS if p.name == "horizon_s")
    with pytest.raises(ConfigError) as info:
        from_dict(_run(shadow={"enabled": True, "horizon_s": 0.5, "lag_s": 1}, drive={"gamma_g": 6}))
    problems = info.value.problems
    assert f"shadow.horizon_s = 0.5 is outside its range [{horizon.lo}, {horizon.hi}]" in problems
    assert any(p.startswith("shadow.lag_s: unknown key") for p in problems)
    assert any(p.startswith("drive.gamma_g = 6") for p in problems)  # every problem at once
