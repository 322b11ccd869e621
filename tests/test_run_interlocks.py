"""The run's interlocks, each tripped in a real `spinner-lab run`: the drive is stopped, the run ends with exit
status 4, and the session says which interlock tripped and why (interlock.yaml).

Simulated runs (the interlocks do not depend on the backend; a hardware run's shaker fault on the emulated DAQ is
in test_rig_verbs_on_emulated_daq.py): a shaker fault (an injected sensor loss), a spinner the tracker cannot
see for longer than the limit, a foreign publisher on a recorded topic, and too little free disk space.
"""

from __future__ import annotations

import pytest
import yaml
from chaos import DomainNode, finish, read_topic, run_description, start_run, wait_for_clock, wait_until

from spinner_interfaces.msg import ShakerState, SpinnerStateArray

pytestmark = [pytest.mark.integration, pytest.mark.slow]

EXIT_INTERLOCK = 4


def _tripped(tmp_path, name: str, **extra) -> dict:
    session = tmp_path / "session"
    run = start_run(run_description(tmp_path / "run.yaml", duration_s=120.0, **extra), session)
    _out, err = finish(run, timeout_s=180.0)
    assert run.returncode == EXIT_INTERLOCK, err[-3000:]
    trip = yaml.safe_load((session / "interlock.yaml").read_text())["interlock"]
    assert trip["name"] == name and f"INTERLOCK {name}" in err
    # the drive seen at zero before the nodes were stopped, or a trip before the shaker was even up (its
    # service not there yet, or not answering yet, within the first second of the run)
    assert trip["drive_seen_at_zero"] is True or "not available" in trip["shaker_stop"] or (
        "did not answer" in trip["shaker_stop"] and trip["t_s"] < 1.0), trip
    return trip


def test_a_shaker_fault_stops_the_run(tmp_path):
    trip = _tripped(tmp_path, "shaker_fault", shaker={"inject": ["accel_loss@3.0"]})
    assert "accel_loss" in trip["reason"]


def test_a_spinner_lost_for_longer_than_the_limit_stops_the_run(tmp_path):
    spinners = [{"design": "main", "position_mm": [-14.0, 0.0]}, {"design": "main", "position_mm": [40.0, 0.0]}]
    trip = _tripped(tmp_path, "tracker_lost", output="camera", spinners=spinners,
                    interlocks={"tracker_lost_s": 2.0})  # the second spinner is outside the camera's view
    assert "spinner 2 LOST" in trip["reason"] and trip["t_s"] > 2.0  # ids count from 1
    states = [(m.state, m.drive_amplitude) for _, m in read_topic(tmp_path / "session" / "bag", "/shaker/state")]
    driving = next(i for i, (_, v) in enumerate(states) if v > 0)
    stopped = next(i for i, (st, v) in enumerate(states) if i > driving and st == ShakerState.STATE_IDLE and v == 0)
    assert all(st != ShakerState.STATE_FAULT for st, _ in states[:stopped])  # stopped by the run, not by a fault
    assert trip["drive_seen_at_zero"] and trip["shaker_stop"].startswith("stopping")


def test_too_little_free_disk_space_stops_the_run(tmp_path):
    trip = _tripped(tmp_path, "disk_nearly_full", interlocks={"disk_free_min_mb": 1e12})
    assert "MB free where the session is written" in trip["reason"]


def test_a_foreign_publisher_stops_the_run_when_its_interlock_is_on(tmp_path):
    session = tmp_path / "session"
    run = start_run(run_description(tmp_path / "run.yaml", duration_s=120.0, interlocks={"foreign_publisher": True}),
                    session)
    impostor = None
    try:
        graph = wait_for_clock(run, session)
        impostor = DomainNode(graph["domain_id"], "interlock_impostor")
        pub = impostor.node.create_publisher(SpinnerStateArray, "spinners/state", 10)
        impostor.node.create_timer(0.5, lambda: pub.publish(SpinnerStateArray()))
        assert wait_until(lambda: (impostor.spin_for(0.2), run.poll() is not None)[1], 120.0)
        _out, err = finish(run)
    finally:
        if impostor is not None:
            impostor.close()
    assert run.returncode == EXIT_INTERLOCK, err[-3000:]
    trip = yaml.safe_load((session / "interlock.yaml").read_text())["interlock"]
    assert trip["name"] == "foreign_publisher" and "/spinners/state from /interlock_impostor" in trip["reason"]
