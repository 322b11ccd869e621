"""Chaos: the disk fills up while a real recorder records real publishers.

The disk is a real 16 MiB tmpfs mounted for the test (so writes fail with ENOSPC from the
kernel, as on a full disk; mounting needs root, which this project's machines and CI run
as). The recorder must stop with a clear error naming the cause and the way out, leave no
lock behind, and leave a file that `spinner-lab recover` refuses to touch while the disk is
still full (the original is kept as it was) and repairs once there is room again.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from rosproc import PROCS, start_python, stop
from spinner_common.verbs import run_verb
from spinner_lab.session import SessionReader
from spinner_lab.session.paths import LOCK_FILENAME
from spinner_lab.session_cli import RecoverVerb

pytestmark = pytest.mark.integration

SPINNER_LAB = Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "spinner_lab"
ENV = {"PYTHONPATH": os.pathsep.join([str(SPINNER_LAB), os.environ.get("PYTHONPATH", "")])}


@pytest.fixture
def small_disk(tmp_path):
    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(mount_point)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.fail(f"cannot mount a 16 MiB tmpfs for the disk-full test (needs root): {done.stderr.strip()}")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_full_disk_stops_the_recorder_clearly_and_the_file_is_recoverable(small_disk, capsys):
    bag = small_disk / "full"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "spinner_lab.recorder", "--out", str(bag), "--topics", "/camera/image_raw", "/chatter",
         "--discovery-period-s", "0.2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, **ENV})
    publisher = start_python(PROCS / "publish_frames.py", "640", "480", "30", "30", env=ENV)
    try:
        _, rec_err = recorder.communicate(timeout=60)  # about 7 MiB/s of compressed frames fill 16 MiB
    finally:
        stop(publisher)
        stop(recorder)
    assert recorder.returncode == 1, rec_err
    error = rec_err.strip().splitlines()[-1]
    assert "No space left on device" in error and "recording stopped" in error, rec_err
    assert f"spinner-lab recover {bag}" in error
    assert "Traceback" not in rec_err
    assert not (bag / LOCK_FILENAME).exists() and not (bag / "metadata.yaml").exists()
    storage = bag / "full_0.mcap"
    before = _digest(storage)

    assert run_verb(RecoverVerb, [str(bag)]) == 2  # still full: a clear refusal, nothing changed
    err = capsys.readouterr().err
    assert "recover failed (No space left on device)" in err and "free some space" in err
    assert _digest(storage) == before and sorted(p.name for p in bag.iterdir()) == ["full_0.mcap"]

    subprocess.run(["mount", "-o", "remount,size=64m", str(small_disk)], check=True)  # room again
    assert run_verb(RecoverVerb, [str(bag)]) == 0
    assert "rewrote: full_0.mcap" in capsys.readouterr().out
    messages = list(SessionReader(bag).messages())
    with RosbagsReader(bag) as reader:
        assert reader.message_count == len(messages)
    chatter = [int(bytes(m.data)[8:].rstrip(b"\0").decode()[1:]) for m in messages if m.topic == "/chatter"]
    frames = [m for m in messages if m.topic == "/camera/image_raw"]
    assert len(frames) > 20 and len(chatter) > 50
    assert chatter == list(range(chatter[0], chatter[0] + len(chatter)))  # every complete chunk, in order
    assert sum(len(m.data) for m in frames) > 8 * 2**20  # most of the disk's worth of frames survived
