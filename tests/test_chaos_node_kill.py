"""Chaos: SIGKILL of each node of a run in turn, mid-run.

The run stops, names the node, exits 1, leaves a readable session (after `recover`
when the recorder itself was killed) and no process behind.
"""

from __future__ import annotations

import signal
import subprocess
import time

import pytest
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

from spinner_interfaces.msg import ShakerState

pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.mark.parametrize("victim", ["recorder", "sync_monitor", "shaker", "tracker", "sim"])
def test_a_killed_node_stops_the_run_names_it_and_leaves_a_readable_session(tmp_path, victim):
    output = "camera" if victim == "tracker" else "model"  # the tracker only runs on camera frames
    session = tmp_path / "session"
    run = start_run(run_description(tmp_path / "run.yaml", output=output), session)
    procs, listener = [], None
    try:
        graph = wait_for_clock(run, session)
        procs = run_children(run, 5 if output == "camera" else 4)
        listener = DomainNode(graph["domain_id"], "chaos_listener")
        listener.listen(ShakerState, "shaker/state")
        # mid-run: the shaker's states have been flowing into the recording for longer than what a killed recorder
        # may lose (its last second, tests/test_recorder_loss_bound.py)
        states = listener.msgs["shaker/state"]
        assert listener.spin_until(lambda: len(states) >= 20 and time.monotonic() - states[0][0] >= 2.0, 60.0)
        target = next(p for p in procs if f"__node:={victim}" in p.cmdline())
        target.send_signal(signal.SIGKILL)
        stdout, stderr = finish(run)
    finally:
        if listener is not None:
            listener.close()
        kill_leftovers(procs)
    assert run.returncode == 1, stderr[-3000:]
    assert f"node '{victim}' exited with code -9" in stderr
    assert stdout.strip().splitlines()[-1] == str(session)
    assert not alive(procs)
    if victim == "recorder":
        assert "spinner-lab recover" in stderr
        recover = subprocess.run(["spinner-lab", "recover", str(session / "bag")], capture_output=True, text=True,
                                 timeout=120)
        assert recover.returncode == 0, recover.stderr
    assert read_topic(session / "bag", "/shaker/state") and read_topic(session / "bag", "/clock")
