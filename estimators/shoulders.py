"""The keypoint distance of a torso tilted towards the camera, from its shoulder width.

Tilting towards the camera (crouching, lying down head first) shortens the S-H line in the
image by cos(tilt), and the pinhole model, made for an upright torso, reads 1 / cos(tilt) too
far: `keypoint_check.max_width_ratio` drops such a keypoint. The line between the shoulders
is perpendicular to the S-H line and does not shorten with that tilt. With `keypoint_check.
on_tilt: shoulders` a tilted frame's keypoint comes from it instead:

    kp_w = kp * r * sh_px / width_px,

the S-H-based distance `kp` (= f L / sh_px) with the S-H length the shoulders imply,
width_px / r, where r is this person's own shoulder width over S-H length, learnt while they
stand upright (the median of the last `shoulder_frames` frames whose ratio is at most
`upright_width_ratio`; no reading before `shoulder_min_frames` of them). No constant of the
human body goes in: YOLO11n-pose puts r at 0.52-0.67 on the five real people of
`../shared/data/five_people` (tests/frontend/test_five_people.py; their bodies turned from the
camera by various angles), against 0.76 for the simulation's square-on skeleton.

Turning the body (yaw) narrows the shoulders by cos(yaw), so kp_w reads long when the person
lies at another angle than they stood at; its sigma adds `shoulder_relative_sigma` of kp_w
to the keypoint noise model's at kp_w. A frame read from the shoulders never teaches the
person's scale (`Readings.teaches`).
"""

from __future__ import annotations

import statistics
from collections import deque

from estimators.config import KeypointCheckConfig

__all__ = ["ShoulderRatio"]


class ShoulderRatio:
    """One person's shoulder width over S-H length, learnt from their upright frames."""

    def __init__(self, config: KeypointCheckConfig) -> None:
        self.config = config
        self._ratios: deque[float] = deque(maxlen=config.shoulder_frames)
        self._track_id: int | None = None

    def observe(self, track_id: int | None, sh_px: float, width_px: float) -> None:
        """Keep this frame's ratio if the torso is upright (at most `upright_width_ratio`);
        a new `track_id` (another person) forgets the ratios learnt so far. Every upright
        frame's geometry counts, whatever the depth says of its distance: the ratio is a
        shape, and one misplaced joint moves a median of many frames little."""
        if track_id != self._track_id:
            self._ratios.clear()
            self._track_id = track_id
        ratio = width_px / sh_px
        if ratio <= self.config.upright_width_ratio:
            self._ratios.append(ratio)

    @property
    def ratio(self) -> float | None:
        """The learnt ratio r, or None before `shoulder_min_frames` upright frames."""
        if len(self._ratios) < self.config.shoulder_min_frames:
            return None
        return statistics.median(self._ratios)

    def keypoint_m(
        self, track_id: int | None, keypoint_m: float, sh_px: float, width_px: float
    ) -> float | None:
        """kp_w = kp r sh_px / width_px, metres (the module docstring), or None while no
        ratio is learnt for `track_id` (another person's is not theirs) or a length is not
        a positive number."""
        r = self.ratio
        if r is None or track_id != self._track_id or not (sh_px > 0 and width_px > 0):
            return None
        return keypoint_m * r * sh_px / width_px

    def reset(self) -> None:
        self._ratios.clear()
        self._track_id = None
