"""Benchmark of spinner_tracker: accuracy, unwrapping, identity and speed.

Run: ``.venv/bin/python bench/bench_tracker.py [--quick] [--part accuracy|realism|unwrap|speed]``
(single core; 5.5 minutes of CPU time measured, 19 minutes of wall time at load 9 on 2 cores).

Frames come from spinner_sim's renderer (real CAD outlines), never from the
tracker's own model. The baseline, measured in the same run, is the paper's
approach: whole-ROI rigid ECC registration of each frame against the first,
without seeding (identity start), angles unwrapped with np.unwrap(3 theta) / 3.

1. Accuracy (targets: 12 px/mm, blur 1 px, noise 5 DN, illumination gradient:
   RMS <= 0.02 deg, max <= 0.1 deg; noise 20 DN, blur 2.5 px or 6 px/mm:
   RMS <= 0.1 deg). Two spinners turning at +0.9 and -1.3 rad/s, 3 fps.
2. Identity: swaps counted over every rendered accuracy run (target: 0).
   Realism, at the default run's camera (576 x 240 px, 12 px/mm, the reference pair
   turning at 0.19 and 0.17 rad/s, 3 fps, 90 Hz, 1.6 g): clean frames, each effect
   of the ``lab`` preset alone (waves, strobe jitter, shake, flicker, rim glints,
   meniscus highlight) and all together (``lab``: targets RMS <= 0.03 deg, max <=
   0.1 deg, zero slips, status OK throughout; clean: no worse than 0.013 deg RMS),
   then the designed hard scenes of spinner_sim.hard_frames (an OK angle must be
   a good angle); each beside the baseline on the same frames.
3. Unwrapping: one hour at 3 fps, 3 % dropped frames, an 8 s gap every 5 min,
   speeds that drift, stop and reverse; angle stream only (target: 0 slips).
4. Speed on one core: frames/s for 1280 x 1024 with 2, 8 and 32 spinners
   (target >= 300 frames/s with 2: ten times the fastest camera), from the thread's
   CPU time (so that other processes on a shared machine do not count), and the
   wall-clock p95 latency; the load average is printed beside it.
5. The second family: frames of spinner_tracker/test/independent_render.py (its own
   rasterisation, blur, noise, lighting, rings, spots, lamp glint, shake, flicker),
   its tuning cases and the cases held out of the tuning, with the default method
   and with "ecc" on the same frames (targets: clean RMS <= 0.02 deg; otherwise RMS
   <= 0.03 deg and max <= 0.1 deg; at most 2 % of frames not OK, none in the first
   ten). Besides RMS and max over the frames reported OK (each spinner's constant
   offset removed), the phase difference's bias (no offset removed: the tracker
   starts from the true angles). In parts 1 and 5 each RMS is also printed as a ratio
   to the Cramer-Rao bound of one frame's angle (its noise, contrast, blur and
   outline; the centre estimated too; the worse spinner's), the least standard
   deviation any method can reach on one frame.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "spinner_sim"), str(ROOT / "spinner_tracker"), str(ROOT / "spinner_tracker" / "test")]

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from independent_render import (  # noqa: E402  (the tests' second renderer)
    HELD_OUT_CASES,
    TUNING_CASES,
    Body,
    Case,
    IndependentRenderer,
    track_case,
)
from spinner_sim.hard_frames import CAMERA, SCENES, HardScene, render_scene  # noqa: E402
from spinner_sim.hard_frames import CENTRES_MM as RUN_CENTRES_MM  # noqa: E402
from spinner_sim.realism import PRESETS, CameraRealism  # noqa: E402
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose  # noqa: E402
from spinner_tracker.angle import PERIOD_RAD  # noqa: E402
from spinner_tracker.calibration import Calibration  # noqa: E402
from spinner_tracker.config import TrackerConfig  # noqa: E402
from spinner_tracker.speed import SpeedEstimator  # noqa: E402
from spinner_tracker.tracker import Tracker  # noqa: E402
from spinner_tracker.unwrap import AngleFollower, BranchUnwrapper  # noqa: E402

cv2.setNumThreads(1)

CENTRES_MM = ((-14.0, 3.0), (16.0, -5.0))
DESIGNS = (("main", 1), ("phase_drift", -1))
OMEGA_RAD_S = (0.9, -1.3)
THETA0_RAD = (0.3, -1.1)


def poses_at(t_s: float) -> list[SpinnerPose]:
    return [SpinnerPose(d, s, c, th0 + w * t_s)
            for (d, s), c, th0, w in zip(DESIGNS, CENTRES_MM, THETA0_RAD, OMEGA_RAD_S, strict=True)]


class UnseededEcc:
    """The baseline: each spinner's raw ROI registered (rigid ECC from identity) against the first."""

    def __init__(self, first: np.ndarray, centres_px: list[tuple[float, float]], half_px: int):
        self.half = half_px
        self.corners = [(round(u) - half_px, round(v) - half_px) for u, v in centres_px]
        self.templates = [self._crop(first, c) for c in self.corners]
        self.previous = [0.0] * len(self.corners)

    def _crop(self, image: np.ndarray, corner: tuple[int, int]) -> np.ndarray:
        u0, v0 = corner
        side = 2 * self.half + 1
        return image[v0 : v0 + side, u0 : u0 + side].astype(np.float32)

    def angles(self, image: np.ndarray) -> list[float]:
        out = []
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-7)
        for k, corner in enumerate(self.corners):
            warp = np.eye(2, 3, dtype=np.float32)
            try:
                _, warp = cv2.findTransformECC(self.templates[k], self._crop(image, corner), warp,
                                               cv2.MOTION_EUCLIDEAN, criteria, None, 1)
                angle = math.atan2(float(warp[0, 1]), float(warp[0, 0]))  # CCW on screen
            except cv2.error:
                angle = math.nan
            out.append(angle)
        return out


