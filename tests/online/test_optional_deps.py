"""pyrealsense2 and rclpy are optional: a missing one gives an error saying how to install it."""

from __future__ import annotations

import sys

import pytest

from cbgraph.online.ros2_node import import_rclpy
from cbgraph.sources.errors import DependencyMissingError
from cbgraph.sources.realsense import import_pyrealsense2


def test_missing_pyrealsense2_names_pip_and_libusb(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import fails as if not installed
    with pytest.raises(
        DependencyMissingError, match=r"`pip install pyrealsense2`.*`apt-get install libusb-1\.0-0`"
    ):
        import_pyrealsense2()


def test_missing_rclpy_says_ros2_is_needed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rclpy", None)
    with pytest.raises(DependencyMissingError, match=r"come with ROS 2 \(not from PyPI\)"):
        import_rclpy()
