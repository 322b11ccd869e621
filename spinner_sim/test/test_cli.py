"""The simulation verbs of spinner-lab: exact columns, full precision, clear errors."""

import argparse
import csv
import math

import numpy as np
import pytest
from spinner_common.verbs import CliError, run_verb
from spinner_sim.cli import ForceProfileVerb, SimulateVerb, SweepVerb, TorqueMapVerb
from spinner_sim.dynamics import point_source_force
from spinner_sim.geometry import point_mass_g
from spinner_sim.params import Drive, Fluid


def run(verb_cls, argv):
    parser = argparse.ArgumentParser()
    verb = verb_cls()
    verb.add_arguments(parser)
    return verb.main(parser.parse_args(argv))


def test_simulate_writes_the_trajectory_columns_at_full_precision(tmp_path):
    out = tmp_path / "traj.csv"
    assert run(SimulateVerb, ["--out", str(out), "--t-end-s", "20", "--theta0", "0,0.5", "--free-speed", "0.19,0.2",
                              "--d-mm", "30", "--rtol", "1e-6", "--method", "DOP853", "--sample-hz", "3",
                              "--phase-out", str(tmp_path / "phi.csv"), "--plot", str(tmp_path / "phi.png")]) == 0
    phase = np.loadtxt(tmp_path / "phi.csv", delimiter=",", skiprows=1)
    assert open(tmp_path / "phi.csv").readline().strip() == "t_s,phi_rad,phi_smooth_rad"
    assert phase[0, 1] == 0.5 and phase.shape == (61, 3)
    assert (tmp_path / "phi.png").read_bytes()[:4] == b"\x89PNG"
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["t_s", "theta_1_rad", "theta_2_rad", "omega_1_rad_s", "omega_2_rad_s"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (61, 5)
    assert data[0].tolist() == [0.0, 0.0, 0.5, 0.19, 0.2]
    assert np.allclose(np.diff(data[:, 0]), 1 / 3)
    assert any(len(v.split(".")[-1]) >= 15 for v in rows[-1][1:])  # not rounded to a few digits


def test_simulate_three_spinners_from_a_config_file_with_overrides(tmp_path):
    cfg = tmp_path / "run.yaml"
    cfg.write_text("spinners:\n  - {position_mm: [0, 0]}\n  - {position_mm: [25, 0], chirality: -1}\n"
                   "  - {position_mm: [0, 25]}\nintegrator: {t_end_s: 5}\n")
    out = tmp_path / "traj.csv"
    assert run(SimulateVerb, ["--config", str(cfg), "--set", "spinners.2.theta0_rad=1.0", "--out", str(out)]) == 0
    header = open(out).readline().strip().split(",")
    assert header == ["t_s"] + [f"theta_{k}_rad" for k in (1, 2, 3)] + [f"omega_{k}_rad_s" for k in (1, 2, 3)]
    first = open(out).readlines()[1].split(",")
    assert float(first[3]) == 1.0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--f-hz", "-90"], "drive.frequency_hz"),
        (["--frequency-hz", "nan"], "drive.frequency_hz"),
        (["--theta0", "0,1,2"], "--theta0"),
        (["--theta0", "a,b"], "--theta0"),
        (["--d-mm", "5"], "overlap"),
        (["--set", "spinners.0.design=star"], "design"),
        (["--config", "/nonexistent.yaml"], "no such file"),
    ],
)
def test_simulate_bad_input_is_a_clear_cli_error(tmp_path, argv, message):
    with pytest.raises(CliError, match=message):
        run(SimulateVerb, ["--out", str(tmp_path / "x.csv"), *argv])


def test_force_profile_is_the_exact_point_source_force_in_newtons(tmp_path):
    out = tmp_path / "force.csv"
    assert run(ForceProfileVerb, ["--f-hz", "70", "--gamma-g", "1.0", "--r-mm", "1,5.5,28", "--out", str(out)]) == 0
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["r_mm", "force_N"]
    r = np.array([float(x[0]) for x in rows[1:]])
    f = np.array([float(x[1]) for x in rows[1:]])
    assert r.tolist() == [1.0, 5.5, 28.0]
    kernel = point_source_force(Fluid(), Drive(70.0, 1.0), 0.15, point_mass_g(0.64))
    assert f.tolist() == (kernel.exact(r) * 1e-6).tolist()
    # F ~ gamma^2: doubling the acceleration quadruples the force
    run(ForceProfileVerb, ["--f-hz", "70", "--gamma-g", "2.0", "--r-min-mm", "1", "--r-max-mm", "28", "--n", "3",
                           "--out", str(out)])
    f2 = np.array([float(x[1]) for x in list(csv.reader(open(out)))[1:]])
    assert np.allclose(f2[[0, 2]], 4 * f[[0, 2]], rtol=1e-13)


@pytest.mark.parametrize(
    "argv",
    [["--r-mm", "1,2", "--n", "3"], ["--r-min-mm", "1"], ["--r-mm", "0,1"], ["--r-mm", "1", "--f-hz", "0"]],
)
def test_force_profile_bad_input(tmp_path, argv):
    base = ["--f-hz", "90", "--gamma-g", "1.6", "--out", str(tmp_path / "f.csv")]
    with pytest.raises(CliError):
        run(ForceProfileVerb, base + argv)


