"""``spinner-lab shaker``: run the controller standalone (no ROS) against the sim or the hardware.

    spinner-lab shaker --backend sim --f-hz 90 --gamma-g 1.6 --duration-s 30 --seed 1 \
        --inject gain_step@20 --out log.csv --plot log.png

Starts from rest, ramps to the set point (default 0.2 g/s, slow final 2 %) and holds
it; one CSV row per control update. ``--inject NAME@SECONDS[:key=value,...]`` takes
the sim's hooks (``shaker_bridge.backends.sim.SIM_HOOKS``) plus ``heartbeat_loss``
(this command stops sending command heartbeats) and ``abort``. ``--backend`` takes any
backend registered in the entry-point group ``spinner_lab.shaker_backends``;
``--backend-param NAME=VALUE`` sets one of that backend's own parameters.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from spinner_common.params import checked_value
from spinner_common.verbs import CliError, Verb

from shaker_bridge import injection
from shaker_bridge.backends import DaqUnavailableError, backend_class, backend_names
from shaker_bridge.config import build_config
from shaker_bridge.controller import ControllerConfig, ShakerController, StatusRecord
from shaker_bridge.safety import DEFAULT_TABLE

CLI_EVENTS = ("heartbeat_loss", "abort")
BACKEND_OPTIONS = ("seed", "device")
"""Options of this command that set the backend parameter of the same name, if it has one."""


def parse_injection(text: str) -> tuple[str, float, dict[str, float]]:
    """``NAME@SECONDS[:key=value,...]`` -> (name, seconds, params); CliError if malformed."""
    try:
        return injection.parse_injection(text)
    except ValueError as exc:
        raise CliError(f"--inject: {exc}") from None


def backend_arguments(name: str, args: argparse.Namespace) -> dict[str, Any]:
    """The constructor keywords of backend ``name``'s own parameters, checked against its ParamSpecs.

    From ``--backend-param NAME=VALUE`` (values read as YAML scalars), else from the option of
    the same name (``--seed``, ``--device``), else the declared default. CliError naming the
    problem (unknown backend or parameter, wrong type, out of range).
    """
    try:
        specs = {s.name: s for s in backend_class(name).PARAMS}
    except ValueError as exc:
        raise CliError(f"--backend: {exc}") from None
    given: dict[str, Any] = {}
    for item in args.backend_param:
        key, eq, text = item.partition("=")
        if not eq or key.strip() not in specs:
            known = ", ".join(sorted(specs)) or "none"
            raise CliError(f"--backend-param {item!r}: expected NAME=VALUE with NAME a parameter of the "
                           f"{name} backend ({known})")
        given[key.strip()] = yaml.safe_load(text)
    values = {}
    for key, spec in specs.items():
        value = given.get(key, getattr(args, key) if key in BACKEND_OPTIONS else None)
        if value is None:
            continue
        typed, problem = checked_value(spec, value, f"--backend-param {key}")
        if problem:
            raise CliError(problem)
        values[key] = typed
    return values


def write_log(path: Path, rows: list[StatusRecord]) -> None:
    """CSV, one row per control update, floats at full precision."""
    with open(path, "w", newline="") as fh:
        w = None
        for r in rows:
            d = {k: (repr(float(v)) if isinstance(v, float) else v) for k, v in r.to_row().items()}
            if w is None:
                w = csv.DictWriter(fh, fieldnames=list(d))
                w.writeheader()
            w.writerow(d)


def plot_log(path: Path, rows: list[StatusRecord]) -> None:
    """Set point, measured and true gamma, drive amplitude and state against time (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r.t_s for r in rows])
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    ax1.plot(t, [r.gamma_set_g for r in rows], label="gamma_set_g")
    ax1.plot(t, [r.gamma_meas_g for r in rows], label="gamma_meas_g")
    if any(math.isfinite(r.gamma_true_g) for r in rows):
        ax1.plot(t, [r.gamma_true_g for r in rows], label="gamma_true_g", lw=0.8)
    ax1.set_ylabel("gamma (g)")
    ax1.legend(loc="lower right")
    ax2.plot(t, [r.drive_v for r in rows], color="k", label="drive (V)")
    for r in rows:
        if r.fault.value != "NONE":
            ax2.axvline(r.t_s, color="r", alpha=0.5, label=f"fault {r.fault.value}")
            break
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("drive amplitude (V)")
    ax2.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


