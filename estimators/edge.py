"""The depth's lasting error near the image's sides, learnt from the sensors' disagreement.

Stereo matching degrades towards the sides of the depth image (and the D435i has no depth
in a band on its left edge), so a person near a side reads worse, and that error lasts as
long as the person stays there: an error every sample of the line shares, which thirty
frames a second do not average away. How much worse is not known and differs between
cameras, so it is learnt, as the overshoot is past 4 m (`estimators.overshoot`): within
`depth_noise.edge_band_fraction` of a side the reading's error grows by sigma_e g, with
g the ramp from 0 at the band's inner border to 1 at the side, and the depth and the
keypoint distance (calibrated by the person's scale where the state has it) both read p,
so their difference r = d - kp has the variance v0 + sigma_e^2 g^2 (v0: their other
errors). A least-squares fit of that in g^2,

    sigma_e^2 = (T0 sigma_p^2 + sum_k w_k g_k^2 (r_k^2 - v0_k)) / (T0 + sum_k w_k g_k^4),

w_k the frame's interval in seconds (at most `MAX_WEIGHT_S` over a gap), the prior
sigma_p = `edge_prior_m` (0 m: the sides as good as the centre) counting as T0 =
`edge_learn_s` seconds of readings at a side. Only frames within the overshoot's start
count (past it the overshoot is in r too), and only those the keypoint check vouches for,
with the torso upright (as for the overshoot). The keypoint's own error near a side (a line
partly outside the image) is attributed to the depth too: the variance then errs on the
safe side. The evidence belongs to the camera: a new track keeps it; `reset` forgets it.
"""

from __future__ import annotations

import math

from estimators.config import DepthNoiseConfig
from estimators.overshoot import MAX_WEIGHT_S

__all__ = ["EdgeEvidence"]


class EdgeEvidence:
    """The depth's lasting extra sigma near the image's sides (`sigma_m`), for
    `config.edge_band_fraction` > 0 (else always 0)."""

    def __init__(self, config: DepthNoiseConfig) -> None:
        self.band = config.edge_band_fraction
        self.enabled = self.band > 0
        self.start_m = config.overshoot_start_m
        self._prior_weight = config.edge_learn_s
        self._prior_num = config.edge_learn_s * config.edge_prior_m**2
        self.frames = 0  # frames counted
        self._num = self._prior_num
        self._den = self._prior_weight

    def ramp(self, edge_fraction: float | None) -> float:
        """g: 0 at the band's inner border (or with no place known) to 1 at the side."""
        if not self.enabled or edge_fraction is None or not math.isfinite(edge_fraction):
            return 0.0
        return min(max((self.band - edge_fraction) / self.band, 0.0), 1.0)

    @property
    def sigma_at_side_m(self) -> float:
        """sigma_e: the learnt extra sigma at a side, metres (the prior's weight keeps the
        denominator positive: `edge_learn_s` > 0)."""
        return math.sqrt(max(self._num / self._den, 0.0))

    def sigma_m(self, edge_fraction: float | None) -> float:
        """The extra sigma of a reading at `edge_fraction` (`Measurement.edge_fraction`), m."""
        return self.sigma_at_side_m * self.ramp(edge_fraction)

    def add(
        self,
        dt_s: float | None,
        edge_fraction: float | None,
        depth_m: float,
        keypoint_m: float,
        keypoint_var_m2: float,
        depth_var_m2: float,
    ) -> None:
        """One frame's readings: the depth `depth_m` with the variance of its errors other
        than the side's, the keypoint `keypoint_m` (calibrated) with its own (scale
        included), at `edge_fraction`; `dt_s` the frame interval (None: not counted)."""
        g = self.ramp(edge_fraction)
        if not g > 0 or dt_s is None or not dt_s > 0.0:
            return
        if not (depth_m < self.start_m and keypoint_m < self.start_m):
            return
        weight = min(dt_s, MAX_WEIGHT_S)
        r = depth_m - keypoint_m
        g2 = g * g
        self._num += weight * g2 * (r * r - keypoint_var_m2 - depth_var_m2)
        self._den += weight * g2 * g2
        self.frames += 1

    def reset(self) -> None:
        """Back to the prior alone."""
        self.frames = 0
        self._num = self._prior_num
        self._den = self._prior_weight
