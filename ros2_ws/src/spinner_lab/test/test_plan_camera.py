"""`spinner-lab plan` on the simulated rig's camera output, one plan read by two tests: a Fig. 3b step (100 Hz,
a = 0.049 mm, d = 28 mm, from phi = pi/6) rendered by the simulator and measured by the tracker matches
`spinner-lab sweep` of the same point (the model alone) to 0.01 rad; then, in the second step, the test's hand
takes spinner 2 out of the camera's view: the tracker has it LOST, the plan is suspended, and stopped once that
lasts longer than the limit, with the first step's result kept.
"""

import subprocess
import time

import pytest
import rclpy
import yaml
from plan_marks import read_marks, read_results
from spinner_lab.plans import plan_file
from spinner_lab.plans.model_reference import sweep_mean_phase

pytestmark = pytest.mark.integration  # a plan's whole graph: node processes over DDS

TOLERANCE_RAD = 0.01
"""The issue's tolerance; the tracker's angle error (RMS <= 0.02 deg, test_sim_camera_tracking.py) is far below."""


def _move_spinner_2(x_mm: float, domain_id: int) -> None:
    """As a hand would: take spinner 2 out of the camera's view (the simulated rig's live positions)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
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


@pytest.fixture(scope="module")
def camera_plan(tmp_path_factory):
    """The plan run: step1 measured, then spinner 2 taken away in step2."""
    tmp = tmp_path_factory.mktemp("camera")
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = [{"frequency_hz": 100.0}, {"frequency_hz": 100.0}]
    raw["run"]["sim"]["output"] = "camera"  # the simulator renders frames, the tracker measures the pair
    # a small frame around the pair (49 x 20 mm), 2 fps (0.14 rad a frame at 0.29 rad/s), no PNG copies: the
    # tracker's pace (the simulated clock waits for it) sets the plan's
    raw["run"]["camera"] = {"width_px": 576, "height_px": 240, "frame_rate_hz": 2.0, "compressed": ""}
    raw["run"]["shaker"] = {"sample_rate_hz": 2000.0}  # a cheaper simulated DAQ
    raw["suspenders"].update(abort_after_s=3.0, resume_after_s=1.0)
    path = tmp / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp / "p"
    proc = subprocess.Popen(["spinner-lab", "plan", str(path), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not read_results(out / "results.csv") and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        _move_spinner_2(300.0, yaml.safe_load((out / "attempt_1" / "graph.yaml").read_text())["domain_id"])
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return {"cfg": plan_file.load(path), "tmp": tmp, "out": out, "done": (proc.returncode, stdout, stderr)}


def test_a_camera_step_matches_the_model_sweep(camera_plan):
    cfg, out = camera_plan["cfg"], camera_plan["out"]
    rows = read_results(out / "results.csv")
    assert [r["label"] for r in rows] == ["step1"], camera_plan["done"][2][-3000:]
    row, step = rows[0], cfg.steps[0]
    assert row["settled"] == "True" and float(row["revolutions"]) >= 6.0
    model = sweep_mean_phase(cfg, step, camera_plan["tmp"] / "sweep")
    assert row["mode"] == model["mode"] == "intermediate"  # 0.49 rad: not a fold's edge
    assert abs(float(row["mean_phase_rad"]) - float(model["mean_phase_rad"])) < TOLERANCE_RAD, (row, model)
    marks = read_marks(out / "attempt_1" / "bag")
    assert not [m for m in marks if m["event"] == "suspended" and m.get("run_time_s", 0) < float(row["t_end_s"])]


def test_a_spinner_lost_for_longer_than_the_limit_stops_the_plan(camera_plan):
    returncode, stdout, stderr = camera_plan["done"]
    assert returncode == 1, stderr[-3000:]
    assert "spinner-lab plan: stopped: spinner LOST for more than 3 s" in stderr
    assert stdout.strip().splitlines()[-1] == str(camera_plan["out"])
    bag = camera_plan["out"] / "attempt_1" / "bag"
    marks = [(m["event"], m.get("reason", m.get("label"))) for m in read_marks(bag)]
    lost = marks.index(("suspended", "spinner LOST"))
    assert ("step_start", "step2") in marks[:lost] and ("step_end", "step2") not in marks
