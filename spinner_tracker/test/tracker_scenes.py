"""Test scenes for spinner_tracker: frames rendered by spinner_sim's renderer (real CAD outlines)."""

from __future__ import annotations

from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose

# Two spinners, left one "main" (+1), right one "phase_drift" (-1), 30 mm apart.
CENTRES_MM = ((-15.0, 2.0), (15.0, -3.0))


def make_renderer(width_px: int = 720, height_px: int = 480, px_per_mm: float = 12.0, mirror: bool = False,
                  **style) -> FrameRenderer:
    camera = CameraModel(width_px=width_px, height_px=height_px, px_per_mm=px_per_mm, mirror=mirror)
    return FrameRenderer(camera, SceneStyle(**style))


def two_spinners(theta_left_rad: float, theta_right_rad: float, designs=("main", "phase_drift"),
                 chiralities=(1, -1)) -> list[SpinnerPose]:
    return [SpinnerPose(designs[0], chiralities[0], CENTRES_MM[0], theta_left_rad),
            SpinnerPose(designs[1], chiralities[1], CENTRES_MM[1], theta_right_rad)]