def test_torque_map_and_sweep_verbs_write_csv_and_png(tmp_path):
    assert run(TorqueMapVerb, ["--d-over-lambda", "5", "--n-phi", "4", "--out", str(tmp_path / "t.csv"),
                               "--plot", str(tmp_path / "t.png")]) == 0
    assert len(open(tmp_path / "t.csv").readlines()) == 5
    assert run(SweepVerb, ["--kind", "mean-phase", "--n-d", "1", "--d-over-lambda-min", "8", "--d-over-lambda-max",
                           "8", "--n-initial", "2", "--revolutions", "2", "--workers", "1",
                           "--out", str(tmp_path / "s.csv"), "--plot", str(tmp_path / "s.png")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "s.csv")))
    assert len(rows) == 2 and float(rows[1]["phi0_rad"]) == math.pi / 3
    assert (tmp_path / "s.png").stat().st_size > 0
    with pytest.raises(CliError, match="workers"):
        run(SweepVerb, ["--kind", "locking-band", "--workers", "0", "--out", str(tmp_path / "b.csv")])


def test_simulate_with_torque_maps_follows_the_direct_run(tmp_path):
    common = ["--t-end-s", "60", "--sample-hz", "3", "--theta0", "0,0.5"]
    run(SimulateVerb, ["--out", str(tmp_path / "d.csv"), *common])
    run(SimulateVerb, ["--out", str(tmp_path / "m.csv"), "--method-torques", "map", *common])
    direct = np.loadtxt(tmp_path / "d.csv", delimiter=",", skiprows=1)
    mapped = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1)
    assert direct.shape == mapped.shape and np.abs(direct - mapped).max() < 1e-3
    with pytest.raises(CliError, match="rel_tol"):
        run(SimulateVerb, ["--out", str(tmp_path / "x.csv"), "--method-torques", "map", "--map-rel-tol", "1e-17"])


def test_sweep_atlas_over_frequency_and_gamma_with_either_torque_method(tmp_path):
    grid = ["--kind", "locking-band", "--n-d", "2", "--d-over-lambda-min", "7", "--d-over-lambda-max", "8",
            "--n-delta-omega", "2", "--delta-omega-min", "-0.04", "--delta-omega-max", "0", "--revolutions", "8",
            "--frequency-hz-min", "80", "--frequency-hz-max", "90", "--gamma-g-min", "1.6", "--workers", "1"]
    modes = {}
    for method in ("direct", "map"):
        out = tmp_path / f"{method}.csv"
        assert run(SweepVerb, [*grid, "--method-torques", method, "--out", str(out),
                               "--plot", str(tmp_path / f"{method}.png")]) == 0
        rows = list(csv.DictReader(open(out)))
        assert list(rows[0])[-2:] == ["frequency_hz", "gamma_g"] and len(rows) == 8
        assert sorted({float(r["frequency_hz"]) for r in rows}) == [80.0, 90.0]
        assert {float(r["gamma_g"]) for r in rows} == {1.6}
        modes[method] = [r["mode"] for r in rows]
        assert (tmp_path / f"{method}.png").read_bytes()[:4] == b"\x89PNG"
    assert modes["direct"] == modes["map"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--n-frequency", "0"], "--n-frequency"),
        (["--frequency-hz-min", "90", "--frequency-hz-max", "80"], "frequency-hz-min"),
        (["--frequency-hz-min", "-5"], "frequency_hz"),
        (["--gamma-g-min", "-1"], "gamma_g"),
        (["--map-rel-tol", "0"], "map_rel_tol"),
        (["--method-torques", "map", "--map-rel-tol", "nan"], "map_rel_tol"),
    ],
)
def test_sweep_bad_axes_are_refused_before_any_run(tmp_path, argv, message):
    with pytest.raises(CliError, match=message):
        run(SweepVerb, ["--kind", "mean-phase", "--n-d", "1", "--workers", "1", "--out", str(tmp_path / "x.csv"),
                        *argv])
    assert not (tmp_path / "x.csv").exists()


def test_simulate_reads_a_run_description_as_its_config(tmp_path):
    """`simulate --config` takes the spinners, drive and duration of a `spinner-lab run` description."""
    import yaml

    run = {"name": "pair", "mode": "sim", "duration_s": 20.0, "camera": {"width_px": 576},
           "drive": {"frequency_hz": 70.0, "gamma_g": 1.2, "ramp_g_s": 0.2},
           "spinners": [{"position_mm": [-15.0, 0.0], "theta0_rad": 0.1}, {"position_mm": [15.0, 0.0]}]}
    cfg = tmp_path / "run.yaml"
    cfg.write_text(yaml.safe_dump(run))
    out = tmp_path / "traj.csv"
    assert run_verb(SimulateVerb, ["--config", str(cfg), "--sample-hz", "1", "--out", str(out)]) == 0
    from spinner_sim.run_section import model_config

    assert model_config(run)["drive"] == {"frequency_hz": 70.0, "gamma_g": 1.2}  # what the model was given
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table[-1, 0] == pytest.approx(20.0) and table[0, 1:3].tolist() == [0.1, 0.0]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**run, "drive": {"gamma_g": 6}}))
    assert run_verb(SimulateVerb, ["--config", str(bad), "--out", str(out)]) == 2
