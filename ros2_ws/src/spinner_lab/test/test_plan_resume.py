"""A plan stopped mid-step (SIGTERM) is finished by `--resume DIR`: every step done once, the cut step redone; the
finished plan's fan picture reads both attempts' recordings."""

import csv
import signal
import subprocess
import time

import pytest
import yaml
from plan_marks import read_marks
from spinner_lab.plans import plan_file

pytestmark = pytest.mark.integration  # a plan's whole graph: node processes over DDS


def _rows(path):
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))



def test_resume_after_a_kill_mid_step_finishes_every_step_once(tmp_path):
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = [{"frequency_hz": 100.0}, {"frequency_hz": 100.0}]  # two trials of one point: a fan
    raw["defaults"]["hold_revolutions"] = 2
    raw["run"]["shaker"] = {"sample_rate_hz": 2000.0}  # a cheaper simulated DAQ
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "p"
    results = out / "results.csv"
    proc = subprocess.Popen(["spinner-lab", "plan", str(path), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while len(_rows(results)) < 1 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert len(_rows(results)) == 1, "the first step did not finish"
        time.sleep(1.0)  # into the second step
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, stderr[-2000:]
    assert "stopped by SIGTERM" in stderr and stdout.strip().splitlines()[-1] == str(out)
    assert [r["label"] for r in _rows(results)] == ["step1"]  # cut in the middle of step2
    first = [(m["event"], m.get("label")) for m in read_marks(out / "attempt_1" / "bag")]
    assert ("step_start", "step2") in first and ("step_end", "step2") not in first

    done = subprocess.run(["spinner-lab", "plan", "--resume", str(out)], capture_output=True, text=True, timeout=400)
    assert done.returncode == 0, done.stderr[-2000:]
    assert [r["label"] for r in _rows(results)] == ["step1", "step2"]
    second = [(m["event"], m.get("label")) for m in read_marks(out / "attempt_2" / "bag")]
    assert [x for x in second if x[0] == "step_end"] == [("step_end", "step2")]
    assert ("step_start", "step1") not in second
    assert (out / "bistability_fan.png").stat().st_size > 10_000  # both attempts' recordings read back
