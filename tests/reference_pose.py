"""The exhaustive search the marker pose estimator replaced: every lead marker with every pair of
the others (n^3 triangles). The tests' reference for the pruned search, the bench's baseline."""

from __future__ import annotations

import itertools
import math
from typing import Optional

from tripedal.hardware import Block, HardwareSettings


def exhaustive_residual(blocks: list[Block], settings: Optional[HardwareSettings] = None) -> float:
    """The smallest residual [m] over every triangle of ``blocks`` with one lead marker: the
    largest of its three sides' differences from ``marker_side`` (inf if there is none)."""
    s = settings if settings is not None else HardwareSettings()
    pts = [(b.x_px * s.metres_per_px, (s.y_flip_px - b.y_px) * s.metres_per_px) for b in blocks]
    lead = [i for i, b in enumerate(blocks) if b.signature == s.lead_signature]
    other = [i for i, b in enumerate(blocks) if b.signature != s.lead_signature]
    return min(
        (
            max(
                abs(math.dist(pts[i], pts[j]) - s.marker_side),
                abs(math.dist(pts[j], pts[k]) - s.marker_side),
                abs(math.dist(pts[k], pts[i]) - s.marker_side),
            )
            for i in lead
            for j, k in itertools.combinations(other, 2)
        ),
        default=math.inf,
    )
