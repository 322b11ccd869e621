"""The shipped CAD outlines: areas, symmetry, orientation, chirality, errors."""

import numpy as np
import pytest
from matplotlib.path import Path
from spinner_sim.outlines import DESIGNS, load_outline, polygon_area_mm2


def _rotate(points, angle_rad):
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return points @ np.array([[c, s], [-s, c]])


def _distance_to_polygon(points, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * ab, axis=-1).min(axis=1)


def _skeleton_s_plus_1():
    """MODEL_NOTES skeleton for s = +1 (its mirror step x -> -s x included)."""
    x = np.linspace(0.0, 5.7 * np.cos(np.deg2rad(20.0)), 8)
    arm = np.column_stack([x, np.tan(np.deg2rad(20.0)) * x])
    arm = (_rotate(arm, np.deg2rad(-2.5)) + np.array([-1.622, 0.876])) * np.array([-1.0, 1.0])
    return np.vstack([arm, _rotate(arm, 4 * np.pi / 3), _rotate(arm, 2 * np.pi / 3)])


def test_main_outline_area_matches_model_notes():
    assert polygon_area_mm2(load_outline("main")) == pytest.approx(30.5, rel=0.02)


@pytest.mark.parametrize("design", DESIGNS)
def test_outline_is_counter_clockwise_with_a_few_hundred_vertices_or_fewer(design):
    poly = load_outline(design)
    assert poly.shape[1] == 2 and 50 <= len(poly) <= 1000
    assert polygon_area_mm2(poly) > 20.0


def test_designs_differ_in_area_as_q_orders_them():
    # q = 0.25 (phase_lock) has the fattest arms, q = 0.76 (phase_drift) the thinnest
    areas = {d: polygon_area_mm2(load_outline(d)) for d in DESIGNS}
    assert areas["phase_lock"] > areas["main"] > areas["phase_drift"]


@pytest.mark.parametrize("design", DESIGNS)
def test_outline_is_three_fold_symmetric_about_origin(design):
    poly = load_outline(design)
    assert _distance_to_polygon(_rotate(poly, 2 * np.pi / 3), poly).max() < 1e-3
    # and not symmetric for a non-multiple of 120 degrees
    assert _distance_to_polygon(_rotate(poly, np.deg2rad(30.0)), poly).max() > 0.3


@pytest.mark.parametrize("design", DESIGNS)
def test_skeleton_lies_inside_the_outline(design):
    inside = Path(load_outline(design)).contains_points(_skeleton_s_plus_1())
    assert inside.all()


def test_mirrored_skeleton_is_not_inside_the_s_plus_1_outline_as_well():
    # the skeleton of chirality +1 fits the +1 outline better than the mirrored outline
    skel = _skeleton_s_plus_1()
    d_plus = _distance_to_polygon(skel, load_outline("main")).min()
    d_minus = _distance_to_polygon(skel, load_outline("main", chirality=-1)).min()
    assert d_plus > 0.3 > d_minus


def test_chirality_minus_one_mirrors_x_and_stays_counter_clockwise():
    plus, minus = load_outline("main", 1), load_outline("main", -1)
    assert polygon_area_mm2(minus) == pytest.approx(polygon_area_mm2(plus), rel=1e-12)
    assert _distance_to_polygon(minus * np.array([-1.0, 1.0]), plus).max() < 1e-12
    assert not np.allclose(np.sort(minus, axis=0), np.sort(plus, axis=0))


def test_returned_outline_is_a_private_copy():
    poly = load_outline("main")
    poly[:] = 0.0
    assert polygon_area_mm2(load_outline("main")) > 20.0


def test_unknown_design_is_a_clear_error():
    with pytest.raises(ValueError, match="design"):
        load_outline("mainn")


def test_bad_chirality_is_a_clear_error():
    with pytest.raises(ValueError, match="chirality"):
        load_outline("main", chirality=0)


@pytest.mark.parametrize("chirality", [1, -1])
def test_outline_matches_the_model_skeleton_of_the_same_chirality(chirality):
    geometry = pytest.importorskip("spinner_sim.geometry")
    skel = np.asarray(geometry.skeleton_mm("main", chirality))
    poly = load_outline("main", chirality)
    assert Path(poly).contains_points(skel).all()
    assert _distance_to_polygon(skel, poly).min() > 0.3


def test_the_designs_are_declared_once():
    """One list of designs (the shipped outlines'); the model's parameters and the node take it from there."""
    from spinner_sim import geometry, node_params, params

    assert params.DESIGNS is DESIGNS and geometry.DESIGNS is DESIGNS
    assert next(s for s in node_params.PARAMS if s.name == "designs").choices is DESIGNS
