"""The drone's own velocity along the camera axis, from a `geometry_msgs/TwistStamped` topic.

`ego_velocity_mps = ego_sign * twist.linear.<ego_axis>`: positive moves the camera away
from the person (see `SourceConfig`). A frame takes the newest twist stamped at or before
its own stamp, and only when that twist is at most `ego_max_age_s` old; otherwise it gets
None, counted (`EgoStats`), never a stale or extrapolated value.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from cbgraph.sources.camera_info import stamp_ns

__all__ = ["TWIST_TYPES", "EgoStats", "EgoVelocity"]

TWIST_TYPES = ("geometry_msgs/msg/TwistStamped",)


@dataclass
class EgoStats:
    """What became of the twist messages and of the frames that asked for one."""

    ego_messages: int = 0
    ego_out_of_order: int = 0  # stamp not after the previous twist's: dropped
    ego_not_finite: int = 0  # NaN or infinite along the axis: dropped
    frames_with_ego: int = 0
    frames_ego_too_old: int = 0  # newest earlier twist older than ego_max_age_s
    frames_ego_none_before: int = 0  # no twist at or before the frame stamp

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class EgoVelocity:
    """The ego velocity series of one bag, looked up per frame stamp.

    messages: deserialised TwistStamped messages in bag order.
    axis, sign, max_age_s: as `SourceConfig.ego_axis`, `ego_sign`, `ego_max_age_s`.
    """

    def __init__(self, messages: Iterable[Any], axis: str, sign: float, max_age_s: float) -> None:
        self.stats = EgoStats()
        self._max_age_ns = round(max_age_s * 1e9)
        self._stamps: list[int] = []
        self._values: list[float] = []
        for msg in messages:
            self.stats.ego_messages += 1
            t_ns = stamp_ns(msg.header)
            value = sign * float(getattr(msg.twist.linear, axis))
            if self._stamps and t_ns <= self._stamps[-1]:
                self.stats.ego_out_of_order += 1
                continue
            if not math.isfinite(value):
                self.stats.ego_not_finite += 1
                continue
            self._stamps.append(t_ns)
            self._values.append(value)

    def at(self, t_ns: int) -> float | None:
        """The ego velocity for a frame stamped `t_ns` (m/s), or None (counted)."""
        i = bisect.bisect_right(self._stamps, t_ns) - 1
        if i < 0:
            self.stats.frames_ego_none_before += 1
            return None
        if t_ns - self._stamps[i] > self._max_age_ns:
            self.stats.frames_ego_too_old += 1
            return None
        self.stats.frames_with_ego += 1
        return self._values[i]
