"""Shared fixtures: the real YOLO11n-pose network and its results, once per session."""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("YOLO_OFFLINE", "1")

FIVE_PEOPLE = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "five_people"


def asset(name: str) -> Path:
    """A photo that ships inside the ultralytics package."""
    return Path(str(importlib.resources.files("ultralytics") / "assets" / name))


@pytest.fixture(scope="session")
def network():  # type: ignore[no-untyped-def]
    pytest.importorskip("ultralytics")
    from cbgraph.frontend.config import PoseConfig
    from cbgraph.frontend.pose import PoseNetwork

    return PoseNetwork(PoseConfig())


@pytest.fixture(scope="session")
def bus_image() -> np.ndarray:
    from cbgraph.frontend.pose import read_color

    return read_color(asset("bus.jpg"))


@pytest.fixture(scope="session")
def zidane_image() -> np.ndarray:
    from cbgraph.frontend.pose import read_color

    return read_color(asset("zidane.jpg"))


@pytest.fixture(scope="session")
def bus_people(network, bus_image):  # type: ignore[no-untyped-def]
    return network.detect(bus_image)


@pytest.fixture(scope="session")
def zidane_people(network, zidane_image):  # type: ignore[no-untyped-def]
    return network.detect(zidane_image)


@pytest.fixture(scope="session")
def five_people():  # type: ignore[no-untyped-def]
    """(colour BGR, depth metres, intrinsics) of the five_people Kinect frame."""
    if not (FIVE_PEOPLE / "five_people_rgb.png").is_file():
        pytest.skip(f"five_people data not found at {FIVE_PEOPLE} (needs ../shared/data)")
    import cv2

    from cbgraph.camera import CameraIntrinsics
    from cbgraph.frontend.pose import read_color

    color = read_color(FIVE_PEOPLE / "five_people_rgb.png")
    raw = cv2.imread(str(FIVE_PEOPLE / "five_people_depth_mm.png"), cv2.IMREAD_UNCHANGED)
    # README: fx = fy = 525, cx = 319.5, cy = 239.5; depth PNG in millimetres
    return (
        color,
        raw.astype(np.float64) * 0.001,
        CameraIntrinsics(640, 480, 525.0, 525.0, 319.5, 239.5),
    )


@pytest.fixture(scope="session")
def five_people_people(network, five_people):  # type: ignore[no-untyped-def]
    return network.detect(five_people[0])
