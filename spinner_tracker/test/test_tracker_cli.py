import argparse
import csv

import cv2
import pytest
from spinner_common.verbs import CliError
from spinner_tracker.cli import CSV_COLUMNS, TrackVerb
from tracker_scenes import make_renderer, two_spinners


def run_track(argv):
    parser = argparse.ArgumentParser()
    TrackVerb().add_arguments(parser)
    return TrackVerb().main(parser.parse_args(argv))


def test_track_writes_the_long_csv_and_an_overlay_and_survives_a_corrupt_file(tmp_path, capsys):
    frames = tmp_path / "frames"
    frames.mkdir()
    renderer = make_renderer(seed=3)
    for i in range(4):
        cv2.imwrite(str(frames / f"f_{i:03d}.png"), renderer.render(two_spinners(0.1 * i, -0.2 * i), i))
    (frames / "f_001x.png").write_bytes(b"\x89PNG broken")
    config = tmp_path / "cfg.yaml"
    config.write_text("method: profile\nexpected_chirality: [1, -1]\n")
    out = tmp_path / "angles.csv"
    assert run_track([str(frames), "--fps", "3", "--config", str(config), "--out", str(out),
                      "--overlay", str(tmp_path / "overlay")]) == 0
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS == ("frame", "t_s", "spinner", "x_px", "y_px", "theta_rad",
                                             "omega_rad_s", "quality", "status")
    body = rows[1:]
    assert len(body) == 10
    assert [r[8] for r in body if r[0] == "2"] == ["COASTING", "COASTING"]  # the corrupt file
    assert [r[8] for r in body if r[0] == "3"] == ["REACQUIRED", "REACQUIRED"]
    last = [r for r in body if r[0] == "4"]  # the file f_003.png: theta 0.3 rad
    assert abs(float(last[0][5]) - 0.3) < 1e-3 and last[0][8] == "OK"
    assert len(list((tmp_path / "overlay").glob("*.png"))) == 4
    assert "tracked 2 spinner(s) in 5 frame(s)" in capsys.readouterr().out


def test_track_rejects_a_missing_source_and_a_bad_config(tmp_path):
    with pytest.raises(CliError, match="no such folder"):
        run_track([str(tmp_path / "nothing"), "--out", str(tmp_path / "a.csv")])
    (tmp_path / "bad.yaml").write_text("method: magic\n")
    with pytest.raises(CliError, match="method"):
        run_track([str(tmp_path), "--config", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "a.csv")])


def test_track_reads_a_video_and_writes_an_overlay_video(tmp_path):
    renderer = make_renderer(seed=5)
    video = tmp_path / "run.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 3.0, (720, 480), False)
    for i in range(3):
        writer.write(renderer.render(two_spinners(0.05 * i, 0.0), i))
    writer.release()
    out = tmp_path / "angles.csv"
    assert run_track([str(video), "--out", str(out), "--overlay", str(tmp_path / "check.mp4")]) == 0
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["OK"] * 6
    assert abs(float(rows[-2]["t_s"]) - 2 / 3) < 1e-6 and abs(float(rows[-2]["theta_rad"]) - 0.1) < 2e-3
    assert (tmp_path / "check.mp4").stat().st_size > 1000
