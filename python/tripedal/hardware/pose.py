"""The robot's pose from the marker blocks of one camera frame."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _validation as check
from ..exceptions import InvalidParameterError
from .camera import Block
from .settings import HardwareSettings

__all__ = ["PoseEstimate", "estimate_pose"]

#: Largest number of candidate triangles searched only to report how far off a rejected frame's
#: best triangle is (the search for a valid one is bounded by the side tolerance instead).
_REPORT_TRIANGLES = 20_000


@dataclass(frozen=True)
class PoseEstimate:
    """A frame's pose: centre ``x``, ``y`` [m] and heading ``xi`` [rad] (NaN when not ``valid``),
    ``residual`` [m] (largest deviation of a triangle side from ``marker_side``; inf if no three
    markers or not searched), ``markers`` (indices into the frame's blocks of the lead and the
    two other markers used), ``reason`` (why rejected, empty when valid), ``considered`` (how
    many of the frame's blocks were looked at: at most ``max_blocks``, or ``nearest_blocks``
    when a last pose was given)."""

    valid: bool
    x: float
    y: float
    xi: float
    residual: float
    markers: tuple[int, ...]
    reason: str
    considered: int = 0


def _considered(blocks: Sequence[Block], s: HardwareSettings, near: Optional[tuple[float, float]]) -> np.ndarray:
    """Indices of the blocks to search, shape (m,): the ``nearest_blocks`` nearest to ``near``
    [m], or the first ``max_blocks`` (the Pixy2 reports the largest blocks first)."""
    n = len(blocks)
    if near is not None and n > s.nearest_blocks:
        xy = np.array([(b.x_px * s.metres_per_px, (s.y_flip_px - b.y_px) * s.metres_per_px) for b in blocks])
        d = np.hypot(xy[:, 0] - near[0], xy[:, 1] - near[1])
        return np.sort(np.argsort(d, kind="stable")[: s.nearest_blocks])
    return np.arange(min(n, s.max_blocks))


def estimate_pose(blocks: Sequence[Block], settings: Optional[HardwareSettings] = None, near: Optional[tuple[float, float]] = None) -> PoseEstimate:
    """Picks the lead marker and two others whose triangle best matches the robot's (side
    ``marker_side``), and returns the centre (mean of the three) and heading (bearing from the
    centre to the lead marker) in the flipped, scaled frame; rejects the frame when no triple is
    within ``side_tolerance``. ``near`` (x, y) [m], the last pose's centre, limits the search
    to the ``nearest_blocks`` blocks nearest to it; without it at most ``max_blocks`` are
    searched. Only marker pairs whose distance is within the tolerance of ``marker_side`` are
    combined, so the cost grows with the square of the blocks considered, not their cube."""
    if not (isinstance(blocks, (list, tuple)) and all(isinstance(b, Block) for b in blocks)):
        raise InvalidParameterError.of("blocks", blocks, "a list of tripedal.hardware.Block")
    s = HardwareSettings() if settings is None else check.instance("settings", settings, HardwareSettings, "a tripedal.HardwareSettings or None")
    if near is not None:
        near = check.pair("near", near, "m")
    nan = math.nan
    idx = _considered(blocks, s, near)
    m = len(idx)
    sig = np.array([blocks[b].signature for b in idx], dtype=int)
    is_lead = sig == s.lead_signature
    is_other = ~is_lead if s.marker_signature is None else sig == s.marker_signature
    lead, other = np.flatnonzero(is_lead), np.flatnonzero(is_other)
    if lead.size == 0 or other.size < 2:
        return PoseEstimate(
            False, nan, nan, nan, math.inf, (), f"{len(blocks)} blocks: need one with signature {s.lead_signature} and two other markers", m
        )
    pts = np.array([(blocks[b].x_px * s.metres_per_px, (s.y_flip_px - blocks[b].y_px) * s.metres_per_px) for b in idx])
    dev = np.abs(np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1]) - s.marker_side)

    def best_among(i: int, cand: np.ndarray) -> Optional[tuple[float, int, int, int]]:
        if cand.size < 2:
            return None
        a, b = np.triu_indices(cand.size, 1)
        j, k = cand[a], cand[b]
        r = np.maximum(np.maximum(dev[i, j], dev[i, k]), dev[j, k])
        q = int(np.argmin(r))
        return float(r[q]), i, int(j[q]), int(k[q])

    best: Optional[tuple[float, int, int, int]] = None
    for li in lead.tolist():
        found = best_among(li, other[dev[li, other] <= s.side_tolerance])
        if found is not None and (best is None or found[0] < best[0]):
            best = found
    if best is None and lead.size * other.size * (other.size - 1) // 2 <= _REPORT_TRIANGLES:
        for li in lead.tolist():  # only to say how far off the best triangle is
            found = best_among(li, other)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
    if best is None:
        return PoseEstimate(
            False, nan, nan, nan, math.inf, (), f"{len(blocks)} blocks: no three form the robot's triangle within {100 * s.side_tolerance:.1f} cm", m
        )
    residual, i, j, k = best
    markers = (int(idx[i]), int(idx[j]), int(idx[k]))  # indices into the frame's blocks
    if residual > s.side_tolerance:
        return PoseEstimate(
            False,
            nan,
            nan,
            nan,
            residual,
            markers,
            f"{len(blocks)} blocks: best marker triangle is off by {100 * residual:.1f} cm (tolerance {100 * s.side_tolerance:.1f} cm)",
            m,
        )
    cx, cy = (pts[i] + pts[j] + pts[k]) / 3.0
    xi = math.atan2(pts[i][1] - cy, pts[i][0] - cx)
    return PoseEstimate(True, float(cx), float(cy), xi, residual, markers, "", m)
