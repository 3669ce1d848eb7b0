"""The simulated person: body size from ANSUR II statistics and the 17 COCO keypoints in 3-D."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cbgraph.sim.config import BodySimConfig

__all__ = ["SKELETON_M", "Person", "draw_person", "keypoints_camera_m", "torso_half_width_m"]

# COCO keypoints of a man with a 0.50 m keypoint S-H length, body frame, metres: x to the
# person's right as the camera sees them facing it, y down, origin at the S-H midpoint.
# Order: nose, eyes (l, r), ears (l, r), shoulders, elbows, wrists, hips, knees, ankles.
SKELETON_M = np.array(
    [
        (0.00, -0.50),
        (0.03, -0.53),
        (-0.03, -0.53),
        (0.07, -0.51),
        (-0.07, -0.51),
        (0.19, -0.25),
        (-0.19, -0.25),
        (0.24, 0.02),
        (-0.24, 0.02),
        (0.25, 0.25),
        (-0.25, 0.25),
        (0.13, 0.25),
        (-0.13, 0.25),
        (0.12, 0.72),
        (-0.12, 0.72),
        (0.12, 1.15),
        (-0.12, 1.15),
    ]
)
_REFERENCE_SH_M = 0.50


@dataclass(frozen=True)
class Person:
    """One simulated person. `sh_length_m`: keypoint S-H length, metres (shoulder midpoint
    to hip midpoint), the quantity the pinhole model assumes is 0.50 m."""

    sh_length_m: float
    male: bool

    @property
    def scale(self) -> float:
        return self.sh_length_m / _REFERENCE_SH_M


def draw_person(rng: np.random.Generator, config: BodySimConfig) -> Person:
    """A person: sex by `male_fraction`, S-H length ~ N(mean, relative_spread * mean)."""
    male = bool(rng.random() < config.male_fraction)
    mean = config.male_sh_m if male else config.female_sh_m
    length = float(mean * (1.0 + config.relative_spread * rng.standard_normal()))
    return Person(sh_length_m=max(length, 0.2 * mean), male=male)


def _rotations(pitch_rad: float, yaw_rad: float) -> NDArray[np.float64]:
    """Body-to-camera rotation: yaw about the vertical, then pitch about the camera x axis
    (positive pitch tilts the shoulders towards the camera)."""
    cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
    yaw = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    # The body's down axis (0, 1, 0) maps to (0, cos p, sin p): shoulders (y < 0) get
    # smaller z, i.e. closer to the camera.
    pitch = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    rotation: NDArray[np.float64] = pitch @ yaw
    return rotation


def keypoints_camera_m(
    person: Person, x_m: float, y_m: float, z_m: float, pitch_rad: float, yaw_rad: float
) -> NDArray[np.float64]:
    """(17, 3) keypoints in the camera frame, metres, with the S-H midpoint at (x, y, z)."""
    body = np.zeros((17, 3))
    body[:, :2] = SKELETON_M * person.scale
    camera_m: NDArray[np.float64] = body @ _rotations(pitch_rad, yaw_rad).T + np.array(
        [x_m, y_m, z_m]
    )
    return camera_m


def torso_half_width_m(person: Person, yaw_rad: float) -> float:
    """Half the torso's apparent width, metres: 0.17 m facing the camera, 0.11 m side on."""
    return float(person.scale * (0.17 * abs(np.cos(yaw_rad)) + 0.11 * abs(np.sin(yaw_rad))))
