"""The 24-point skeleton of MODEL_NOTES.md, point mass, and placement helpers."""

import math

import numpy as np
import pytest

from spinner_sim import geometry as G


def test_first_arm_follows_the_published_recipe():
    pts = G.skeleton_mm("main", -1)  # s = -1: x -> x (no mirror)
    arm = pts[:8]
    # undo the translation and the -2.5 deg rotation: points on y = tan(20 deg) x, x in [0, L cos 20 deg]
    back = (arm - np.array(G.ARM_OFFSET_MM)) @ G._rotation(math.radians(2.5)).T
    assert np.allclose(back[:, 1], math.tan(math.radians(20.0)) * back[:, 0], atol=1e-12)
    assert np.allclose(back[:, 0], np.linspace(0.0, 5.7 * math.cos(math.radians(20.0)), 8), atol=1e-12)


def test_chirality_mirrors_and_arms_are_rotated_copies():
    for s in (1, -1):
        pts = G.skeleton_mm("main", s)
        assert pts.shape == (24, 2)
        for k, angle in ((1, 4 * math.pi / 3), (2, 2 * math.pi / 3)):
            assert np.allclose(pts[8 * k : 8 * k + 8], G.rotate(pts[:8], s * angle), atol=1e-12)
    plus, minus = G.skeleton_mm("main", 1), G.skeleton_mm("main", -1)
    assert np.allclose(plus[:8] * [-1, 1], minus[:8], atol=1e-12)
    assert not np.allclose(plus, minus)


def test_point_mass_gives_the_moment_of_inertia():
    m = G.point_mass_g(0.64)
    assert m * np.sum(G.skeleton_mm() ** 2) == pytest.approx(0.64, rel=1e-14)


def test_unknown_design_and_bad_chirality_raise():
    with pytest.raises(ValueError, match="design"):
        G.skeleton_mm("star", 1)
    with pytest.raises(ValueError, match="chirality"):
        G.skeleton_mm("main", 0)


@pytest.mark.parametrize("kind", ["square", "hex"])
def test_lattice_has_n_sites_at_the_spacing(kind):
    c = G.lattice_centres_mm(10, 20.0, kind)
    assert c.shape == (10, 2)
    d = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    nearest = np.min(d + np.eye(10) * 1e9, axis=1)
    assert np.allclose(nearest, 20.0)
    assert np.allclose(c.mean(axis=0), 0.0, atol=1e-12)
