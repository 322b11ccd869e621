"""The plan's suspenders, each tripped: a shaker FAULT suspends the plan until it clears (then the step is
redone and the plan completes), or stops the plan when it lasts longer than the limit; so does a spinner the
tracker has LOST (taken out of the camera's view mid-step)."""

import csv
import os
import subprocess
import threading
import time

import pytest
import rclpy
import yaml
from plan_marks import read_marks
from spinner_lab.plans import plan_file
from std_srvs.srv import Trigger

from spinner_interfaces.msg import ShakerState

pytestmark = pytest.mark.integration  # a plan's whole graph: node processes over DDS


def _plan(tmp_path, steps, inject, abort_after_s):
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = [{"frequency_hz": f} for f in steps]
    raw["defaults"]["hold_revolutions"] = 2
    # the simulated DAQ fails once; the drive halts, FAULT latches (2 kHz: a cheaper simulated DAQ, same faults)
    raw["run"]["shaker"] = {"inject": [inject], "sample_rate_hz": 2000.0}
    raw["suspenders"]["abort_after_s"] = abort_after_s
    raw["run"]["ros"] = {"domain_id": int(os.environ["ROS_DOMAIN_ID"])}  # the test's operator resets the fault
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path



class Operator:
    """Watches shaker/state; a few seconds into a FAULT, resets it (as the operator would)."""

    def __init__(self, after_s: float = 4.0) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("test_operator", context=self.context)
        self.fault_since = None
        self.resets = 0
        self.after_s = after_s
        self.node.create_subscription(ShakerState, "shaker/state", self._on_state, 10)
        self.client = self.node.create_client(Trigger, "shaker/reset_fault")
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.node.create_timer(0.5, self._tick)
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


def test_a_shaker_fault_suspends_the_plan_until_cleared_then_the_step_is_redone(tmp_path):
    path = _plan(tmp_path, [100.0, 95.0], "daq_error@40", 120.0)
    out = tmp_path / "p"
    operator = Operator()
    try:
        done = subprocess.run(["spinner-lab", "plan", str(path), "--out", str(out)], capture_output=True, text=True,
                              timeout=400)
    finally:
        operator.close()
    assert done.returncode == 0, done.stderr[-3000:]
    assert operator.resets >= 1
    with open(out / "results.csv", newline="") as fh:
        assert [r["label"] for r in csv.DictReader(fh)] == ["step1", "step2"]
    marks = [(m["event"], m.get("reason", m.get("label"))) for m in read_marks(out / "attempt_1" / "bag")]
    assert ("suspended", "shaker FAULT") in marks and ("cleared", "shaker FAULT") in marks
    cut = marks.index(("suspended", "shaker FAULT"))
    suspended_in = [m for m in marks[:cut] if m[0] == "step_start"][-1][1]
    after = marks[marks.index(("cleared", "shaker FAULT")):]
    # redone after the fault: measuring again (step_restart) or, when the fault came while the drive was being
    # set, the whole step from its checkpoint (step_start again)
    again = {("step_restart", suspended_in), ("step_start", suspended_in)}
    redone = next((i for i, m in enumerate(after) if m in again), None)
    assert redone is not None and redone < after.index(("step_end", suspended_in)), after
    cleared_s = next(m["run_time_s"] for m in read_marks(out / "attempt_1" / "bag") if m["event"] == "cleared")
    with open(out / "results.csv", newline="") as fh:
        row = next(r for r in csv.DictReader(fh) if r["label"] == suspended_in)
    assert float(row["t_start_s"]) > cleared_s  # the step's result is measured after the fault cleared
    assert [m for m in marks if m[0] == "step_end"] == [("step_end", "step1"), ("step_end", "step2")]


def test_a_fault_that_lasts_beyond_the_limit_stops_the_plan(tmp_path):
    path = _plan(tmp_path, [100.0], "daq_error@15", 3.0)
    out = tmp_path / "p"
    done = subprocess.run(["spinner-lab", "plan", str(path), "--out", str(out)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 1
    assert "spinner-lab plan: stopped: shaker FAULT for more than 3 s" in done.stderr
    assert done.stdout.strip().splitlines()[-1] == str(out)
    assert not (out / "results.csv").exists()


def _move_spinner_2(x_mm: float) -> None:
    """As a hand would: take spinner 2 out of the camera's view (the simulated rig's live positions)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("test_hand", context=context)
    try:
        client = node.create_client(SetParameters, "sim/set_parameters")
        assert client.wait_for_service(timeout_sec=20.0)
        request = SetParameters.Request(parameters=[
            Parameter("positions_x_mm", Parameter.Type.DOUBLE_ARRAY, [-14.0, x_mm]).to_parameter_msg()])
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=20.0)
        assert future.result() is not None and future.result().results[0].successful
        executor.shutdown(timeout_sec=2.0)
    finally:
        node.destroy_node()
        context.try_shutdown()


def test_a_spinner_lost_for_longer_than_the_limit_stops_the_plan(tmp_path):
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = [{"frequency_hz": 90.0}]
    raw["run"]["sim"]["output"] = "camera"  # the tracker measures the pair: it loses a spinner it cannot see
    raw["run"]["real_time_factor"] = 2.0
    raw["run"]["shaker"] = {"sample_rate_hz": 2000.0}
    raw["suspenders"].update(abort_after_s=3.0, resume_after_s=1.0)
    raw["run"]["ros"] = {"domain_id": int(os.environ["ROS_DOMAIN_ID"])}  # the test's hand moves a spinner
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "p"
    proc = subprocess.Popen(["spinner-lab", "plan", str(path), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not ((out / "events.jsonl").is_file() and (out / "events.jsonl").stat().st_size) \
                and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)  # the plan has started its first step (the run's start document)
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        _move_spinner_2(300.0)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, stderr[-3000:]
    assert "spinner-lab plan: stopped: spinner LOST for more than 3 s" in stderr
    assert stdout.strip().splitlines()[-1] == str(out)
    marks = [(m["event"], m.get("reason")) for m in read_marks(out / "attempt_1" / "bag")]
    assert ("suspended", "spinner LOST") in marks and not (out / "results.csv").exists()
