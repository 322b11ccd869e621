"""``spinner-lab commission``: measure the shaker's drive-per-g map at safe low drive and write the commissioning file.

    spinner-lab commission --rig rig.yaml --f-min-hz 20 --f-max-hz 200 --out commissioning/
    spinner-lab commission --backend nidaqmx --device Dev1 --calibration-v-per-g 0.1021,-0.0987 \
        --sensor-ids SN1234,SN1235 --fluid water-glycerol --out commissioning/

Sweeps with the fault table active (:mod:`shaker_bridge.commissioning`); Ctrl-C or any
fault tapers the drive to zero and exits 1 without writing a file. On success it
writes ``commissioning.yaml``, ``drive_map.csv`` and ``commissioning.png`` into
``--out``; the last line printed is the commissioning file's path.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.params import section_values
from spinner_common.rig import load_rig
from spinner_common.session_hooks import session_written
from spinner_common.verbs import CliError, Verb

from shaker_bridge.backends import backend_class
from shaker_bridge.backends.base import BackendError
from shaker_bridge.cli import backend_arguments, parse_calibration
from shaker_bridge.commissioning import (
    CommissioningAborted,
    CommissionPoint,
    CommissionResult,
    CommissionSettings,
    commission,
)
from shaker_bridge.commissioning_file import write_commissioning
from shaker_bridge.config import calibration_from_signed
from shaker_bridge.node_params import node_param_specs
from shaker_bridge.preflight import describe_device
from shaker_bridge.safety import DEFAULT_TABLE, FaradayTable, SafetyCeiling


def plot_commissioning(path: Path, result: CommissionResult, title: str) -> None:
    """Drive per g, sensor agreement (amplitude, phase) and THD against frequency (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = result.points
    f = np.array([p.f_hz for p in pts])
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    ax1.plot(f, [p.drive_per_g_v_per_g for p in pts], "o-")
    ax1.set_ylabel("drive per g (V/g)")
    ax1.set_title(title)
    ax2.plot(f, [100 * (p.amplitude_ratio - 1) for p in pts], "o-", label="amplitude 2/1 - 1 (%)")
    ax2.plot(f, [p.phase_diff_deg for p in pts], "s-", label="phase 1 - 2 (deg)")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylabel("sensor agreement")
    ax2.legend(loc="best")
    for c in range(2):
        ax3.plot(f, [100 * p.thd[c] for p in pts], "o-", label=f"THD sensor {c} (%)")
    ax3.set_ylabel("THD (%)")
    ax3.set_xlabel("frequency (Hz)")
    ax3.legend(loc="best", title=f"noise at rest: {result.noise_floor_g[0]:.2g}, {result.noise_floor_g[1]:.2g} g RMS")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _frequencies(args: argparse.Namespace) -> tuple[float, ...]:
    if args.f_hz:
        try:
            f = tuple(float(x) for x in args.f_hz.split(","))
        except ValueError:
            raise CliError(f"--f-hz must be comma-separated numbers, got {args.f_hz!r}") from None
        return f
    if not (0 < args.f_min_hz < args.f_max_hz and args.f_step_hz > 0):
        raise CliError(f"need 0 < --f-min-hz < --f-max-hz and --f-step-hz > 0, got {args.f_min_hz}, "
                       f"{args.f_max_hz}, {args.f_step_hz}")
    n = math.floor((args.f_max_hz - args.f_min_hz) / args.f_step_hz + 1e-9)
    return tuple(float(args.f_min_hz + i * args.f_step_hz) for i in range(n + 1))


def _point_line(p: CommissionPoint) -> str:
    return (f"commission: {p.f_hz:7.2f} Hz  drive {p.drive_v:.4f} V  {p.gamma_g:.4f} g  {p.drive_per_g_v_per_g:.5f} V/g"
            f"  sensors {100 * (p.amplitude_ratio - 1):+.2f} % {p.phase_diff_deg:+.2f} deg"
            f"  THD {100 * max(p.thd):.2f} %")


class CommissionVerb(Verb):
    """The ``commission`` verb."""

    help = "Commission the shaker: drive-per-g map, sensor agreement, noise, distortion -> commissioning file."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--out", type=Path, required=True, help="directory for the commissioning file")
        parser.add_argument("--rig", type=Path, default=None,
                            help="rig description: its shaker section (backend, device, sensitivities, ...) and "
                                 "fluid; the options below override it")
        parser.add_argument("--backend", default=None, help="a registered DAQ backend (default: the rig's, else sim)")
        parser.add_argument("--backend-param", action="append", default=[], metavar="NAME=VALUE",
                            help="one of the backend's own parameters, e.g. device=Dev2 (repeatable)")
        parser.add_argument("--device", default=None, help="NI device name (nidaqmx backend)")
        parser.add_argument("--seed", type=int, default=None, help="sim seed")
        parser.add_argument("--calibration-v-per-g", default=None, metavar="S1,S2",
                            help="signed accelerometer sensitivities (V/g); required on hardware")
        parser.add_argument("--sensor-ids", default=None, metavar="ID1,ID2", help="accelerometer identities")
        parser.add_argument("--fluid", default=None, help="the bath fluid's name (recorded in the file)")
        parser.add_argument("--f-min-hz", type=float, default=20.0)
        parser.add_argument("--f-max-hz", type=float, default=200.0)
        parser.add_argument("--f-step-hz", type=float, default=5.0)
        parser.add_argument("--f-hz", default="", metavar="F1,F2,...", help="explicit frequencies (Hz)")
        parser.add_argument("--gamma-g", type=float, default=0.2,
                            help="acceleration aimed at (g peak), at most half the safety ceiling at each frequency")
        parser.add_argument("--probe-drive-v", type=float, default=0.05, help="drive of the first probe (V)")
        parser.add_argument("--max-drive-v", type=float, default=2.0, help="never drive more than this (V)")
        parser.add_argument("--ramp-s", type=float, default=0.5)
        parser.add_argument("--settle-s", type=float, default=0.5)
        parser.add_argument("--measure-s", type=float, default=0.5)
        parser.add_argument("--rest-s", type=float, default=1.0, help="zero-drive noise measurement (s)")
        parser.add_argument("--sample-rate-hz", type=float, default=None, help="default: the rig's, else 10000")
        parser.add_argument("--block-s", type=float, default=None, help="default: the rig's, else 0.05")
        parser.add_argument("--faraday-table", type=Path, default=None, help="default: the rig's, else shipped")
        parser.add_argument("--ceiling-g", type=float, default=None, help="default: the rig's, else 3")
        parser.add_argument("--margin", type=float, default=None, help="default: the rig's, else 0.85")
        parser.add_argument("--no-plot", action="store_true", help="skip commissioning.png")

    def main(self, args: argparse.Namespace) -> int:
        rig = _rig_settings(args)
        freqs = _frequencies(args)
        ids = tuple(args.sensor_ids.split(",")) if args.sensor_ids is not None else tuple(rig["sensor_ids"])
        if len(ids) != 2:
            raise CliError(f"--sensor-ids must be two identities ID1,ID2, got {args.sensor_ids!r}")
        try:
            settings = CommissionSettings(
                f_hz=freqs, gamma_g=args.gamma_g, probe_drive_v=args.probe_drive_v, max_drive_v=args.max_drive_v,
                ramp_s=args.ramp_s, settle_s=args.settle_s, measure_s=args.measure_s, rest_s=args.rest_s)
            ceiling = SafetyCeiling(FaradayTable.load(rig["faraday_table_file"]), rig["ceiling_g"], rig["margin"])
            for f in freqs:
                ceiling.gamma_max_g(f)  # a frequency outside the Faraday table fails here, before driving
            signed = parse_calibration(args.calibration_v_per_g) or rig["calibration_v_per_g"]
            calibration = calibration_from_signed(signed) if signed is not None else None
        except (OSError, ValueError) as exc:
            raise CliError(str(exc)) from None
        try:
            backend = backend_class(rig["backend"])(sample_rate_hz=rig["sample_rate_hz"], block_s=rig["block_s"],
                                                    latency_blocks=rig["latency_blocks"], **rig["own"])
            daq = backend.device_info()
        except (BackendError, ValueError) as exc:
            raise CliError(str(exc)) from None
        if calibration is None:
            calibration = backend.commissioned_calibration()
            if calibration is None:
                backend.close()
                raise CliError("--calibration-v-per-g (or the rig's shaker.calibration_v_per_g) is required with "
                               f"the {rig['backend']} backend: the sensors' certificates")
            signed = tuple(s * g for s, g in zip(calibration.sensitivity_v_per_g, calibration.sign, strict=True))
        stop: list[str] = []

        def on_sigint(_signum, _frame) -> None:
            stop.append("interrupted (Ctrl-C)")

        old = signal.signal(signal.SIGINT, on_sigint)
        try:
            backend.start()
            result = commission(backend, settings, calibration, ceiling, lambda: stop[0] if stop else None,
                                lambda p: print(_point_line(p), flush=True))
        except CommissioningAborted as exc:
            print(f"spinner-lab commission: stopped at zero drive after {len(exc.points)} point(s): {exc.reason}. "
                  "No commissioning file written.", file=sys.stderr)
            return 130 if stop else 1
        except BackendError as exc:
            print(f"spinner-lab commission: DAQ error, nothing written: {exc}", file=sys.stderr)
            return 1
        finally:
            signal.signal(signal.SIGINT, old)
            backend.close()
        fluid = args.fluid if args.fluid is not None else rig["fluid"]
        path = write_commissioning(args.out, result, settings, daq, signed, backend.sample_rate_hz, ids, fluid)
        if not args.no_plot:
            plot_commissioning(args.out / "commissioning.png", result, describe_device(daq))
        session_written(args.out)  # the lab notebook's row
        s = result.summary()
        print(f"commission: {len(result.points)} points {freqs[0]:g}..{freqs[-1]:g} Hz; sensors agree within "
              f"{100 * s['max_amplitude_disagreement']:.2f} % and {s['max_phase_diff_deg']:.2f} deg; THD <= "
              f"{100 * s['max_thd']:.2f} %; noise at rest {result.noise_floor_g[0]:.2g}, "
              f"{result.noise_floor_g[1]:.2g} g RMS. In the rig description: shaker.commissioning_file: {path}")
        print(path)
        return 0


def _rig_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The shaker settings: the command line's, else the rig description's shaker section, else the node's defaults.

    ``own`` holds the backend's own constructor keywords. CliError naming every problem of the rig's section.
    """
    rig = {}
    if args.rig is not None:
        try:
            rig = load_rig(args.rig)
        except ValueError as exc:
            raise CliError(str(exc)) from None
    section = rig.get("shaker") or {}
    backend = args.backend or section.get("backend") or "sim"
    try:
        specs = node_param_specs(backend)
    except ValueError as exc:
        raise CliError(f"--backend: {exc}") from None
    values, problems = section_values(f"{args.rig}: shaker", section, specs)
    if problems:
        raise CliError("; ".join(problems))
    defaults = {s.name: s.default for s in specs}
    cli = {"sample_rate_hz": args.sample_rate_hz, "block_s": args.block_s, "ceiling_g": args.ceiling_g,
           "margin": args.margin, "faraday_table_file": args.faraday_table}
    out = {k: cli[k] if cli.get(k) is not None else values.get(k, defaults[k])
           for k in ("sample_rate_hz", "block_s", "latency_blocks", "ceiling_g", "margin", "faraday_table_file",
                     "sensor_ids")}
    out["faraday_table_file"] = out["faraday_table_file"] or DEFAULT_TABLE
    cal = values.get("calibration_v_per_g")
    out["calibration_v_per_g"] = tuple(cal) if cal and any(cal) else None
    own_names = {s.name for s in backend_class(backend).PARAMS}
    out["own"] = {**{k: v for k, v in values.items() if k in own_names}, **backend_arguments(backend, args)}
    out["backend"], out["fluid"] = backend, rig.get("fluid")
    return out
