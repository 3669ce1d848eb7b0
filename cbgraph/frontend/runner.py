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
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.identity import IdentityState, TargetIdentity
from cbgraph.frontend.measurement import FrameReport, MeasurementBuilder, PersonObservation
from cbgraph.frontend.target import TargetDecision, TargetLock
from estimators.config import DepthNoiseConfig

if TYPE_CHECKING:
    from cbgraph.frontend.face import FaceIdentifier

__all__ = ["FrameResult", "Inferred", "VisionFrontend"]


@dataclass(frozen=True)
class Inferred:
    """The network pass of one frame (`VisionFrontend.infer`): its people, and the seconds
    it took."""

    people: list[PersonObservation]
    network_s: float


@dataclass(frozen=True)
class FrameResult:
    """One frame through the front end: all people, the target decision, the report, the
    identity's state after the frame (`none`, `unconfirmed`, `confirmed`), and the time spent
    in the network (detection, tracking, pose on the crop) and in the rest (target lock,
    appearance and face checks, S-H line, depth, monocular model), seconds."""

    people: tuple[PersonObservation, ...]
    target: TargetDecision
    report: FrameReport
    notes: tuple[str, ...] = field(default_factory=tuple)
    network_s: float = 0.0
    other_s: float = 0.0
    identity: IdentityState = "none"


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
        self.lock = TargetLock(config.target, config.identity)
        self.builder = MeasurementBuilder(config, intrinsics, depth_noise)
        self.face: FaceIdentifier | None = None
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
        self.identity = TargetIdentity(config.identity, self.face, config.face.threshold)
        self.lock.banned_ids = self.identity.banned_ids
        self.frame_index = 0
        self._last_ids: set[int | None] = set()
        self._last_ambiguous = False

    def request_confirmation(self, confirm: bool) -> None:
        """The operator's answer about the captured target (True: it is the target), from
        any thread; applied on the next frame (`TargetIdentity.request`)."""
        self.identity.request(confirm)

    def people(self, image_bgr: NDArray[np.uint8]) -> list[PersonObservation]:
        """Detect (and track, when configured) the people of one frame."""
        net = self.detector
        if self.tracker.yaml is None:
            return net.detect(image_bgr)
        return net.track(image_bgr, self.tracker.yaml)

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
        identity = self.identity
        answers, rejected = identity.apply_requests(self.frame_index, t_ns, self.lock.locked_id)
        notes += answers
        if rejected:
            self.lock.reset()
        # Face checks (slow): while acquiring, when lost past lost_frames, and periodically.
        check_faces = self.face is not None and (
            not self.lock.locked
            or self.lock.frames_lost >= self.config.target.lost_frames
            or self.frame_index % self.config.face.every_n_frames == 0
        )
        # Appearance checks: periodically, and whenever the lock is not sure (not locked,
        # lost, ambiguous) or a track id it has not seen appears (a possible id switch);
        # and on every face-check frame.
        ids = {p.track_id for p in people}
        check = identity.has_model and (
            check_faces
            or not self.lock.locked
            or self.lock.frames_lost > 0
            or self._last_ambiguous
            or bool(ids - self._last_ids)
            or self.frame_index % self.config.identity.every_n_frames == 0
        )
        self._last_ids = ids
        scores = identity.scores(image_bgr, people, check_faces=check_faces) if check else None
        decision = self.lock.update(people, shape, None, scores, have_reference=identity.has_model)
        self._last_ambiguous = decision.ambiguous
        index = next((i for i, p in enumerate(people) if p is decision.person), None)
        if index is not None and not decision.ambiguous:
            if not identity.has_model or (identity.config.body and identity.body is None):
                captured = identity.capture(image_bgr, people, index, self.frame_index, t_ns)
                if captured:
                    notes.append(captured)
            elif scores is not None and scores.get(index, 1.0) <= identity.config.learn_below:
                identity.learn(image_bgr, people, index, check_faces=check_faces)
            if identity.has_model and decision.status == "tracking":
                identity.remember_others(image_bgr, people, index)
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
        return FrameResult(
            tuple(people), decision, report, tuple(notes), network_s, other_s, identity.state
        )
