"""Extract the spinner outlines from the SyncSpinners CAD moulds.

Reads the binary STL moulds (nine cavities each), cuts them with a horizontal
plane a given depth below the mould's top face, chains the cut segments into
closed loops, keeps one cavity's outer boundary, centres it on the cavity's
three-fold symmetry centre and rotates (and if needed mirrors) it so that the
MODEL_NOTES 24-point skeleton (chirality s = +1, theta = 0) lies along its arms.
Writes ``x_mm,y_mm`` CSV polygons (counter-clockwise, seen from above).

Usage: .venv/bin/python tools/extract_outlines.py [--depth-mm 1.0] [--out DIR]

Mould axes (as found in the files): the block spans x, z in [-10, 50] mm and
y in [-5, 0] mm; y is vertical with the open top face at y = 0. Seen from above
(looking along -y) with x to the right, the plan coordinates are (x, -z).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

CAD_DIR = Path("/work/shared/reference/SyncSpinners/CAD_Files")
DEFAULT_OUT = Path(__file__).resolve().parents[1] / "spinner_sim" / "spinner_sim" / "data" / "outlines"
MOULDS = {
    "main": "MainSpinnerDesign.stl",
    "phase_lock": "KuramotoPhaseLock.stl",
    "phase_drift": "KuramotoPhaseDrift.stl",
}
STL_TRIANGLE = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def read_binary_stl(path: Path) -> np.ndarray:
    """Triangles of a binary STL file as an (n, 3, 3) float64 array (mm)."""
    data = path.read_bytes()
    n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
    if len(data) != 84 + 50 * n:
        raise ValueError(f"{path}: not a binary STL ({len(data)} bytes for {n} triangles)")
    return np.frombuffer(data, dtype=STL_TRIANGLE, count=n, offset=84)["vertices"].astype(np.float64)


def section_segments(tri: np.ndarray, height: float) -> list[tuple[tuple, tuple, np.ndarray, np.ndarray]]:
    """Cut triangles with the plane y = height.

    Returns segments as (edge_key_a, edge_key_b, point_a, point_b) with points in
    plan coordinates (x, -z). Each crossing point is keyed by the mesh edge it
    lies on (sorted rounded vertex pair), so neighbouring triangles share keys.
    """
    h = tri[:, :, 1] - height
    if np.any(np.abs(h) < 1e-9):
        raise ValueError(f"section height {height} passes through a mesh vertex; shift it slightly")
    segments = []
    for t, hv in zip(tri[np.any(h > 0, axis=1) & np.any(h < 0, axis=1)],
                     h[np.any(h > 0, axis=1) & np.any(h < 0, axis=1)], strict=True):
        crossings = []
        for i, j in ((0, 1), (1, 2), (2, 0)):
            if (hv[i] > 0) != (hv[j] > 0):
                a, b = t[i], t[j]
                ka, kb = tuple(np.round(a, 5)), tuple(np.round(b, 5))
                if kb < ka:
                    a, b, ka, kb = b, a, kb, ka
                ha, hb = a[1] - height, b[1] - height
                p = a + (b - a) * (ha / (ha - hb))
                crossings.append(((ka, kb), np.array([p[0], -p[2]])))
        if len(crossings) == 2:
            segments.append((crossings[0][0], crossings[1][0], crossings[0][1], crossings[1][1]))
    return segments


def chain_loops(segments) -> list[np.ndarray]:
    """Chain segments sharing end keys into closed loops ((K, 2) arrays)."""
    neighbours: dict[tuple, list[tuple]] = {}
    points: dict[tuple, np.ndarray] = {}
    for ka, kb, pa, pb in segments:
        neighbours.setdefault(ka, []).append(kb)
        neighbours.setdefault(kb, []).append(ka)
        points[ka], points[kb] = pa, pb
    bad = [k for k, v in neighbours.items() if len(v) != 2]
    if bad:
        raise ValueError(f"section is not a set of closed loops ({len(bad)} open ends)")
    loops, seen = [], set()
    for start in neighbours:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            a, b = neighbours[cur]
            nxt = b if a == prev else a
            if nxt == start:
                break
            loop.append(nxt)
            seen.add(nxt)
            prev, cur = cur, nxt
        loops.append(np.array([points[k] for k in loop]))
    return loops


def signed_area(poly: np.ndarray) -> float:
    """Shoelace area (mm^2), positive for counter-clockwise."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid of a simple polygon."""
    x, y = poly[:, 0], poly[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    a = 0.5 * cross.sum()
    return np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (6 * a)


def rotate(points: np.ndarray, angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return points @ np.array([[c, s], [-s, c]])


def skeleton_points(chirality: int = 1) -> np.ndarray:
    """MODEL_NOTES 24-point skeleton at theta = 0, (24, 2) mm.

    Per arm 8 points evenly spaced in x from 0 to 5.7 cos 20 deg on
    y = tan 20 deg |x|, rotated by -2.5 deg, translated by (-1.622, 0.876) mm,
    mirrored x -> -s x; the other arms are that arm rotated by s 4pi/3, s 2pi/3.
    """
    x = np.linspace(0.0, 5.7 * np.cos(np.deg2rad(20.0)), 8)
    arm = np.column_stack([x, np.tan(np.deg2rad(20.0)) * np.abs(x)])
    arm = rotate(arm, np.deg2rad(-2.5)) + np.array([-1.622, 0.876])
    arm = arm * np.array([-chirality, 1.0])
    return np.vstack([arm, rotate(arm, chirality * 4 * np.pi / 3), rotate(arm, chirality * 2 * np.pi / 3)])


def signed_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of points to the polygon boundary, positive inside (mm)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    dist = np.linalg.norm(rel - t[..., None] * ab, axis=-1).min(axis=1)
    # crossing-number point-in-polygon test
    ya, yb = a[:, 1][None], b[:, 1][None]
    py, px = points[:, 1:2], points[:, 0:1]
    crosses = (ya > py) != (yb > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = a[:, 0][None] + (py - ya) * (b[:, 0] - a[:, 0])[None] / (yb - ya)
    inside = (np.sum(crosses & (px < xint), axis=1) % 2) == 1
    return np.where(inside, dist, -dist)


def c3_mismatch_mm(poly: np.ndarray) -> float:
    """RMS distance of the polygon's vertices rotated by 120 deg to the polygon (mm)."""
    d = signed_distance(rotate(poly, 2 * np.pi / 3), poly)
    return float(np.sqrt(np.mean(d**2)))


@dataclass
class Fit:
    angle_rad: float
    mirrored: bool
    mean_depth_mm: float
    min_depth_mm: float
    fraction_inside: float


def fit_orientation(poly: np.ndarray) -> Fit:
    """Rotation (and mirror) of a centred outline that best overlays the skeleton.

    Maximises the mean signed depth of the skeleton points inside the outline
    (a grid over one 120-degree period, then a bounded 1-D refinement).
    """
    skel = skeleton_points()
    best = None
    for mirrored in (False, True):
        p = poly * np.array([-1.0, 1.0]) if mirrored else poly

        def cost(angle, p=p):
            return -float(np.mean(signed_distance(skel, rotate(p, angle))))

        grid = np.linspace(0.0, 2 * np.pi / 3, 241, endpoint=False)
        g0 = grid[int(np.argmin([cost(a) for a in grid]))]
        step = grid[1] - grid[0]
        res = minimize_scalar(cost, bounds=(g0 - step, g0 + step), method="bounded",
                              options={"xatol": 1e-7})
        depth = -float(res.fun)
        if best is None or depth > best.mean_depth_mm:
            sd = signed_distance(skel, rotate(p, res.x))
            best = Fit(float(res.x), mirrored, depth, float(sd.min()), float(np.mean(sd > 0)))
    return best


def cavity_outlines(tri: np.ndarray, height: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Loops of the section: (cavity outer boundaries, loops inside a cavity)."""
    loops = chain_loops(section_segments(tri, height))
    loops.sort(key=lambda lp: -abs(signed_area(lp)))
    block, rest = loops[0], loops[1:]  # largest loop: the mould block's outside
    del block
    outers, inners = [], []
    for lp in rest:
        host = [o for o in outers if signed_distance(lp[:1], o)[0] > 0]
        (inners if host else outers).append(lp)
    return outers, inners


def process(design: str, depth_mm: float) -> dict:
    tri = read_binary_stl(CAD_DIR / MOULDS[design])
    top = float(tri[:, :, 1].max())
    height = top - depth_mm
    outers, inners = cavity_outlines(tri, height)
    areas = np.array([abs(signed_area(o)) for o in outers])
    # the cavity nearest the block centre (middle of the 3x3 grid)
    centres = np.array([centroid(o) for o in outers])
    mid = int(np.argmin(np.linalg.norm(centres - centres.mean(axis=0), axis=1)))
    poly = outers[mid] - centres[mid]
    if signed_area(poly) < 0:
        poly = poly[::-1]
    _, deep_inners = cavity_outlines(tri, top - 1.75)
    pocket = [i for i in deep_inners if signed_distance(i[:1], outers[mid])[0] > 0]
    fit = fit_orientation(poly)
    if fit.mirrored:
        poly = (poly * np.array([-1.0, 1.0]))[::-1]
    poly = rotate(poly, fit.angle_rad)
    return {
        "design": design, "height": height, "top": top, "n_cavities": len(outers),
        "n_inner": len(inners), "cavity_areas": areas, "poly": poly, "fit": fit,
        "c3_rms_mm": c3_mismatch_mm(poly), "area": signed_area(poly),
        "pocket": [(abs(signed_area(i)), centroid(i) - centres[mid]) for i in pocket],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depth-mm", type=float, default=1.0, help="section depth below the top face")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for design in MOULDS:
        r = process(design, args.depth_mm)
        fit = r["fit"]
        with open(args.out / f"{design}.csv", "w") as fh:
            fh.write("x_mm,y_mm\n")
            for x, y in r["poly"]:
                fh.write(f"{float(x)!r},{float(y)!r}\n")
        print(
            f"{design}: section y = {r['height']:.3f} mm (top {r['top']:.3f}), "
            f"{r['n_cavities']} cavities, {r['n_inner']} inner loops, "
            f"cavity areas {r['cavity_areas'].min():.4f}..{r['cavity_areas'].max():.4f} mm^2, "
            f"kept {len(r['poly'])} vertices, area {r['area']:.4f} mm^2, "
            f"C3 rms {r['c3_rms_mm'] * 1e3:.2f} um, rotation {np.rad2deg(fit.angle_rad):.3f} deg, "
            f"mirrored {fit.mirrored}, skeleton inside {fit.fraction_inside:.3f}, "
            f"depth mean {fit.mean_depth_mm:.3f} min {fit.min_depth_mm:.3f} mm, "
            f"radius max {np.linalg.norm(r['poly'], axis=1).max():.3f} mm",
            file=sys.stderr,
        )
        for area, offset in r["pocket"]:
            print(f"  {design}: inner loop at depth 1.75 mm: area {area:.4f} mm^2, "
                  f"offset from cavity centroid ({offset[0]:.2e}, {offset[1]:.2e}) mm", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
