"""Annotated images: the S-H line on colour and on a colourised depth, side by side."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from cbgraph.frontend.measurement import PersonAnalysis

__all__ = ["annotate", "colourise_depth"]


def colourise_depth(depth_m: NDArray[np.floating], max_m: float) -> NDArray[np.uint8]:
    """Depth as a BGR turbo colour map from 0 to `max_m` metres; no depth is black."""
    import cv2

    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0)
    scaled = np.clip(d / max_m * 255.0, 0, 255).astype(np.uint8)
    out: NDArray[np.uint8] = np.asarray(cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO), np.uint8)
    out[d <= 0] = 0
    return out


def annotate(
    color_bgr: NDArray[np.uint8],
    depth_m: NDArray[np.floating] | None,
    analyses: Sequence[PersonAnalysis],
    max_m: float = 10.0,
) -> NDArray[np.uint8]:
    """Colour (left) and colourised depth (right, when given) with each person's box,
    S-H line, sh_px and distances drawn."""
    import cv2

    panels = [color_bgr.copy()]
    if depth_m is not None:
        panels.append(colourise_depth(depth_m, max_m))
    for a in analyses:
        x0, y0, x1, y1 = (round(v) for v in a.person.box_xyxy_px)
        label = f"id {a.person.track_id}" if a.person.track_id is not None else ""
        if a.line is not None:
            label += f" sh {a.line.sh_px:.0f}px"
            if a.monocular is not None and a.monocular.distance_m is not None:
                label += f" kp {a.monocular.distance_m:.2f}m"
            if a.depth_m is not None:
                label += f" d {a.depth_m:.2f}m"
        for panel in panels:
            cv2.rectangle(panel, (x0, y0), (x1, y1), (0, 255, 0), 2)
            if a.line is not None:
                p0 = tuple(round(v) for v in a.line.shoulder_xy_px)
                p1 = tuple(round(v) for v in a.line.hip_xy_px)
                cv2.line(panel, p0, p1, (255, 255, 255), 3)
                cv2.line(panel, p0, p1, (0, 0, 255), 1)
                cv2.circle(panel, p0, 4, (0, 255, 255), -1)
                cv2.circle(panel, p1, 4, (255, 0, 255), -1)
            cv2.putText(
                panel,
                label.strip(),
                (x0, max(12, y0 - 6)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                (0, 0, 0),
                3,
            )
            cv2.putText(
                panel,
                label.strip(),
                (x0, max(12, y0 - 6)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                (255, 255, 255),
                1,
            )
    return np.hstack(panels) if len(panels) > 1 else panels[0]
