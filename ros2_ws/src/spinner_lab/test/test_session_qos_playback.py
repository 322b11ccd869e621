"""QoS as rosbag2 stores and adapts it; the player's schedule and topic selection."""

from __future__ import annotations

import pytest
from spinner_lab.playback import PlaybackClock, TopicSelection, parse_remap, select
from spinner_lab.session import QosProfile, RecordedMessage, adapt_playback_qos, adapt_subscription_qos
from spinner_lab.session.qos import qos_list_from_yaml, qos_list_to_yaml

RELIABLE_LATCHED = QosProfile(reliability="reliable", durability="transient_local", depth=1)
BEST_EFFORT = QosProfile(reliability="best_effort", durability="volatile")


def test_qos_yaml_round_trips_including_finite_durations():
    profile = QosProfile(history="keep_all", depth=0, deadline_ns=1_500_000_000, lifespan_ns=20)
    assert qos_list_from_yaml(qos_list_to_yaml([profile, BEST_EFFORT])) == [profile, BEST_EFFORT]


def test_qos_from_pre_version_9_enum_numbers():
    node = {"history": 1, "depth": 5, "reliability": 2, "durability": 1,
            "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0}, "liveliness": 1,
            "liveliness_lease_duration": {"sec": 0, "nsec": 0}, "avoid_ros_namespace_conventions": False}
    profile = qos_list_from_yaml([node])[0]
    assert (profile.history, profile.reliability, profile.durability) == ("keep_last", "best_effort",
                                                                         "transient_local")


def test_bad_qos_names_the_field():
    with pytest.raises(ValueError, match="reliability"):
        QosProfile(reliability="sometimes")


def test_subscription_is_reliable_and_latched_only_if_every_publisher_is():
    sub = adapt_subscription_qos([RELIABLE_LATCHED, RELIABLE_LATCHED], depth=500)
    assert (sub.reliability, sub.durability, sub.depth) == ("reliable", "transient_local", 500)
    mixed = adapt_subscription_qos([RELIABLE_LATCHED, BEST_EFFORT], depth=500)
    assert (mixed.reliability, mixed.durability) == ("best_effort", "volatile")


def test_playback_keeps_latched_topics_transient_local():
    pub = adapt_playback_qos([RELIABLE_LATCHED])
    assert (pub.reliability, pub.durability, pub.depth) == ("reliable", "transient_local", 1)
    assert adapt_playback_qos([BEST_EFFORT]).reliability == "best_effort"


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_schedule_follows_rate_and_pause():
    now = FakeClock()
    clock = PlaybackClock(start_ns=5_000_000_000, rate=2.0, now=now)
    assert clock.wait_s(7_000_000_000) == pytest.approx(1.0)
    now.t += 0.25
    clock.pause()
    now.t += 10.0
    assert clock.wait_s(7_000_000_000) == float("inf")
    assert clock.playback_time_ns() == 5_500_000_000
    clock.resume()
    assert clock.wait_s(7_000_000_000) == pytest.approx(0.75)


def test_rate_must_be_positive():
    with pytest.raises(ValueError, match="rate"):
        PlaybackClock(0, rate=0.0)


def test_selection_filters_offset_and_remaps():
    messages = [RecordedMessage(t, b"", ns, ns) for t, ns in [("/a", 1), ("/b", 2), ("/a", 3), ("/c", 4)]]
    selection = TopicSelection(topics=frozenset({"/a", "/c"}), exclude=frozenset({"/c"}),
                               remap=parse_remap(["/a:=/x"]))
    assert [(m.topic, m.log_time_ns) for m in select(messages, selection, start_ns=2)] == [("/a", 3)]
    assert selection.target("/a") == "/x" and selection.target("/b") == "/b"
    with pytest.raises(ValueError, match="--remap"):
        parse_remap(["a=b"])


def test_a_late_start_still_plays_the_latest_latched_message_first():
    messages = [RecordedMessage(t, d, ns, ns) for t, d, ns in
                [("/l", b"old", 1), ("/l", b"new", 2), ("/a", b"x", 3), ("/a", b"y", 6)]]
    got = [(m.topic, m.data, m.log_time_ns) for m in select(messages, TopicSelection(), 5, frozenset({"/l"}))]
    assert got == [("/l", b"new", 5), ("/a", b"y", 6)]
