"""The calibration plans on the simulated rig (model output, 30 fps), in one plan run: free_speed.yaml's and
spin_down.yaml's steps (two each) against a simulation whose tau_nu (0.41 s) and free-speed exponent (1.5) are
not the defaults. The plan recovers both to 2 %, the drive is cut (not ramped), the calibration is written into the
rig the plan names (comments kept) and a simulated run of that rig takes it; every step is an MCAP metadata record
of the recording, read back with the mcap reader."""

import csv
import json
import subprocess

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from spinner_lab import run_config
from spinner_lab.plans import plan_file

# a plan's whole graph: node processes over DDS; alone: the decay's frames are counted, and with another test's
# graph beside it (CI, two at a time) the plan's node got fewer than 8 of a decay's ~37
pytestmark = [pytest.mark.integration, pytest.mark.alone]

TAU_NU_S = 0.41
EXPONENT = 1.5
TOLERANCE = 0.02


def _plan(tmp_path):
    spin = yaml.safe_load((plan_file.plans_dir() / "spin_down.yaml").read_text())
    free = yaml.safe_load((plan_file.plans_dir() / "free_speed.yaml").read_text())
    assert spin["run"] == free["run"]  # one graph runs both
    spin["run"]["sim"].update(tau_nu_s=TAU_NU_S, free_speed_exponent=EXPONENT)
    spin["run"]["rig"] = "rig.yaml"
    spin["run"]["shaker"] = {"sample_rate_hz": 2000.0}  # a cheaper simulated DAQ (the plant keeps up under load)
    # two accelerations each (the law's exponent from the widest pair; tau_nu over two trials): free speed at 1.0
    # and 1.6 g, then the spin-downs from 1.6 g (the drive already there) and 1.2 g
    free_steps = {s["gamma_g"]: {**free["defaults"], **s, "hold_revolutions": 0.1} for s in free["steps"]}
    spin_steps = {s["gamma_g"]: {**spin["defaults"], **s} for s in spin["steps"]}
    steps = [free_steps[1.0], free_steps[1.6], spin_steps[1.6], spin_steps[1.2]]
    raw = {"name": "calibration", "run": spin["run"], "steps": steps}
    (tmp_path / "rig.yaml").write_text("# the simulated rig\nname: sim-rig\n")
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _recording(bag_dir):
    metadata, marks, states = [], [], []
    for mcap_file in sorted(bag_dir.glob("*.mcap")):
        with open(mcap_file, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            metadata += [m for m in reader.iter_metadata() if m.name.startswith("spinner_lab.plan_step.")]
            for _s, channel, _m, ros in reader.iter_decoded_messages(topics=["/plan/events", "/shaker/state"]):
                if channel.topic == "/plan/events":
                    marks.append(json.loads(ros.data))
                else:
                    states.append(ros.state)
    return metadata, marks, states


@pytest.mark.integration
def test_the_calibration_plans_recover_the_simulations_tau_nu_and_exponent(tmp_path):
    path = _plan(tmp_path)
    out = tmp_path / "plan"
    done = subprocess.run(["spinner-lab", "plan", str(path), "--out", str(out)], capture_output=True, text=True,
                          timeout=400)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip().splitlines()[-1] == str(out)
    cal = yaml.safe_load((out / "calibration.yaml").read_text())
    assert cal["spin_down"]["tau_nu_s"] == pytest.approx(TAU_NU_S, rel=TOLERANCE), cal["spin_down"]
    assert cal["spin_down"]["fits"] >= 3  # of 4 (2 trials x 2 spinners)
    assert cal["free_speed"]["exponent"] == pytest.approx(EXPONENT, rel=TOLERANCE), cal["free_speed"]
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    decays = [r for r in rows if r["measure"] == "spin_down"]
    # 30 fps resolves the decay: its part above 5 % of Omega0 lasts ln(20) tau_nu = 1.2 s, 37 frames (3 fps: at most
    # 4); the plan's node may miss some of them on a loaded machine (9 to 34 fitted seen at load 2-11)
    assert all(int(r["decay_samples_1"]) >= 8 for r in decays if r["tau_nu_1_s"] != "nan")

    rig = (tmp_path / "rig.yaml").read_text()
    assert rig.startswith("# the simulated rig")
    assert yaml.safe_load(rig)["sim"]["tau_nu_s"] == pytest.approx(TAU_NU_S, rel=TOLERANCE)
    mirrored = run_config.from_dict({"rig": "rig.yaml"}, tmp_path).sim_params
    assert mirrored["tau_nu_s"] == pytest.approx(cal["sim"]["tau_nu_s"], abs=1e-6)
    assert mirrored["free_speed_exponent"] == pytest.approx(cal["sim"]["free_speed_exponent"], abs=1e-6)

    metadata, marks, states = _recording(out / "attempt_1" / "bag")
    by_label = {m.metadata["label"]: m.metadata for m in metadata}
    assert sorted(by_label) == sorted(r["label"] for r in rows) and len(metadata) == len(rows)
    for row in rows:  # each step's settings, result and time range, as in the results table
        record = by_label[row["label"]]
        assert record["measure"] == row["measure"] and float(record["gamma_g"]) == float(row["gamma_g"])
        assert float(record["t_start_s"]) == pytest.approx(float(row["t_start_s"]), abs=1e-6)
        assert float(record["t_end_s"]) == pytest.approx(float(row["t_end_s"]), abs=1e-6)
    # each cut: from HOLDING to IDLE within one 0.05 s block of STOPPING (the normal stop ramps for 2 s: 40)
    sequence = "".join("IRHSF"[state] for state in states)
    assert len([m for m in marks if m["event"] == "cut"]) == 2
    assert sequence.count("HI") + sequence.count("HSI") == 2 and "SS" not in sequence, sequence
