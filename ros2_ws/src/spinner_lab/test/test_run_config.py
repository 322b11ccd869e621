"""The run description: the shipped default is the paper's reference case; every problem is refused at once,
against the ranges the nodes themselves declare; a session's run.yaml is read back by one reader."""

import math

import pytest
import yaml
from shaker_bridge.node_params import node_param_specs as shaker_specs
from spinner_common.params import ConfigError
from spinner_lab.run_cli import _write_session_description
from spinner_lab.run_config import default_run_path, from_dict, load, session_description, spinners_of
from spinner_lab.run_nodes import node_parameters
from spinner_sim.node_params import PARAMS as SIM_PARAMS
from spinner_sim.outlines import DESIGNS, outline_radius_mm
from spinner_tracker.node_params import node_param_specs as tracker_specs

from spinner_sim import params as model


def _default(**changes) -> dict:
    raw = yaml.safe_load(default_run_path().read_text())
    raw.update(changes)
    return raw


def _problems(raw: dict) -> list[str]:
    with pytest.raises(ConfigError) as info:
        from_dict(raw)
    return info.value.problems


def test_default_run_is_the_reference_case():
    cfg = load()
    assert cfg.mode == "sim" and cfg.sim_params["output_mode"] == "camera"
    assert (cfg.shaker_params["frequency_hz"], cfg.shaker_params["gamma_g"]) == (90.0, 1.6)
    (a, b) = cfg.description["spinners"]
    assert math.dist(a["position_mm"], b["position_mm"]) == pytest.approx(28.0)
    assert (a["theta0_rad"], b["theta0_rad"]) == (0.0, 0.8)
    # six revolutions at the free speed
    assert cfg.duration_s == pytest.approx(6 * 2 * math.pi / 0.19, abs=0.1)


def test_round_trip_through_dict():
    cfg = load()
    assert from_dict(yaml.safe_load(yaml.safe_dump(cfg.to_dict()))) == cfg


def test_a_gamma_the_shaker_would_refuse_is_one_line_naming_key_value_and_range():
    gamma = next(s for s in shaker_specs("sim") if s.name == "gamma_g")
    assert _problems(_default(drive={"gamma_g": 6})) == [
        f"drive.gamma_g = 6 is outside its range [{gamma.lo}, {gamma.hi}]"]


def test_the_drive_has_one_range_on_the_shaker_and_the_simulator():
    shaker = {s.name: s for s in shaker_specs("sim")}
    sim = {s.name: s for s in SIM_PARAMS}
    for name in ("frequency_hz", "gamma_g"):
        assert (shaker[name].lo, shaker[name].hi) == (sim[name].lo, sim[name].hi), name


@pytest.mark.parametrize(
    ("change", "problem"),
    [
        ({"drive": {"gamma": 1.0}}, "drive.gamma: unknown key"),
        ({"shaker": {"ceiling": 2.0}}, "shaker.ceiling: unknown key"),
        ({"spinners": [{"colour": "red"}]}, "spinners[0].colour: unknown key"),
        ({"sim": {"speed": 2}}, "sim.speed: unknown key"),
        ({"camera": {"iso": 100}}, "camera.iso: unknown key"),
        ({"tracker": {"methd": "ecc"}}, "tracker.methd: unknown key"),
        ({"record": {"topic": "all"}}, "record.topic: unknown key"),
        ({"colour": "red"}, "colour: unknown key"),
        ({"camera": {"px_per_mm": 0}}, "camera.px_per_mm = 0 is outside its range [1.0, 1000.0]"),
        ({"camera": {"width_px": 8}}, "camera.width_px = 8 is outside its range [16, 8192]"),
        ({"sim": {"seed": -1}}, "sim.seed = -1 is outside its range [0, 2147483647]"),
        ({"sim": {"jitter_mm": 3.0}}, "sim.jitter_mm = 3.0 is outside its range [0.0, 1.0]"),
        ({"sim": {"method_torques": "fast"}}, "sim.method_torques = 'fast' is not one of 'direct', 'map'"),
        ({"tracker": {"queue_depth": 0}}, "tracker.queue_depth = 0 is outside its range [1, 10000]"),
        ({"tracker": {"method": "hough"}}, "tracker.method = 'hough' is not one of 'profile', 'ecc', 'moment'"),
        ({"mode": "rig"}, "mode = 'rig' is not one of 'sim', 'hardware'"),
        ({"drive": {"frequency_hz": -5}}, "drive.frequency_hz = -5 is outside its range [10.0, 500.0]"),
        ({"drive": {"gamma_g": float("nan")}}, "drive.gamma_g must be finite"),
        ({"drive": {"gamma_g": 4.0}}, "above ceiling"),
        ({"spinners": [{"design": "star"}]}, "spinners[0].design = 'star' is not one of"),
        ({"spinners": [{"chirality": 0}]}, "spinners[0].chirality = 0 is not one of 1, -1"),
        ({"shaker": {"backend": "teleport"}}, "unknown shaker backend 'teleport'"),
        ({"tracker": {"source": "genicam:sim"}}, "a frame source is for hardware runs"),
        ({"duration_s": 0}, "duration_s = 0 is outside its range"),
    ],
)
def test_each_section_refuses_unknown_keys_and_values_out_of_the_node_range(change, problem):
    problems = _problems(_default(**change))
    assert len(problems) == 1 and problem in problems[0], problems


