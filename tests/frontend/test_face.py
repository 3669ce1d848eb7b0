"""Face identity with dlib on the real photos."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from cbgraph.frontend.config import FaceConfig
from cbgraph.frontend.errors import InputError

pytest.importorskip("dlib")


@pytest.fixture(scope="module")
def faces():  # type: ignore[no-untyped-def]
    from cbgraph.frontend.face import FaceIdentifier

    return FaceIdentifier(FaceConfig())


def test_model_files_are_found_without_importing_the_package() -> None:
    from cbgraph.frontend.face import RECOGNITION_MODEL, face_model_dir

    assert (face_model_dir() / RECOGNITION_MODEL).is_file()


def test_same_face_matches_other_faces_do_not(
    faces, zidane_image, zidane_people, bus_image
) -> None:  # type: ignore[no-untyped-def]
    # reference: zidane.jpg mirrored and scaled to 80 %, a different image of the same face
    mirrored = cv2.resize(zidane_image[:, ::-1], None, fx=0.8, fy=0.8)
    ref = faces.faces(mirrored)
    assert len(ref) == 1 and ref[0].descriptor.shape == (128,)
    faces.reference = ref[0].descriptor
    # the face belongs to the right-hand person's box in the original
    right = max(zidane_people, key=lambda p: p.box_xyxy_px[0])
    d_same = faces.distance(zidane_image, right.box_xyxy_px)
    assert d_same is not None and d_same < 0.6 and faces.matches(d_same)
    # the two faces in bus.jpg are other people: above dlib's 0.6
    others = faces.faces(bus_image)
    assert len(others) == 2
    for f in others:
        assert float(np.linalg.norm(f.descriptor - faces.reference)) > 0.6


def test_capture_reference_when_none_given(zidane_image, zidane_people) -> None:  # type: ignore[no-untyped-def]
    from cbgraph.frontend.face import FaceIdentifier

    fid = FaceIdentifier(FaceConfig())
    right = max(zidane_people, key=lambda p: p.box_xyxy_px[0])
    assert fid.capture_reference(zidane_image, right.box_xyxy_px) is True
    assert fid.captured and fid.reference is not None
    assert fid.capture_reference(zidane_image, right.box_xyxy_px) is False  # already has one
    assert fid.distance(zidane_image, right.box_xyxy_px) == pytest.approx(0.0, abs=1e-6)


def test_reference_image_without_a_face(tmp_path: Path) -> None:
    from cbgraph.frontend.face import FaceIdentifier

    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((100, 100, 3), 200, np.uint8))
    with pytest.raises(InputError, match=r"blank.png: no face found"):
        FaceIdentifier(FaceConfig(reference_image=blank))
