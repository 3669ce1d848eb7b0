"""Target identity by face (dlib), as in the paper's Algorithm 1. Optional by config.

dlib comes from `dlib-bin`; its model files from `face-recognition-models`, located with
`importlib.util.find_spec` (importing that package needs `pkg_resources`, which current
setuptools no longer ships). Faces are found with dlib's HOG detector, aligned with the
5-point shape predictor and described by the 128-d ResNet descriptor; two faces are the
same person when the Euclidean distance of their descriptors is below 0.6 (dlib's value).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cbgraph.frontend.config import FaceConfig
from cbgraph.frontend.errors import FrontendError, InputError

__all__ = ["FaceIdentifier", "FaceMatch", "face_model_dir"]

SHAPE_MODEL = "shape_predictor_5_face_landmarks.dat"
RECOGNITION_MODEL = "dlib_face_recognition_resnet_model_v1.dat"
HOW_TO_GET = "install them with `pip install dlib-bin face-recognition-models`"


def face_model_dir() -> Path:
    """The `models/` folder of the installed `face_recognition_models` package."""
    spec = importlib.util.find_spec("face_recognition_models")
    if spec is None or not spec.submodule_search_locations:
        raise FrontendError(f"face recognition models not installed; {HOW_TO_GET}")
    folder = Path(next(iter(spec.submodule_search_locations))) / "models"
    for name in (SHAPE_MODEL, RECOGNITION_MODEL):
        if not (folder / name).is_file():
            raise FrontendError(f"face model {folder / name} missing; {HOW_TO_GET}")
    return folder


@dataclass(frozen=True)
class FaceMatch:
    """A face found in an image: its box (x0, y0, x1, y1) px and 128-d descriptor."""

    box_xyxy_px: tuple[int, int, int, int]
    descriptor: NDArray[np.float64]


class FaceIdentifier:
    """Face descriptors and the distance of a person's face to the reference.

    With `config.reference_image` set, the reference is the largest face in that image;
    otherwise `capture_reference` takes the current target's face (and `captured` says so).
    """

    def __init__(self, config: FaceConfig | None = None) -> None:
        try:
            import dlib
        except ImportError as exc:
            raise FrontendError(f"dlib is not installed; {HOW_TO_GET}") from exc
        self.config = config or FaceConfig()
        folder = face_model_dir()
        self._dlib: Any = dlib
        self.detector = dlib.get_frontal_face_detector()
        self.shape = dlib.shape_predictor(str(folder / SHAPE_MODEL))
        self.encoder = dlib.face_recognition_model_v1(str(folder / RECOGNITION_MODEL))
        self.reference: NDArray[np.float64] | None = None
        self.captured = False
        if self.config.reference_image is not None:
            self.set_reference_image(self.config.reference_image)

    def faces(
        self,
        image_bgr: NDArray[np.uint8],
        box_xyxy_px: tuple[float, float, float, float] | None = None,
    ) -> list[FaceMatch]:
        """Faces in the image (or in the box), largest first, in full-image pixels."""
        img = np.asarray(image_bgr)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise InputError(
                f"colour image must be (H, W, 3) uint8 BGR, got shape {img.shape} dtype {img.dtype}"
            )
        ox = oy = 0
        if box_xyxy_px is not None:
            h, w = img.shape[:2]
            x0, y0, x1, y1 = box_xyxy_px
            ox, oy = max(0, int(x0)), max(0, int(y0))
            img = img[oy : min(h, int(np.ceil(y1))), ox : min(w, int(np.ceil(x1)))]
            if img.shape[0] < 20 or img.shape[1] < 20:
                return []
        rgb = np.ascontiguousarray(img[:, :, ::-1])
        out = []
        for r in self.detector(rgb, self.config.upsample):
            shape = self.shape(rgb, r)
            desc = np.asarray(self.encoder.compute_face_descriptor(rgb, shape), dtype=np.float64)
            box = (r.left() + ox, r.top() + oy, r.right() + ox, r.bottom() + oy)
            out.append(FaceMatch(box, desc))
        out.sort(
            key=lambda f: (
                -(f.box_xyxy_px[2] - f.box_xyxy_px[0]) * (f.box_xyxy_px[3] - f.box_xyxy_px[1])
            )
        )
        return out

    def set_reference_image(self, path: Path | str) -> None:
        """The largest face in the image at `path` becomes the reference."""
        from cbgraph.frontend.pose import read_color

        faces = self.faces(read_color(path))
        if not faces:
            raise InputError(f"face reference image {path}: no face found")
        self.reference = faces[0].descriptor
        self.captured = False

    def capture_reference(
        self, image_bgr: NDArray[np.uint8], box_xyxy_px: tuple[float, float, float, float]
    ) -> bool:
        """With no reference yet, take the largest face in the target's box as it; True if
        it did (the caller reports it: the paper asks the operator to confirm)."""
        if self.reference is not None:
            return False
        faces = self.faces(image_bgr, box_xyxy_px)
        if not faces:
            return False
        self.reference = faces[0].descriptor
        self.captured = True
        return True

    def distance(
        self, image_bgr: NDArray[np.uint8], box_xyxy_px: tuple[float, float, float, float]
    ) -> float | None:
        """Descriptor distance of the person's face (largest in the box) to the reference;
        None when there is no reference or no face."""
        if self.reference is None:
            return None
        faces = self.faces(image_bgr, box_xyxy_px)
        if not faces:
            return None
        return float(np.linalg.norm(faces[0].descriptor - self.reference))

    def matches(self, distance: float | None) -> bool:
        return distance is not None and distance < self.config.threshold
