"""Fixtures of the spinner_tracker tests (scenes in tracker_scenes.py)."""

from __future__ import annotations

import numpy as np
import pytest
from spinner_sim.render import FrameRenderer
from tracker_scenes import make_renderer


@pytest.fixture
def renderer() -> FrameRenderer:
    return make_renderer(seed=7)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(11)