def match_ids(measurements, centres_px) -> int:
    """Identity swaps: measurements whose centre is nearer another spinner's true centre."""
    swaps = 0
    for k, m in enumerate(measurements):
        if math.isnan(m.x_px):
            continue
        d = [math.hypot(m.x_px - u, m.y_px - v) for u, v in centres_px]
        swaps += int(int(np.argmin(d)) != k)
    return swaps


def accuracy(label: str, px_per_mm: float, style: SceneStyle, frames: int, rms_target: float,
             max_target: float | None) -> tuple[bool, int]:
    camera = CameraModel(px_per_mm=px_per_mm)
    renderer = FrameRenderer(camera, style)
    times = np.arange(frames) / 3.0
    images = [renderer.render(poses_at(float(t)), i) for i, t in enumerate(times)]
    centres_px = [tuple(camera.lab_to_px(c)) for c in CENTRES_MM]
    truth = np.array([[w * t for w in OMEGA_RAD_S] for t in times])
    results: dict[str, np.ndarray] = {}
    swaps = 0
    for method in ("profile", "ecc", "moment"):
        tracker = Tracker(TrackerConfig(calibration=Calibration(px_per_mm=px_per_mm), method=method))
        est, statuses = [], []
        for i, (img, t) in enumerate(zip(images, times, strict=True)):
            ms = tracker.process(img, float(t), i)
            swaps += match_ids(ms, centres_px)
            est.append([m.theta_rad for m in ms])
            statuses += [str(m.status) for m in ms]
        bad = sum(s not in ("OK", "REACQUIRED") for s in statuses)
        results[method] = np.degrees(np.asarray(est) - truth)
        if bad:
            print(f"    {method}: {bad} measurements not OK")
    sizing = Tracker(TrackerConfig(calibration=Calibration(px_per_mm=px_per_mm)))
    sizing.process(images[0], 0.0, 0)  # the same ROI size as the tracker's
    baseline = UnseededEcc(images[0], centres_px, sizing.spinners[0].template.geometry.half_size_px)
    raw = np.array([baseline.angles(img) for img in images])
    unwrapped = np.unwrap(3 * np.nan_to_num(raw), axis=0) / 3
    results["baseline"] = np.degrees(unwrapped - truth)
    bound = max(sim_bound_deg(px_per_mm, style, k) for k in range(len(CENTRES_MM)))
    print(f"  {label}:   Cramer-Rao bound of one frame {bound:.4f} deg")
    ok = True
    for name, err in results.items():
        rms = float(np.sqrt(np.mean(err**2)))
        worst = float(np.max(np.abs(err)))
        failed = int(np.sum(np.abs(err) > 1.0))
        line = (f"    {name:9s} RMS {rms:9.4f} deg ({rms / bound:6.2f} x bound)  max {worst:9.4f} deg  "
                f"frames off by > 1 deg: {failed}")
        if name == "profile":
            passed = rms <= rms_target and (max_target is None or worst <= max_target)
            ok &= passed
            line += f"   target RMS <= {rms_target}" + (f", max <= {max_target}" if max_target else "")
            line += "  PASS" if passed else "  FAIL"
        print(line)
    return ok, swaps


