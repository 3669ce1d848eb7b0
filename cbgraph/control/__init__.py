"""Follow control: a PID distance keeper that turns estimates into velocity set points.

`FollowController(config, intrinsics).step(t_ns, estimate, target_u_px, ego_velocity_mps)`
returns a `VelocityCommand` in the heading frame (FRD, m/s, rad/s); see docs/control.md.
"""

from cbgraph.control.command import (
    MAV_FRAME_BODY_NED,
    VELOCITY_YAW_RATE_TYPE_MASK,
    CommandReason,
    VelocityCommand,
)
from cbgraph.control.config import ControlConfig, DroneModelConfig, LostAction
from cbgraph.control.errors import ControlError
from cbgraph.control.follow import FollowController, bearing_rad

__all__ = [
    "MAV_FRAME_BODY_NED",
    "VELOCITY_YAW_RATE_TYPE_MASK",
    "CommandReason",
    "ControlConfig",
    "ControlError",
    "DroneModelConfig",
    "FollowController",
    "LostAction",
    "VelocityCommand",
    "bearing_rad",
]
