"""A RealSense Viewer (librealsense) ROS 1 recording, written with rosbags in its layout: depth
unaligned, its intrinsics and the per-stream extrinsics `.../tf/<group>` (from the group's
reference stream to the stream). Depth is registered to colour; on a synthetic scene (a box
in front of a wall, both fronto-parallel to the depth camera) the registered depth matches
an independent ray cast from the colour camera."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cbgraph.camera import CameraIntrinsics
from cbgraph.sample.recording import RecordingWriter
from cbgraph.sources.bag import BagSource
from cbgraph.sources.errors import TopicError

T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 33_333_333
DEPTH_K = CameraIntrinsics(96, 72, 80.0, 80.0, 47.5, 35.5)
COLOR_K = CameraIntrinsics(128, 96, 100.0, 100.0, 63.5, 47.5)
DEPTH_UNIT_M = 0.0001  # the bag's Depth_Units option (not the 1 mm default)
WALL_M, BOX_M = 3.0, 1.5  # depth-frame z of the wall and of the box face


def _edge_m(edge_px: float, c_px: float, f_px: float) -> float:
    return (edge_px - c_px) / f_px * BOX_M


# Box face extent in the depth frame, metres: its edges on depth pixel boundaries (pixel u
# spans u - 0.5 .. u + 0.5), so the depth image holds the box exactly (columns 32..58, rows
# 25..48), with no quantisation of its outline.
BOX_X = (_edge_m(31.5, DEPTH_K.cx_px, DEPTH_K.fx_px), _edge_m(58.5, DEPTH_K.cx_px, DEPTH_K.fx_px))
BOX_Y = (_edge_m(24.5, DEPTH_K.cy_px, DEPTH_K.fy_px), _edge_m(48.5, DEPTH_K.cy_px, DEPTH_K.fy_px))
DEPTH = "/device_0/sensor_0/Depth_0"
COLOR = "/device_0/sensor_1/Color_0"


def rigid(rotvec_deg: tuple[float, float, float], t: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec_deg, degrees=True).as_matrix()
    T[:3, 3] = t
    return T


# Depth camera to colour camera: a large, rotated offset so that the wrong convention
# (the inverse transform) lands the box far from where it belongs.
COLOR_T_DEPTH = rigid((-2.0, 4.0, 1.0), (0.12, -0.05, 0.02))


def depth_image_mm() -> np.ndarray:
    """The scene seen by the depth camera, in Depth_Units (0.1 mm) steps."""
    u, v = np.meshgrid(np.arange(DEPTH_K.width_px), np.arange(DEPTH_K.height_px))
    x = (u - DEPTH_K.cx_px) / DEPTH_K.fx_px * BOX_M
    y = (v - DEPTH_K.cy_px) / DEPTH_K.fy_px * BOX_M
    box = (x >= BOX_X[0]) & (x <= BOX_X[1]) & (y >= BOX_Y[0]) & (y <= BOX_Y[1])
    z = np.where(box, BOX_M, WALL_M)
    return np.round(z / DEPTH_UNIT_M).astype(np.uint16)


def expected_color_depth(color_T_depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ray cast from each colour pixel centre: colour-frame z of the first surface hit, and
    whether that surface is the box."""
    R, t = color_T_depth[:3, :3], color_T_depth[:3, 3]
    u, v = np.meshgrid(np.arange(COLOR_K.width_px), np.arange(COLOR_K.height_px))
    d_c = np.stack(
        [
            (u - COLOR_K.cx_px) / COLOR_K.fx_px,
            (v - COLOR_K.cy_px) / COLOR_K.fy_px,
            np.ones(u.shape),
        ],
        axis=-1,
    )
    # A colour-frame point s * d_c is R^T (s d_c - t) in the depth frame.
    origin = -R.T @ t
    direction = d_c @ R  # rows: R^T d_c
    s_box = (BOX_M - origin[2]) / direction[..., 2]
    p = origin + s_box[..., None] * direction
    on_box = (p[..., 0] >= BOX_X[0]) & (p[..., 0] <= BOX_X[1])
    on_box &= (p[..., 1] >= BOX_Y[0]) & (p[..., 1] <= BOX_Y[1])
    s_wall = (WALL_M - origin[2]) / direction[..., 2]
    return np.where(on_box, s_box, s_wall), on_box


def transform_msg(w: RecordingWriter, T: np.ndarray, *, negate_quaternion: bool = False):  # type: ignore[no-untyped-def]
    types = w.typestore.types
    x, y, z, qw = Rotation.from_matrix(T[:3, :3]).as_quat()
    if negate_quaternion:  # newer librealsense writes -q (the same rotation)
        x, y, z, qw = -x, -y, -z, -qw
    return types["geometry_msgs/msg/Transform"](
        translation=types["geometry_msgs/msg/Vector3"](x=T[0, 3], y=T[1, 3], z=T[2, 3]),
        rotation=types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=qw),
    )


