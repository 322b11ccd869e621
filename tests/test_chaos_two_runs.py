"""Chaos: two simulated runs started together on one machine each keep to their own graph.

Each session is as one run alone makes it: one clock (simulated time strictly
increasing), every simulated frame once (frame indices 0..N-1, a gap only where the
recorder counted a drop), no foreign publisher, and the two runs on different domains.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from chaos import clock_ns, finish, read_topic, run_description, start_run

pytestmark = [pytest.mark.integration, pytest.mark.slow]

DURATION_S = 10.0
CLOCK_STEP_S = 0.05  # the sim node's default clock step
FRAME_RATE_HZ = 3.0


def test_two_runs_started_together_record_only_themselves(tmp_path):
    config = run_description(tmp_path / "run.yaml", duration_s=DURATION_S)
    sessions = [tmp_path / "a", tmp_path / "b"]
    runs = [start_run(config, s) for s in sessions]
    results = [finish(r, timeout_s=180.0) for r in runs]
    for run, (_out, err) in zip(runs, results, strict=True):
        assert run.returncode == 0, err[-3000:]
    graphs = [yaml.safe_load((s / "graph.yaml").read_text()) for s in sessions]
    assert graphs[0]["domain_id"] != graphs[1]["domain_id"]
    for session, graph in zip(sessions, graphs, strict=True):
        assert graph["clean"] and graph["foreign_publishers"] == [] and graph["domain_chosen"] == "auto"
        clock = np.array([clock_ns(m) for _, m in read_topic(session / "bag", "/clock")])
        assert np.all(np.diff(clock) > 0), "simulated time went back: more than one clock"
        assert (clock[-1] - clock[0]) / 1e9 >= DURATION_S - CLOCK_STEP_S
        meta = yaml.safe_load((session / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        dropped = {k.split("/", 1)[1]: int(v) for k, v in meta["custom_data"].items()
                   if k.startswith("spinner_lab.dropped_messages/")}  # counted by the recorder (a loaded machine)
        frames = [m.frame_index for _, m in read_topic(session / "bag", "/sim/ground_truth")]
        assert frames[0] == 0 and np.all(np.diff(frames) > 0), "a frame twice: another run's simulator"
        assert frames[-1] + 1 - len(frames) <= dropped.get("sim/ground_truth", 0), "frames lost uncounted"
        assert frames[-1] + 1 >= DURATION_S * FRAME_RATE_HZ
        states = read_topic(session / "bag", "/spinners/state")
        # every frame's state too, but those the recorder counted as dropped and the last (the stop may fall
        # between a frame's two messages)
        assert len(states) >= len(frames) - 1 - dropped.get("spinners/state", 0), meta["custom_data"]
        assert len(states) <= frames[-1] + 1
