"""Interlocks, ROS-free: each trips on its condition and only then; the first trip is kept; the section is checked."""

from __future__ import annotations

from spinner_common.status import ShakerControlState, SpinnerStatus
from spinner_lab.interlocks import Interlocks, InterlockSpec


def test_each_interlock_trips_on_its_condition_and_the_first_trip_is_kept():
    locks = Interlocks(InterlockSpec(tracker_lost_s=2.0, disk_free_min_mb=100.0))
    assert locks.on_shaker_state(ShakerControlState.HOLDING, "", "", 1.0) is None
    assert locks.on_spinner_statuses({0: SpinnerStatus.LOST, 1: SpinnerStatus.OK}, 1.0) is None
    assert locks.on_spinner_statuses({0: SpinnerStatus.OK, 1: SpinnerStatus.OK}, 2.5) is None  # recovered: reset
    assert locks.on_spinner_statuses({0: SpinnerStatus.LOST}, 3.0) is None
    assert locks.on_disk_free(200_000_000, 4.0) is None
    trip = locks.on_spinner_statuses({0: SpinnerStatus.LOST}, 5.5)
    assert trip.name == "tracker_lost" and "spinner 0 LOST for 2.5 s" in trip.reason
    later = locks.on_shaker_state(ShakerControlState.FAULT, "accel_loss", "sensor 1 lost", 6.0)
    assert later is trip and locks.tripped is trip
    assert Interlocks(InterlockSpec()).on_shaker_state(ShakerControlState.FAULT, "ceiling", "peak", 1.0).name \
        == "shaker_fault"
    assert Interlocks(InterlockSpec()).on_disk_free(10_000_000, 1.0).name == "disk_nearly_full"
    assert Interlocks(InterlockSpec()).on_foreign_publisher("/shaker/state from /intruder", 1.0).name \
        == "foreign_publisher"


def test_switched_off_interlocks_never_trip_and_bad_sections_are_refused_with_every_reason():
    off = Interlocks(InterlockSpec(shaker_fault=False, tracker_lost_s=None, foreign_publisher=False,
                                   disk_free_min_mb=None))
    assert off.on_shaker_state(ShakerControlState.FAULT, "x", "y", 1.0) is None
    assert off.on_spinner_statuses({0: SpinnerStatus.LOST}, 1e9) is None
    assert off.on_foreign_publisher("x", 1.0) is None and off.on_disk_free(0, 1.0) is None
    spec, problems = InterlockSpec.from_section({"tracker_lost_s": -1, "shaker_fault": "yes", "flood": 1})
    assert len(problems) == 3 and spec == InterlockSpec()
    sim, _ = InterlockSpec.from_section(None, "sim")
    assert sim.shaker_fault and sim.tracker_lost_s is None and not sim.foreign_publisher
    spec, problems = InterlockSpec.from_section({"tracker_lost_s": None, "disk_free_min_mb": 50})
    assert not problems and spec.tracker_lost_s is None and spec.disk_free_min_mb == 50.0