class ShakerVerb(Verb):
    """The ``shaker`` verb."""

    help = "Run the shaker controller standalone (sim plant or NI DAQ), log one CSV row per update."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--backend", choices=backend_names(), default="sim",
                            help="a registered backend (entry-point group spinner_lab.shaker_backends)")
        parser.add_argument("--backend-param", action="append", default=[], metavar="NAME=VALUE",
                            help="one of the backend's own parameters, e.g. seed=3 (repeatable)")
        parser.add_argument("--f-hz", "--frequency-hz", dest="f_hz", type=float, required=True,
                            help="drive frequency (Hz)")
        parser.add_argument("--gamma-g", type=float, required=True, help="peak acceleration set point (g)")
        parser.add_argument("--duration-s", type=float, required=True, help="run length on the sample clock (s)")
        parser.add_argument("--seed", type=int, default=None, help="sim seed (a backend parameter; default 0)")
        parser.add_argument("--inject", action="append", default=[], metavar="NAME@SECONDS",
                            help="sim hook or heartbeat_loss/abort at a time, e.g. gain_step@20 (repeatable)")
        parser.add_argument("--out", type=Path, required=True, help="CSV log")
        parser.add_argument("--plot", type=Path, default=None, help="PNG plot of the run")
        parser.add_argument("--ramp-g-s", type=float, default=0.2, help="set-point ramp rate (g/s)")
        parser.add_argument("--block-s", type=float, default=0.05, help="DAQ block = control period (s)")
        parser.add_argument("--drive-map", type=Path, default=None,
                            help="drive-per-g CSV from a commissioning sweep (default with sim: the shipped sim map)")
        parser.add_argument("--faraday-table", type=Path, default=DEFAULT_TABLE)
        parser.add_argument("--ceiling-g", type=float, default=3.0, help="user ceiling (g)")
        parser.add_argument("--margin", type=float, default=0.85, help="fraction of the Faraday threshold allowed")
        parser.add_argument("--calibration-v-per-g", default=None, metavar="S1,S2",
                            help="sensor sensitivities (V/g), negative for an inverted sensor "
                                 "(default with sim: the rig's commissioned values)")
        parser.add_argument("--heartbeat-timeout-s", type=float, default=1.0)
        parser.add_argument("--device", default=None, help="NI device name (nidaqmx backend; default Dev1)")

    def main(self, args: argparse.Namespace) -> int:
        for name in ("f_hz", "gamma_g", "duration_s", "ramp_g_s", "block_s", "heartbeat_timeout_s"):
            v = getattr(args, name)
            if not (math.isfinite(v) and v > 0):
                raise CliError(f"--{name.replace('_', '-')} must be > 0, got {v!r}")
        events = [parse_injection(s) for s in args.inject]
        own = backend_arguments(args.backend, args)
        try:
            backend = backend_class(args.backend)(block_s=args.block_s, **own)
        except (DaqUnavailableError, ValueError) as exc:
            raise CliError(str(exc)) from None
        for name, t_s, params in events:
            if name in CLI_EVENTS:
                continue
            try:
                backend.inject(name, t_s, **params)
            except ValueError as exc:
                backend.close()
                raise CliError(f"--inject: {exc}") from None
        try:
            config = build_config(
                backend,
                calibration_v_per_g=parse_calibration(args.calibration_v_per_g),
                drive_map_path=args.drive_map,
                faraday_table_path=args.faraday_table,
                ceiling_g=args.ceiling_g,
                margin=args.margin,
                ramp_g_s=args.ramp_g_s,
                heartbeat_timeout_s=args.heartbeat_timeout_s,
            )
        except (OSError, ValueError) as exc:
            backend.close()
            raise CliError(str(exc)) from None
        rows = run(backend, config, args.f_hz, args.gamma_g, args.duration_s, events)
        write_log(args.out, rows)
        if args.plot is not None:
            plot_log(args.plot, rows)
        last = rows[-1]
        print(f"shaker: {len(rows)} updates, final state {last.state.value}, fault {last.fault.value}, "
              f"gamma_meas_g {last.gamma_meas_g:.6g}, wrote {args.out}")
        return 0


def parse_calibration(text: str | None) -> tuple[float, float] | None:
    """``S1,S2`` (V/g, signed) -> tuple, or None."""
    if text is None:
        return None
    try:
        s1, s2 = (float(x) for x in text.split(","))
    except ValueError:
        raise CliError(f"--calibration-v-per-g must be two numbers S1,S2, got {text!r}") from None
    return s1, s2


def run(backend, config: ControllerConfig, f_hz: float, gamma_g: float, duration_s: float,
        events: list[tuple[str, float, dict[str, float]]]) -> list[StatusRecord]:
    """Start from rest, request the set point, step for duration_s; CLI events act at their times."""
    from tqdm import tqdm

    ctl = ShakerController(backend, config)
    ctl.start()
    ok, reason = ctl.set_drive(f_hz, gamma_g)
    if not ok:
        backend.close()
        raise CliError(f"set point refused: {reason}")
    hb_loss = min([t for n, t, _ in events if n == "heartbeat_loss"], default=math.inf)
    aborts = sorted(t for n, t, _ in events if n == "abort")
    rows = []
    steps = math.ceil(duration_s / backend.block_s)
    try:
        for _ in tqdm(range(steps), file=sys.stderr, disable=None, desc="shaker", unit="block"):
            if ctl.t_s < hb_loss:
                ctl.heartbeat()
            if aborts and ctl.t_s >= aborts[0]:
                aborts.pop(0)
                ctl.abort("abort requested on the command line")
            rows.append(ctl.step())
    except KeyboardInterrupt:
        ctl.abort("interrupted")  # taper the drive to zero before releasing the DAQ
        for _ in range(1 + backend.latency_blocks + 1):
            ctl.step()
        raise
    finally:
        backend.close()
    return rows
