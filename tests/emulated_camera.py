"""An emulated GigE Vision camera that images rendered spinners (test code only, never imported by the product).

What is real: Aravis 0.8's own fake GigE Vision camera (``ArvGvFakeCamera`` from
Debian's libaravis-0.8-0): the GVCP control protocol and the GVSP stream over UDP on
the loopback interface, the camera's GenICam XML (Width, Height, OffsetX/Y,
ExposureTimeAbs, GainRaw, AcquisitionFrameRate, PixelFormat), its frame clock and
frame ids; and on the other side the project's unchanged ``AravisSource`` reading it
through Aravis's GObject API, exactly as it reads a camera on the network.

What is emulated: the sensor. The fake camera's fill-pattern hook, which normally
draws a diagonal ramp, is given spinner_sim's renderer: each frame is the scene at the
wall time of the exposure, cropped to the camera's ROI, with the exposure time and
gain the camera holds applied as a linear response (``response``). The hook is set
through ctypes on libaravis itself: in 0.8.26 the GObject-introspection annotation of
``arv_fake_camera_set_fill_pattern`` is ``(scope call)``, so a Python callback given
through ``gi`` is freed when the call returns and the camera thread then crashes on
it (segmentation fault; fixed upstream in 0.9.1 with a destroy notifier).

In a test: ``with FakeSpinnerCamera(scene) as cam: AravisSource(cam.device, ...)``.
For processes: ``python tests/emulated_camera.py --scene scene.yaml [--records frames.csv]`` prints
``ready DEVICE SERIAL`` once it streams and runs until SIGINT/SIGTERM; with ``--records`` it
then writes what it drew (:func:`write_records`: raw frame id, scene time, each spinner's
rendered angle), for a test to judge a tracker that ran in another process. Only one fake
camera can hold 127.0.0.1:3956, so a file lock serialises concurrent test sessions.
"""

from __future__ import annotations

import argparse
import ctypes
import fcntl
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose

LIB_ARAVIS = "libaravis-0.8.so.0"
LIB_GOBJECT = "libgobject-2.0.so.0"
APT_HINT = ("Debian's Aravis is missing: run `make camera-setup` "
            "(as root: apt-get install -y libaravis-0.8-0 gir1.2-aravis-0.8 aravis-tools python3-gi)")
PIXEL_FORMAT_MONO_8 = 0x01080001
# Registers of the fake camera (arvfakecamera.h, 0.8.26)
REG_WIDTH, REG_HEIGHT = 0x100, 0x104
REG_SENSOR_HEIGHT, REG_SENSOR_WIDTH = 0x118, 0x11C
REG_FRAME_PERIOD_US = 0x138
REFERENCE_EXPOSURE_US = 10000.0
"""The fake camera's default exposure: the renderer's scene brightness holds at this exposure and gain 0."""
LOCK_TIMEOUT_S = 300.0
MAX_LATE_SLOTS = 3
"""A frame rendered ahead for a slot older than this is stale (a stream stopped since): rendered anew."""

_FILL = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint32, ctypes.c_uint32)


def response(exposure_us: float, gain: float) -> float:
    """The emulated sensor's signal factor: linear in exposure, ``gain`` in dB (the fake's GainRaw steps)."""
    return exposure_us / REFERENCE_EXPOSURE_US * 10.0 ** (gain / 20.0)


def _load_aravis() -> tuple[ctypes.CDLL, ctypes.CDLL]:
    """libaravis and libgobject with the signatures used here; RuntimeError saying what to install."""
    try:
        lib, gobject = ctypes.CDLL(LIB_ARAVIS), ctypes.CDLL(LIB_GOBJECT)
    except OSError as exc:
        raise RuntimeError(f"{APT_HINT} ({exc})") from exc
    ptr, u32 = ctypes.c_void_p, ctypes.c_uint32
    signatures = {
        "arv_gv_fake_camera_new": ([ctypes.c_char_p, ctypes.c_char_p], ptr),
        "arv_gv_fake_camera_is_running": ([ptr], ctypes.c_int),
        "arv_gv_fake_camera_get_fake_camera": ([ptr], ptr),
        "arv_fake_camera_set_fill_pattern": ([ptr, _FILL, ptr], None),
        "arv_fake_camera_write_register": ([ptr, u32, u32], ctypes.c_int),
        "arv_fake_camera_read_register": ([ptr, u32, ctypes.POINTER(u32)], ctypes.c_int),
        "arv_buffer_get_data": ([ptr, ctypes.POINTER(ctypes.c_size_t)], ptr),
        "arv_buffer_get_image_width": ([ptr], ctypes.c_int),
        "arv_buffer_get_image_height": ([ptr], ctypes.c_int),
        "arv_buffer_get_image_x": ([ptr], ctypes.c_int),
        "arv_buffer_get_image_y": ([ptr], ctypes.c_int),
        "arv_buffer_get_frame_id": ([ptr], ctypes.c_uint64),
    }
    for name, (argtypes, restype) in signatures.items():
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = argtypes, restype
    gobject.g_object_unref.argtypes, gobject.g_object_unref.restype = [ptr], None
    return lib, gobject


