"""Which node processes a run starts, with which parameters (ROS-free).

Translates a :class:`~spinner_lab.run_config.RunConfig` into one
:class:`~spinner_lab.supervisor.ProcessSpec` per node, each with a ROS parameter
YAML file written into the session. Executables are found the way ``ros2 run``
finds them: ``<prefix>/lib/<package>/<executable>`` on AMENT_PREFIX_PATH.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from spinner_lab.isolation import FOLLOWERS, MONITOR_NODE
from spinner_lab.live.run_nodes import live_nodes
from spinner_lab.run_config import RunConfig
from spinner_lab.supervisor import ProcessSpec

RECORDER_WINDOW_S = 0.5
"""Simulated seconds a simulated run's clock may be ahead of the last /clock its recorder has written
(``spinner_sim`` ``recorder_window_s``): the recorder's back-pressure. Ten clock steps; every data
publisher's history (100 messages, ``spinner_common.qos``) holds far more than that."""


def find_executable(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>`` for the first prefix that has it, as ``ros2 run`` does."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        candidate = Path(prefix) / "lib" / package / executable
        if prefix and candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise FileNotFoundError(
        f"executable '{executable}' of package '{package}' not found on AMENT_PREFIX_PATH "
        "(is ros2_ws/install/setup.bash sourced and the workspace built?)"
    )


def write_params(path: Path, node_name: str, params: dict[str, Any]) -> Path:
    """Write a ROS 2 parameter file for one node."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({node_name: {"ros__parameters": params}}, sort_keys=True))
    return path


def node_parameters(cfg: RunConfig, hold_at_s: float = 0.0) -> dict[str, tuple[str, str, dict[str, Any]]]:
    """{process name: (package, executable, parameters)} for every node of the run, in start order.

    The parameters are the node packages' own reading of the run description (validated in
    :func:`spinner_lab.run_config.from_dict`), plus the run's start-up orchestration. The
    recorder is first so that it sees every topic from the start; the source of the clock
    (spinner_sim) is last. In simulation the clock waits for the recorder (:data:`RECORDER_WINDOW_S`)
    when the recording has the clock, and stops at ``hold_at_s`` (simulated s, 0: never).
    """
    sim = cfg.mode == "sim"
    nodes: dict[str, tuple[str, str, dict[str, Any]]] = {}
    nodes["recorder"] = ("spinner_lab", "recorder", {
        "topics": [] if cfg.record.topics == "all" else list(cfg.record.topics),
        "exclude": list(cfg.record.exclude) or [""],
    })
    # the live nodes start before (so stop after) every source of the frames they follow
    nodes.update(live_nodes(cfg))
    if cfg.shadow_params:
        nodes["shadow"] = ("spinner_sim", "shadow_node", cfg.shadow_params)
    nodes["shaker"] = ("shaker_bridge", "shaker_node", cfg.shaker_params)
    if cfg.measures_frames:
        nodes["tracker"] = ("spinner_tracker", "tracker_node", cfg.tracker_params)
    if sim:
        nodes["sim"] = ("spinner_sim", "sim_node", {
            **cfg.sim_params,
            "publish_clock": True,
            "recorder_window_s": RECORDER_WINDOW_S if cfg.record.records("/clock") else 0.0,
            "recorder_followers": [f"{f}<{lead}" for f, lead in FOLLOWERS if cfg.record.records(f)
                                   and cfg.record.records(lead)] or [""],
            "hold_at_s": hold_at_s,
            # the recorder and the tracker must be listening before the first frame
            "wait_for_subscribers": start_subscribers(cfg),
            **({"max_frames_ahead": FRAMES_AHEAD} if cfg.measures_frames else {}),
        })
    return nodes


def start_subscribers(cfg: RunConfig) -> list[str]:
    """What the simulator waits for before its clock starts: ``topic@node`` (the sync monitor and the view
    bridge also subscribe, so "anybody" is not enough), the recorder's only for the topics it records."""
    recorded = ["sim/ground_truth", "spinners/state", "shaker/state", "shaker/accel", "sync/state",
                *(["shadow/prediction", "shadow/error"] if cfg.shadow_params else []),
                *(["camera/camera_info", "camera/image_raw", "camera/image_raw/compressed"] if cfg.measures_frames
                  else [])]
    published = set(recorded) - ({"camera/image_raw/compressed"} if not cfg.sim_params.get("publish_compressed")
                                 else set())
    waits = [f"{t}@recorder" for t in recorded if t in published and cfg.record.records(f"/{t}")]
    # the run's monitor hears where simulated time starts (it counts progress, and the end, from there)
    return waits + (["camera/image_raw@tracker"] if cfg.measures_frames else []) + \
        [f"sim/clock_start@{MONITOR_NODE}"] + (["spinners/state@shadow"] if cfg.shadow_params else [])