def sim_bound_deg(px_per_mm: float, style: SceneStyle, body: int) -> float:
    """The Cramer-Rao bound (deg) of body ``body``'s angle in one frame at t = 0 with spinner_sim's scene
    ``style``: its Gaussian noise, contrast, blur, lighting gradient and the bodies' outlines and poses
    (the bound's noiseless frames from the independent renderer, which models exactly these)."""
    bodies = tuple(Body(d, c, centre, th0, w) for (d, c), centre, th0, w
                   in zip(DESIGNS, CENTRES_MM, THETA0_RAD, OMEGA_RAD_S, strict=True))
    case = Case("spinner_sim style", px_per_mm=px_per_mm, bodies=bodies, background_dn=style.background_dn,
                body_dn=style.spinner_dn, dome=0.0, blur_px=style.blur_px, noise_dn=max(style.noise_dn, 1e-3),
                shot_dn_per_dn=0.0, row_noise_dn=0.0, gradient=style.illumination_gradient, vignette=0.0)
    return math.degrees(IndependentRenderer(case).angle_bound_rad(body))


def _lab_effect(name: str) -> CameraRealism:
    """The lab preset with only one of its effects kept."""
    lab, clean = PRESETS["lab"], PRESETS["clean"]
    keep = {"waves": ("wave_gain", "exposure_s"), "strobe jitter": ("wave_gain", "exposure_s", "trigger_jitter_s"),
            "shake": ("shake_px_per_g",), "flicker": ("flicker", "exposure_s"),
            "glints": ("glint_dn", "glint_lobe_deg"), "meniscus": ("meniscus_dn", "meniscus_offset_mm")}[name]
    return CameraRealism(**{**clean.__dict__, **{k: getattr(lab, k) for k in keep}})


def realism_run(label: str, scene: HardScene, frames: int, targets: dict | None,
                ok_bound_deg: float = 0.1) -> tuple[bool, int]:
    """Track one scene: per-spinner RMS and max (OK frames, from each spinner's first OK frame), statuses,
    120-degree slips and OK frames off by more than ok_bound_deg; beside the unseeded-ECC
    baseline on the same frames."""
    rendered = list(render_scene(scene, frames))
    tracker = Tracker(TrackerConfig(calibration=Calibration(px_per_mm=12.0,
                                                            centre_px=CAMERA.image_centre_px)))
    errors, ok, ref = [], [], [None, None]
    for k, (t, frame, truth) in enumerate(rendered):
        ms = tracker.process(frame, t, k)
        row, flags = [], []
        for i, (m, theta) in enumerate(zip(ms, truth, strict=True)):
            if ref[i] is None and str(m.status) == "OK":
                ref[i] = theta - m.theta_rad
            row.append(math.degrees(m.theta_rad + ref[i] - theta) if ref[i] is not None else math.nan)
            flags.append(str(m.status) == "OK")
        errors.append(row)
        ok.append(flags)
    err, ok_mask = np.array(errors), np.array(ok)
    slips = int(np.nansum(np.abs(err) > 60.0))
    good = np.where(ok_mask, err, np.nan)
    counted = np.maximum(ok_mask.sum(axis=0), 1)
    rms = np.where(ok_mask.any(axis=0), np.sqrt(np.nansum(good**2, axis=0) / counted), np.nan)
    worst = np.where(ok_mask.any(axis=0), np.nanmax(np.where(ok_mask, np.abs(err), 0.0), axis=0), np.nan)
    wrong_ok = int(np.sum(ok_mask & ~(np.abs(err) <= ok_bound_deg)))
    not_ok = int((~ok_mask).sum())
    centres = [tuple(CAMERA.lab_to_px(c)) for c in RUN_CENTRES_MM]
    sizing = Tracker(TrackerConfig(calibration=Calibration(px_per_mm=12.0)))
    sizing.process(rendered[0][1], 0.0, 0)
    half = sizing.spinners[0].template.geometry.half_size_px if sizing.spinners and sizing.spinners[0].template \
        else 76
    baseline = UnseededEcc(rendered[0][1], centres, half)
    raw = np.array([baseline.angles(f) for _, f, _ in rendered])
    truth = np.array([th for _, _, th in rendered])
    base = np.degrees(np.unwrap(3 * np.nan_to_num(raw), axis=0) / 3 - (truth - truth[0]))
    base_rms = np.sqrt(np.mean(base**2, axis=0))
    line = (f"    {label:22s} RMS {rms[0]:7.4f} {rms[1]:7.4f} deg  max {worst[0]:7.4f} {worst[1]:7.4f} deg  "
            f"not OK {not_ok:3d}/{err.size}  OK off > {ok_bound_deg} deg {wrong_ok:2d}  slips {slips}   "
            f"baseline (unseeded ECC) RMS {base_rms[0]:7.3f} {base_rms[1]:7.3f} deg")
    passed = True
    if targets is not None:
        passed = (rms.max() <= targets["rms"] and worst.max() <= targets.get("max", math.inf) and slips == 0
                  and (not targets.get("all_ok") or not_ok == 0))
        line += f"   target {targets['text']}  {'PASS' if passed else 'FAIL'}"
    elif wrong_ok:
        passed = False
        line += f"  FAIL (an OK angle off by more than {ok_bound_deg} deg)"
    print(line)
    return passed, slips