def require_aravis() -> None:
    """Raise AssertionError with the install command unless libaravis and the venv's ``gi`` + typelib work."""
    try:
        _load_aravis()
        import gi

        gi.require_version("Aravis", "0.8")
        from gi.repository import Aravis  # noqa: F401
    except (RuntimeError, ImportError, ValueError) as exc:
        raise AssertionError(f"{APT_HINT}: {exc}") from exc


@dataclass
class SpinnerMotion:
    """One spinner turning at a constant speed about a fixed centre."""

    design: str = "main"
    chirality: int = 1
    position_mm: tuple[float, float] = (0.0, 0.0)
    theta0_rad: float = 0.0
    omega_rad_s: float = 0.0


@dataclass
class Scene:
    """What the emulated camera looks at: the sensor (CameraModel = full sensor), the look, the spinners.

    The spinners turn at constant speed, or, with ``model`` (a spinner_sim model mapping, e.g.
    ``{drive: {frequency_hz: 90, gamma_g: 1.6}}``), as the paper's model moves them at that
    drive from their ``theta0_rad`` with free speed ``omega_rad_s`` (the drive is assumed held:
    the emulated sensor does not listen to the shaker).
    """

    camera: CameraModel = field(default_factory=lambda: CameraModel(640, 480, 12.0))
    style: SceneStyle = field(default_factory=SceneStyle)
    spinners: list[SpinnerMotion] = field(default_factory=list)
    model: dict | None = None

    def __post_init__(self) -> None:
        self._motion = _ModelMotion(self) if self.model is not None else None

    def poses_at(self, t_s: float) -> list[SpinnerPose]:
        if self._motion is not None:
            theta = self._motion.theta_at(t_s)
        else:
            theta = [s.theta0_rad + s.omega_rad_s * t_s for s in self.spinners]
        return [SpinnerPose(s.design, s.chirality, tuple(s.position_mm), float(a))
                for s, a in zip(self.spinners, theta, strict=True)]

    @classmethod
    def from_dict(cls, data: dict) -> Scene:
        """From ``{camera: CameraModel fields, style: SceneStyle fields, spinners: [SpinnerMotion fields],
        model: optional spinner_sim model mapping}``."""
        camera = dict(data.get("camera") or {})
        for key in ("centre_mm",):
            if key in camera:
                camera[key] = tuple(camera[key])
        return cls(CameraModel(**camera), SceneStyle(**(data.get("style") or {})),
                   [SpinnerMotion(**{**s, "position_mm": tuple(s.get("position_mm", (0.0, 0.0)))})
                    for s in data.get("spinners") or []], data.get("model"))


class _ModelMotion:
    """The spinners' angles from spinner_sim's SimRig, integrated forward once and kept for earlier times."""

    def __init__(self, scene: Scene):
        from spinner_sim.params import from_dict
        from spinner_sim.rig import SimRig

        spinners = [{"design": s.design, "chirality": s.chirality, "position_mm": list(s.position_mm),
                     "free_speed_rad_s": s.omega_rad_s, "theta0_rad": s.theta0_rad} for s in scene.spinners]
        self.rig = SimRig(from_dict({**(scene.model or {}), "spinners": spinners}))
        self.times = [0.0]
        self.thetas = [self.rig.theta_rad]
        self.lock = threading.Lock()  # the camera's render-ahead thread and a test may ask at once

    def theta_at(self, t_s: float) -> np.ndarray:
        with self.lock:
            if t_s > self.times[-1]:
                self.rig.advance_to(t_s)
                self.times.append(t_s)
                self.thetas.append(self.rig.theta_rad)
            history = np.array(self.thetas)
            return np.array([np.interp(t_s, self.times, history[:, k]) for k in range(history.shape[1])])


@dataclass(frozen=True)
class FrameRecord:
    """What the emulated sensor drew for one frame (kept for tests to compare with what arrived)."""

    raw_frame_id: int
    t_s: float
    """Scene time of the frame: its slot on the camera's frame clock, seconds since the camera started."""
    frame_index: int
    """The frame-clock slot (seeds the renderer's noise)."""
    exposure_us: int
    gain: int
    roi_px: tuple[int, int, int, int]


