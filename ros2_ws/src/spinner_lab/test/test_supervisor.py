"""The process supervisor: logs per process, notices a death by name, stops cleanly in reverse order."""

import sys
import time

from spinner_lab.supervisor import ProcessSpec, Supervisor

SLEEPER = (
    "import signal, sys, time\n"
    "signal.signal(signal.SIGINT, lambda *a: (print('clean stop', flush=True), sys.exit(0)))\n"
    "print('up', flush=True)\ntime.sleep(60)\n"
)


def _spec(name: str, code: str) -> ProcessSpec:
    return ProcessSpec(name=name, argv=[sys.executable, "-c", code])


def _wait_for(predicate, timeout_s: float = 20.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_dead_process_is_reported_by_name_and_stop_is_clean(tmp_path):
    sup = Supervisor(tmp_path / "logs")
    sup.start(_spec("alive", SLEEPER))
    sup.start(_spec("crasher", "import sys; print('boom'); sys.exit(3)"))
    assert _wait_for(lambda: sup.exited())
    dead = sup.exited()
    assert [(d.name, d.returncode) for d in dead] == [("crasher", 3)]
    assert "boom" in dead[0].log_tail
    assert _wait_for(lambda: "up" in (tmp_path / "logs" / "alive.log").read_text())
    codes = sup.stop_all(grace_s=5.0)
    assert codes == {"alive": 0, "crasher": 3}
    assert "clean stop" in (tmp_path / "logs" / "alive.log").read_text()


def test_process_ignoring_sigint_is_terminated(tmp_path):
    sup = Supervisor(tmp_path / "logs")
    stubborn = (
        "import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nprint('up', flush=True)\ntime.sleep(60)\n"
    )
    sup.start(_spec("stubborn", stubborn))
    assert _wait_for(lambda: "up" in (tmp_path / "logs" / "stubborn.log").read_text())
    t0 = time.monotonic()
    assert sup.stop("stubborn", grace_s=0.5) != 0
    assert time.monotonic() - t0 < 5.0


def test_stop_all_waits_between_stops_so_the_last_messages_drain(tmp_path):
    sup = Supervisor(tmp_path / "logs")
    sup.start(_spec("first", SLEEPER))
    sup.start(_spec("second", SLEEPER))
    assert _wait_for(lambda: all("up" in (tmp_path / "logs" / f"{n}.log").read_text() for n in ("first", "second")))
    t0 = time.monotonic()
    assert sup.stop_all(grace_s=5.0, drain_s=1.0) == {"first": 0, "second": 0}
    assert time.monotonic() - t0 >= 1.0  # one pause, between the two stops


STOP_CLOCK = (
    "import signal, sys, time\n"
    "signal.signal(signal.SIGINT, lambda *a: (print('stopped at', time.time(), flush=True), sys.exit(0)))\n"
    "print('up', flush=True)\ntime.sleep(60)\n"
)


def test_stop_all_stops_the_newest_then_the_middle_together_then_the_oldest(tmp_path):
    sup = Supervisor(tmp_path / "logs")
    names = ["recorder", "monitor", "shaker", "tracker", "sim"]  # start order, as a run starts them
    for name in names:
        sup.start(_spec(name, STOP_CLOCK))
    logs = {n: tmp_path / "logs" / f"{n}.log" for n in names}
    assert _wait_for(lambda: all("up" in logs[n].read_text() for n in names))
    assert sup.stop_all(grace_s=5.0, drain_s=1.0) == dict.fromkeys(names, 0)
    at = {n: float(logs[n].read_text().split("stopped at")[1]) for n in names}
    middle = [at[n] for n in ("monitor", "shaker", "tracker")]
    assert min(middle) - at["sim"] >= 1.0 and at["recorder"] - max(middle) >= 1.0  # a drain after each stage
    assert max(middle) - min(middle) < 0.5  # stopped together, not one drain apart
