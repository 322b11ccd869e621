"""Parameter structure: reference defaults, loading, overrides, and validation errors."""

import math

import pytest

from spinner_sim import params as P


def test_defaults_are_the_reference_run():
    p = P.SimParams()
    assert (p.drive.frequency_hz, p.drive.gamma_g) == (90.0, 1.6)
    assert p.n == 2
    (x0, _), (x1, _) = p.spinners[0].position_mm, p.spinners[1].position_mm
    assert x1 - x0 == pytest.approx(28.0)
    assert [s.theta0_rad for s in p.spinners] == [0.0, 0.8]
    assert [s.initial_speed_rad_s for s in p.spinners] == [0.19, 0.19]
    assert p.integrator.t_end_s == pytest.approx(6 * 2 * math.pi / 0.19)
    assert (p.integrator.method, p.integrator.rtol, p.integrator.atol) == ("RK45", 1e-3, 1e-6)
    assert (p.tau_nu_s, p.alpha, p.inertia_g_mm2) == (0.53, 0.15, 0.64)


def test_dict_roundtrip_and_dotted_overrides(tmp_path):
    p = P.SimParams()
    assert P.from_dict(p.to_dict()) == p
    cfg = tmp_path / "run.yaml"
    cfg.write_text("drive: {frequency_hz: 70}\nd_mm: 20\nintegrator: {method: DOP853}\n")
    q = P.load_yaml(cfg, ["drive.gamma_g=1.1", "integrator.rtol=1e-8"])
    assert (q.drive.frequency_hz, q.drive.gamma_g, q.integrator.rtol, q.integrator.method) == (70.0, 1.1, 1e-8,
                                                                                               "DOP853")
    assert q.spinners[1].position_mm[0] - q.spinners[0].position_mm[0] == pytest.approx(20.0)
    r = P.from_dict(P.apply_overrides({}, ["spinners.1.theta0_rad=0.9", "spinners.2.position_mm=[0, 30]"]))
    assert r.n == 3 and r.spinners[1].theta0_rad == 0.9 and r.spinners[2].position_mm == (0.0, 30.0)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["drive.frequency_hz=-90"], "drive.frequency_hz"),
        (["drive.frequency_hz=.nan"], "drive.frequency_hz"),
        (["drive.gamma_g=-1"], "drive.gamma_g"),
        (["spinners.1.position_mm=[-14, 0]"], "coincide"),
        (["spinners.1.position_mm=[-10, 0]"], "overlap"),
        (["spinners.0.design=star"], "spinners.0.design"),
        (["spinners.1.chirality=2"], "spinners.1.chirality"),
        (["integrator.method=Euler"], "integrator.method"),
        (["integrator.rtol=0"], "integrator.rtol"),
        (["tau_nu_s=-1"], "tau_nu_s"),
        (["fluid.sigma_g_s2=.inf"], "fluid.sigma_g_s2"),
        (["cutoff_mm=-5"], "cutoff_mm"),
        (["drive.frequency=3"], "drive.frequency"),
        (["spinners.5.theta0_rad=1"], "spinners.5"),
    ],
)
def test_invalid_values_raise_naming_the_field(overrides, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        P.from_dict(P.apply_overrides({}, overrides))


def test_bad_yaml_is_a_clear_error(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("drive: [1, 2\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        P.load_yaml(cfg)