class FakeSpinnerCamera:
    """Aravis's fake GigE Vision camera on ``interface`` streaming the rendered ``scene``.

    The fake camera's thread sends a frame in every slot of its frame clock (multiples
    of the frame period on the wall clock) that it is ready for; a frame that takes
    longer than a period to fill makes it skip slots. So that the emulated sensor, like
    a real one, costs the frame clock nothing, the next slot's frame is rendered ahead on
    a thread of its own and the fill hook only copies it; if rendering falls behind, the
    newest rendered scene goes out (counted in ``late_frames``, its own slot recorded).
    Only the first frame of a stream and a change of settings render in the hook.
    """

    def __init__(self, scene: Scene, serial: str = "SPIN0001", interface: str = "127.0.0.1",
                 poses_at: Callable[[float], Sequence[SpinnerPose]] | None = None):
        self.scene = scene
        self.serial = serial
        self.interface = interface
        self.poses_at = poses_at or scene.poses_at
        self.records: list[FrameRecord] = []
        self.errors: list[str] = []
        self.late_frames = 0
        """Frames sent with the scene of an earlier slot because rendering ahead fell behind (a loaded host)."""
        self.t0_s = 0.0
        self._local = threading.local()  # a FrameRenderer is not thread-safe: one set of them per thread
        self._lib, self._gobject = _load_aravis()
        self._callback = _FILL(self._fill)
        self._gv: int | None = None
        self._fake: int | None = None
        self._lock_file = None
        self._cond = threading.Condition()
        self._request: tuple[int, int, int, int] | None = None
        self._prepared: tuple[tuple[int, int, int, int], np.ndarray] | None = None
        self._closing = False
        self._ahead = threading.Thread(target=self._render_ahead, name="fake-camera-sensor", daemon=True)

    @property
    def device(self) -> str:
        """What to give AravisSource (the camera's IP address: Aravis opens it on that interface)."""
        return self.interface

    def frame(self, t_s: float, exposure_us: int = int(REFERENCE_EXPOSURE_US), gain: int = 0,
              frame_index: int = 0) -> np.ndarray:
        """The full-sensor frame the emulated sensor draws at scene time ``t_s`` (noise seeded by frame_index)."""
        return self._renderer(exposure_us, gain).render(list(self.poses_at(t_s)), frame_index)

    def _renderer(self, exposure_us: int, gain: int) -> FrameRenderer:
        renderers = self._local.__dict__.setdefault("renderers", {})
        key = (exposure_us, gain)
        if key not in renderers:
            style = replace(self.scene.style, gain=self.scene.style.gain * response(exposure_us, gain))
            renderers[key] = FrameRenderer(self.scene.camera, style)
        return renderers[key]

    def _slot_time_s(self, index: int, period_us: int) -> float:
        return index * period_us * 1e-6 - self.t0_s

    def _render_slot(self, key: tuple[int, int, int, int]) -> np.ndarray:
        index, period_us, exposure_us, gain = key
        return self.frame(self._slot_time_s(index, period_us), exposure_us, gain, index)

    def _render_ahead(self) -> None:
        while True:
            with self._cond:
                while self._request is None and not self._closing:
                    self._cond.wait()
                if self._closing:
                    return
                key, self._request = self._request, None
            try:
                image = self._render_slot(key)
            except Exception as exc:
                self.errors.append(f"render ahead: {type(exc).__name__}: {exc}")
                continue
            with self._cond:
                self._prepared = (key, image)

    def _fill(self, buffer: int, _data: int, exposure_us: int, gain: int, pixel_format: int) -> None:
        """The fake camera thread's fill hook: the slot's frame cropped to the ROI, copied into the buffer."""
        try:
            lib = self._lib
            period = ctypes.c_uint32(0)
            lib.arv_fake_camera_read_register(self._fake, REG_FRAME_PERIOD_US, ctypes.byref(period))
            period_us = period.value or 1_000_000
            index = int(time.time() * 1e6) // period_us  # the thread wakes just after its slot starts
            key = (index, period_us, int(exposure_us), int(gain))
            with self._cond:
                prepared = self._prepared
                self._request = (index + 1, period_us, int(exposure_us), int(gain))
                self._cond.notify()
            w, h = lib.arv_buffer_get_image_width(buffer), lib.arv_buffer_get_image_height(buffer)
            x, y = lib.arv_buffer_get_image_x(buffer), lib.arv_buffer_get_image_y(buffer)
            if pixel_format != PIXEL_FORMAT_MONO_8:
                raise ValueError(f"pixel format {pixel_format:#x} is not Mono8")
            if prepared is not None and prepared[0][1:] == key[1:] and key[0] - prepared[0][0] <= MAX_LATE_SLOTS:
                (index, *_), full = prepared  # on a loaded host it may be an earlier slot: recorded as such
                self.late_frames += prepared[0][0] != key[0]
            else:  # the first frame of a stream, or the settings changed: nothing rendered ahead fits
                full = self._render_slot(key)
            image = np.ascontiguousarray(full[y : y + h, x : x + w])
            if image.shape != (h, w):
                raise ValueError(f"ROI {x},{y} {w}x{h} leaves the {full.shape[1]}x{full.shape[0]} sensor")
            ctypes.memmove(lib.arv_buffer_get_data(buffer, None), image.ctypes.data, image.nbytes)
            self.records.append(FrameRecord(int(lib.arv_buffer_get_frame_id(buffer)),
                                            self._slot_time_s(index, period_us), index, int(exposure_us),
                                            int(gain), (x, y, w, h)))
        except Exception as exc:  # never raise into the C thread; the test asserts there were none
            self.errors.append(f"{type(exc).__name__}: {exc}")

    def __enter__(self) -> FakeSpinnerCamera:
        self._lock_file = _acquire_lock(Path(f"/tmp/spinner-lab-fake-gv-{self.interface}.lock"))
        lib = self._lib
        self._gv = lib.arv_gv_fake_camera_new(self.interface.encode(), self.serial.encode())
        if not self._gv or not lib.arv_gv_fake_camera_is_running(self._gv):
            self.__exit__()
            raise RuntimeError(f"Aravis's fake camera could not start on {self.interface} (is port 3956 taken?)")
        self._fake = lib.arv_gv_fake_camera_get_fake_camera(self._gv)
        cam = self.scene.camera
        for register, value in ((REG_SENSOR_WIDTH, cam.width_px), (REG_SENSOR_HEIGHT, cam.height_px),
                                (REG_WIDTH, cam.width_px), (REG_HEIGHT, cam.height_px)):
            lib.arv_fake_camera_write_register(self._fake, register, int(value))
        self.t0_s = time.time()
        self._ahead.start()
        lib.arv_fake_camera_set_fill_pattern(self._fake, self._callback, None)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fake:
            self._lib.arv_fake_camera_set_fill_pattern(self._fake, _FILL(), None)  # back to the built-in ramp
            self._fake = None
        if self._gv:
            self._gobject.g_object_unref(self._gv)  # stops and joins the camera thread
            self._gv = None
        with self._cond:
            self._closing = True
            self._cond.notify()
        if self._ahead.is_alive():
            self._ahead.join(5.0)
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None


