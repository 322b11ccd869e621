"""A plan file is validated whole before anything starts: every problem at once, exit 2, nothing created."""

import math
import subprocess

import pytest
import yaml
from spinner_common.params import ConfigError
from spinner_lab.plans import plan_file
from spinner_lab.plans.plan_file import gamma_from_displacement_g, plans_dir


def test_fig3b_has_seven_frequencies_at_fixed_displacement():
    cfg = plan_file.load(plans_dir() / "fig3b.yaml")
    assert [s["frequency_hz"] for s in cfg.steps] == [70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0]
    for s in cfg.steps:  # a = gamma / omega^2 = 0.049 mm: gamma follows f^2
        omega = 2 * math.pi * s["frequency_hz"]
        assert s["gamma_g"] * plan_file.G_MM_S2 / omega**2 == pytest.approx(0.049, rel=1e-12)
        assert s["hold_revolutions"] == 6 and s["reset_phase"]
    assert cfg.steps[4]["gamma_g"] == pytest.approx(1.598, abs=1e-3)  # 90 Hz: the paper's 1.6 g
    assert cfg.run.sim_params["output_mode"] == "model"
    assert len({s["label"] for s in cfg.steps}) == 7


def test_gamma_from_displacement():
    assert gamma_from_displacement_g(1.0, 1.0 / (2 * math.pi)) == pytest.approx(1.0 / plan_file.G_MM_S2)


def test_every_problem_is_reported_at_once():
    raw = yaml.safe_load((plans_dir() / "fig3b.yaml").read_text())
    raw["run"]["drive"]["gamma_g"] = 7.0
    raw["run"]["sim"]["follow_shaker"] = False
    raw["defaults"]["hold_revolutions"] = 0
    raw["steps"][1] = {"frequency_hz": 75.0, "gamma_g": 1.0, "displacement_mm": 0.049}
    raw["steps"][2] = {"frequency_hz": -3, "colour": "red"}
    raw["steps"][3]["label"] = "x"
    raw["steps"][4]["label"] = "x"
    raw["bogus"] = 1
    with pytest.raises(ConfigError) as err:
        plan_file.from_dict(raw)
    problems = err.value.problems
    assert len(problems) == 7, problems
    for fragment in ("bogus: unknown key", "run.drive.gamma_g = 7.0", "defaults.hold_revolutions = 0",
                     "steps[1]: give gamma_g or displacement_mm, not both", "steps[2].frequency_hz = -3",
                     "steps[2].colour: unknown key", "label 'x' is used twice"):
        assert any(fragment in p for p in problems), (fragment, problems)


def test_the_verb_refuses_a_bad_plan_with_exit_2_and_creates_nothing(tmp_path):
    raw = yaml.safe_load((plans_dir() / "fig3b.yaml").read_text())
    raw["steps"][0]["frequency_hz"] = 0.5
    raw["suspenders"]["abort_after_s"] = -1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(raw))
    out = tmp_path / "plan"
    done = subprocess.run(["spinner-lab", "plan", str(bad), "--out", str(out)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines[0] == "spinner-lab plan: error: the plan is invalid:"
    assert any("steps[0].frequency_hz = 0.5" in x for x in lines[1:]) and any("abort_after_s" in x for x in lines[1:])
    assert not out.exists()


def test_every_shipped_plan_is_valid():
    names = sorted(p.name for p in plans_dir().glob("*.yaml"))
    assert {"fig3b.yaml", "bistability.yaml", "spacing.yaml", "spin_down.yaml", "free_speed.yaml"} <= set(names)
    for name in names:
        plan_file.load(plans_dir() / name)
    trials = plan_file.load(plans_dir() / "bistability.yaml").steps
    assert len(trials) == 16 and all(s["from_rest"] and s["gamma_g"] == 1.6 for s in trials)
    assert len({round(s["initial_phase_rad"], 6) for s in trials}) == 16


def test_a_spacing_sweep_moves_the_pair_along_its_axis_and_refuses_touching_arms():
    cfg = plan_file.load(plans_dir() / "spacing.yaml")
    assert sorted({s["d_mm"] for s in cfg.steps}) == [27.0, 28.0, 29.0, 30.0, 31.0, 32.0, 33.0]
    step = next(s for s in cfg.steps if s["d_mm"] == 31.0)
    assert step["positions_mm"] == [(-15.5, 0.0), (15.5, 0.0)]
    assert step["d_over_lambda"] == pytest.approx(31.0 / 28.0 * cfg.steps[3]["d_over_lambda"])  # same f: d / lambda
    raw = yaml.safe_load((plans_dir() / "spacing.yaml").read_text())
    raw["steps"][0]["d_mm"] = 8.0
    with pytest.raises(ConfigError) as err:
        plan_file.from_dict(raw)
    assert len(err.value.problems) == 1 and err.value.problems[0].startswith("steps[0].d_mm = 8:")


def test_a_step_above_the_shakers_ceiling_at_its_frequency_is_refused():
    raw = yaml.safe_load((plans_dir() / "spin_down.yaml").read_text())
    raw["steps"][2]["gamma_g"] = 1.8  # the ceiling at 90 Hz: 0.85 x the Faraday threshold, 1.71 g
    with pytest.raises(ConfigError) as err:
        plan_file.from_dict(raw)
    (problem,) = err.value.problems
    assert problem.startswith("steps[2]: gamma_g 1.800 g at 90 Hz") and "above ceiling 1.712 g" in problem


def test_without_a_mode_the_plan_follows_its_rig(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sim-rig.yaml").write_text("name: sim-rig\n")
    (tmp_path / "rig.yaml").write_text(yaml.safe_dump({"name": "rig-A", "shaker": {"backend": "nidaqmx",
                                                                                  "device": "Dev1"}}))
    raw = yaml.safe_load((plans_dir() / "fig3b.yaml").read_text())
    del raw["run"]["mode"]
    assert plan_file.mode_of(raw["run"]) == "sim"  # no rig: the simulated one
    assert plan_file.mode_of({**raw["run"], "rig": "sim-rig.yaml"}) == "sim"
    assert plan_file.mode_of({**raw["run"], "rig": "rig.yaml"}) == "hardware"
    assert plan_file.mode_of({**raw["run"], "rig": "rig.yaml", "mode": "sim"}) == "sim"  # a mode given wins
    raw["run"]["rig"] = "sim-rig.yaml"
    assert plan_file.from_dict(raw).sim