FRAMES_AHEAD = 4
"""A simulated run's camera holds its clock while this many frames wait for the tracker's measurement:
no frame is lost when the machine is too loaded for the real-time factor (``spinner_sim.pacing``)."""

HEARTBEAT_TIMEOUT_S = 1.0
"""Wall seconds without the run's heartbeat after which the shaker on the rig cuts its drive (abort taper
0.02 s and one block of DAQ latency later it is at zero: within about 1.2 s of the last heartbeat).
0.3 s faulted healthy runs in CI (a Python heartbeat thread starved on a loaded 2-core machine); the
supervisor's death is caught at once by the lifeline (parent watch), the heartbeat covers a hung one."""

SIM_HEARTBEAT_TIMEOUT_S = 3.0
"""The same in simulation, in wall-equivalent seconds: nothing physical is driven there, and a loaded
machine must not fault a run (seen: 0.3 s gaps with the load average at 15 on 2 cores; a 2.0 s timeout
faulted a run at load 8 with two test runs side by side)."""


def supervised_parameters(name: str, cfg: RunConfig) -> dict[str, Any]:
    """Parameters a run adds to a node because the run supervises it.

    The shaker takes the supervisor's ``shaker/heartbeat``: it starts its drive at the first
    one (unless ``autostart_on_heartbeat`` is false: a plan sets every set point itself) and cuts it
    after :data:`HEARTBEAT_TIMEOUT_S` without one (:data:`SIM_HEARTBEAT_TIMEOUT_S`
    in simulation, counted on the simulated clock: times the real-time factor), unless the
    description's ``shaker.heartbeat_timeout_s`` says otherwise.
    """
    if name != "shaker":
        return {}
    timeout_s = HEARTBEAT_TIMEOUT_S
    if cfg.mode == "sim":
        timeout_s = SIM_HEARTBEAT_TIMEOUT_S * cfg.sim_params.get("real_time_factor", 1.0)
    return {"autostart": False, "autostart_on_heartbeat": cfg.shaker_params.get("autostart_on_heartbeat", True),
            "heartbeat_timeout_s": cfg.shaker_params.get("heartbeat_timeout_s") or timeout_s}  # a given one stays


def resolve_executables(cfg: RunConfig) -> dict[str, Path]:
    """The executable of every node of the run (FileNotFoundError naming a missing one)."""
    return {name: find_executable(pkg, exe) for name, (pkg, exe, _) in node_parameters(cfg).items()}


NUMERIC_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread pools of numpy's BLAS: one thread per node, unless the user's environment says otherwise."""


def single_threaded_numerics() -> dict[str, str]:
    """Environment for a node: single-threaded BLAS. A run's nodes are several processes sharing the
    cores; a pool of threads per process only oversubscribes them."""
    return {name: "1" for name in NUMERIC_THREAD_VARIABLES if name not in os.environ}


def process_specs(cfg: RunConfig, session_dir: Path, hold_at_s: float = 0.0) -> list[ProcessSpec]:
    """One ProcessSpec per node, parameter files written to ``session_dir/params`` (``hold_at_s``: see
    :func:`node_parameters`)."""
    specs = []
    sim_time = ["-p", "use_sim_time:=true"] if cfg.mode == "sim" else []
    executables = resolve_executables(cfg)
    for name, (_package, _executable, params) in node_parameters(cfg, hold_at_s).items():
        params = {**params, **supervised_parameters(name, cfg)}
        node_name = f"{name}"
        pfile = write_params(session_dir / "params" / f"{name}.yaml", node_name, params)
        argv = [str(executables[name])]
        if name == "recorder":
            argv += ["--out", str(session_dir / "bag"), "--run-description", str(session_dir / "run.yaml")]
        argv += ["--ros-args", "-r", f"__node:={node_name}", "--params-file", str(pfile), *sim_time]
        specs.append(ProcessSpec(name=name, argv=argv, env=single_threaded_numerics()))
    return specs
