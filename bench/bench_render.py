"""Frame-renderer speed: 1280x1024 and the default run's 576x240, two main spinners, one core.

Run: .venv/bin/python bench/bench_render.py
Prints frames/s of spinner_sim.render.FrameRenderer and of a naive baseline
measured in the same run (whole frame supersampled 4x with cv2.fillPoly,
INTER_AREA downsampling, illumination multiply, full-frame blur and noise),
their ratio, and the pixel-area agreement of the two renderings; then the
default run's frame size with the ``clean`` and ``lab`` realism (strobed caustics
of the model's waves, shake, flicker, glints; target >= 30 frames/s with ``lab``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "spinner_sim"))

from spinner_sim.outlines import load_outline
from spinner_sim.realism import PRESETS, BathState
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose, body_to_lab


def naive_render(renderer: FrameRenderer, poses: list[SpinnerPose], frame_index: int) -> np.ndarray:
    """Straightforward render: rasterise the whole frame at supersample x resolution."""
    cam, st = renderer.camera, renderer.style
    ss, shift = st.supersample, 8
    big = np.zeros((cam.height_px * ss, cam.width_px * ss), np.uint8)
    for pose in poses:
        uv = cam.lab_to_px(body_to_lab(load_outline(pose.design, pose.chirality),
                                       pose.centre_mm, pose.theta_rad))
        sub = (uv + 0.5) * ss - 0.5  # sub-pixel centres at integers
        cv2.fillPoly(big, [np.round(sub * (1 << shift)).astype(np.int32)], 255, cv2.LINE_8, shift)
    cov = cv2.resize(big, (cam.width_px, cam.height_px), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    bg = st.background_dn * renderer.illumination
    img = (bg + cov * (st.spinner_dn - st.background_dn) * renderer.illumination).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), st.blur_px)
    rng = np.random.default_rng([st.seed, frame_index])
    img += rng.normal(0.0, st.noise_dn, img.shape).astype(np.float32)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def fps(fn, n: int) -> float:
    fn(0)
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - t0)


def main() -> int:
    cv2.setNumThreads(1)
    renderer = FrameRenderer(CameraModel(), SceneStyle(jitter_mm=0.01))
    poses = [SpinnerPose("main", 1, (-14.0, 0.0), 0.3), SpinnerPose("main", 1, (14.0, 0.0), 1.1)]
    fast = fps(lambda i: renderer.render(poses, i), 150)
    naive = fps(lambda i: naive_render(renderer, poses, i), 8)
    clean = FrameRenderer(CameraModel(), SceneStyle(background_dn=0, spinner_dn=255, illumination_gradient=0,
                                                    ring_light=False, noise_dn=0, blur_px=1.0))
    a_fast = clean.render(poses, 0).astype(np.float64).sum() / 255
    a_naive = naive_render(clean, poses, 0).astype(np.float64).sum() / 255
    print(f"naive full-frame supersampled render: {naive:.1f} frames/s (baseline)")
    print(f"ROI renderer (1280x1024, 2 spinners, 1 thread): {fast:.1f} frames/s")
    print(f"blob area px: ROI {a_fast:.1f}, naive {a_naive:.1f} (ratio {a_naive / a_fast:.5f})")
    print(f"speed-up {fast / naive:.1f}x; target >= 30 frames/s: {'met' if fast >= 30 else 'NOT met'}")
    run_camera = CameraModel(width_px=576, height_px=240, px_per_mm=12.0)
    ok = fast >= 30
    for name in ("clean", "lab"):
        realistic = FrameRenderer(run_camera, SceneStyle(seed=1), PRESETS[name])
        realistic.render(poses, 0, bath=BathState(90.0, 1.6, 0.0))  # builds the wave grids once
        rate = fps(lambda i, r=realistic: r.render(poses, i, bath=BathState(90.0, 1.6, i / 3.0)), 150)
        line = f"default run's frame 576x240, realism {name!r}: {rate:.1f} frames/s"
        if name == "lab":
            ok &= rate >= 30
            line += f"; target >= 30 frames/s: {'met' if rate >= 30 else 'NOT met'}"
        print(line)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
