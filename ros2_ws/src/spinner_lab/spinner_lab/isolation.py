"""A run's own ROS graph: its domain and discovery range, claimed against other runs (ROS-free).

The run description's ``ros`` section says where a run's nodes meet::

    ros:
      domain_id: auto            # auto: a free private domain | 0..232
      discovery_range: localhost # localhost | subnet | off | system_default
      static_peers: []           # hosts to discover beyond the range (ROS_STATIC_PEERS)

``domain_id`` defaults to ``auto`` in simulation and to the environment's
``ROS_DOMAIN_ID`` (else 0) on hardware, so that the rig's own tools see it.
``auto`` takes the first domain (in a random order over ``SPINNER_LAB_DOMAINS``,
default 1-101, never the environment's own domain) that no other run of this
machine has claimed and on which a short discovery probe sees no node. A named
domain is refused when another run of this machine holds it or when a lab graph is
already on it (a node publishing a lab topic or serving a lab service), naming its
nodes. The claim is an exclusive ``flock`` on one file per domain, so two runs
starting together never pick the same domain, and it ends with the run's process
whatever ends it. The probe itself is passed in (:mod:`spinner_lab.graph_watch`
has the one over real DDS), so that this module stays ROS-free.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

DISCOVERY_RANGES = {"localhost": "LOCALHOST", "subnet": "SUBNET", "off": "OFF", "system_default": "SYSTEM_DEFAULT"}
"""Run-description value -> ROS_AUTOMATIC_DISCOVERY_RANGE."""

MAX_DOMAIN_ID = 232
"""Largest ROS domain id with valid DDS ports (0..101 are clear of Linux's ephemeral ports)."""

DOMAINS_ENV = "SPINNER_LAB_DOMAINS"
"""Environment variable: the domains ``auto`` may take, e.g. ``80-100`` or ``40-49,60``."""

DEFAULT_AUTO_DOMAINS = "1-101"

LAB_TOPICS = ("shaker/state", "shaker/accel", "shaker/heartbeat", "camera/image_raw", "camera/camera_info",
              "spinners/state", "sim/ground_truth", "sync/state", "clock")  # /clock matches "clock"
"""Topics (in any namespace) whose publisher makes a node part of a lab graph."""

LAB_SERVICES = ("shaker/set_drive", "shaker/stop", "sim/reset")

WALL_CLOCK_TOPICS = frozenset({"/rosout", "/parameter_events", "/diagnostics", "/shaker/heartbeat"})
"""Topics published on the wall clock's beat, also while a simulated clock holds or a run stops: they do not
tell whether the data of a run has all been received."""

FOLLOWERS = (("/spinners/state", "/sim/ground_truth"), ("/sync/state", "/spinners/state"))
"""(follower, leader) topics of a simulated run: one follower message per leader message (the tracker measures every
frame whose truth the simulator published, the sync monitor follows every measurement)."""

MONITOR_NODE = "run_supervisor"
"""The node of a run's own process on its graph (:class:`spinner_lab.graph_watch.RunMonitor`)."""
"""Services (in any namespace) whose server makes a node part of a lab graph."""


@dataclass(frozen=True)
class RosSpec:
    """The ``ros`` section: domain (``auto``, a number, or None for the mode's default), discovery, peers."""

    domain_id: int | str | None = None
    discovery_range: str = "localhost"
    static_peers: tuple[str, ...] = ()


def parse_ros_section(raw: Any) -> RosSpec:
    """Validate the ``ros`` section of a run description (ValueError naming the key)."""
    if raw is None:
        return RosSpec()
    if not isinstance(raw, dict):
        raise ValueError(f"ros must be a mapping, got {raw!r}")
    unknown = set(raw) - {"domain_id", "discovery_range", "static_peers"}
    if unknown:
        raise ValueError(f"ros: unknown keys {sorted(unknown)}")
    domain = raw.get("domain_id")
    if domain is not None and domain != "auto":
        if isinstance(domain, bool) or not isinstance(domain, int) or not 0 <= domain <= MAX_DOMAIN_ID:
            raise ValueError(f"ros.domain_id must be 'auto' or an integer 0..{MAX_DOMAIN_ID}, got {domain!r}")
    rng = str(raw.get("discovery_range", "localhost")).lower()
    if rng not in DISCOVERY_RANGES:
        raise ValueError(f"ros.discovery_range must be one of {sorted(DISCOVERY_RANGES)}, got {rng!r}")
    peers = raw.get("static_peers") or []
    if not isinstance(peers, list) or not all(isinstance(p, str) and p and ";" not in p for p in peers):
        raise ValueError(f"ros.static_peers must be a list of host names or addresses, got {peers!r}")
    return RosSpec(domain_id=domain, discovery_range=rng, static_peers=tuple(peers))


@dataclass(frozen=True)
class SeenNode:
    """A node found on a domain: full name, the topics it publishes and the services it serves."""

    name: str
    publishes: tuple[str, ...] = ()
    serves: tuple[str, ...] = ()

    def lab_endpoints(self) -> list[str]:
        """The lab topics and services this node offers (empty: not part of a lab graph)."""
        def is_lab(name: str, suffixes: tuple[str, ...]) -> bool:
            return any(name == f"/{s}" or name.endswith(f"/{s}") for s in suffixes)

        topics = [t for t in self.publishes if is_lab(t, LAB_TOPICS)]
        return topics + [s for s in self.serves if is_lab(s, LAB_SERVICES)]


@dataclass(frozen=True)
class ForeignPublisher:
    """A publisher on a recorded topic from a node that is not part of the run."""

    topic: str  # '*': a second node with the name of a run node
    node: str
    first_seen_s: float  # wall seconds since the run's graph watch started

    def describe(self) -> str:
        """``topic from node``, or ``a second node /name`` for a name taken twice."""
        return f"a second node {self.node}" if self.topic == "*" else f"{self.topic} from {self.node}"


RTPS_PORT_BASE, RTPS_DOMAIN_GAIN, RTPS_PARTICIPANT_GAIN, RTPS_MAX_PARTICIPANTS = 7400, 250, 2, 120
"""The RTPS well-known ports (OMG DDSI-RTPS 2.x, section 9.6.1.1; Fast DDS and Cyclone DDS follow them): participant
i of domain d listens on UDP 7400 + 250 d + 10 + 2 i (discovery) and + 11 + 2 i (data), i < 120 per host."""


def participants_here(domain_id: int) -> int | None:
    """How many DDS participants of ``domain_id`` have their discovery port bound on this machine (None: unknown).

    Read from the kernel's socket tables (``/proc/net/udp``, ``udp6``), no DDS involved: a domain with none
    is empty as far as localhost discovery reaches, known at once instead of after a discovery timeout.
    """
    first = RTPS_PORT_BASE + RTPS_DOMAIN_GAIN * domain_id + 10
    wanted = range(first, first + RTPS_PARTICIPANT_GAIN * RTPS_MAX_PARTICIPANTS, RTPS_PARTICIPANT_GAIN)
    bound = set()
    try:
        for table in ("/proc/net/udp", "/proc/net/udp6"):
            with open(table) as f:
                next(f, None)
                bound.update(int(line.split()[1].rsplit(":", 1)[1], 16) for line in f if line.strip())
    except (OSError, ValueError, IndexError):
        return None
    return sum(1 for port in wanted if port in bound)


Probe = Callable[["RunGraph"], list[SeenNode]]
"""Looks at one domain (with the run's discovery range) for a short while; returns the nodes seen there."""


class GraphBusy(ValueError):
    """The run's domain cannot be used: another run holds it or a lab graph is on it."""


@dataclass(frozen=True)
class RunGraph:
    """Where a run's nodes meet: domain id, discovery range, static peers, and how the domain was chosen."""

    domain_id: int
    discovery_range: str = "localhost"
    static_peers: tuple[str, ...] = ()
    chosen: str = "auto"  # auto | description | environment
    others_seen: tuple[str, ...] = field(default=(), compare=False)  # non-lab nodes already on a named domain

    def environment(self) -> dict[str, str]:
        """The ROS environment variables of every process of the run (ROS_STATIC_PEERS only if there are any:
        set but empty, it stops Fast DDS from discovering participants that do not have it)."""
        env = {"ROS_DOMAIN_ID": str(self.domain_id),
               "ROS_AUTOMATIC_DISCOVERY_RANGE": DISCOVERY_RANGES[self.discovery_range]}
        if self.static_peers:
            env["ROS_STATIC_PEERS"] = ";".join(self.static_peers)
        return env

    def to_dict(self) -> dict[str, Any]:
        """YAML-ready: what the session records about its graph."""
        return {"domain_id": self.domain_id, "discovery_range": self.discovery_range,
                "static_peers": list(self.static_peers), "domain_chosen": self.chosen}

    def describe(self) -> str:
        """One line for the user."""
        how = {"auto": "a free private domain", "description": "from the run description",
               "environment": "from ROS_DOMAIN_ID"}[self.chosen]
        peers = f", static peers {', '.join(self.static_peers)}" if self.static_peers else ""
        return f"ROS domain {self.domain_id} ({how}), discovery {self.discovery_range}{peers}"


@contextmanager
def ros_environment(graph: RunGraph) -> Iterator[None]:
    """Set this process's ROS environment to ``graph`` (the nodes inherit it); restore it afterwards.

    ROS_LOCALHOST_ONLY (deprecated) and an inherited ROS_STATIC_PEERS are removed, so that
    they cannot widen or override the run's range.
    """
    names = ["ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"]
    saved = {name: os.environ.get(name) for name in names}
    for name in ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        os.environ.pop(name, None)
    os.environ.update(graph.environment())
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def claim_dir() -> Path:
    """The machine-wide directory of domain claims (shared by every user: sticky, world-writable)."""
    path = Path(tempfile.gettempdir()) / "spinner_lab-ros-domains"
    try:
        path.mkdir(mode=0o1777)
        path.chmod(0o1777)  # mkdir's mode is masked by the umask
    except FileExistsError:
        pass
    return path


class DomainClaim:
    """An exclusive claim on one domain by this process, for as long as it holds the open file."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id = domain_id
        self._fd: int | None = fd

    @classmethod
    def try_claim(cls, domain_id: int, note: str) -> DomainClaim | None:
        """Claim ``domain_id`` (None if another process holds it). ``note`` is left for whoever asks."""
        path = claim_dir() / f"domain-{domain_id}.lock"
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except PermissionError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None
        try:
            os.fchmod(fd, 0o666)
        except PermissionError:
            pass  # another user's file: it stays as it is
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {note}\n".encode())
        return cls(domain_id, fd)

    @staticmethod
    def holder(domain_id: int) -> str:
        """What the holder of a domain's claim wrote ('pid note'), or '' if unknown."""
        try:
            return (claim_dir() / f"domain-{domain_id}.lock").read_text().strip()
        except OSError:
            return ""

    def release(self) -> None:
        """End the claim (also ends with the process)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def parse_domains(text: str) -> list[int]:
    """``"80-100,105"`` -> [80, ..., 100, 105] (ValueError on anything else)."""
    out: list[int] = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(f"{DOMAINS_ENV}: {part!r} is not a domain id or a range a-b") from None
        if not 0 <= a <= b <= MAX_DOMAIN_ID:
            raise ValueError(f"{DOMAINS_ENV}: {part!r} is outside 0..{MAX_DOMAIN_ID}")
        out.extend(range(a, b + 1))
    if not out:
        raise ValueError(f"{DOMAINS_ENV} names no domain")
    return list(dict.fromkeys(out))


def environment_domain() -> int:
    """This environment's ROS_DOMAIN_ID (0, ROS's default, when unset)."""
    value = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not value:
        return 0
    if not value.isdigit() or int(value) > MAX_DOMAIN_ID:
        raise ValueError(f"ROS_DOMAIN_ID must be an integer 0..{MAX_DOMAIN_ID}, got {value!r}")
    return int(value)


def _busy_message(domain_id: int, lab: list[SeenNode]) -> str:
    nodes = "; ".join(f"{n.name} ({', '.join(n.lab_endpoints()[:4])})" for n in lab)
    return (f"ROS domain {domain_id} already holds a lab graph: {nodes}. Stop it, or give this run another "
            "ros.domain_id (or 'auto')")


def choose_graph(spec: RosSpec, mode: str, probe: Probe, note: str = "") -> tuple[RunGraph, DomainClaim]:
    """Pick and claim the run's domain (GraphBusy if a named one cannot be used).

    ``note`` (e.g. the session directory) is written into the claim for whoever meets it.
    """
    domain = spec.domain_id if spec.domain_id is not None else ("auto" if mode == "sim" else None)
    common = {"discovery_range": spec.discovery_range, "static_peers": spec.static_peers}
    if domain == "auto":
        own = environment_domain()
        candidates = [d for d in parse_domains(os.environ.get(DOMAINS_ENV, DEFAULT_AUTO_DOMAINS)) if d != own]
        random.SystemRandom().shuffle(candidates)
        for d in candidates:
            claim = DomainClaim.try_claim(d, note)
            if claim is None:
                continue
            graph = RunGraph(d, chosen="auto", **common)
            if not probe(graph):
                return graph, claim
            claim.release()
        raise GraphBusy(f"no free ROS domain among {DOMAINS_ENV}={os.environ.get(DOMAINS_ENV, DEFAULT_AUTO_DOMAINS)} "
                        "(each is claimed by a run of this machine or has nodes on it)")
    chosen = "description" if isinstance(domain, int) else "environment"
    d = domain if isinstance(domain, int) else environment_domain()
    claim = DomainClaim.try_claim(d, note)
    if claim is None:
        holder = DomainClaim.holder(d)
        raise GraphBusy(f"ROS domain {d} is in use by another run of this machine"
                        f"{f' (pid and session: {holder})' if holder else ''}")
    seen = probe(RunGraph(d, chosen=chosen, **common))
    lab = [n for n in seen if n.lab_endpoints()]
    if lab:
        claim.release()
        raise GraphBusy(_busy_message(d, lab))
    return RunGraph(d, chosen=chosen, others_seen=tuple(n.name for n in seen), **common), claim


GRAPH_RECORD = "graph.yaml"
"""The session file that records the run's graph. Keys: ``domain_id``, ``discovery_range``,
``static_peers``, ``domain_chosen`` (auto | description | environment), ``run_nodes``,
``others_seen_before_start`` (non-lab nodes already on a named domain), ``foreign_publishers``
(list of ``{topic, node, first_seen_s}``: publishers on recorded topics from nodes not part of
the run; ``topic: '*'`` is a second node with a run node's name), ``foreign_nodes`` (every
other node seen while running) and ``clean`` (true when ``foreign_publishers`` is empty)."""


def write_graph_record(session: Path, graph: RunGraph, run_nodes: list[str],
                       foreign: list[ForeignPublisher] = (), foreign_nodes: list[str] = ()) -> Path:
    """Write (or rewrite, atomically) ``session/graph.yaml``; return its path."""
    record = {**graph.to_dict(), "run_nodes": list(run_nodes), "others_seen_before_start": list(graph.others_seen),
              "foreign_publishers": [{"topic": f.topic, "node": f.node, "first_seen_s": f.first_seen_s}
                                     for f in foreign],
              "foreign_nodes": sorted(foreign_nodes), "clean": not foreign}
    path = session / GRAPH_RECORD
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(record, sort_keys=False))
    tmp.replace(path)
    return path
