"""Designed hard test frames for a spinner tracker, generated deterministically (no images in the repository).

There are no real rig frames here, so these scenes are built to be at least as
hard as the rig: the default run's camera (576 x 240 px at 12 px/mm, two
co-chiral "main" spinners 28 mm apart, turning at 0.19 and 0.17 rad/s, 3 fps),
with one difficulty each, or all together:

- ``clean``: the plain renderer (the earlier frames);
- ``lab``: the ``lab`` realism preset (the default run's frames);
- ``waves``: the model's waves four times as high over a lighter bath bottom
  (70 DN): bright and dark rings around and between the spinners, strobed;
- ``glints``: strong rim glints (200 DN, a wide lobe): whole sides light up as
  they face the lamp;
- ``magnet_shadow``: the shadow of the left spinner's magnet (a 1.6 mm disc,
  60 % dark) cast 1.8 mm off its centre, fixed in the lab as the body turns;
- ``meniscus``: a bright meniscus highlight merged with the rim (0.15 mm out,
  150 DN, wide): a partial occlusion on the side away from the lamp;
- ``all``: lab, waves, glints, shadow and meniscus at once.

:func:`render_scene` returns the frames and the true angles; a tracker should
either measure each frame well or say that it cannot (status not OK).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from .realism import PRESETS, BathState, CameraRealism
from .render import CameraModel, FrameRenderer, SceneStyle, Shadow, SpinnerPose

CAMERA = CameraModel(width_px=576, height_px=240, px_per_mm=12.0)
"""The default run's camera."""
CENTRES_MM = ((-14.0, 0.0), (14.0, 0.0))
SPEEDS_RAD_S = (0.19, 0.17)
THETA0_RAD = (0.0, 0.8)
FRAME_RATE_HZ = 3.0
DRIVE = (90.0, 1.6)
"""Frequency (Hz) and peak acceleration (g) of the bath."""


@dataclass(frozen=True)
class HardScene:
    """One designed difficulty: the camera's realism, the scene's look and extra shadows."""

    name: str
    realism: CameraRealism
    style: SceneStyle = field(default_factory=SceneStyle)
    shadows: tuple[Shadow, ...] = ()


_GLINTS = {"glint_dn": 200.0, "glint_lobe_deg": 8.0}
_MENISCUS = {"meniscus_dn": 150.0, "meniscus_offset_mm": 0.15}
_SHADOW = (Shadow((CENTRES_MM[0][0] + 1.8, CENTRES_MM[0][1] - 0.4), 0.8, 0.6, 0.1),)

SCENES: dict[str, HardScene] = {
    "clean": HardScene("clean", PRESETS["clean"]),
    "lab": HardScene("lab", PRESETS["lab"]),
    "waves": HardScene("waves", replace(PRESETS["clean"], wave_gain=4.0), SceneStyle(background_dn=70.0)),
    "glints": HardScene("glints", replace(PRESETS["clean"], **_GLINTS)),
    "magnet_shadow": HardScene("magnet_shadow", PRESETS["clean"], shadows=_SHADOW),
    "meniscus": HardScene("meniscus", replace(PRESETS["clean"], **_MENISCUS)),
    "all": HardScene("all", replace(PRESETS["lab"], wave_gain=4.0, **_GLINTS, **_MENISCUS),
                     SceneStyle(background_dn=70.0), _SHADOW),
}


def poses_at(t_s: float) -> list[SpinnerPose]:
    """The two spinners at time t (s)."""
    return [SpinnerPose("main", 1, c, th + w * t_s) for c, th, w in zip(CENTRES_MM, THETA0_RAD, SPEEDS_RAD_S,
                                                                       strict=True)]


def render_scene(scene: HardScene | str, frames: int, seed: int = 1,
                 camera: CameraModel = CAMERA) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
    """Yield (t_s, mono8 frame, true angles (2,) rad) for ``frames`` frames at FRAME_RATE_HZ."""
    scene = SCENES[scene] if isinstance(scene, str) else scene
    renderer = FrameRenderer(camera, replace(scene.style, seed=seed), scene.realism)
    for k in range(frames):
        t = k / FRAME_RATE_HZ
        poses = poses_at(t)
        frame = renderer.render(poses, k, bath=BathState(*DRIVE, t), shadows=scene.shadows)
        yield t, frame, np.array([p.theta_rad for p in poses])