def write_viewer_bag(
    path: Path,
    depth_T_ref: np.ndarray,
    color_T_ref: np.ndarray,
    *,
    n: int = 3,
    tf: bool = True,
    negate_quaternion: bool = False,
) -> None:
    """The Viewer's layout: `/file_version`, the depth unit option, each stream's
    camera_info and tf/0, mono16 depth and rgb8 colour."""
    types = None
    with RecordingWriter(path, "ros1") as w:
        types = w.typestore.types
        w.write("/file_version", 1, types["std_msgs/msg/UInt32"](data=3))
        w.write(
            "/device_0/sensor_0/option/Depth_Units/value",
            1,
            types["std_msgs/msg/Float32"](data=DEPTH_UNIT_M),
        )
        w.topics["camera_info"] = f"{DEPTH}/info/camera_info"
        w.write_camera_info(1, DEPTH_K)
        w.topics["camera_info"] = f"{COLOR}/info/camera_info"
        w.write_camera_info(1, COLOR_K)
        if tf:
            for prefix, T in ((DEPTH, depth_T_ref), (COLOR, color_T_ref)):
                msg = transform_msg(w, T, negate_quaternion=negate_quaternion)
                w.write(f"{prefix}/tf/0", 1, msg)
        depth = depth_image_mm()
        for k in range(n):
            t = T0 + k * PERIOD
            w.write(f"{DEPTH}/image/data", t, w.image_msg(t, depth, "mono16", "0"))
            w.write_color(t, np.full((COLOR_K.height_px, COLOR_K.width_px, 3), 128, np.uint8))


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


REFERENCES = {
    # For a D400 the group's reference (pin) stream is depth: its tf is the identity.
    "depth_is_reference": (np.eye(4), COLOR_T_DEPTH, False),
    # Any other reference: each tf maps the reference to the stream.
    "other_reference": (
        rigid((3.0, -1.0, 2.0), (0.01, 0.03, -0.02)),
        COLOR_T_DEPTH @ rigid((3.0, -1.0, 2.0), (0.01, 0.03, -0.02)),
        True,
    ),
}


@pytest.mark.parametrize("case", sorted(REFERENCES))
def test_viewer_depth_is_registered_to_colour(tmp_path: Path, case: str) -> None:
    depth_T_ref, color_T_ref, negate = REFERENCES[case]
    bag = tmp_path / "viewer.bag"
    write_viewer_bag(bag, depth_T_ref, color_T_ref, negate_quaternion=negate)
    with BagSource(bag) as source:
        frames = list(source)
        assert source.registration is not None
        np.testing.assert_allclose(source.registration.color_T_depth, COLOR_T_DEPTH, atol=1e-6)
        assert source.registration.depth_intrinsics == DEPTH_K
        assert source.depth_scale_m == pytest.approx(DEPTH_UNIT_M)
        assert source.stats.registered == source.stats.paired == 3
        assert source.topics["registration"] == (
            f"{DEPTH}/info/camera_info, {DEPTH}/tf/0, {COLOR}/tf/0"
        )
    frame = frames[0]
    assert frame.intrinsics == COLOR_K
    assert frame.depth_m.shape == (COLOR_K.height_px, COLOR_K.width_px)
    assert frame.depth_m.dtype == np.float32
    expected, box = expected_color_depth(COLOR_T_DEPTH)
    got = frame.depth_m.astype(np.float64)
    valid = got > 0
    # Depth reaches most of the colour image (the rest: outside the depth camera's view,
    # and the wall behind the box that the depth camera cannot see).
    assert valid.mean() > 0.75
    # Where it lands, it is the colour-frame depth of the surface the colour pixel sees;
    # a few pixels on the box outline differ (a pixel's footprint straddles the edge).
    close = np.abs(got - expected) < 0.01
    assert close[valid].mean() > 0.995
    # The box lands where the colour camera sees it.
    got_box = valid & (got < 0.5 * (BOX_M + WALL_M))
    assert iou(got_box, box) > 0.97
    rows, cols = np.nonzero(box)
    grows, gcols = np.nonzero(got_box)
    assert abs(gcols.mean() - cols.mean()) < 0.15 and abs(grows.mean() - rows.mean()) < 0.15
    # The test tells the conventions apart: with the inverse transform the box would be
    # somewhere else.
    _, wrong_box = expected_color_depth(np.linalg.inv(COLOR_T_DEPTH))
    assert iou(got_box, wrong_box) < 0.2


def test_viewer_bag_without_extrinsics_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "notf.bag"
    write_viewer_bag(bag, np.eye(4), COLOR_T_DEPTH, tf=False)
    with pytest.raises(TopicError) as info:
        BagSource(bag)
    assert str(info.value) == (
        f"{bag}: a librealsense recording holds depth unaligned to colour; registering it "
        f"needs {DEPTH}/tf/<g> and {COLOR}/tf/<g> of one extrinsics group g "
        "[geometry_msgs/msg/Transform]; the bag's extrinsics topics: none"
    )


def test_lazy_viewer_frames_register_on_access(tmp_path: Path) -> None:
    bag = tmp_path / "viewer.bag"
    write_viewer_bag(bag, np.eye(4), COLOR_T_DEPTH, n=4)
    with BagSource(bag) as source:
        eager = list(source)
    with BagSource(bag, lazy=True) as source:
        frames = list(source)
        assert source.stats.registered == 0
        np.testing.assert_array_equal(frames[2].depth_m, eager[2].depth_m)
        assert source.stats.registered == source.stats.decoded == 1
