"""The shaker node's parameters, ROS-free: declared by the node, checked by the run before it starts.

The chosen backend adds its own (``ShakerBackend.PARAMS``, e.g. ``seed`` of the simulated
plant, ``device`` of the NI DAQ): :func:`node_param_specs` is the full list for a backend.
"""

from __future__ import annotations

import dataclasses

from spinner_common.params import ParamSpec
from spinner_common.shared_params import FREQUENCY_HZ, GAMMA_G

from shaker_bridge.backends import backend_class

BACKEND = ParamSpec("backend", "sim", "DAQ backend by registered name: sim (simulated plant), nidaqmx (the rig), "
                    "or any other in the entry-point group spinner_lab.shaker_backends", read_only=True)

PARAMS = [
    BACKEND,
    dataclasses.replace(FREQUENCY_HZ, description="drive frequency at start-up, Hz"),
    dataclasses.replace(GAMMA_G, description="peak acceleration set point at start-up, g"),
    ParamSpec("ramp_g_s", 0.2, "set-point ramp rate, g/s", 0.001, 5.0),
    ParamSpec("autostart", False, "ramp to gamma_g at start-up (else wait for shaker/set_drive)"),
    ParamSpec("autostart_on_heartbeat", False, "ramp to gamma_g at the first shaker/heartbeat (a supervised start)"),
    ParamSpec("ceiling_g", 3.0, "user ceiling on the acceleration, g (the Faraday margin may be lower)", 0.0, 10.0),
    ParamSpec("margin", 0.85, "fraction of the Faraday threshold the ceiling stays below", 0.1, 1.0),
    ParamSpec("faraday_table_file", "", "CSV of the fluid's Faraday threshold by frequency ('' = shipped)"),
    ParamSpec("drive_map_file", "", "CSV drive-per-g map from a commissioning sweep ('' = the commissioning "
              "file's, else the backend's default)"),
    ParamSpec("commissioning_file", "", "commissioning.yaml of spinner-lab commission: its drive map, and the DAQ "
              "and sensitivities it fits (checked at start-up); '' = none"),
    ParamSpec("sensor_ids", ["", ""], "identities of the two accelerometers (recorded; e.g. model and serial)"),
    ParamSpec("calibration_v_per_g", [0.0, 0.0], "signed sensitivities of the two accelerometers, V/g "
              "(zeros: the backend's commissioned values; required on hardware)"),
    ParamSpec("heartbeat_timeout_s", 0.0, "cut the drive when no heartbeat or command for this long, s (0 = off)",
              0.0, 3600.0),
    ParamSpec("block_s", 0.05, "control block length, s (one update per block)", 0.01, 1.0),
    ParamSpec("sample_rate_hz", 10000.0, "DAQ sample rate, Hz", 1000.0, 200000.0),
    ParamSpec("latency_blocks", 1, "drive blocks queued ahead of the input (hardware: margin against underflow, "
              "but a stop waits for them)", 0, 8),
    ParamSpec("nice", -10, "hardware backends: the node's nice value (below 0 needs CAP_SYS_NICE; 0 leaves it): "
              "a starved DAQ loop underflows and halts the drive", -20, 19),
    ParamSpec("realtime_priority", 0, "hardware backends: SCHED_RR priority of the node's threads (needs "
              "CAP_SYS_NICE; 0 = off): on a saturated machine nice alone does not wake the DAQ loop in time", 0, 99),
    ParamSpec("accel_batch_s", 0.1, "length of each shaker/accel message, s", 0.01, 2.0),
    ParamSpec("inject", [""], "fault injections of a simulated plant NAME@SECONDS[:key=value,...], e.g. accel_loss@30"),
    ParamSpec("frame_id", "shaker", "frame_id of published messages"),
]
"""Every backend's node parameters (``BACKEND`` first: it selects the backend's own)."""


def node_param_specs(backend: str) -> list[ParamSpec]:
    """The node's parameters with backend ``backend``: PARAMS, then the backend's own.

    ValueError for an unknown backend, or one whose parameters clash with the node's.
    """
    own = list(backend_class(backend).PARAMS)
    clash = {s.name for s in own} & {s.name for s in PARAMS}
    if clash:
        raise ValueError(f"shaker backend {backend!r} declares parameter(s) the node has: {sorted(clash)}")
    return [*PARAMS, *own]
