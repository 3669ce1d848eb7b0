"""The depth camera's overshoot sigma learnt from the sensors' disagreement past its start.

`depth_noise.overshoot_sigma_per_m` is a prior: how far the D435i reads long past about
4 m differs between cameras and scenes, and a camera that overshoots by more than the
prior allows leaves the reported variance short (NEES 4 on the simulation's family "0-50%
at 9 m", docs/variance.md). Past the start the depth and the keypoint distance (calibrated
by the person's scale where the state has it) both read p. Their difference r = d - kp
has, without an overshoot, the variance v0 of their other errors (the keypoint's noise and
scale, the depth's sensor sigma); an overshoot of b per metre adds b x, x = kp - start
(taken from the keypoint: the depth itself reads (1 + b) x past the start). Only the
positive part r+ = max(r, 0) counts: an overshoot reads long, while the keypoint's own
lasting error, a torso leaning towards the camera, makes the keypoint read long too. Of
zero-mean noise r+ keeps half the variance, so E[r+^2] = v0 / 2 + b^2 x^2 (for b x well
above the noise), and `OvershootEvidence` fits that by least squares in x^2,

    sigma_b^2 = (W0 sigma_0^2 + sum_k w_k x_k^2 (r+_k^2 - v0_k / 2)) / (W0 + sum_k w_k x_k^4),

w_k the frame's interval in seconds (so the fit does not depend on the frame rate, capped
at `MAX_WEIGHT_S` over a gap), the prior sigma_0 counting as `overshoot_learn_s` seconds
of readings `REFERENCE_PAST_M` past the start (W0 = T0 x_ref^4), and reports
max(sigma_0, sigma_b) (`overshoot_learn_floor: prior`: within the start and with agreeing
sensors nothing says the camera is better than the prior), sigma_b (`none`: a camera
seen to agree past the start is trusted more than the prior says) or max(floor, sigma_b)
(`fixed`: a prior as wide as the cameras differ, a floor for one seen to agree). What
the disagreement the other errors do not explain is attributed to the depth: the
keypoint's scale has a prior from anthropometry (6% between people) and, with
`scale.enabled`, is taught within the start; the overshoot has no such bound.

Only frames that can show it are counted: both readings present, the keypoint past the start
and, with `keypoint_check`, one its history vouches for (a brief reflection is not an
overshoot), the torso upright (`keypoint_check.max_width_ratio`). The evidence belongs to
the camera, not to a track: a new track keeps it; `reset` forgets it.
"""

from __future__ import annotations

import math

from estimators.config import DepthNoiseConfig

__all__ = ["MAX_WEIGHT_S", "REFERENCE_PAST_M", "OvershootEvidence"]

REFERENCE_PAST_M = 3.0  # the prior's readings lie this far past the start (7 m for 4 m)
MAX_WEIGHT_S = 0.1  # a frame after a gap weighs no more than this many seconds


