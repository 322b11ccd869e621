"""Chaos: SIGTERM to the run, and Ctrl-C (SIGINT to its process group, as a terminal sends it).

Every node stops on its own (none needs killing), the session is closed properly (no
`recover` needed), and nothing is lost: every simulated frame that a listener on the
run's domain received is in the recording, up to the last one, and the recorded frames
have no gap (but those the recorder counted as dropped on a loaded machine).
"""

from __future__ import annotations

import os
import signal
import time

import pytest
import yaml
from chaos import (
    DomainNode,
    alive,
    finish,
    kill_leftovers,
    read_topic,
    run_children,
    run_description,
    start_run,
    wait_for_clock,
)

from spinner_interfaces.msg import SpinnerStateArray

pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.mark.parametrize("how", ["SIGTERM", "Ctrl-C"])
def test_a_signal_stops_the_run_cleanly_and_loses_nothing(tmp_path, how):
    session = tmp_path / "session"
    run = start_run(run_description(tmp_path / "run.yaml"), session)
    procs, listener = [], None
    try:
        graph = wait_for_clock(run, session)
        procs = run_children(run, 4)
        listener = DomainNode(graph["domain_id"], "chaos_listener")
        listener.listen(SpinnerStateArray, "sim/ground_truth")
        assert listener.spin_until(lambda: len(listener.msgs["sim/ground_truth"]) >= 5, 60.0)
        if how == "SIGTERM":
            os.kill(run.pid, signal.SIGTERM)
        else:
            os.killpg(run.pid, signal.SIGINT)  # the run's own group: the nodes have theirs
        end = time.monotonic() + 60.0
        while run.poll() is None and time.monotonic() < end:
            listener.spin_for(0.1)
        stdout, stderr = finish(run)
        listener.spin_for(0.2)
    finally:
        if listener is not None:
            listener.close()
        kill_leftovers(procs)
    name = "SIGTERM" if how == "SIGTERM" else "SIGINT"
    assert run.returncode == 1 and f"stopped by {name}" in stderr, stderr[-3000:]
    assert stdout.strip().splitlines()[-1] == str(session)
    assert not alive(procs)
    assert "ended with errors" not in stderr  # every node exited on its own, none had to be killed
    meta = yaml.safe_load((session / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert "spinner_lab.recovered_files" not in meta.get("custom_data", {})
    dropped = int(meta["custom_data"].get("spinner_lab.dropped_messages/sim/ground_truth", 0))  # a loaded machine
    recorded = [m.frame_index for _, m in read_topic(session / "bag", "/sim/ground_truth")]
    assert recorded[0] == 0 and recorded[-1] + 1 - len(recorded) <= dropped, "frames lost uncounted"
    heard = {m.frame_index for _, m in listener.msgs["sim/ground_truth"]}
    assert max(heard) in recorded  # the stop cut nothing off the end
    assert len(heard - set(recorded)) <= dropped, sorted(heard - set(recorded))
