"""Image-to-lab calibration: pixels to millimetres and image angles to lab angles.

Conventions (shared by all packages):

- Image: column ``u`` to the right, row ``v`` DOWN, pixel centres at integers.
- Lab: millimetres seen from above, ``x`` to the right, ``y`` up; angles
  counter-clockwise seen from above.
- An unmirrored camera with ``rotation_rad = 0`` maps lab ``(x, y)`` to
  ``u = cu + s (x - x0)``, ``v = cv - s (y - y0)`` with ``s = px_per_mm``; so a
  counter-clockwise turn on screen is counter-clockwise from above.
- ``rotation_rad`` rotates the scene on screen: a lab direction at angle a
  appears at a + rotation_rad (counter-clockwise on screen, before the mirror);
  ``mirror`` then flips the image left-right (u -> -u about ``centre_px``), a
  camera seen through a mirror. This is spinner_sim's CameraModel convention.
  A mirrored camera reverses the sense of rotation, which
  :meth:`Calibration.image_to_lab_angle` undoes.
- Image angles used by the tracker are counter-clockwise ON SCREEN, i.e. in the
  frame (u, -v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Calibration:
    """Pixels <-> lab millimetres.

    px_per_mm: scale (pixels per millimetre), > 0.
    centre_px: image point (u, v) in pixels that sees ``centre_mm``.
    centre_mm: lab point (x, y) in mm seen at ``centre_px``.
    rotation_rad: on-screen rotation of the lab directions (counter-clockwise).
    mirror: True if the image is mirrored left-right (after the rotation).
    lamp_azimuth_rad: the lamp's direction seen from the bath, counter-clockwise from the lab's x axis (rad),
    as ``calibrate-camera`` measures it from the spinners' glints; None: not calibrated (the tracker learns
    it from the glints as it goes, :mod:`spinner_tracker.glints`).
    """

    px_per_mm: float = 12.0
    centre_px: tuple[float, float] = (639.5, 511.5)
    centre_mm: tuple[float, float] = (0.0, 0.0)
    rotation_rad: float = 0.0
    mirror: bool = False
    lamp_azimuth_rad: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.px_per_mm) and self.px_per_mm > 0):
            raise ValueError(f"calibration.px_per_mm must be a positive number, got {self.px_per_mm!r}")
        if not math.isfinite(self.rotation_rad):
            raise ValueError(f"calibration.rotation_rad must be finite, got {self.rotation_rad!r}")
        if self.lamp_azimuth_rad is not None and not math.isfinite(self.lamp_azimuth_rad):
            raise ValueError(f"calibration.lamp_azimuth_rad must be finite or null, got {self.lamp_azimuth_rad!r}")
        for name in ("centre_px", "centre_mm"):
            value = getattr(self, name)
            if len(value) != 2 or not all(math.isfinite(float(c)) for c in value):
                raise ValueError(f"calibration.{name} must be two finite numbers, got {value!r}")

    @property
    def angle_sign(self) -> float:
        """+1 if counter-clockwise on screen is counter-clockwise from above, else -1."""
        return -1.0 if self.mirror else 1.0

    def px_to_mm(self, u_px: float, v_px: float) -> tuple[float, float]:
        """Lab position (x_mm, y_mm) of the image point (u_px, v_px)."""
        a = (u_px - self.centre_px[0]) / self.px_per_mm
        b = -(v_px - self.centre_px[1]) / self.px_per_mm
        if self.mirror:
            a = -a
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        return (self.centre_mm[0] + c * a + s * b, self.centre_mm[1] - s * a + c * b)

    def mm_to_px(self, x_mm: float, y_mm: float) -> tuple[float, float]:
        """Image point (u_px, v_px) of the lab position (x_mm, y_mm)."""
        dx, dy = x_mm - self.centre_mm[0], y_mm - self.centre_mm[1]
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        a, b = c * dx - s * dy, s * dx + c * dy
        if self.mirror:
            a = -a
        return (self.centre_px[0] + self.px_per_mm * a, self.centre_px[1] - self.px_per_mm * b)

    def image_to_lab_angle(self, angle_image_rad: float) -> float:
        """A rotation increment counter-clockwise on screen -> counter-clockwise from above."""
        return self.angle_sign * angle_image_rad

    def lab_to_image_direction(self, azimuth_rad: float) -> float:
        """A lab direction (counter-clockwise from the lab's x axis, rad) as an image angle (CCW on screen, rad)."""
        on_screen = azimuth_rad + self.rotation_rad
        return math.pi - on_screen if self.mirror else on_screen

    def image_to_lab_direction(self, angle_image_rad: float) -> float:
        """An image angle (CCW on screen, rad) as a lab direction (CCW from the lab's x axis, rad, in [-pi, pi])."""
        on_screen = math.pi - angle_image_rad if self.mirror else angle_image_rad
        return math.remainder(on_screen - self.rotation_rad, 2.0 * math.pi)

    @classmethod
    def from_dict(cls, data: dict) -> Calibration:
        """Build from a mapping with the field names above (missing keys keep defaults)."""
        known = {"px_per_mm", "centre_px", "centre_mm", "rotation_rad", "mirror", "lamp_azimuth_rad"}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"calibration: unknown field(s) {sorted(unknown)}; known: {sorted(known)}")
        kwargs: dict = {}
        for key, value in data.items():
            if key in ("centre_px", "centre_mm"):
                kwargs[key] = (float(value[0]), float(value[1]))
            elif key == "mirror":
                kwargs[key] = bool(value)
            elif key == "lamp_azimuth_rad":
                kwargs[key] = None if value is None else float(value)
            else:
                kwargs[key] = float(value)
        return cls(**kwargs)
