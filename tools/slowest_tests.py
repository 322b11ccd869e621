"""Print the slowest tests of one ``make test`` from its phases' JUnit reports (tools/run_tests.sh).

    python tools/slowest_tests.py N REPORT.xml ...

A test that ran in several phases (the unit tests on the host and as on other CPUs) is listed per
phase: each is a cost of the suite.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def slowest(n: int, reports: list[Path]) -> list[tuple[float, str, str]]:
    """The ``n`` largest (seconds, phase, test id) over the reports' test cases (setup and teardown included)."""
    rows = []
    for report in reports:
        if not report.is_file() or report.stat().st_size == 0:
            continue
        for case in ET.parse(report).getroot().iter("testcase"):
            rows.append((float(case.get("time", 0.0)), report.stem, f"{case.get('classname')}::{case.get('name')}"))
    return sorted(rows, reverse=True)[:n]


def main(argv: list[str]) -> int:
    n, reports = int(argv[0]), [Path(a) for a in argv[1:]]
    rows = slowest(n, reports)
    print(f"run_tests: the {len(rows)} slowest tests (seconds, phase, test)")
    for seconds, phase, name in rows:
        print(f"{seconds:8.1f}  {phase:<12} {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
