"""Worlds the estimators do not know: the depth camera's overshoot and the person's size,
drawn from families with parameters that no estimator config holds (issue 14, part 3).

`draw_world(base, family, seed)` returns `base` (the calibrated `sim:` section) with the
depth overshoot and the person replaced by one draw of `family`:

| family | overshoot past `start` ~ U(3.5, 4.5) m, u = (Z - start) / (9 m - start) |
|---|---|
| `none` | 0 (an unbiased depth camera) |
| `quadratic` | b9 u^2, b9 ~ U(0.3, 2.0) m at 9 m |
| `exponential` | b9 (e^(c u) - 1) / (e^c - 1), b9 ~ U(0.3, 2.5) m, c ~ U(1.5, 4) (the paper) |
| `relative` | b9 u^c, b9 = f * 9 m with f ~ U(0, 0.5) (0-50% at 9 m), c ~ U(1, 3) |
| `undershoot` | b9 u^2, b9 ~ U(-0.4, -0.05) m (a slight undershoot) |

and in every family a person of S-H length 0.50 m * s, s ~ U(0.85, 1.12), against the 0.50 m
the estimators assume, who turns slowly about their vertical axis with a sigma ~ U(0, 25)
deg (`sim.keypoints.turn_sigma_deg`: the shoulders narrow by cos(yaw), which a reading from
the shoulder width, `keypoint_check.on_tilt: shoulders`, cannot tell from distance). The
draw depends only on (family, seed), through its own random stream, so the same seed gives
the same motion and sensor noise in every family.

Seeds are split by use, so that nothing that chose a setting is reused to judge it:

- `DEVELOPMENT_SEEDS` (0-99): tests, plots, `bench/accuracy.py`'s tables;
- `SELECTION_SEEDS` (100-104): choosing the paper baseline (docs/paper-mapping.md);
- `CALIBRATION_SEEDS` (200-204): calibrating the sensor models to the paper
  (`bench/single_source.py`);
- `HELD_BACK_SEEDS` (1000-1004): only the final tables (`bench/accuracy.py --held-out`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, get_args

import numpy as np

from cbgraph.sim.config import SimConfig

__all__ = [
    "CALIBRATION_SEEDS",
    "DEVELOPMENT_SEEDS",
    "FAMILIES",
    "HELD_BACK_SEEDS",
    "PERSON_SCALE_RANGE",
    "SELECTION_SEEDS",
    "TURN_SIGMA_RANGE_DEG",
    "Family",
    "WorldDraw",
    "draw_world",
    "seed_use",
]

Family = Literal["none", "quadratic", "exponential", "relative", "undershoot"]
FAMILIES: tuple[Family, ...] = get_args(Family)

DEVELOPMENT_SEEDS = range(0, 100)
SELECTION_SEEDS = range(100, 105)
CALIBRATION_SEEDS = range(200, 205)
HELD_BACK_SEEDS = range(1000, 1005)

PERSON_SCALE_RANGE = (0.85, 1.12)
# How squarely the person faces the camera: the sigma of their slow turning (degrees,
# `sim.keypoints.turn_sigma_deg`), which narrows the shoulders by cos(yaw).
TURN_SIGMA_RANGE_DEG = (0.0, 25.0)
ASSUMED_SH_M = 0.50  # what the estimators' monocular model assumes
_STREAM = 7919  # the families' random stream: no run stream uses it
# The depth model's overshoot shape behind each family.
_SHAPE = {
    "none": "none",
    "quadratic": "quadratic",
    "exponential": "exponential",
    "relative": "power",
    "undershoot": "quadratic",
}


@dataclass(frozen=True)
class WorldDraw:
    """One draw: the family, the overshoot's parameters and the person's scale."""

    family: Family
    seed: int
    start_m: float
    at_9m_m: float
    curvature: float
    person_scale: float
    turn_sigma_deg: float = 0.0

    def describe(self) -> str:
        shape = _SHAPE[self.family]
        if shape == "none":
            text = "none"
        elif shape == "quadratic":
            text = f"{self.at_9m_m:+.2f} m at 9 m, quadratic"
        else:
            c = "exponential c" if shape == "exponential" else "power"
            text = f"{self.at_9m_m:+.2f} m at 9 m, {c} {self.curvature:.2f}"
        return (
            f"{self.family}: from {self.start_m:.2f} m, {text}; person x{self.person_scale:.3f}, "
            f"turning {self.turn_sigma_deg:.0f} deg"
        )


def seed_use(seed: int) -> str:
    """Which use `seed` is kept for: development | selection | calibration | held back."""
    for name, seeds in (
        ("selection", SELECTION_SEEDS),
        ("calibration", CALIBRATION_SEEDS),
        ("held back", HELD_BACK_SEEDS),
    ):
        if seed in seeds:
            return name
    return "development"


def _draw(family: Family, seed: int) -> WorldDraw:
    if family not in FAMILIES:
        raise ValueError(f"unknown overshoot family {family!r}; known: {', '.join(FAMILIES)}")
    rng = np.random.default_rng((int(seed), _STREAM, FAMILIES.index(family)))
    start = float(rng.uniform(3.5, 4.5))
    scale = float(rng.uniform(*PERSON_SCALE_RANGE))
    at_9m, curvature = 0.0, 2.0
    if family == "quadratic":
        at_9m = float(rng.uniform(0.3, 2.0))
    elif family == "exponential":
        at_9m, curvature = float(rng.uniform(0.3, 2.5)), float(rng.uniform(1.5, 4.0))
    elif family == "relative":
        at_9m, curvature = 9.0 * float(rng.uniform(0.0, 0.5)), float(rng.uniform(1.0, 3.0))
    elif family == "undershoot":
        at_9m = float(rng.uniform(-0.4, -0.05))
    # Drawn last, so that the draws above are those of the worlds before it was added.
    turn = float(rng.uniform(*TURN_SIGMA_RANGE_DEG))
    return WorldDraw(family, int(seed), start, at_9m, curvature, scale, turn)


def draw_world(base: SimConfig, family: Family, seed: int) -> tuple[SimConfig, WorldDraw]:
    """`base` with the overshoot and the person of one draw of `family` (see the module)."""
    draw = _draw(family, seed)
    depth = replace(
        base.depth,
        overshoot_shape=_SHAPE[family],  # type: ignore[arg-type]
        overshoot_start_m=draw.start_m,
        overshoot_at_9m_m=draw.at_9m_m,
        overshoot_curvature=draw.curvature,
    )
    keypoints = replace(base.keypoints, turn_sigma_deg=draw.turn_sigma_deg)
    body = replace(
        base.body,
        male_fraction=1.0,
        male_sh_m=ASSUMED_SH_M * draw.person_scale,
        relative_spread=0.0,
    )
    return replace(base, depth=depth, keypoints=keypoints, body=body), draw
