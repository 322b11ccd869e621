"""A run's domain: the `ros` section, the choice of a domain, claims between runs (ROS-free).

The probe is a plain function here (what the DDS probe of spinner_lab.graph_watch would
have seen); the claims are real flocks, held by another process where it matters.
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from spinner_lab.isolation import (
    DomainClaim,
    GraphBusy,
    RosSpec,
    RunGraph,
    SeenNode,
    choose_graph,
    claim_dir,
    parse_domains,
    parse_ros_section,
    ros_environment,
)

LAB_NODE = SeenNode("/shaker", publishes=("/rosout", "/shaker/state"), serves=("/shaker/set_drive",))
VIEWER = SeenNode("/foxglove_bridge", publishes=("/rosout",))


def _hold_claim(domain_id: int) -> subprocess.Popen:
    """Another process holding the claim on ``domain_id`` until killed."""
    code = ("import sys, time\nfrom spinner_lab.isolation import DomainClaim\n"
            f"c = DomainClaim.try_claim({domain_id}, 'runs/other')\nprint(c is not None, flush=True)\ntime.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "True"
    return proc


@pytest.mark.parametrize(("raw", "message"), [
    ({"domain_id": 233}, "ros.domain_id must be 'auto' or an integer 0..232"),
    ({"domain_id": "7"}, "ros.domain_id"),
    ({"discovery_range": "everywhere"}, "ros.discovery_range must be one of"),
    ({"static_peers": "host"}, "ros.static_peers must be a list"),
    ({"peers": []}, "ros: unknown keys ['peers']"),
])
def test_bad_ros_sections_are_refused_naming_the_key(raw, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_ros_section(raw)


def test_ros_section_defaults_and_domain_lists():
    assert parse_ros_section(None) == RosSpec()
    assert parse_ros_section({"domain_id": 5, "discovery_range": "SUBNET", "static_peers": ["rig-pc"]}) == RosSpec(
        5, "subnet", ("rig-pc",))
    assert parse_domains("80-82, 90") == [80, 81, 82, 90]
    with pytest.raises(ValueError, match="SPINNER_LAB_DOMAINS"):
        parse_domains("80-300")


def test_auto_passes_over_claimed_and_busy_domains_and_never_takes_the_environments_own(monkeypatch):
    monkeypatch.setenv("SPINNER_LAB_DOMAINS", "220-223")
    monkeypatch.setenv("ROS_DOMAIN_ID", "223")
    other = _hold_claim(220)
    probed = []

    def probe(graph: RunGraph) -> list[SeenNode]:
        probed.append(graph.domain_id)
        return [VIEWER] if graph.domain_id == 221 else []

    try:
        graph, claim = choose_graph(RosSpec(), "sim", probe, note="runs/this")
        try:
            assert graph.domain_id == 222 and graph.chosen == "auto" and graph.discovery_range == "localhost"
            assert set(probed) <= {221, 222}  # 220 was claimed, 223 is the environment's
            assert DomainClaim.try_claim(222, "x") is None  # held until released
            assert "runs/this" in DomainClaim.holder(222)
        finally:
            claim.release()
        assert DomainClaim.try_claim(222, "x") is not None
    finally:
        other.kill()
        other.wait()


def test_a_named_domain_is_refused_when_claimed_or_holding_a_lab_graph_and_kept_beside_a_viewer():
    other = _hold_claim(224)
    try:
        with pytest.raises(GraphBusy, match=r"ROS domain 224 is in use by another run .*runs/other"):
            choose_graph(RosSpec(domain_id=224), "sim", lambda g: [])
    finally:
        other.kill()
        other.wait()
    with pytest.raises(GraphBusy, match=r"domain 225 already holds a lab graph: /shaker \(/shaker/state"):
        choose_graph(RosSpec(domain_id=225), "hardware", lambda g: [LAB_NODE, VIEWER])
    graph, claim = choose_graph(RosSpec(domain_id=225), "hardware", lambda g: [VIEWER])
    claim.release()
    assert graph.domain_id == 225 and graph.chosen == "description" and graph.others_seen == ("/foxglove_bridge",)


def test_a_hardware_run_takes_the_environments_domain_and_the_environment_is_restored(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "226")
    monkeypatch.setenv("ROS_STATIC_PEERS", "somewhere")
    graph, claim = choose_graph(RosSpec(discovery_range="subnet"), "hardware", lambda g: [])
    claim.release()
    assert (graph.domain_id, graph.chosen) == (226, "environment")
    import os

    with ros_environment(graph):
        assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and "ROS_STATIC_PEERS" not in os.environ
    assert os.environ["ROS_STATIC_PEERS"] == "somewhere" and os.environ["ROS_DOMAIN_ID"] == "226"


def test_a_claim_ends_with_its_process():
    other = _hold_claim(227)
    assert DomainClaim.try_claim(227, "x") is None
    other.kill()
    other.wait()
    time.sleep(0.1)
    claim = DomainClaim.try_claim(227, "x")
    assert claim is not None
    claim.release()
    assert (claim_dir().stat().st_mode & 0o1777) == 0o1777
