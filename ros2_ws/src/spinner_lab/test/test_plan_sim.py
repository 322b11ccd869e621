"""`spinner-lab plan` on the simulated rig (model output): two Fig. 3b points, 6 revolutions each, the second
at another spacing (d = 30 mm: the simulated rig moves its spinners, as spacing.yaml's sweep does).

The steps' mean phases match `spinner-lab sweep` of the same points (same model, same d/lambda) to 0.01 rad;
the recording marks every step on plan/events (read back with the mcap reader); the results
table and the event stream are written. The whole figure (7 points) is bench/bench_plan_fig3b.py.
"""

import csv
import json
import math
import subprocess

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from spinner_lab.plans import plan_file
from spinner_lab.plans.model_reference import sweep_mean_phase

pytestmark = pytest.mark.integration  # a plan's whole graph: node processes over DDS

TOLERANCE_RAD = 0.01


def _plan(tmp_path, steps):
    raw = yaml.safe_load((plan_file.plans_dir() / "fig3b.yaml").read_text())
    raw["steps"] = steps
    raw["pictures"] = {"model_curve": True, "model_points": 2}
    raw["run"]["shaker"] = {"sample_rate_hz": 2000.0}  # a cheaper simulated DAQ (the drive is what it holds)
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _plan_events(bag_dir):
    events = []
    for mcap_file in sorted(bag_dir.glob("*.mcap")):
        with open(mcap_file, "rb") as f:
            for _schema, _channel, _message, ros in make_reader(f, decoder_factories=[DecoderFactory()]) \
                    .iter_decoded_messages(topics=["/plan/events"]):
                events.append(json.loads(ros.data))
    return events


def test_fig3b_points_match_the_model_sweep_and_are_marked_in_the_recording(tmp_path):
    path = _plan(tmp_path, [{"frequency_hz": 85.0}, {"frequency_hz": 100.0, "d_mm": 30.0}])
    out = tmp_path / "fig3b"
    done = subprocess.run(["spinner-lab", "plan", str(path), "--out", str(out)], capture_output=True, text=True,
                          timeout=400)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip().splitlines()[-1] == str(out)
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    cfg = plan_file.load(path)
    assert [r["label"] for r in rows] == [s["label"] for s in cfg.steps]
    for row, step in zip(rows, cfg.steps, strict=True):
        assert row["settled"] == "True" and float(row["revolutions"]) >= 6.0
        assert float(row["d_mm"]) == step["d_mm"] and float(row["d_over_lambda"]) == step["d_over_lambda"]
        model = sweep_mean_phase(cfg, step, tmp_path / "sweep")
        assert row["mode"] == model["mode"]
        assert abs(float(row["mean_phase_rad"]) - float(model["mean_phase_rad"])) < TOLERANCE_RAD, (row, model)
    assert (out / "phase_vs_d.png").stat().st_size > 10_000  # Fig. 3c: two d/lambda
    assert len(list((out / "model").glob("sweep_*.csv"))) == 1  # the model's curve, from spinner-lab sweep
    docs = [json.loads(line)["name"] for line in (out / "events.jsonl").read_text().splitlines()]
    assert docs[0] == "start" and docs[-1] == "stop" and docs.count("event") == len(cfg.steps)
    marks = _plan_events(out / "attempt_1" / "bag")
    kinds = [(m["event"], m.get("label")) for m in marks]
    for step in cfg.steps:
        assert kinds.count(("step_start", step["label"])) == 1 and kinds.count(("step_end", step["label"])) == 1
    for row in rows:  # each step's time range is in the recording's marks
        end = next(m for m in marks if m["event"] == "step_end" and m["label"] == row["label"])
        assert math.isclose(end["t_start_s"], float(row["t_start_s"])) and end["t_end_s"] > end["t_start_s"]
