"""A run description's `lattice`: its sites, its spinners for every node, the frame that holds it, and the refusals
(exit code 2, every reason, before any process starts)."""

import math
import subprocess

import numpy as np
import pytest
import yaml
from spinner_common.params import ConfigError
from spinner_lab import run_config
from spinner_sim.lattice import lattice_spinners, sites_mm


def _description(**lattice):
    raw = yaml.safe_load(run_config.default_run_path().read_text())
    del raw["spinners"], raw["camera"]["width_px"], raw["camera"]["height_px"]
    raw["lattice"] = lattice
    return raw


@pytest.mark.parametrize(("kind", "n", "bonds"), [("line", 5, 4), ("ring", 6, 6), ("square", 9, 12),
                                                   ("hexagonal", 7, 12), ("hexagonal", 19, 42)])
def test_sites_are_centred_with_nearest_neighbours_one_spacing_apart(kind, n, bonds):
    xy = sites_mm(kind, n, 28.0)
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    pairs = d[np.triu_indices(n, 1)]
    assert np.allclose(xy.mean(axis=0), 0.0, atol=1e-9)
    assert pairs.min() == pytest.approx(28.0, abs=1e-9)
    assert int(np.sum(pairs <= 28.0 * 1.05)) == bonds


def test_a_lattice_gives_every_node_its_spinners_and_the_frame_holds_them():
    cfg = run_config.from_dict(_description(kind="hexagonal", n=7, spacing_mm=28.0, spread_rad_s=0.03, seed=2))
    spinners = cfg.description["spinners"]
    assert len(spinners) == 7 and spinners[0]["position_mm"] == [0.0, 0.0]
    assert cfg.sim_params["positions_x_mm"] == [s["position_mm"][0] for s in spinners]
    assert cfg.tracker_params["anchors_x_mm"] == [s["position_mm"][0] for s in spinners]
    assert len(set(cfg.sim_params["free_speeds_rad_s"])) == 7
    assert all(0.0 <= s["theta0_rad"] < 2 * math.pi / 3 for s in spinners)
    w, h = cfg.sim_params["width_px"], cfg.sim_params["height_px"]
    assert (w, h) == (2 * math.ceil((28 + 12) * 12.0), 2 * math.ceil((28 * math.sqrt(3) / 2 + 12) * 12.0))
    again = run_config.spinners_of({"run": yaml.safe_load(yaml.safe_dump(cfg.to_dict()))})  # a session's run.yaml
    assert again == spinners
    explicit = _description(kind="line", n=3, spacing_mm=30.0)
    explicit["camera"].update(width_px=640, height_px=480)
    assert (run_config.from_dict(explicit).sim_params["width_px"], 480) == (640, 480)


def test_the_same_seed_gives_the_same_lattice_and_another_seed_other_angles():
    a, b, c = (lattice_spinners({"kind": "ring", "n": 5, "spacing_mm": 25.0, "seed": s})[0] for s in (1, 1, 2))
    assert a == b and [s["theta0_rad"] for s in a] != [s["theta0_rad"] for s in c]


def test_a_bad_lattice_is_refused_with_every_reason():
    with pytest.raises(ConfigError) as err:
        run_config.from_dict(_description(kind="triangle", n=1, spacing_mm=-2, chirality=0, colour="red"))
    problems = err.value.problems
    for key in ("lattice.colour: unknown key", "lattice.kind = 'triangle'", "lattice.n = 1", "lattice.spacing_mm",
                "lattice.chirality"):
        assert any(p.startswith(key) for p in problems), (key, problems)
    with pytest.raises(ConfigError, match="overlap"):
        run_config.from_dict(_description(kind="square", n=4, spacing_mm=10.0))
    both = _description(kind="line", n=2, spacing_mm=28.0)
    both["spinners"] = [{"position_mm": [0, 0]}, {"position_mm": [30, 0]}]
    with pytest.raises(ConfigError, match="either spinners or lattice"):
        run_config.from_dict(both)


def test_spinner_lab_run_refuses_a_bad_lattice_before_any_process(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_description(kind="ring", n=2, spacing_mm=28.0)))
    session = tmp_path / "session"
    done = subprocess.run(["spinner-lab", "run", str(bad), "--out", str(session)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == ["spinner-lab run: error: lattice.n = 2 must be an integer in [3, 100]"]
    assert not session.exists()
