"""Front ends for the online loop (the `runner.FrontEnd` protocol) over the team's front end.

- `CameraFrontEnd`: camera frames (`cbgraph.sources.bag.Frame`: bag replay, RealSense, ROS)
  through `cbgraph.frontend.runner.VisionFrontend` (pose network, tracking, target lock,
  S-H line, depth), which times its network calls and raises their failures as
  `NetworkError`.
- `SimFrameFrontEnd`: the simulation's raw frames (keypoints + aligned depth) through the
  same S-H line and depth code (`cbgraph.sim.run.measurement_from_frame`), no network.
- `runner.MeasurementFrontEnd`: frames that already are measurements.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from cbgraph.frontend.errors import NetworkError
from cbgraph.pipeline.loop import FrontEnd, MeasurementFrontEnd
from estimators.records import Measurement

if TYPE_CHECKING:
    from cbgraph.camera import CameraIntrinsics
    from cbgraph.frontend.config import FrontendConfig
    from cbgraph.frontend.measurement import FrameReport, FrontendCounters
    from cbgraph.frontend.runner import Inferred, VisionFrontend
    from cbgraph.pipeline.config import FrontEndSections

__all__ = ["CameraFrontEnd", "SimFrameFrontEnd", "build_front_end"]


class CameraFrontEnd:
    """`VisionFrontend` per frame.

    `last_report` is the last frame's `FrameReport` (S-H line, why a reading is missing);
    `last_identity` the target identity's state after it (`none`, `unconfirmed`,
    `confirmed`; see `cbgraph.frontend.identity`), `last_notes` its notes (a capture, an
    operator's answer); `counters` and `notes` are the front end's own (None and empty
    before the first frame). `request_confirmation` passes the operator's answer on.

    Args:
        config: the whole `Config` (its `frontend` and `estimator.depth_noise` sections).
        intrinsics: the colour camera's, when known up front: the network loads now.
            Otherwise it loads on the first frame (which is then slow).
    """

    def __init__(
        self, config: FrontEndSections, intrinsics: CameraIntrinsics | None = None
    ) -> None:
        self.config = config
        self.last_network_ns = 0
        self.last_report: FrameReport | None = None
        self.last_identity = "none"
        self.last_notes: tuple[str, ...] = ()
        self.vision: VisionFrontend | None = None
        self._answers: list[bool] = []  # the operator's, before the network is built
        self.network_failures = 0
        if intrinsics is not None:
            self._build(intrinsics)

    def _build(self, intrinsics: CameraIntrinsics) -> VisionFrontend:
        from cbgraph.frontend.measurement import MeasurementBuilder
        from cbgraph.frontend.runner import VisionFrontend

        if self.vision is None:
            vision = VisionFrontend(
                self.config.frontend, intrinsics, self.config.estimator.depth_noise
            )
            self.vision = vision
            for answer in self._answers:
                vision.request_confirmation(answer)
            self._answers.clear()
        elif self.vision.intrinsics != intrinsics:
            # A new camera_info (another resolution): rebuild what depends on it.
            # The frame loop counts the change (`intrinsics_changes`); the counts go on.
            counters = self.vision.builder.counters
            self.vision.intrinsics = intrinsics
            self.vision.builder = MeasurementBuilder(
                self.config.frontend, intrinsics, self.config.estimator.depth_noise
            )
            self.vision.builder.counters = counters
        return self.vision

    def request_confirmation(self, confirm: bool) -> None:
        """The operator's answer about the captured target (True: it is the target; False:
        capture someone else), from any thread; applied on the next frame."""
        if self.vision is None:
            self._answers.append(bool(confirm))
        else:
            self.vision.request_confirmation(confirm)

    @property
    def identity_summary(self) -> dict[str, Any]:
        """The identity for `summary.json`: its state, how it is confirmed, its events (frame
        numbers count from 0) and the lock's counts."""
        if self.vision is None:
            return {"state": "none"}
        ident, lock = self.vision.identity, self.vision.lock
        return {
            "state": ident.state,
            "confirm": ident.config.confirm,
            "events": [dataclasses.asdict(e) for e in ident.events],
            "swaps_undone": lock.swaps_undone,
            "reacquired_by_appearance": lock.reacquired_by_appearance,
            "ambiguous_frames": lock.ambiguous_frames,
        }

    @property
    def counters(self) -> FrontendCounters | None:
        return None if self.vision is None else self.vision.builder.counters

    @property
    def notes(self) -> list[str]:
        return [] if self.vision is None else list(getattr(self.vision, "notes", []))

    def measure(self, frame: Any, t_ns: int) -> Measurement:
        return self.finish(frame, self.infer(frame), t_ns)

    @property
    def pipelinable(self) -> bool:
        """Whether the frame loop may run `infer` on the next frame while it `finish`es
        this one (`VisionFrontend.pipelinable`; before the first frame: not known, no)."""
        return self.vision is not None and self.vision.pipelinable

    def infer(self, frame: Any) -> Inferred:
        """The network pass of `frame` (the `StagedFrontEnd` protocol); the network is built
        on the first frame. A network failure is a `NetworkError` (counted)."""
        vision = self.vision if self.vision is not None else self._build(frame.intrinsics)
        try:
            return vision.infer(frame.color)
        except NetworkError:
            self.network_failures += 1
            raise

    def finish(self, frame: Any, inferred: Inferred, t_ns: int) -> Measurement:
        """The rest of the front end on `frame` after `infer`, in frame order."""
        self.last_report = None
        vision = self._build(frame.intrinsics)
        # The bag's (or flight controller's) own velocity travels with the frame.
        ego = getattr(frame, "ego_velocity_mps", None)
        try:
            result = vision.finish(t_ns, frame.color, frame.depth_m, ego, inferred)
        except NetworkError:
            self.network_failures += 1
            raise
        # The front end times its own network calls (detection or tracking, pose on a crop).
        self.last_network_ns = round(result.network_s * 1e9)
        self.last_report = result.report
        self.last_identity = result.identity
        self.last_notes = result.notes
        measurement: Measurement = result.report.measurement
        return measurement


class SimFrameFrontEnd:
    """`cbgraph.sim.run.SimFrame`s through the front end's S-H line and depth sampling."""

    last_network_ns = 0

    def __init__(self, frontend: FrontendConfig) -> None:
        self.frontend_config = frontend

    def measure(self, frame: Any, t_ns: int) -> Measurement:
        from dataclasses import replace

        from cbgraph.sim.run import measurement_from_frame

        m = measurement_from_frame(frame, self.frontend_config)
        return m if m.t_ns == t_ns else replace(m, t_ns=t_ns)


def build_front_end(config: FrontEndSections, kind: str = "camera") -> FrontEnd:
    """The front end for a source kind: `camera` (real images), `sim_frames`, `measurements`."""
    if kind == "camera":
        return CameraFrontEnd(config)
    if kind == "sim_frames":
        return SimFrameFrontEnd(config.frontend)
    if kind == "measurements":
        return MeasurementFrontEnd()
    raise ValueError(
        f"unknown front end kind {kind!r}; known kinds: camera, measurements, sim_frames"
    )
