import numpy as np
from spinner_tracker.detection import AnchorSet, Blob, find_blobs, order_left_to_right


def blob(u, v):
    return Blob(u, v, 4000.0, (int(u) - 50, int(v) - 50, 100, 100))


def test_numbering_is_left_to_right_then_top_to_bottom():
    points = [(500.0, 100.0), (100.0, 400.0), (102.0, 90.0), (300.0, 250.0)]
    assert order_left_to_right(points, column_tol_px=20.0) == [2, 1, 3, 0]


def test_ids_stay_with_their_anchor_whatever_the_blob_order():
    anchors = AnchorSet(None, gate_px=40.0, column_tol_px=20.0)
    anchors.initialise_from([blob(600, 300), blob(200, 310)])
    moved = [blob(203, 312), blob(597, 298)]
    assigned = anchors.assign(moved[::-1])
    assert [a.u_px for a in assigned] == [203, 597]


def test_a_blob_outside_the_gate_is_nobody():
    anchors = AnchorSet([(200.0, 300.0)], gate_px=40.0, column_tol_px=20.0)
    assert anchors.assign([blob(260, 300)]) == [None]


def test_black_saturated_and_noise_frames_give_no_blob(rng):
    black = np.zeros((256, 320), np.uint8)
    saturated = np.full((256, 320), 255, np.uint8)
    noise = np.clip(rng.normal(30, 8, (256, 320)), 0, 255).astype(np.uint8)
    verdicts = [find_blobs(img, 4, None, 30.0, 500.0)[1].verdict for img in (black, saturated, noise)]
    assert verdicts == ["black", "saturated", "no_blobs"]


def test_a_bright_disc_is_found_at_its_centre():
    img = np.full((400, 480), 20, np.uint8)
    yy, xx = np.mgrid[0:400, 0:480]
    img[(xx - 301) ** 2 + (yy - 150) ** 2 < 40**2] = 200
    blobs, check = find_blobs(img, 4, None, 30.0, 500.0)
    assert check.verdict == "ok" and len(blobs) == 1
    assert abs(blobs[0].u_px - 301) < 2 and abs(blobs[0].v_px - 150) < 2
    assert abs(blobs[0].area_px - np.pi * 40**2) < 0.1 * np.pi * 40**2
