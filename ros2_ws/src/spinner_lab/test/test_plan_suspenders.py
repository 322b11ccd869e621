"""A shaker FAULT that lasts longer than the suspenders' limit stops the plan. (A FAULT that clears in time:
test_plan_sim.py; a spinner LOST beyond the limit: test_plan_camera.py.)"""

import subprocess

import pytest
import yaml
from plan_marks import read_marks
from spinner_lab.plans import plan_file

pytestmark = pytest.mark.integration  # a plan's whole graph: node processes over DDS


def test_a_fault_that_lasts_beyond_the_limit_stops_the_plan(tmp_path):
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = [{"frequency_hz": 100.0}]
    # the simulated DAQ fails once, early; the drive halts, FAULT latches and nobody resets it (2 kHz: a cheaper
    # simulated DAQ, same faults)
    raw["run"]["shaker"] = {"inject": ["daq_error@15"], "sample_rate_hz": 2000.0}
    raw["suspenders"]["abort_after_s"] = 3.0
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "p"
    done = subprocess.run(["spinner-lab", "plan", str(path), "--out", str(out)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 1
    assert "spinner-lab plan: stopped: shaker FAULT for more than 3 s" in done.stderr
    assert done.stdout.strip().splitlines()[-1] == str(out)
    assert not (out / "results.csv").exists()
    marks = [(m["event"], m.get("reason")) for m in read_marks(out / "attempt_1" / "bag")]
    assert ("suspended", "shaker FAULT") in marks and ("cleared", "shaker FAULT") not in marks
