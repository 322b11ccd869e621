"""`spinner-lab plan` on the simulated rig (model output), one plan read by several tests: two Fig. 3b points,
6 revolutions each, the second at another spacing (d = 30 mm: the simulated rig moves its spinners, as
spacing.yaml's sweep does). The simulated DAQ fails once in the first step: the shaker FAULT suspends the plan
until the test's operator resets it, then the step is redone. The plan is then stopped by SIGTERM in the middle of
its second step and `--resume DIR` finishes it.

Claims: the steps' mean phases match `spinner-lab sweep` of the same points (same model, same d/lambda) to
0.01 rad, the redone step included; every step is done once over the two attempts; the recordings mark every step
on plan/events (read back with the mcap reader) and hold each step's samples, from which its result is recomputed;
the results table, the event stream and the summary picture with the model's curve are written. The whole figure
(7 points) is bench/bench_plan_fig3b.py.
"""

import json
import math
import signal
import subprocess
import threading
import time

import pytest
import rclpy
import yaml
from plan_marks import read_marks, read_results
from spinner_lab.plans import plan_file
from spinner_lab.plans.model_reference import sweep_mean_phase
from spinner_lab.plans.pictures import step_samples
from spinner_lab.plans.plan_steps import REFERENCE_SAMPLES
from spinner_lab.plans.step_analysis import step_result
from std_srvs.srv import Trigger

from spinner_interfaces.msg import ShakerState

pytestmark = pytest.mark.integration  # a plan's whole graph: node processes over DDS

TOLERANCE_RAD = 0.01
FAULT_AT_S = 40.0
"""The simulated DAQ's failure, s of its sample clock (the blocks it has stepped: its plant lags the simulated
clock by a load-dependent factor, so this is not the pair's time): early in the first step, while its drive is set
or its phase settles (the 85 Hz step is the longest of the plan)."""


