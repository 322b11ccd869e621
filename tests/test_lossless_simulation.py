"""A simulated one-step plan at 40 times real time, beside two CPU hogs, records every message published.

In simulation time is ours: the simulator holds its clock while it is more than half a simulated second ahead
of the last /clock the recorder has written (``recorder/progress``), so a starved recorder slows the run
instead of losing messages. The claim is checked against the publishers' own counts (each node logs
``published messages: {...}`` as it ends, ``spinner_common.node_utils.run_node``), not against the
recorder's: every message of the simulated data topics is in the recording, read back with the mcap
library's own reader, and the recorder reports no drop.
"""

import ast
import subprocess
import sys
from collections import Counter

import pytest
import yaml
from mcap.reader import make_reader
from spinner_common.node_utils import PUBLISHED_LOG_PREFIX
from spinner_lab.plans import plan_file

pytestmark = [pytest.mark.integration, pytest.mark.alone]  # it loads the machine on purpose: nothing beside it

DATA_TOPICS = ("/clock", "/spinners/state", "/sim/ground_truth", "/shaker/state", "/shaker/accel", "/sync/state")
"""The topics the simulated clock drives (diagnostics, logs and parameter events go by the wall clock)."""

HOG = "while True: pass"


def published_counts(log_dir) -> Counter:
    """Messages published per topic, summed over the nodes' last log lines."""
    counts = Counter()
    for log in log_dir.glob("*.log"):
        for line in log.read_text(errors="replace").splitlines():
            if PUBLISHED_LOG_PREFIX in line:
                counts.update(ast.literal_eval(line.split(PUBLISHED_LOG_PREFIX, 1)[1]))
    return counts


def recorded_counts(bag_dir) -> Counter:
    """Messages per topic in every MCAP file of the bag (the mcap library's reader, no project code)."""
    counts = Counter()
    for path in sorted(bag_dir.glob("*.mcap")):
        with open(path, "rb") as f:
            for _schema, channel, _message in make_reader(f).iter_messages():
                counts[channel.topic] += 1
    return counts


@pytest.fixture(scope="module")
def plan_beside_hogs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lossless")
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    assert raw["run"]["real_time_factor"] == 40.0
    raw["steps"] = [{"frequency_hz": 90.0}]
    raw["defaults"]["hold_revolutions"] = 2
    raw["pictures"] = {"model_curve": False}
    path = tmp / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    hogs = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(2)]
    try:
        done = subprocess.run(["spinner-lab", "plan", str(path), "--out", str(tmp / "p")], capture_output=True,
                              text=True, timeout=400)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    return done, tmp / "p" / "attempt_1"


def test_every_message_published_in_a_loaded_40x_plan_is_in_the_recording(plan_beside_hogs):
    done, attempt = plan_beside_hogs
    assert done.returncode == 0, done.stderr[-3000:]
    published = published_counts(attempt / "logs")
    recorded = recorded_counts(attempt / "bag")
    for topic in DATA_TOPICS:
        assert published[topic] > 0, (topic, published)
        assert recorded[topic] == published[topic], (topic, recorded[topic], published[topic])
    metadata = yaml.safe_load((attempt / "bag" / "metadata.yaml").read_text())
    custom = metadata["rosbag2_bagfile_information"]["custom_data"]
    assert custom["spinner_lab.dropped_messages"] == "0", custom
    print({t: (published[t], recorded[t]) for t in DATA_TOPICS})  # the closing note's figures (pytest -s)
