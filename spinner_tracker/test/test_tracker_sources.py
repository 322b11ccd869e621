import sys
import threading
import time

import cv2
import numpy as np
import pytest
from spinner_tracker.sources import (
    Frame,
    ImageFolderSource,
    LatestFrameQueue,
    SourceUnavailable,
    VideoFileSource,
    open_source,
)
from spinner_tracker.sources.aravis import unwrap_frame_id
from spinner_tracker.sources.base import ThreadedSource
from spinner_tracker.sources.genicam import GenICamSource, find_simulated_producer
from spinner_tracker.sources.settings import CameraSettings


def write_images(folder, count=3):
    for i in range(count):
        cv2.imwrite(str(folder / f"img_{i:03d}.png"), np.full((40, 50), 10 * i, np.uint8))


def test_folder_is_read_in_name_order_and_corrupt_files_become_error_frames(tmp_path):
    write_images(tmp_path)
    good = (tmp_path / "img_001.png").read_bytes()
    (tmp_path / "img_001b.png").write_bytes(good[: len(good) // 2])  # truncated
    (tmp_path / "img_002b.png").write_bytes(b"not an image at all")
    frames = list(ImageFolderSource(tmp_path, fps=4.0))
    assert [f.frame_id for f in frames] == [0, 1, 2, 3, 4]
    assert [f.image is None for f in frames] == [False, False, True, False, True]
    assert "img_001b.png" in frames[2].error and frames[4].t_device_s == 1.0


def test_video_file_frames_come_back_mono8(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 5.0, (64, 48))
    for i in range(4):
        writer.write(np.full((48, 64, 3), 40 * i, np.uint8))
    writer.release()
    with open_source(str(path)) as source:
        frames = list(source)
    assert isinstance(source, VideoFileSource) and len(frames) == 4
    assert frames[2].image.shape == (48, 64) and abs(frames[2].image.mean() - 80) < 3


def test_bad_source_names_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="no such folder"):
        open_source(str(tmp_path / "missing"))
    with pytest.raises(ValueError, match="no image"):
        open_source(str(tmp_path))
    with pytest.raises(SourceUnavailable, match="not found"):
        GenICamSource(tmp_path / "absent.cti")


def test_newest_frame_queue_drops_the_unread_and_times_out():
    queue = LatestFrameQueue()
    for i in range(3):
        queue.put(Frame(None, i, None, 0.0))
    assert queue.get(0.1).frame_id == 2 and queue.dropped == 2
    started = time.monotonic()
    assert queue.get(0.05) is None and time.monotonic() - started >= 0.04


class FakeCamera(ThreadedSource):
    """Delivers ``count`` frames with ids 0, 1, 3, ... (id 2 lost), then stops delivering."""

    def __init__(self, count):
        super().__init__()
        self.ids = iter([i for i in range(count + 1) if i != 2])
        self.done = threading.Event()

    def open(self):
        self._start_thread()

    def close(self):
        self._stop_thread()

    def _grab(self):
        frame_id = next(self.ids, None)
        if frame_id is None:
            self.done.set()
            time.sleep(0.01)
            return None
        time.sleep(0.005)
        return Frame(np.zeros((4, 4), np.uint8), frame_id, frame_id * 0.1, time.time())


def test_a_camera_that_stops_delivering_times_out_and_gaps_are_counted():
    with FakeCamera(5) as camera:
        frames = []
        while (frame := camera.read(0.5)) is not None:
            frames.append(frame)
        assert camera.done.is_set() and not camera.finished
    assert camera.stats.missing == 1 and camera.stats.gaps == 1 and camera.stats.delivered == len(frames)
    assert camera.stats.delivered + camera.stats.dropped == 5


def test_genicam_simulated_producer_streams_with_ids_and_a_drop_counter():
    assert find_simulated_producer() is not None, ("genicam's simulated GenTL producer is missing: the genicam and "
                                                   "harvesters packages come with make setup (requirements.txt)")
    with open_source("genicam:sim") as camera:
        first = camera.read(5.0)
        time.sleep(0.3)  # the producer runs at 20 fps: some frames are overwritten meanwhile
        later = camera.read(5.0)
    assert first.image.dtype == np.uint8 and first.image.ndim == 2
    assert later.frame_id > first.frame_id + 1
    assert camera.stats.dropped + camera.stats.missing >= 1 and first.t_host_s <= later.t_host_s


def test_a_missing_camera_sdk_disables_only_its_source(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "gi", None)
    with pytest.raises(SourceUnavailable, match="aravis: Aravis is not available"):
        open_source("aravis").open()
    monkeypatch.setitem(sys.modules, "harvesters.core", None)
    cti = tmp_path / "producer.cti"
    cti.write_bytes(b"")
    with pytest.raises(SourceUnavailable, match="harvesters package is not installed"):
        GenICamSource(cti).open()
    write_images(tmp_path)
    assert len(list(open_source(str(tmp_path)))) == 3  # the file sources still work


def test_sixteen_bit_gige_frame_ids_unwrap_into_a_growing_count():
    last, offset, ids = None, 0, []
    for raw in (65533, 65534, 65535, 1, 2, 4, 3):  # the wrap skips 0; 4 then 3 is a late frame, not a wrap
        unwrapped, offset = unwrap_frame_id(raw, last, offset)
        ids.append(unwrapped)
        last = raw
    assert ids == [65533, 65534, 65535, 65536, 65537, 65539, 65538]


def test_camera_settings_refuse_bad_values_with_the_key_named():
    assert CameraSettings.from_dict({"roi_px": [0, 0, 64, 32]}).roi_px == (0, 0, 64, 32)
    for bad, message in (({"exposure_us": 0}, "exposure_us"), ({"gain": -1}, "gain"),
                         ({"roi_px": [0, 0, 64]}, "roi_px"), ({"roi_px": [0, 0, 0, 8]}, "width, height"),
                         ({"fps": 3}, "unknown key")):
        with pytest.raises(ValueError, match=message):
            CameraSettings.from_dict(bad)