def test_every_problem_is_reported_at_once():
    problems = _problems(_default(drive={"gamma_g": 6}, camera={"width_px": 8}, sim={"seed": -1},
                                  tracker={"queue_depth": 0}, colour="red"))
    assert len(problems) == 5
    for key in ("drive.gamma_g", "camera.width_px", "sim.seed", "tracker.queue_depth", "colour"):
        assert any(p.startswith(key) for p in problems), key


def test_a_hardware_run_needs_the_rigs_commissioning_before_it_starts():
    problems = _problems(_default(mode="hardware"))
    assert [p.split(" is required")[0] for p in problems] == ["shaker.calibration_v_per_g", "shaker.drive_map_file"]


def test_spinners_too_close_are_refused_by_the_models_one_spacing_check():
    """The run and the model refuse the same pairs with the same reason (the one check, spinner_sim.params)."""
    limit = 2 * max(outline_radius_mm(d) for d in DESIGNS)
    for gap, refused in ((limit - 0.2, True), (limit + 0.2, False)):
        pair = [{"position_mm": [0.0, 0.0]}, {"position_mm": [gap, 0.0]}]
        if refused:
            with pytest.raises(ValueError) as in_model:
                model.from_dict({"spinners": pair})
            assert _problems(_default(spinners=pair)) == [str(in_model.value)]
            assert "arms would touch" in str(in_model.value)
        else:
            assert from_dict(_default(spinners=pair)).description["spinners"][1]["position_mm"] == [gap, 0.0]
            model.from_dict({"spinners": pair})


def test_every_parameter_the_run_sends_is_declared_by_its_node():
    cfg = load()
    declared = {"shaker": shaker_specs("sim"), "tracker": tracker_specs(""), "sim": SIM_PARAMS}
    for name, (_, _, params) in node_parameters(cfg).items():
        if name in declared:
            names = {s.name for s in declared[name]}
            assert set(params) <= names, (name, set(params) - names)
    assert "input" not in node_parameters(cfg)["tracker"][2]


def test_the_session_run_yaml_that_run_writes_gives_the_spinners_free_speeds(tmp_path):
    cfg = from_dict(_default(spinners=[{"position_mm": [-14.0, 0.0], "free_speed_rad_s": 0.21},
                                       {"position_mm": [14.0, 0.0]}]))
    _write_session_description(tmp_path, cfg)
    written = yaml.safe_load((tmp_path / "run.yaml").read_text())
    assert "spinners" not in written  # the schema: {software_version, python, run: <description>}
    assert session_description(written)["name"] == "reference"
    spinners = spinners_of(written)
    assert [s["free_speed_rad_s"] for s in spinners] == [0.21, 0.19]  # the default filled in
    assert [s["design"] for s in spinners] == ["main", "main"]
    with pytest.raises(ValueError, match="no 'run' mapping"):
        spinners_of(cfg.to_dict())


def test_unreadable_file_gives_clear_error(tmp_path):
    bad = tmp_path / "run.yaml"
    bad.write_text("drive: [unclosed")
    with pytest.raises(ValueError, match="not valid YAML"):
        load(bad)
    with pytest.raises(ValueError, match="cannot read"):
        load(tmp_path / "missing.yaml")
