"""A YOLO11n person detector made from the YOLO11n-pose weights, for the two-stage form
where no detection checkpoint can be downloaded.

The Pose head is a Detect head with a keypoint branch added: its box and class branches
are a one-class (person) detector. `person_detector_from_pose` builds a `DetectionModel`
with the pose model's backbone, neck and those two branches (the same weights, no
keypoint branch) and saves it as a detection checkpoint: ultralytics loads it with task
`detect`, and it finds the same person boxes as the pose model. With internet, the COCO
detector `yolo11n.pt` serves the same purpose (`frontend.tracker.detector_weights`).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from cbgraph.frontend.errors import InputError
from cbgraph.frontend.pose import load_model

__all__ = ["person_detector_from_pose"]


def person_detector_from_pose(pose_weights: Path, output: Path) -> Path:
    """Write the person detector of the YOLO11-pose checkpoint `pose_weights` to `output`
    (a `.pt`) and return `output`.

    Raises:
        InputError: `pose_weights` is not a pose checkpoint.
    """
    import torch
    from ultralytics.nn.tasks import DetectionModel

    pose = load_model(pose_weights, "pose").model
    cfg = copy.deepcopy(getattr(pose, "yaml", None))
    if not isinstance(cfg, dict) or cfg.get("head", [[None, None, None]])[-1][2] != "Pose":
        raise InputError(f"{pose_weights}: not a YOLO pose checkpoint (no Pose head)")
    cfg.pop("kpt_shape", None)
    cfg["nc"] = 1
    head = cfg["head"][-1]
    cfg["head"][-1] = [head[0], head[1], "Detect", ["nc"]]
    detector: Any = DetectionModel(cfg, nc=1, verbose=False)  # type: ignore[no-untyped-call]
    weights = pose.state_dict()
    detector.load_state_dict({k: weights[k] for k in detector.state_dict()}, strict=True)
    detector.names = {0: "person"}
    detector.args = getattr(pose, "args", {})
    output.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"model": detector.half(), "train_args": {}, "date": None}, output)
    return output