def start_camera_process(cwd: Path, serial: str, *extra: str) -> subprocess.Popen:
    """This script with ``--scene scene.yaml --serial SERIAL EXTRA...`` in ``cwd`` (a session of its own), returned
    once it reports ready (AssertionError with its error output otherwise)."""
    proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--scene", "scene.yaml", "--serial", serial,
                             *extra], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    if not proc.stdout.readline().startswith(f"ready 127.0.0.1 {serial}"):
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f"the emulated camera {serial} did not start: {err}")
    return proc


def write_records(path: Path, camera: FakeSpinnerCamera) -> None:
    """CSV of every frame drawn: ``raw_frame_id, t_s, theta_1_rad, ...`` (the angles the renderer drew)."""
    lines = ["raw_frame_id,t_s," + ",".join(f"theta_{i}_rad" for i in range(1, len(camera.scene.spinners) + 1))]
    for r in list(camera.records):
        thetas = ",".join(f"{p.theta_rad:.12g}" for p in camera.poses_at(r.t_s))
        lines.append(f"{r.raw_frame_id},{r.t_s:.6f},{thetas}")
    path.write_text("\n".join(lines) + "\n")


def read_records(path: Path) -> dict[int, tuple[float, np.ndarray]]:
    """{raw frame id: (scene time s, rendered angles rad)} from :func:`write_records` (the last frame of an id)."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {int(row[0]): (float(row[1]), row[2:]) for row in data}


def _acquire_lock(path: Path) -> object:
    handle = open(path, "w")  # held open for the camera's lifetime
    deadline = time.monotonic() + LOCK_TIMEOUT_S
    while True:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return handle
        except BlockingIOError:
            if time.monotonic() > deadline:
                handle.close()
                raise RuntimeError(f"another fake camera has held {path} for {LOCK_TIMEOUT_S:.0f} s") from None
            time.sleep(0.2)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, required=True, help="scene YAML (see Scene.from_dict)")
    parser.add_argument("--serial", default="SPIN0001")
    parser.add_argument("--interface", default="127.0.0.1")
    parser.add_argument("--records", type=Path, help="write what was drawn here at exit (write_records)")
    args = parser.parse_args(argv)
    scene = Scene.from_dict(yaml.safe_load(args.scene.read_text()) or {})
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with FakeSpinnerCamera(scene, args.serial, args.interface) as camera:
        print(f"ready {camera.device} {camera.serial}", flush=True)
        while not stop.wait(0.5):
            pass
        errors = camera.errors
    if args.records is not None:
        write_records(args.records, camera)
    for error in errors[:5]:
        print(f"fill error: {error}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
