"""The simulated camera's back-pressure: frames ahead of their measurement hold the clock, a timeout frees it."""

from spinner_sim.pacing import FramePacer


def test_the_clock_is_held_at_max_ahead_frames_and_freed_by_their_measurement():
    pacer = FramePacer(max_ahead=3, timeout_s=5.0)
    for stamp in (10, 20, 30):
        assert pacer.may_publish(0.0)
        pacer.published(stamp)
    assert not pacer.may_publish(1.0) and pacer.in_flight == 3 and pacer.holds == 1
    pacer.measured(10)
    assert pacer.may_publish(1.5) and pacer.in_flight == 2
    pacer.published(40)
    pacer.measured(35)  # a later stamp measures every earlier frame too
    assert pacer.in_flight == 1 and pacer.timeouts == 0


def test_a_measurement_that_never_comes_releases_the_clock_after_the_timeout():
    pacer = FramePacer(max_ahead=2, timeout_s=5.0)
    pacer.published(1)
    pacer.published(2)
    assert not pacer.may_publish(100.0)
    assert not pacer.may_publish(104.9)
    assert pacer.may_publish(105.0) and pacer.timeouts == 1 and pacer.in_flight == 0


def test_pacing_off_never_holds():
    pacer = FramePacer(max_ahead=0, timeout_s=1.0)
    for stamp in range(1000):
        assert pacer.may_publish(0.0)
        pacer.published(stamp)
    assert pacer.in_flight == 0 and pacer.holds == 0