class OvershootEvidence:
    """The overshoot's sigma per metre past `config.overshoot_start_m` from the readings so
    far (`sigma_per_m`), for `config.overshoot_learn_s` > 0 (else the prior, fixed)."""

    def __init__(self, config: DepthNoiseConfig) -> None:
        self.config = config
        self.prior_var = config.overshoot_sigma_per_m * config.overshoot_sigma_per_m
        self.enabled = config.overshoot_learn_s > 0 and self.prior_var > 0
        self.frames = 0  # frames counted
        self._informed = config.overshoot_learn_weights == "information"
        # The prior as T0 seconds of frames REFERENCE_PAST_M past the start, or (weighed by
        # information) of frames with no other error: x^4 / (sigma_0^2 x^2)^2 = sigma_0^-4.
        if self._informed and self.prior_var > 0:
            self._prior_weight = config.overshoot_learn_s / (self.prior_var * self.prior_var)
        else:
            self._prior_weight = config.overshoot_learn_s * REFERENCE_PAST_M**4
        self._num = self._prior_weight * self.prior_var
        self._den = self._prior_weight
        # Per band of `overshoot_learn_bands_m` past the start (the variance's overshoot):
        # [num, den] by band index, each starting from the prior at the band's centre.
        self.band_m = config.overshoot_learn_bands_m if self.enabled else 0.0
        self._bands: dict[int, list[float]] = {}
        self._grows = config.overshoot_learn_bands_grow
        self._grow_seen = config.overshoot_learn_bands_grow_from == "seen"
        floor = {
            "prior": config.overshoot_sigma_per_m,
            "none": 0.0,
            "fixed": config.overshoot_learn_floor_per_m,
        }[config.overshoot_learn_floor]
        self._floor_var = floor * floor
        self._band_weights = self.band_m > 0 and config.overshoot_learn_bands_weights

    def _band_prior(self, index: int) -> list[float]:
        if self._informed:
            weight = self._prior_weight  # the same for every band
        else:
            weight = self.config.overshoot_learn_s * ((index + 0.5) * self.band_m) ** 4
        return [weight * self.prior_var, weight]

    def band_sigma_per_m(self, past_m: float) -> float:
        """The overshoot's sigma per metre `past_m` past the start for the reported
        variance: the fit of that band alone, no floor (`overshoot_learn_bands_m`; 0: the
        one slope, `sigma_per_m`), and with `overshoot_learn_bands_grow` at least every
        nearer band's fit."""
        if not self.band_m > 0 or not past_m > 0:
            return self.sigma_per_m
        index = int(past_m // self.band_m)
        num, den = self._bands.get(index) or self._band_prior(index)
        fit = num / den
        if self._grows:
            # The overshoot per metre grows with range: no band below a nearer band's fit.
            for near, (n_num, n_den) in self._bands.items():
                if near < index and self._bounds_farther(near, n_den):
                    fit = max(fit, n_num / n_den)
        return math.sqrt(max(fit, 0.0))

    def _bounds_farther(self, index: int, den: float) -> bool:
        """Whether band `index` (its fit's denominator `den`, prior included) bounds the
        bands beyond it: any band with readings, or with `overshoot_learn_bands_grow_from:
        seen` one whose readings weigh at least as much as its prior."""
        return not self._grow_seen or den >= 2.0 * self._band_prior(index)[1]

    def weight_sigma_per_m(self, past_m: float) -> float:
        """The overshoot's sigma per metre a depth reading `past_m` past the start is
        weighed with (m/m): `sigma_per_m`, or with `overshoot_learn_bands_weights` its own
        band's fit (`band_sigma_per_m`, the grow rule included) with `sigma_per_m`'s floor."""
        if not self._band_weights or not past_m > 0:
            return self.sigma_per_m
        band = self.band_sigma_per_m(past_m)
        return math.sqrt(max(self._floor_var, band * band))

    @property
    def sigma_per_m(self) -> float:
        """max(floor, fit): the overshoot's sigma per metre past the start (m/m); the floor is
        the prior, 0 or `overshoot_learn_floor_per_m` (`overshoot_learn_floor`)."""
        if not self.enabled:
            return self.config.overshoot_sigma_per_m
        fit = self._num / self._den
        return math.sqrt(max(self._floor_var, fit))

    def add(
        self,
        dt_s: float | None,
        depth_m: float,
        keypoint_m: float,
        keypoint_var_m2: float,
        depth_var_m2: float,
    ) -> None:
        """One frame's readings, counted where the keypoint is past the start: the depth
        `depth_m` with the variance of its
        errors other than the overshoot, the keypoint `keypoint_m` (calibrated) with its
        own variance (scale included); `dt_s` the frame interval (None, a track's first
        frame: not counted)."""
        if not self.enabled:
            return
        # Past the start by the keypoint, not the depth: the depth reads (1 + b) (p - start)
        # past it, which would find b / (1 + b).
        x = keypoint_m - self.config.overshoot_start_m
        if not x > 0.0:
            return
        if dt_s is None or not dt_s > 0.0:
            return
        weight = min(dt_s, MAX_WEIGHT_S)
        # One-sided (the module docstring): r+ of zero-mean noise keeps half its variance.
        r = max(depth_m - keypoint_m, 0.0)
        x2 = x * x
        v0 = keypoint_var_m2 + depth_var_m2
        if self._informed:
            spread = v0 + self.prior_var * x2
            weight /= spread * spread
        num = weight * x2 * (r * r - 0.5 * v0)
        den = weight * x2 * x2
        self._num += num
        self._den += den
        if self.band_m > 0:
            index = int(x // self.band_m)
            band = self._bands.setdefault(index, self._band_prior(index))
            band[0] += num
            band[1] += den
        self.frames += 1

    def reset(self) -> None:
        """Back to the prior alone."""
        self.frames = 0
        self._num = self._prior_weight * self.prior_var
        self._den = self._prior_weight
        self._bands = {}
