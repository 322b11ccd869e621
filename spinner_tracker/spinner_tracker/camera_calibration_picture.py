"""The annotated picture of a camera calibration, for a person to check it at a glance.

On the last frame (enlarged to at least ``MIN_WIDTH_PX``): each spinner's CAD
outline at the measured scale, centre and best-matching angle (green when its
checks passed, red otherwise), its anchor, id and figures; the lab axes as
calibrated, 10 mm long; a header with the scale, the rotation, the mirror flag, the
verdict and the failed checks.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from spinner_tracker.camera_calibration import CalibrationResult, SpinnerSpec

MIN_WIDTH_PX = 1000
GREEN, RED, YELLOW, WHITE = (60, 220, 60), (60, 60, 255), (0, 220, 255), (255, 255, 255)


def draw_calibration(result: CalibrationResult, spinners: list[SpinnerSpec]) -> np.ndarray:
    """BGR picture of ``result`` (spinners: the rig description's, by id)."""
    assert result.image is not None
    zoom = max(1, math.ceil(MIN_WIDTH_PX / result.image.shape[1]))
    canvas = cv2.cvtColor(cv2.resize(result.image, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST),
                          cv2.COLOR_GRAY2BGR)
    cal = result.calibration
    failed = [c.item for c in result.checks if not c.ok]

    def screen(u: float, v: float) -> tuple[int, int]:
        return round((u + 0.5) * zoom - 0.5), round((v + 0.5) * zoom - 0.5)

    for s in result.spinners:
        outline = spinners[s.id - 1].outline_mm
        shown = s.chirality_observed * (-1 if cal.mirror else 1)
        if shown == -1:
            outline = outline * np.array([-1.0, 1.0])
        c, sn = math.cos(s.outline_angle_rad), math.sin(s.outline_angle_rad)
        x, y = outline[:, 0] * c - outline[:, 1] * sn, outline[:, 0] * sn + outline[:, 1] * c
        points = np.array([screen(s.anchor_px[0] + cal.px_per_mm * a, s.anchor_px[1] - cal.px_per_mm * b)
                           for a, b in zip(x, y, strict=True)], np.int32)
        colour = RED if any(item.startswith(f"spinner {s.id} ") for item in failed) else GREEN
        cv2.polylines(canvas, [points], True, colour, 1, cv2.LINE_AA)
        centre = screen(*s.anchor_px)
        cv2.drawMarker(canvas, centre, YELLOW, cv2.MARKER_CROSS, 12, 1, cv2.LINE_AA)
        lines = [f"{s.id}: {s.design} {s.chirality_observed:+d} at {s.anchor_px[0]:.2f}, {s.anchor_px[1]:.2f} px",
                 f"{s.px_per_mm:.4f} px/mm, blur {s.edge_blur_px:.2f} px",
                 f"bath {s.background_dn:.0f} body {s.body_dn:.0f} DN, clipped {100 * s.saturated_fraction:.1f} %"]
        top = max(centre[1] - round(cal.px_per_mm * 6.5 * zoom) - 16 * len(lines), 36)
        for k, text in enumerate(lines):
            cv2.putText(canvas, text, (max(centre[0] - 150, 2), top + 16 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                        colour, 1, cv2.LINE_AA)
    # the lab axes, 10 mm long, in a bottom corner (the right one for a mirrored camera)
    h, w = canvas.shape[:2]
    origin = np.array([w - 20.0 if cal.mirror else 20.0, h - 20.0])
    for angle_screen, label in ((cal.rotation_rad, "x"), (cal.rotation_rad + math.pi / 2, "y")):
        direction = np.array([math.cos(angle_screen), -math.sin(angle_screen)])
        if cal.mirror:
            direction[0] = -direction[0]
        tip = origin + direction * cal.px_per_mm * 10.0 * zoom
        cv2.arrowedLine(canvas, tuple(np.round(origin).astype(int)), tuple(np.round(tip).astype(int)), WHITE, 1,
                        cv2.LINE_AA, tipLength=0.1)
        cv2.putText(canvas, label, tuple(np.round(tip + direction * 10).astype(int)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    WHITE, 1, cv2.LINE_AA)
    cv2.putText(canvas, "10 mm", (int(origin[0]) + (-50 if cal.mirror else 6), int(origin[1]) - 6),
                cv2.FONT_HERSHEY_SIMPLEX, 0.4, WHITE, 1, cv2.LINE_AA)
    verdict = "OK" if not failed else "FAIL: " + ", ".join(failed)
    header = (f"{cal.px_per_mm:.4f} px/mm  rotation {math.degrees(cal.rotation_rad):.2f} deg  "
              f"mirror {'yes' if cal.mirror else 'no'}  {verdict}")
    cv2.putText(canvas, header, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, GREEN if not failed else RED, 1, cv2.LINE_AA)
    return canvas
