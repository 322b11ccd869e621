"""Chaos: other graphs on a run's domain.

Before starting: a named domain that holds a lab graph is refused with its nodes
named (nothing started, no session written), and ``auto`` passes over domains
that have nodes on them. While running: a publisher on a recorded topic from a
node that is not part of the run is flagged on diagnostics, in graph.yaml and in
the exit status (3).
"""

from __future__ import annotations

import pytest
import yaml
from chaos import DomainNode, finish, read_topic, run_description, start_run, wait_for_clock, wait_until
from std_msgs.msg import Empty

from spinner_interfaces.msg import SpinnerStateArray

pytestmark = [pytest.mark.integration, pytest.mark.slow]

OCCUPIED = (77, 79)  # domains of this test, outside SPINNER_LAB_DOMAINS (root conftest.py)
FREE = 78


@pytest.fixture
def occupants():
    """A lab-like node (publishing shaker/state) on each of OCCUPIED, each seen by a newcomer to its domain before
    the test goes on (a run's probe is such a newcomer: it cannot see a node whose own discovery is not up yet)."""
    nodes = []
    for d in OCCUPIED:
        n = DomainNode(d, "chaos_lab_occupant")
        n.node.create_publisher(Empty, "shaker/state", 10)  # the type does not matter to the check
        nodes.append(n)
    for d in OCCUPIED:
        watcher = DomainNode(d, "chaos_watcher")
        try:
            seen = watcher.spin_until(lambda w=watcher: w.node.count_publishers("shaker/state") > 0
                                      and "chaos_lab_occupant" in w.node.get_node_names(), 30.0)
            assert seen, f"the occupant of domain {d} is not seen"
        finally:
            watcher.close()
    yield nodes
    for n in nodes:
        n.close()


def test_a_named_domain_with_a_lab_graph_is_refused_naming_its_nodes(tmp_path, occupants):
    session = tmp_path / "session"
    run = start_run(run_description(tmp_path / "run.yaml", ros={"domain_id": OCCUPIED[0]}), session)
    _out, err = finish(run, timeout_s=60.0)
    assert run.returncode == 2
    assert f"ROS domain {OCCUPIED[0]} already holds a lab graph" in err
    assert "/chaos_lab_occupant" in err and "/shaker/state" in err
    assert not session.exists()  # refused before anything started


def test_a_foreign_publisher_on_a_recorded_topic_is_flagged(tmp_path, occupants):
    session = tmp_path / "session"
    domains = f"{min(OCCUPIED)}-{max(OCCUPIED)}"  # auto must pass over the occupied ones
    run = start_run(run_description(tmp_path / "run.yaml", duration_s=40.0), session,
                    env={"SPINNER_LAB_DOMAINS": domains})
    impostor = None
    try:
        graph = wait_for_clock(run, session)
        assert graph["domain_id"] == FREE and graph["domain_chosen"] == "auto"
        impostor = DomainNode(graph["domain_id"], "chaos_impostor")
        pub = impostor.node.create_publisher(SpinnerStateArray, "spinners/state", 10)
        impostor.node.create_timer(0.5, lambda: pub.publish(SpinnerStateArray()))
        assert wait_until(lambda: (impostor.spin_for(0.2), run.poll() is not None)[1], 120.0)
        _out, err = finish(run)
    finally:
        if impostor is not None:
            impostor.close()
    assert run.returncode == 3, err[-3000:]
    assert "/spinners/state from /chaos_impostor" in err
    record = yaml.safe_load((session / "graph.yaml").read_text())
    assert not record["clean"]
    assert {"topic": "/spinners/state", "node": "/chaos_impostor"} in [
        {k: f[k] for k in ("topic", "node")} for f in record["foreign_publishers"]]
    flagged = [s for _, m in read_topic(session / "bag", "/diagnostics") for s in m.status
               if s.name == "run_supervisor: graph" and "/spinners/state from /chaos_impostor" in s.message]
    assert flagged and all(s.level == 2 for s in flagged)  # ERROR
    from spinner_lab.analysis.analyze import analyze_recording

    warned = analyze_recording(session, tmp_path / "analysis", plots=False).warnings
    assert any("graph.yaml: nodes outside the run published" in w and "/chaos_impostor" in w for w in warned), warned
