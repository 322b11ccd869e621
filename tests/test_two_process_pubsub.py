"""A custom spinner_interfaces message crosses between two processes over real Fast DDS."""

import json
import os

import pytest
from rosproc import PROCS, start_python, stop

pytestmark = pytest.mark.integration


def _run_pair(sub_domain: str | None = None) -> dict:
    """Start publisher and subscriber processes; return the subscriber's report."""
    pub = start_python(PROCS / "publish_spinner_states.py")
    env = {"ROS_DOMAIN_ID": sub_domain} if sub_domain else None
    sub = start_python(PROCS / "count_spinner_states.py", "4.0", env=env)
    try:
        out, err = sub.communicate(timeout=60)
    finally:
        stop(pub)
    assert sub.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


def test_custom_message_crosses_between_processes():
    report = _run_pair()
    assert report["count"] >= 10, report
    frames = report["frames"]
    assert frames == sorted(frames) and len(set(frames)) == len(frames)
    for n, thetas, ids in zip(frames, report["thetas"], report["ids"], strict=True):
        assert ids == [1, 2]
        assert thetas == pytest.approx([0.1 * n, -0.1 * n])


def test_subscriber_on_another_domain_receives_nothing():
    """The check above can fail: isolated from the publisher, the subscriber sees no message."""
    other = str(1 + (int(os.environ["ROS_DOMAIN_ID"]) + 50) % 100)
    report = _run_pair(sub_domain=other)
    assert report["count"] == 0
