"""Where the lamp is, learnt from the spinners' specular glints (image angles, CCW on screen, rad).

A lamp off the camera's axis is reflected by a spinner's rim where the rim's
outward normal points towards it; the lamp stays put while the spinners turn, so
the glints always sit on edges facing one azimuth. Even a glint too faint to see
moves such an edge outwards by a fraction of a pixel, which a pose fit would
read as a rotation; once the lamp's azimuth is known, the registration leaves
those edges out (:mod:`spinner_tracker.polar_registration`).

Evidence: pixels near a body's edge brighter than the body's own plateau (its
median) by ``GLINT_MARGIN`` of the contrast and 4 noise sigmas (on a body too
bright for that, 2 x 2 blocks of saturated pixels), each voting with its excess
brightness for the outward normal of the edge there. A lamp is known
once the votes are plentiful (``MIN_EVIDENCE_DN_PX``) and one direction holds most
of them (``MIN_SHARE``); a ring light, whose glints come from every side, is
never taken for a lamp.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

GLINT_MARGIN = 0.08
"""A glint pixel is brighter than the body's plateau by this share of the contrast (and 4 noise sigmas)."""
BINS = 36
"""Azimuth bins of the lamp's histogram (10 degrees)."""
MIN_EVIDENCE_DN_PX = 200.0
"""Votes (excess DN summed over glint pixels) before a lamp is believed."""
MIN_SHARE = 0.5
"""Share of the votes within one bin and its neighbours for a single lamp."""
ENOUGH_EVIDENCE_DN_PX = 50000.0
"""Votes after which a known lamp is settled and no more are taken (lamps do not move)."""

_NEAR_EDGE = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
_BLOCK = np.ones((2, 2), np.uint8)


def glint_votes(crop: np.ndarray, w: np.ndarray, background_dn: float,
                contrast_dn: float) -> tuple[np.ndarray, np.ndarray]:
    """Outward edge-normal azimuths (rad, CCW on screen) at a ROI's glint pixels, and their excess (DN)."""
    inner = w >= 1.0
    if not inner.any():
        return np.empty(0), np.empty(0)
    edges = np.concatenate([crop[:2].ravel(), crop[-2:].ravel(), crop[:, :2].ravel(), crop[:, -2:].ravel()])
    noise = 1.4826 * float(np.median(np.abs(edges.astype(np.float32) - np.float32(background_dn))))
    plateau = float(np.median(crop[inner]))
    level = plateau + max(GLINT_MARGIN * contrast_dn, 4.0 * noise)
    near_edge = cv2.dilate(((w > 0.0) & ~inner).astype(np.uint8), _NEAR_EDGE) > 0
    if level <= 254.0:
        glint = (crop >= level) & near_edge
    elif plateau < 250.0:  # a bright body: 2 x 2 blocks of saturated pixels (noise hardly makes them) are glints
        glint = cv2.morphologyEx(((crop >= 254) & near_edge).astype(np.uint8), cv2.MORPH_OPEN, _BLOCK) > 0
    else:  # a body this bright hides its glints in saturation
        return np.empty(0), np.empty(0)
    v, u = np.nonzero(glint)
    if not u.size:
        return np.empty(0), np.empty(0)
    smooth = cv2.GaussianBlur(w, (0, 0), 1.5)
    gu = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)[v, u]
    gv = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)[v, u]
    # outward normal -grad w in image axes (u right, v down); on screen (u, -v)
    return np.arctan2(gv, -gu), crop[v, u].astype(np.float64) - plateau


class LampDirection:
    """A histogram of glint votes over all frames and spinners; ``azimuth_rad`` once a single lamp stands out."""

    def __init__(self) -> None:
        self.votes = np.zeros(BINS)
        self.azimuth_rad: float | None = None

    @property
    def wants_votes(self) -> bool:
        """False once a lamp is known from plenty of votes (``ENOUGH_EVIDENCE_DN_PX``)."""
        return self.azimuth_rad is None or float(self.votes.sum()) < ENOUGH_EVIDENCE_DN_PX

    def update(self, azimuths_rad: np.ndarray, excess_dn: np.ndarray) -> None:
        """Add one ROI's votes and re-decide."""
        if not len(azimuths_rad):
            return
        index = np.floor((np.asarray(azimuths_rad) % (2 * math.pi)) / (2 * math.pi) * BINS).astype(int) % BINS
        self.votes += np.bincount(index, np.asarray(excess_dn, dtype=float), BINS)
        total = float(self.votes.sum())
        if total < MIN_EVIDENCE_DN_PX:
            return
        around = self.votes + np.roll(self.votes, 1) + np.roll(self.votes, -1)
        peak = int(np.argmax(around))
        if around[peak] < MIN_SHARE * total:
            self.azimuth_rad = None
            return
        near = (peak + np.arange(-1, 2)) % BINS
        centres = (near + 0.5) * (2 * math.pi / BINS)
        z = np.sum(self.votes[near] * np.exp(1j * centres))
        self.azimuth_rad = float(np.angle(z))
