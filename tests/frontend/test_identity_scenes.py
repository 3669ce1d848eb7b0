"""Issue 13 on real people: the whole front end (YOLO11n-pose, BoT-SORT, the target lock
with its appearance model) on scenes composited from bus.jpg and five_people
(`cbgraph.sample.scenes`): two people cross in front of and behind each other, a pillar
hides the target for 1 s and 3 s, the target leaves for 5 s and comes back on the other
side, two people seen from behind (no face) cross, and zidane.jpg's two men in dark suits
cross."""

from __future__ import annotations

from dataclasses import replace

import pytest

from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.runner import VisionFrontend
from cbgraph.sample.scenes import (
    CAMERA,
    FPS,
    SCENES,
    Scene,
    SceneScore,
    make_scene,
    scene_cast,
    scene_people,
    score,
)

from .conftest import FIVE_PEOPLE

K = CAMERA


@pytest.fixture(scope="module")
def scenes(network, five_people):  # type: ignore[no-untyped-def]
    sprites = scene_people(network.detect, FIVE_PEOPLE / "five_people_rgb.png")
    assert len(sprites["bus"]) >= 2 and len(sprites["zidane"]) == 2
    assert len(sprites["five_people"]) >= 4
    return {name: make_scene(name, *scene_cast(sprites, name)) for name in SCENES}


def play(scene: Scene, config: FrontendConfig) -> tuple[SceneScore, VisionFrontend]:
    fe = VisionFrontend(config, K)
    boxes = []
    for k, frame in enumerate(scene.frames):
        r = fe.process(round(k * 1e9 / FPS), frame.image, None)
        boxes.append(r.target.person.box_xyxy_px if r.target.person is not None else None)
    return score(scene, boxes), fe


@pytest.mark.slow
def test_the_target_stays_the_target(scenes) -> None:  # type: ignore[no-untyped-def]
    assert FIVE_PEOPLE.is_dir()
    results = {name: play(scene, FrontendConfig()) for name, scene in scenes.items()}
    for name, (s, _) in results.items():
        print(
            f"{name}: right {s.right_frames}/{s.expected_frames}, wrong {s.wrong_frames}, "
            f"re-acquired after {s.reacquire_s} s"
        )
        # never another person reported as the target, in any scene
        assert s.wrong_frames == 0, name
        # re-acquired within 1 s of every return
        assert all(t <= 1.0 for t in s.reacquire_s), (name, s.reacquire_s)
        # a new track is reported one frame after it appears (BoT-SORT confirms it then):
        # one frame of a 3 s occlusion's 44 is 97.7%
        assert s.accuracy >= 0.97, (name, s.accuracy)
    right = sum(s.right_frames for s, _ in results.values())
    expected = sum(s.expected_frames for s, _ in results.values())
    assert right / expected >= 0.98
    # the returns after 3 s behind the pillar and after 5 s away came under new track ids
    assert results["occluded_3s"][0].reacquire_s and results["leave_5s"][0].reacquire_s
    assert results["leave_5s"][1].lock.reacquired_by_appearance >= 1
    # the people seen from behind have no face: the body was captured
    events = results["from_behind"][1].identity.events
    assert [(e.kind, e.frame, e.how) for e in events] == [("captured", 0, "body")]


@pytest.mark.slow
def test_without_the_body_model_the_old_failures_come_back(scenes) -> None:  # type: ignore[no-untyped-def]
    """The same lock with `identity.body: false` (track ids and position only): the crossing
    hands the target to the other person, and the return on the other side is never found."""
    base = FrontendConfig()
    config = replace(base, identity=replace(base.identity, body=False))
    crossing, _ = play(scenes["crossing_front"], config)
    assert crossing.wrong_frames > 5
    leave, _ = play(scenes["leave_5s"], config)
    assert leave.reacquire_s == (float("inf"),)


@pytest.mark.slow
def test_paper_yaml_selects_a_person_seen_from_behind_after_capture_and_confirmation(  # type: ignore[no-untyped-def]
    five_people,
) -> None:
    """paper.yaml (`select: face`, face recognition on, no reference image) on five_people,
    where nobody shows a face: the largest person is taken and their body captured; the
    identity waits for the operator, and after the confirmation the same person is kept."""
    pytest.importorskip("dlib")
    from cbgraph.config import load_config
    from cbgraph.paths import config_path

    color, depth_m, intrinsics = five_people
    fe = VisionFrontend(load_config(config_path("paper")).frontend, intrinsics)
    first = fe.process(0, color, depth_m)
    assert first.target.status == "acquired" and first.target.person is not None
    assert first.target.note == "no reference: the largest person, to be captured"
    assert first.identity == "unconfirmed"
    assert first.notes == (
        "no reference: captured the target's body; the operator must confirm it",
    )
    assert first.report.measurement.depth_m is not None  # a distance while it waits
    fe.request_confirmation(True)
    second = fe.process(66_666_667, color, depth_m)
    assert second.identity == "confirmed" and second.notes == ("the operator confirmed the target",)
    assert second.target.track_id == first.target.track_id
    assert second.target.status == "tracking"
