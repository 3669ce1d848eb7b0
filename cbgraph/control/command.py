"""The controller's output: a velocity set point in the drone's heading frame.

Frame (body FRD, levelled by yaw only, i.e. MAVLink's MAV_FRAME_BODY_NED as PX4 reads it):
x forward along the camera's optical axis projected on the horizontal, y right, z down.
Units: vx_mps, vy_mps, vz_mps in m/s; yaw_rate_rps in rad/s about the down axis, positive
clockwise seen from above (turn right). The camera looks along +x: image right is +y,
image down is +z (the optical frame's x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "MAV_FRAME_BODY_NED",
    "VELOCITY_YAW_RATE_TYPE_MASK",
    "CommandReason",
    "VelocityCommand",
]

CommandReason = Literal[
    "tracking", "hold", "back_off", "climb", "min_distance_guard", "awaiting_confirmation"
]

# MAVLink SET_POSITION_TARGET_LOCAL_NED.coordinate_frame for velocities in the heading frame.
MAV_FRAME_BODY_NED = 8
# type_mask: ignore position (1|2|4), acceleration (64|128|256) and yaw (1024); use
# vx, vy, vz and yaw_rate.
VELOCITY_YAW_RATE_TYPE_MASK = 1 | 2 | 4 | 64 | 128 | 256 | 1024  # = 1479


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """One velocity set point (see the module docstring for the frame and units).

    Attributes:
        t_ns: stamp of the command, nanoseconds.
        vx_mps, vy_mps, vz_mps: velocity, heading frame FRD, m/s (vx > 0 approaches the
            person, vz < 0 climbs).
        yaw_rate_rps: rad/s about down, positive turns right.
        reason: why this command: `tracking` (PID), `hold` (stale or uncertain estimate),
            `back_off` / `climb` (the lost-target action), `min_distance_guard` (the
            estimate, or its k-sigma bound, is inside the minimum distance; no approach),
            `awaiting_confirmation` (the operator has not confirmed the target; hold).
        stale: the estimate's last reading was older than `max_estimate_age_s` (or there
            was no initialized estimate).
        uncertain: the estimate's sigma exceeded `max_sigma_m`.
        estimate_age_s: age of the last reading the estimate used, s (inf if none).
        distance_m: the estimated distance the command was computed from, m (NaN if none).
        p_term_mps, i_term_mps, d_term_mps, ff_term_mps: the PID's parts and the ego
            feedforward before the limits, m/s (0 outside `tracking`/`min_distance_guard`).
    """

    t_ns: int
    vx_mps: float
    vy_mps: float
    vz_mps: float
    yaw_rate_rps: float
    reason: CommandReason
    stale: bool
    uncertain: bool
    estimate_age_s: float
    distance_m: float
    p_term_mps: float = 0.0
    i_term_mps: float = 0.0
    d_term_mps: float = 0.0
    ff_term_mps: float = 0.0

    @property
    def approaches(self) -> bool:
        """True when the command moves the drone towards the person (vx > 0)."""
        return self.vx_mps > 0.0

    def to_local_ned(self, yaw_rad: float) -> tuple[float, float, float, float]:
        """(v_north, v_east, v_down, yawspeed) for PX4's TrajectorySetpoint (local NED),
        given the drone's yaw, radians from north, positive towards east."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        return (
            c * self.vx_mps - s * self.vy_mps,
            s * self.vx_mps + c * self.vy_mps,
            self.vz_mps,
            self.yaw_rate_rps,
        )

    def mavlink_fields(self) -> dict[str, float | int]:
        """The fields of a MAVLink SET_POSITION_TARGET_LOCAL_NED carrying this command."""
        return {
            "coordinate_frame": MAV_FRAME_BODY_NED,
            "type_mask": VELOCITY_YAW_RATE_TYPE_MASK,
            "vx": self.vx_mps,
            "vy": self.vy_mps,
            "vz": self.vz_mps,
            "yaw_rate": self.yaw_rate_rps,
        }
