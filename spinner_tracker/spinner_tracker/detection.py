"""Spinner detection and identity: bright blobs on a dark bath, gated to anchors.

Detection runs on a frame subsampled by an integer factor: a threshold
(automatic unless configured) and 8-connected components. Each
blob's centroid and area are scaled back to full-resolution pixels.

Identity: each spinner has an anchor (its magnet position, in pixels). Blobs are
assigned to anchors by minimum total distance (Hungarian assignment), and only
within ``gate_px`` of an anchor; ids therefore never swap unless two spinners
move more than the gate. Without configured anchors, the blobs of the first
frame that has any become the anchors, numbered 0, 1, ... left to right, then
top to bottom (blobs whose columns differ by less than ``column_tol_px`` count
as one column and are ordered top to bottom).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SATURATED_DN = 250
"""Pixel value at or above which an 8-bit pixel counts as saturated."""


@dataclass(frozen=True)
class Blob:
    """One connected bright region, in full-resolution pixels."""

    u_px: float
    v_px: float
    area_px: float
    bbox_px: tuple[int, int, int, int]
    """(u0, v0, width, height), full resolution."""

    @property
    def radius_px(self) -> float:
        """Half the diagonal of the bounding box: an upper bound of the blob's extent."""
        return 0.5 * float(np.hypot(self.bbox_px[2], self.bbox_px[3]))


@dataclass(frozen=True)
class FrameCheck:
    """What the detector saw in the whole frame."""

    threshold_dn: float
    background_dn: float
    saturated_fraction: float
    verdict: str
    """"ok", "black" (no pixel reaches min_contrast_dn), "saturated" (most pixels saturated) or "no_blobs"."""


def histogram_median(hist: np.ndarray) -> float:
    """Median grey level of a 256-bin histogram."""
    cumulative = np.cumsum(hist)
    return float(np.searchsorted(cumulative, 0.5 * cumulative[-1]))


def auto_threshold(small: np.ndarray, hist: np.ndarray, min_contrast_dn: float) -> tuple[float, float]:
    """Threshold and background level (DN) of a downsampled frame.

    Otsu's threshold, but never closer to the background (median) than
    ``min_contrast_dn`` nor than 6 robust standard deviations of the pixel
    noise, so that pure noise, a black frame or a saturated frame give no blob.
    """
    background = histogram_median(hist)
    deviation = np.abs(np.arange(256) - background)
    order = np.argsort(deviation, kind="stable")
    cumulative = np.cumsum(hist[order])
    mad = float(deviation[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])
    floor = background + max(min_contrast_dn, 6.0 * 1.4826 * mad)
    otsu, _ = cv2.threshold(small, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return max(float(otsu), floor), background


def find_blobs(
    image: np.ndarray,
    downsample: int,
    threshold_dn: float | None,
    min_contrast_dn: float,
    min_area_px: float,
) -> tuple[list[Blob], FrameCheck]:
    """Bright blobs of at least ``min_area_px`` full-resolution pixels, and a frame check.

    The frame is subsampled (every ``downsample``-th pixel, offset to the centre
    of each block): detection only needs blobs, the ROI refinement uses every pixel.
    """
    offset = (downsample - 1) // 2
    small = np.ascontiguousarray(image[offset::downsample, offset::downsample])
    hist = np.bincount(small.ravel(), minlength=256).astype(np.float64)
    saturated_fraction = float(hist[SATURATED_DN:].sum() / small.size)
    if threshold_dn is None:
        threshold, background = auto_threshold(small, hist, min_contrast_dn)
    else:
        threshold, background = float(threshold_dn), histogram_median(hist)
    if saturated_fraction > 0.5:
        return [], FrameCheck(threshold, background, saturated_fraction, "saturated")
    if int(small.max()) < min_contrast_dn:
        return [], FrameCheck(threshold, background, saturated_fraction, "black")
    if threshold >= 255 or int(small.max()) <= threshold:
        return [], FrameCheck(threshold, background, saturated_fraction, "no_blobs")
    _, mask = cv2.threshold(small, threshold, 255, cv2.THRESH_BINARY)
    count, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    scale = float(downsample)
    blobs = []
    for i in range(1, count):
        area = float(stats[i, cv2.CC_STAT_AREA]) * scale * scale
        if area < min_area_px:
            continue
        u0, v0, bw, bh = (int(stats[i, k]) * downsample for k in range(4))
        u = float(centroids[i, 0]) * scale + offset
        v = float(centroids[i, 1]) * scale + offset
        blobs.append(Blob(u, v, area, (u0, v0, bw, bh)))
    verdict = "ok" if blobs else "no_blobs"
    return blobs, FrameCheck(threshold, background, saturated_fraction, verdict)


def order_left_to_right(points: list[tuple[float, float]], column_tol_px: float) -> list[int]:
    """Indices of ``points`` (u, v) left to right; within one column (|du| < tol), top to bottom."""
    by_u = sorted(range(len(points)), key=lambda i: points[i][0])
    columns: list[list[int]] = []
    for i in by_u:
        if columns and points[i][0] - points[columns[-1][0]][0] < column_tol_px:
            columns[-1].append(i)
        else:
            columns.append([i])
    return [i for column in columns for i in sorted(column, key=lambda j: points[j][1])]


class AnchorSet:
    """Spinner ids bound to anchor positions (full-resolution pixels)."""

    def __init__(self, anchors_px: list[tuple[float, float]] | None, gate_px: float, column_tol_px: float):
        if gate_px <= 0:
            raise ValueError(f"gate_px must be > 0, got {gate_px!r}")
        self.gate_px = float(gate_px)
        self.column_tol_px = float(column_tol_px)
        self.anchors_px: list[tuple[float, float]] | None = (
            [(float(u), float(v)) for u, v in anchors_px] if anchors_px else None
        )

    @property
    def initialised(self) -> bool:
        return self.anchors_px is not None

    def initialise_from(self, blobs: list[Blob]) -> None:
        """Make the given blobs the anchors, numbered left to right then top to bottom."""
        points = [(b.u_px, b.v_px) for b in blobs]
        self.anchors_px = [points[i] for i in order_left_to_right(points, self.column_tol_px)]

    def assign(self, blobs: list[Blob]) -> list[Blob | None]:
        """The blob of each anchor (None if no blob within the gate), by minimum total distance."""
        if self.anchors_px is None:
            raise RuntimeError("AnchorSet.assign called before the anchors were initialised")
        result: list[Blob | None] = [None] * len(self.anchors_px)
        if not blobs:
            return result
        anchors = np.asarray(self.anchors_px)
        centres = np.asarray([(b.u_px, b.v_px) for b in blobs])
        dist = np.hypot(anchors[:, None, 0] - centres[None, :, 0], anchors[:, None, 1] - centres[None, :, 1])
        cost = np.where(dist <= self.gate_px, dist, 1e9)
        from scipy.optimize import linear_sum_assignment  # here: scipy.optimize costs every CLI start 0.7 s

        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols, strict=True):
            if dist[r, c] <= self.gate_px:
                result[r] = blobs[c]
        return result

    def follow(self, index: int, u_px: float, v_px: float, rate: float = 0.05) -> None:
        """Move anchor ``index`` a fraction ``rate`` towards a trusted measurement (slow drift)."""
        assert self.anchors_px is not None
        u0, v0 = self.anchors_px[index]
        self.anchors_px[index] = (u0 + rate * (u_px - u0), v0 + rate * (v_px - v0))
