"""The sample recording: the person cut from bus.jpg is real (the network finds it where
the constants say), and composited frames show it at the simulated distance."""

from __future__ import annotations

import csv
import importlib.resources
import os
from pathlib import Path

import numpy as np
import pytest

from cbgraph.sample.make import make_sample, sample_path, sample_run
from cbgraph.sample.person import BUS_PERSON
from cbgraph.sources.bag import BagSource
from cbgraph.sources.config import GroundTruthConfig

os.environ.setdefault("YOLO_OFFLINE", "1")


@pytest.fixture(scope="module")
def network():  # type: ignore[no-untyped-def]
    from cbgraph.frontend.config import PoseConfig
    from cbgraph.frontend.pose import PoseNetwork

    return PoseNetwork(PoseConfig())


@pytest.fixture(scope="module")
def sample(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sample")
    make_sample(out, seconds=1.4)
    return out


def _sh_mids(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (keypoints[5] + keypoints[6]) / 2, (keypoints[11] + keypoints[12]) / 2


def test_bus_person_constants_match_the_network(network) -> None:  # type: ignore[no-untyped-def]
    from cbgraph.frontend.pose import read_color

    photo = read_color(Path(str(importlib.resources.files("ultralytics") / "assets" / "bus.jpg")))
    people = network.detect(photo)
    x0, y0, x1, y1 = BUS_PERSON.box_xyxy
    inside = [
        p
        for p in people
        if x0 <= p.box_center_px[0] <= x1
        and y0 <= p.box_center_px[1] <= y1
        and p.box_xyxy_px[0] < 120
    ]
    assert len(inside) == 1
    kp = inside[0].keypoints_xy_px
    for i in (5, 6, 11, 12):
        assert np.linalg.norm(kp[i] - BUS_PERSON.point(i)) < 3.0, i
    assert min(inside[0].keypoint_conf[i] for i in (5, 6, 11, 12)) > 0.9
    assert BUS_PERSON.sh_px == pytest.approx(151.1, abs=0.2)


def test_network_finds_the_composited_person_at_the_simulated_length(sample: Path, network) -> None:  # type: ignore[no-untyped-def]
    run = sample_run(seconds=1.4)
    checked = 0
    with BagSource(sample_path(sample)) as source:
        for k, frame in enumerate(source):
            if k % 5:
                continue
            people = network.detect(frame.color)
            assert len(people) == 1, k
            shoulder, hip = _sh_mids(people[0].keypoints_xy_px)
            state = run.depth_state(k)
            intended = float(np.linalg.norm(state.hip_px - state.shoulder_px))
            # The network's S-H length on the pasted person is within 5% of the simulated
            # pinhole projection, and its midpoint within 5 px of the simulated midpoint.
            assert np.linalg.norm(hip - shoulder) == pytest.approx(intended, rel=0.05), k
            mid = (shoulder + hip) / 2
            assert np.linalg.norm(mid - (state.shoulder_px + state.hip_px) / 2) < 5.0, k
            checked += 1
        assert source.stats.paired == run.n_frames == 22
    assert checked == 5


def test_depth_along_the_line_and_ground_truth(sample: Path) -> None:
    run = sample_run(seconds=1.4)
    truth = {}
    with open(sample / "cbgraph_sample_truth.csv") as fh:
        for row in csv.DictReader(fh):
            truth[int(row["t_ns"])] = float(row["distance_m"])
    with BagSource(sample_path(sample)) as source:
        gt = source.ground_truth(
            GroundTruthConfig(
                camera_pose_topic="/vrpn_client_node/camera/pose",
                body_pose_topic="/vrpn_client_node/body/pose",
                max_gap_s=0.1,
            )
        )
        assert gt is not None
        for k, frame in enumerate(source):
            state = run.depth_state(k)
            mid = np.rint((state.shoulder_px + state.hip_px) / 2).astype(int)
            patch = frame.depth_m[mid[1] - 3 : mid[1] + 4, mid[0] - 3 : mid[0] + 4]
            valid = patch[patch > 0]
            # The sim's depth at the torso centre: truth + its D435i noise (well under 10 cm
            # at 1.5-3.5 m, as a median of a 7x7 patch), plus any reflection spike.
            if state.spike is None:
                assert float(np.median(valid)) == pytest.approx(truth[frame.t_ns], abs=0.1)
            # Motion-capture distance between the two origins = the simulated distance.
            assert gt.lookup(frame.t_ns).distance_m == pytest.approx(truth[frame.t_ns], abs=0.002)
            assert truth[frame.t_ns] == pytest.approx(float(run.truth_m[k]))
    assert gt.report()["gaps"] == {
        "/vrpn_client_node/camera/pose": [],
        "/vrpn_client_node/body/pose": [],
    }


@pytest.mark.parametrize("storage", ["mcap", "ros1"])
def test_other_storages(tmp_path: Path, storage: str) -> None:
    info = make_sample(tmp_path, storage=storage, seconds=0.3)  # type: ignore[arg-type]
    with BagSource(info.bag) as source:
        frames = list(source)
    assert len(frames) == info.frames == 5
    assert frames[0].color.shape == (480, 640, 3)


def test_existing_bag_is_not_overwritten(sample: Path) -> None:
    with pytest.raises(FileExistsError, match=r"cbgraph_sample exists already"):
        make_sample(sample, seconds=0.2)
