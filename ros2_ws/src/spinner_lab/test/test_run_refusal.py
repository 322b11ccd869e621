"""`spinner-lab run` refuses a bad run description before anything starts: exit code 2, every reason."""

import subprocess

import yaml
from spinner_lab.run_config import default_run_path


def test_a_run_the_shaker_would_refuse_exits_2_before_any_process_or_file(tmp_path):
    raw = yaml.safe_load(default_run_path().read_text())
    raw["drive"]["gamma_g"] = 6
    raw["camera"]["noise_dn"] = -1
    bad = tmp_path / "bad_run.yaml"
    bad.write_text(yaml.safe_dump(raw))
    session = tmp_path / "session"
    done = subprocess.run(["spinner-lab", "run", str(bad), "--out", str(session)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines == ["spinner-lab run: error: drive.gamma_g = 6 is outside its range [0.0, 5.0]",
                     "camera.noise_dn = -1 is outside its range [0.0, 100.0]"]
    assert not session.exists()  # refused before the session (and so before any node) was started