def realism(frames: int) -> bool:
    ok = True
    print("  default run's camera, each effect of the lab preset alone, then all (columns: spinner 1, 2):")
    ok &= realism_run("clean", SCENES["clean"], frames,
                      {"rms": 0.013, "text": "RMS <= 0.013 deg"})[0]
    for effect in ("waves", "strobe jitter", "shake", "flicker", "glints", "meniscus"):
        ok &= realism_run(effect, HardScene(effect, _lab_effect(effect)), frames, None)[0]
    ok &= realism_run("lab (all together)", SCENES["lab"], frames,
                      {"rms": 0.03, "max": 0.1, "all_ok": True, "text": "RMS <= 0.03, max <= 0.1 deg, all OK"})[0]
    print("  designed hard scenes (spinner_sim.hard_frames): an OK angle must be within 0.1 deg (0.25 deg with the "
          "meniscus highlight merged with the rim)")
    for name, bound in (("waves", 0.1), ("glints", 0.1), ("magnet_shadow", 0.1), ("meniscus", 0.25), ("all", 0.25)):
        ok &= realism_run(f"hard: {name}", SCENES[name], frames, None, bound)[0]
    return ok


def true_speed(t: np.ndarray) -> np.ndarray:
    """Drifting speed that stops and reverses (|alpha| < 0.005 rad/s^2)."""
    return 0.22 * np.cos(2 * np.pi * t / 900.0) + 0.05 * np.sin(2 * np.pi * t / 130.0)


def unwrap_hour(seed: int = 5) -> bool:
    rng = np.random.default_rng(seed)
    fps, duration_s = 3.0, 3600.0
    t = np.arange(0.0, duration_s, 1.0 / fps)
    dt = 1.0 / fps
    theta = np.cumsum(true_speed(t)) * dt
    keep = rng.random(t.size) >= 0.03
    for start in np.arange(120.0, duration_s, 300.0):  # an 8 s gap every five minutes
        keep &= ~((t >= start) & (t < start + 8.0))
    t_kept, theta_kept = t[keep], theta[keep]
    raw = (theta_kept + rng.normal(0.0, math.radians(0.02), t_kept.size)) % PERIOD_RAD
    follower = AngleFollower(BranchUnwrapper(), SpeedEstimator())
    est = np.empty_like(raw)
    resets = 0
    for i, (r, ti) in enumerate(zip(raw, t_kept, strict=True)):
        result = follower.update(float(r), float(ti))
        est[i] = result.theta_rad
        resets += int(result.reset)
    branch = np.round((est - theta_kept - (est[0] - theta_kept[0])) / PERIOD_RAD)
    slips = int(np.count_nonzero(np.diff(branch)))
    plain = np.unwrap(3 * raw) / 3
    plain_branch = np.round((plain - theta_kept - (plain[0] - theta_kept[0])) / PERIOD_RAD)
    plain_slips = int(np.count_nonzero(np.diff(plain_branch)))
    alpha = float(np.max(np.abs(np.gradient(true_speed(t), t))))
    print(f"  1 h at 3 fps, {100 * (1 - keep.mean()):.1f} % frames missing (3 % dropped + 8 s gaps every 5 min), "
          f"|omega| <= {np.max(np.abs(true_speed(t))):.2f} rad/s, |alpha| <= {alpha:.4f} rad/s^2")
    print(f"    speed-predicted branch: {slips} slips, {resets} unwrap resets   "
          f"baseline np.unwrap(3 theta)/3: {plain_slips} slips   target 0 slips  {'PASS' if slips == 0 else 'FAIL'}")
    return slips == 0


