"""``spinner-lab check [run.yaml]``: the rig's preflight without driving anything.

Prints a table (item, value, OK/FAIL, why): the run description validates (with its rig
description), then every package's items (the DAQ opens, the accelerometers at rest, the
commissioning file fits and is recent, ...; :mod:`spinner_lab.preflight`). Exits 1 on any
FAIL, 0 when everything is OK; the last line says which.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from spinner_common.checks import CheckOptions, CheckResult, format_table
from spinner_common.verbs import CliError, Verb

from spinner_lab.preflight import run_checks
from spinner_lab.run_config import load


def check_run(config: Path | None, options: CheckOptions) -> list[CheckResult]:
    """The run description's row, then (if it validated) every package's rows."""
    try:
        cfg = load(config)
    except ValueError as exc:
        why = "; ".join(getattr(exc, "problems", None) or [str(exc)])
        return [CheckResult("run description", str(config or "default"), False, why)]
    rig = cfg.description.get("rig")
    value = f"{config or 'default'} ({cfg.mode}" + (f", rig {rig['name']})" if rig else ")")
    return [CheckResult("run description", value, True), *run_checks(cfg, options)]


class CheckVerb(Verb):
    """The ``check`` verb."""

    help = "Preflight: the run description, the DAQ, the sensors at rest, the calibration files (a table)."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("config", nargs="?", type=Path, help="run description YAML (default: shipped reference)")
        parser.add_argument("--max-age-days", type=float, default=30.0,
                            help="oldest acceptable commissioning/calibration file (days)")
        parser.add_argument("--rest-s", type=float, default=1.0, help="how long to listen to the sensors at rest (s)")

    def main(self, args: argparse.Namespace) -> int:
        if not args.max_age_days > 0 or not args.rest_s > 0:
            raise CliError("--max-age-days and --rest-s must be > 0")
        rows = check_run(args.config, CheckOptions(max_age_days=args.max_age_days, rest_s=args.rest_s))
        print(format_table(rows))
        failed = [r.item for r in rows if not r.ok]
        print(f"check: {len(failed)} FAIL ({', '.join(failed)})" if failed else f"check: all {len(rows)} items OK")
        return 1 if failed else 0