class Operator:
    """Watches shaker/state; a second into a FAULT, resets it (as the operator would)."""

    def __init__(self, domain_id: int, after_s: float = 1.0) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("test_operator", context=self.context)
        self.fault_since = None
        self.resets = 0
        self.after_s = after_s
        self.node.create_subscription(ShakerState, "shaker/state", self._on_state, 10)
        self.client = self.node.create_client(Trigger, "shaker/reset_fault")
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.node.create_timer(0.2, self._tick)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_state(self, msg) -> None:
        if msg.state == ShakerState.STATE_FAULT:
            self.fault_since = self.fault_since or time.monotonic()
        else:
            self.fault_since = None

    def _tick(self) -> None:
        if self.fault_since is not None and time.monotonic() - self.fault_since > self.after_s:
            self.client.call_async(Trigger.Request())
            self.resets += 1
            self.fault_since = None

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def _start(args, session, timeout_s=60.0):
    """``spinner-lab ARGS`` and an operator on the ROS domain its attempt ``session`` claimed (graph.yaml)."""
    proc = subprocess.Popen(["spinner-lab", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        graph = session / "graph.yaml"
        domain = (yaml.safe_load(graph.read_text()) or {}).get("domain_id") if graph.is_file() else None
        if domain is not None:
            return proc, Operator(domain)
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"no graph.yaml in {session}: {proc.communicate()[1][-3000:]}")


@pytest.fixture(scope="module")
def plan_run(tmp_path_factory):
    """The plan, its first attempt (FAULT in step1, SIGTERM in step2) and the resumed one; their outputs."""
    tmp = tmp_path_factory.mktemp("fig3b")
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = [{"frequency_hz": 85.0}, {"frequency_hz": 100.0, "d_mm": 30.0}]
    raw["pictures"] = {"model_curve": True, "model_points": 2}
    # the simulated DAQ fails once (the drive halts, FAULT latches); 2 kHz: a cheaper simulated DAQ, same faults
    raw["run"]["shaker"] = {"sample_rate_hz": 2000.0, "inject": [f"daq_error@{FAULT_AT_S:g}"]}
    raw["suspenders"]["resume_after_s"] = 0.5
    path = tmp / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp / "p"
    results = out / "results.csv"
    proc, operator = _start(["plan", str(path), "--out", str(out)], out / "attempt_1")
    try:
        deadline = time.monotonic() + 240
        while len(read_results(results)) < 1 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        time.sleep(1.0)  # into the second step
        proc.send_signal(signal.SIGTERM)
        first = proc.communicate(timeout=120)
    finally:
        operator.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    first_rows = read_results(results)
    again, second_operator = _start(["plan", "--resume", str(out)], out / "attempt_2")  # the fault recurs in it
    try:
        resumed = subprocess.CompletedProcess(again.args, 0, *again.communicate(timeout=400))
        resumed.returncode = again.returncode
    finally:
        second_operator.close()
        if again.poll() is None:
            again.kill()
            again.wait()
    return {"cfg": plan_file.load(path), "tmp": tmp, "out": out, "first": (proc.returncode, *first),
            "first_rows": first_rows, "resumed": resumed, "resets": operator.resets}


def test_a_plan_killed_mid_step_is_finished_by_resume_with_every_step_done_once(plan_run):
    out = plan_run["out"]
    returncode, stdout, stderr = plan_run["first"]
    assert returncode == 1, stderr[-3000:]
    assert "stopped by SIGTERM" in stderr and stdout.strip().splitlines()[-1] == str(out)
    assert [r["label"] for r in plan_run["first_rows"]] == ["step1"]  # cut in the middle of step2
    first = [(m["event"], m.get("label")) for m in read_marks(out / "attempt_1" / "bag")]
    assert ("step_start", "step2") in first and ("step_end", "step2") not in first
    resumed = plan_run["resumed"]
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert resumed.stdout.strip().splitlines()[-1] == str(out)
    assert [r["label"] for r in read_results(out / "results.csv")] == ["step1", "step2"]
    second = [(m["event"], m.get("label")) for m in read_marks(out / "attempt_2" / "bag")]
    assert [x for x in second if x[0] == "step_end"] == [("step_end", "step2")]
    assert ("step_start", "step1") not in second


def test_a_shaker_fault_suspends_the_plan_until_cleared_then_the_step_is_redone(plan_run):
    assert plan_run["resets"] >= 1
    marks = read_marks(plan_run["out"] / "attempt_1" / "bag")
    kinds = [(m["event"], m.get("reason", m.get("label"))) for m in marks]
    assert ("suspended", "shaker FAULT") in kinds and ("cleared", "shaker FAULT") in kinds, kinds
    cut = kinds.index(("suspended", "shaker FAULT"))
    assert [k for k in kinds[:cut] if k[0] == "step_start"][-1] == ("step_start", "step1"), kinds  # mid-step1
    after = kinds[kinds.index(("cleared", "shaker FAULT")):]
    # redone after the fault: measuring again (step_restart) or, when the fault came while the drive was being
    # set, the whole step from its checkpoint (step_start again)
    again = {("step_restart", "step1"), ("step_start", "step1")}
    redone = next((i for i, m in enumerate(after) if m in again), None)
    assert redone is not None and redone < after.index(("step_end", "step1")), after
    assert kinds.count(("step_end", "step1")) == 1
    cleared_s = next(m["run_time_s"] for m in marks if m["event"] == "cleared")
    row = plan_run["first_rows"][0]
    assert float(row["t_start_s"]) > cleared_s  # the step's result is measured after the fault cleared


def test_fig3b_points_match_the_model_sweep_and_each_step_is_in_the_recording(plan_run):
    out, cfg = plan_run["out"], plan_run["cfg"]
    rows = read_results(out / "results.csv")
    assert [r["label"] for r in rows] == [s["label"] for s in cfg.steps]
    for row, step in zip(rows, cfg.steps, strict=True):
        assert row["settled"] == "True" and float(row["revolutions"]) >= 6.0
        assert float(row["d_mm"]) == step["d_mm"] and float(row["d_over_lambda"]) == step["d_over_lambda"]
        model = sweep_mean_phase(cfg, step, plan_run["tmp"] / "sweep")
        assert row["mode"] == model["mode"]
        assert abs(float(row["mean_phase_rad"]) - float(model["mean_phase_rad"])) < TOLERANCE_RAD, (row, model)
    assert (out / "phase_vs_d.png").stat().st_size > 10_000  # Fig. 3c: two d/lambda
    assert len(list((out / "model").glob("sweep_*.csv"))) == 1  # the model's curve, from spinner-lab sweep
    docs = [json.loads(line)["name"] for line in (out / "events.jsonl").read_text().splitlines()]
    assert docs.count("start") == docs.count("stop") == 2 and docs.count("event") == len(cfg.steps)
    bags = [out / "attempt_1" / "bag", out / "attempt_2" / "bag"]
    for row, bag in zip(rows, bags, strict=True):  # each step's time range is in its attempt's marks
        end = next(m for m in read_marks(bag) if m["event"] == "step_end" and m["label"] == row["label"])
        assert math.isclose(end["t_start_s"], float(row["t_start_s"])) and end["t_end_s"] > end["t_start_s"]
    recorded = step_samples(bags)  # each step re-analysed from its own attempt's recording alone
    assert sorted(recorded) == ["step1", "step2"]
    for row in rows:  # (the recorder may have lost a few of the plan's samples under load, or the plan some)
        hold = recorded[row["label"]].since(float(row["t_start_s"])).first_until(float(row["t_end_s"]))
        assert hold.t_s.size >= REFERENCE_SAMPLES
        again = step_result(hold, float(row["mean_speed_1_rad_s"]))
        assert abs(again.mean_phase_rad - float(row["mean_phase_rad"])) < TOLERANCE_RAD, (again, row)