def grid_poses(n: int, theta_rad: float) -> list[SpinnerPose]:
    if n == 2:
        return [SpinnerPose("main", 1, c, theta_rad) for c in CENTRES_MM]
    cols = 8 if n >= 8 else n
    rows = max(1, n // cols)
    xs = (np.arange(cols) - (cols - 1) / 2) * 12.8
    ys = (np.arange(rows) - (rows - 1) / 2) * 20.0
    return [SpinnerPose("main", 1 if (i + j) % 2 else -1, (float(x), float(y)), theta_rad * (1 + 0.1 * i))
            for j, y in enumerate(ys) for i, x in enumerate(xs)][:n]


def speed(counts: tuple[int, ...], frames: int) -> bool:
    """Cost per frame; also counts identity swaps (centres jitter by 0.3 mm, neighbours 12.8 mm apart)."""
    camera = CameraModel()
    renderer = FrameRenderer(camera, SceneStyle(jitter_mm=0.3))
    ok = True
    for n in counts:
        poses = [grid_poses(n, 0.05 * i) for i in range(frames)]
        images = [renderer.render(p, i) for i, p in enumerate(poses)]
        tracker = Tracker(TrackerConfig())
        tracker.process(images[0], 0.0, 0)
        assert len(tracker.spinners) == n, f"expected {n} spinners, found {len(tracker.spinners)}"
        order = [int(np.argmin([math.hypot(a[0] - u, a[1] - v) for u, v in
                                (camera.lab_to_px(q.centre_mm) for q in poses[0])]))
                 for a in tracker.anchors.anchors_px or []]
        latencies, cpu, swaps, untrusted = [], [], 0, 0
        for rep in range(3):
            for i, img in enumerate(images[1:], start=1):
                k = rep * frames + i
                start, start_cpu = time.perf_counter(), time.thread_time()
                measurements = tracker.process(img, k / 30.0, k)
                cpu.append(time.thread_time() - start_cpu)
                latencies.append(time.perf_counter() - start)
                drawn = [tuple(c) for c in camera.lab_to_px(renderer.centres_mm(poses[i], i))]
                swaps += match_ids(measurements, [drawn[j] for j in order])
                untrusted += sum(str(m.status) not in ("OK", "REACQUIRED") for m in measurements)
        lat, cpu_s = np.asarray(latencies), np.asarray(cpu)
        fps = 1.0 / cpu_s.mean()
        centres = [(round(m.x_px), round(m.y_px)) for m in tracker.process(images[1], 1e3, 10**6)]
        baseline = UnseededEcc(images[0], centres, tracker.spinners[0].template.geometry.half_size_px)
        start_cpu = time.thread_time()
        for img in images[1:]:
            baseline.angles(img)
        base_fps = (len(images) - 1) / (time.thread_time() - start_cpu)
        line = (f"  {n:3d} spinners: {fps:7.1f} frames/s of CPU ({1e3 * cpu_s.mean():6.2f} ms/frame, "
                f"{1e3 * cpu_s.mean() / n:5.2f} ms/spinner; wall p95 {1e3 * np.percentile(lat, 95):6.2f} ms)   "
                f"baseline unseeded ECC: {base_fps:6.1f} frames/s   ratio {fps / base_fps:5.1f}x   "
                f"id swaps {swaps}, not OK {untrusted}")
        ok &= swaps == 0
        if n == 2:
            passed = fps >= 300.0
            ok &= passed
            line += f"   target >= 300 frames/s  {'PASS' if passed else 'FAIL'}"
        print(line)
    return ok


def independent(frames: int) -> bool:
    """Part 5: the independent renderer's cases, the default method beside "ecc" on the same frames."""
    ok = True
    for group, cases in (("tuning cases", TUNING_CASES), ("held out of the tuning", HELD_OUT_CASES)):
        print(f"  {group}:")
        for name, case in cases.items():
            renderer = IndependentRenderer(case)
            bound = math.degrees(max(renderer.angle_bound_rad(k) for k in range(len(case.bodies))))
            clean = case.wave_dn == 0 and case.lamp_dn == 0 and case.body_spots == 0 and case.shake_px == 0 \
                and case.flicker == 0
            rms_target, max_target = (0.02, math.inf) if clean else (0.03, 0.1)
            print(f"    {name} ({case.width_px} x {case.height_px}, {case.px_per_mm:g} px/mm, {frames} frames; "
                  f"Cramer-Rao bound of one frame {bound:.4f} deg)")
            for method in ("profile", "ecc"):
                r = track_case(case, frames, method=method)
                rms, worst = r.rms_max_deg()
                early = sum(not all(row) for row in r.ok[:10])
                bias = float(np.mean(r.phase_error_deg[r.ok.all(axis=1)])) if r.ok.all(axis=1).any() else math.nan
                line = (f"      {method:8s} RMS {rms:7.4f} deg ({rms / bound:5.2f} x bound)  max {worst:7.4f} deg  "
                        f"not OK {100 * r.not_ok_share:4.1f} % (first ten frames: {early})  phase bias {bias:+.4f} deg")
                if method == "profile":
                    passed = rms <= rms_target and worst <= max_target and r.not_ok_share <= 0.02 and early == 0
                    ok &= passed
                    line += (f"   target RMS <= {rms_target}" + ("" if clean else f", max <= {max_target}")
                             + f", <= 2 % not OK, none early  {'PASS' if passed else 'FAIL'}")
                print(line)
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames (a smoke run, not the figures)")
    parser.add_argument("--part", choices=("all", "accuracy", "realism", "unwrap", "speed", "independent"),
                        default="all",
                        help="run one part only (default: all)")
    args = parser.parse_args()
    n = 30 if args.quick else 150
    print("spinner_tracker benchmark (single core); method 'profile' is the default, 'baseline' the paper's")
    results = []
    if args.part in ("all", "accuracy"):
        print("1. accuracy on rendered frames (theta error vs ground truth):")
        swaps = 0
        for label, ppm, style, rms_t, max_t in (
            ("12 px/mm, blur 1 px, noise 5 DN, gradient + ring light", 12.0, SceneStyle(seed=1), 0.02, 0.1),
            ("noise 20 DN", 12.0, SceneStyle(noise_dn=20.0, seed=2), 0.1, None),
            ("blur 2.5 px", 12.0, SceneStyle(blur_px=2.5, seed=3), 0.1, None),
            ("6 px/mm", 6.0, SceneStyle(seed=4), 0.1, None),
        ):
            ok, s = accuracy(label, ppm, style, n, rms_t, max_t)
            results.append(ok)
            swaps += s
        print(f"2. identity swaps over all rendered accuracy runs: {swaps}   target 0  "
              f"{'PASS' if swaps == 0 else 'FAIL'}")
        results.append(swaps == 0)
    if args.part in ("all", "realism"):
        print("2b. realism (spinner_sim.realism, spinner_sim.hard_frames):")
        results.append(realism(45 if args.quick else 300))
    if args.part in ("all", "unwrap"):
        print("3. unwrapping:")
        results.append(unwrap_hour())
    if args.part in ("all", "speed"):
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
        print(f"4. speed, 1280 x 1024 frames, one core (load average {load}; {os.cpu_count()} cores):")
        results.append(speed((2, 8, 32), 8 if args.quick else 20))
    if args.part in ("all", "independent"):
        print("5. the independent renderer (spinner_tracker/test/independent_render.py):")
        results.append(independent(30 if args.quick else 90))
    print(f"summary: {sum(results)}/{len(results)} targets met")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
