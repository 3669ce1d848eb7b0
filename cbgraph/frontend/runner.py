"""The front end per frame: people -> target -> pose -> S-H line -> `Measurement`.

Single-stage (`tracker.stages: single`): the pose model detects, tracks and gives keypoints
in one pass. Two-stage (`two`, the paper's form): a detector tracks the people, the target
lock picks one, and pose runs again on the crop of the target's box. Only the pose weights
are available offline here, so with no `tracker.detector_weights` the detector is the pose
model itself, used for its person boxes; the benchmark compares the two forms.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.measurement import FrameReport, MeasurementBuilder, PersonObservation
from cbgraph.frontend.target import TargetDecision, TargetLock
from estimators.config import DepthNoiseConfig

__all__ = ["FrameResult", "Inferred", "VisionFrontend"]


@dataclass(frozen=True)
class Inferred:
    """The network pass of one frame (`VisionFrontend.infer`): its people, and the seconds
    it took."""

    people: list[PersonObservation]
    network_s: float


@dataclass(frozen=True)
class FrameResult:
    """One frame through the front end: all people, the target decision, the report, and
    the time spent in the network (detection, tracking, pose on the crop) and in the rest
    (target lock, face checks, S-H line, depth, monocular model), seconds."""

    people: tuple[PersonObservation, ...]
    target: TargetDecision
    report: FrameReport
    notes: tuple[str, ...] = field(default_factory=tuple)
    network_s: float = 0.0
    other_s: float = 0.0


class VisionFrontend:
    """Runs the configured front end frame by frame (one `Measurement` per frame).

    Args:
        config: the `frontend:` section.
        intrinsics: the colour camera's; depth must be aligned to it.
        depth_noise: the estimator's depth noise model (per-frame depth sigma).
    """

    def __init__(
        self,
        config: FrontendConfig,
        intrinsics: CameraIntrinsics,
        depth_noise: DepthNoiseConfig | None = None,
    ) -> None:
        from cbgraph.frontend.pose import PoseNetwork
        from cbgraph.frontend.tracking import tracker_setup

        self.config = config
        self.intrinsics = intrinsics
        self.pose = PoseNetwork(config.pose)
        two = config.tracker.stages == "two"
        det_w = config.tracker.detector_weights
        self.detector = (
            PoseNetwork(config.pose, det_w, task="detect")
            if two and det_w is not None
            else self.pose
        )
        self.tracker = tracker_setup(config.tracker, self.detector.loaded)
        self.lock = TargetLock(config.target)
        self.builder = MeasurementBuilder(config, intrinsics, depth_noise)
        self.face = None
        self.notes: list[str] = [*self.pose.notes, *self.tracker.notes]
        if self.detector is not self.pose:
            self.notes += self.detector.notes
        if two and det_w is None:
            self.notes.append(
                "two-stage: no detector_weights configured, the pose model serves as the detector"
            )
        if config.face.enabled:
            from cbgraph.frontend.face import FaceIdentifier

            self.face = FaceIdentifier(config.face)
        self.frame_index = 0

    def people(self, image_bgr: NDArray[np.uint8]) -> list[PersonObservation]:
        """Detect (and track, when configured) the people of one frame."""
        net = self.detector
        if self.tracker.yaml is None:
            return net.detect(image_bgr)
        return net.track(image_bgr, self.tracker.yaml)

    def _face_scores(
        self, image_bgr: NDArray[np.uint8], people: list[PersonObservation], needed: bool
    ) -> dict[int, float] | None:
        if self.face is None or not needed or self.face.reference is None:
            return None
        scores = {}
        for i, p in enumerate(people):
            d = self.face.distance(image_bgr, p.box_xyxy_px)
            if self.face.matches(d):
                assert d is not None
                scores[i] = d
        return scores

    @property
    def pipelinable(self) -> bool:
        """Whether `infer` on one frame may run while `finish` runs on the previous one:
        they must not share a model (the two-stage form with the pose model as its own
        detector runs both passes on one model, which is not safe from two threads)."""
        return self.config.tracker.stages == "single" or self.detector is not self.pose

    def infer(self, image_bgr: NDArray[np.uint8]) -> Inferred:
        """The network pass of one frame: its people (detected and tracked). It touches
        only the detector and its tracker, so it may run on another thread while `finish`
        handles the previous frame (see `pipelinable`)."""
        t0 = time.perf_counter()
        people = self.people(image_bgr)
        return Inferred(people, time.perf_counter() - t0)

    def process(
        self,
        t_ns: int,
        image_bgr: NDArray[np.uint8],
        depth_m: NDArray[np.floating] | None,
        ego_velocity_mps: float | None = None,
    ) -> FrameResult:
        """One frame: its people, the target and the target's `Measurement` (which carries
        the frame's `ego_velocity_mps`, the drone's own velocity, when the source has one)."""
        return self.finish(t_ns, image_bgr, depth_m, ego_velocity_mps, self.infer(image_bgr))

    def finish(
        self,
        t_ns: int,
        image_bgr: NDArray[np.uint8],
        depth_m: NDArray[np.floating] | None,
        ego_velocity_mps: float | None,
        inferred: Inferred,
    ) -> FrameResult:
        """The rest of `process` after `infer`: target lock, face checks, the pose pass on
        the target's crop (two-stage), S-H line, depth, `Measurement`. Frames must be
        finished in their order."""
        notes: list[str] = []
        people = inferred.people
        network_s = inferred.network_s
        t1 = time.perf_counter()
        shape = (int(image_bgr.shape[0]), int(image_bgr.shape[1]))
        # Face checks: while acquiring, when lost past lost_frames, and periodically.
        needed = (
            not self.lock.locked
            or self.lock.frames_lost >= self.config.target.lost_frames
            or self.frame_index % self.config.face.every_n_frames == 0
        )
        if (
            self.face is not None
            and self.face.reference is None
            and people
            and not self.lock.locked
        ):
            first = max(people, key=lambda p: p.box_height_px)
            if self.face.capture_reference(image_bgr, first.box_xyxy_px):
                notes.append(
                    "no face reference image: captured the current target's face as the "
                    "reference (confirm the identity)"
                )
        scores = self._face_scores(image_bgr, people, needed)
        decision = self.lock.update(people, shape, scores)
        target = decision.person
        if target is not None and self.config.tracker.stages == "two":
            t2 = time.perf_counter()
            crop = self.pose.pose_on_crop(
                image_bgr, target.box_xyxy_px, self.config.tracker.crop_margin
            )
            crop_s = time.perf_counter() - t2
            network_s += crop_s
            t1 += crop_s
            if crop is None:
                notes.append("two-stage: no person found in the crop of the target's box")
                target = None
            else:
                target = PersonObservation(
                    crop.box_xyxy_px,
                    crop.score,
                    crop.keypoints_xy_px,
                    crop.keypoint_conf,
                    decision.person.track_id if decision.person else None,
                )
        report = self.builder.build(t_ns, target, depth_m, ego_velocity_mps)
        self.frame_index += 1
        other_s = time.perf_counter() - t1
        return FrameResult(tuple(people), decision, report, tuple(notes), network_s, other_s)
