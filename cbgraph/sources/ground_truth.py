"""Ground-truth C-B distance at frame stamps, from motion capture or a CSV.

The paper's ground truth is the Euclidean distance between the origin of the camera frame
(a marker pattern centred on the depth sensor) and the origin of the body frame (a marker
on the S-H line midpoint), both tracked by OptiTrack. Here: two `geometry_msgs/PoseStamped`
topics (as a mocap bridge such as vrpn_client_ros publishes them), or a CSV
`t_ns,distance_m`. Values are linearly interpolated to the frame stamps; a stamp outside
the coverage or inside a gap longer than `max_gap_s` gets no ground truth and the reason
is counted, never a filled-in guess.
"""

from __future__ import annotations

import csv
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from cbgraph.sources.camera_info import stamp_ns
from cbgraph.sources.errors import GroundTruthError, TopicError

__all__ = [
    "GroundTruth",
    "GtLookup",
    "Track",
    "ground_truth_from_bag",
    "ground_truth_from_csv",
]

POSE_TYPE = "geometry_msgs/msg/PoseStamped"
MissReason = Literal["before_start", "after_end", "in_gap"]


@dataclass(frozen=True)
class GtLookup:
    """The ground truth at one stamp: `distance_m`, or None with the `reason` it is missing."""

    distance_m: float | None
    reason: MissReason | None = None


@dataclass(frozen=True)
class Track:
    """Samples of a vector quantity: `t_ns` (N,) strictly increasing int64, `values` (N, k)."""

    name: str
    t_ns: NDArray[np.int64]
    values: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.t_ns.ndim != 1 or self.t_ns.size == 0:
            raise GroundTruthError(f"{self.name}: no ground-truth samples")
        if self.values.shape[0] != self.t_ns.size:
            raise GroundTruthError(
                f"{self.name}: {self.t_ns.size} stamps but {self.values.shape[0]} values"
            )
        steps = np.diff(self.t_ns)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise GroundTruthError(
                f"{self.name}: stamps must increase; sample {i + 1} ({int(self.t_ns[i + 1])} ns) "
                f"is not after sample {i} ({int(self.t_ns[i])} ns)"
            )
        if not np.all(np.isfinite(self.values)):
            raise GroundTruthError(f"{self.name}: non-finite ground-truth values")

    def at(
        self, t_ns: int, max_gap_ns: int
    ) -> tuple[NDArray[np.float64] | None, MissReason | None]:
        """Linear interpolation at `t_ns`, or (None, reason) outside coverage or in a gap."""
        t = self.t_ns
        if t_ns < t[0]:
            return None, "before_start"
        if t_ns > t[-1]:
            return None, "after_end"
        j = int(np.searchsorted(t, t_ns, side="left"))
        if t[j] == t_ns:
            return self.values[j].copy(), None
        i = j - 1
        if int(t[j] - t[i]) > max_gap_ns:
            return None, "in_gap"
        w = (t_ns - int(t[i])) / int(t[j] - t[i])
        return (1.0 - w) * self.values[i] + w * self.values[j], None

    def gaps(self, max_gap_ns: int) -> list[tuple[int, int]]:
        """(start_ns, end_ns) of every interval between samples longer than `max_gap_ns`."""
        steps = np.diff(self.t_ns)
        return [
            (int(self.t_ns[i]), int(self.t_ns[i + 1])) for i in np.flatnonzero(steps > max_gap_ns)
        ]


@dataclass
class GroundTruth:
    """C-B distance ground truth: one distance track, or a camera and a body position track.

    `lookup` answers a stamp and counts misses by reason in `missing`; `report` describes
    the coverage against the frame stamps seen.
    """

    source: str
    max_gap_s: float
    distance: Track | None = None
    camera: Track | None = None
    body: Track | None = None
    missing: Counter[str] = field(default_factory=Counter)
    found: int = 0
    first_frame_ns: int | None = None
    last_frame_ns: int | None = None

    def __post_init__(self) -> None:
        if self.distance is None and (self.camera is None or self.body is None):
            raise GroundTruthError(
                f"{self.source}: needs a distance track or camera and body tracks"
            )

    @property
    def max_gap_ns(self) -> int:
        return round(self.max_gap_s * 1e9)

    @property
    def tracks(self) -> list[Track]:
        return [t for t in (self.distance, self.camera, self.body) if t is not None]

    def lookup(self, t_ns: int) -> GtLookup:
        if self.first_frame_ns is None:
            self.first_frame_ns = t_ns
        self.last_frame_ns = t_ns
        result = self._value(t_ns)
        if result.distance_m is None:
            assert result.reason is not None
            self.missing[result.reason] += 1
        else:
            self.found += 1
        return result

    def _value(self, t_ns: int) -> GtLookup:
        gap = self.max_gap_ns
        if self.distance is not None:
            value, reason = self.distance.at(t_ns, gap)
            return GtLookup(None if value is None else float(value[0]), reason)
        assert self.camera is not None and self.body is not None
        cam, reason = self.camera.at(t_ns, gap)
        if cam is None:
            return GtLookup(None, reason)
        body, reason = self.body.at(t_ns, gap)
        if body is None:
            return GtLookup(None, reason)
        # The paper's ground truth: Euclidean distance between the two frame origins.
        return GtLookup(float(np.linalg.norm(body - cam)))

    def report(self) -> dict[str, Any]:
        """Coverage: gaps per track, a late start or early end against the frames, misses."""
        gaps = {t.name: [[a, b] for a, b in t.gaps(self.max_gap_ns)] for t in self.tracks}
        start = max(int(t.t_ns[0]) for t in self.tracks)
        end = min(int(t.t_ns[-1]) for t in self.tracks)
        out: dict[str, Any] = {
            "source": self.source,
            "start_ns": start,
            "end_ns": end,
            "max_gap_s": self.max_gap_s,
            "gaps": gaps,
            "frames_with_ground_truth": self.found,
            "frames_without_ground_truth": dict(self.missing),
        }
        if self.first_frame_ns is not None:
            out["starts_late_s"] = max(0.0, (start - self.first_frame_ns) * 1e-9)
        if self.last_frame_ns is not None:
            out["ends_early_s"] = max(0.0, (self.last_frame_ns - end) * 1e-9)
        return out

    def warnings(self) -> list[str]:
        """Human-readable lines for the report's notable coverage problems."""
        rep = self.report()
        lines = []
        if rep.get("starts_late_s", 0.0) > 0:
            lines.append(f"ground truth starts {rep['starts_late_s']:.3f} s after the first frame")
        if rep.get("ends_early_s", 0.0) > 0:
            lines.append(f"ground truth ends {rep['ends_early_s']:.3f} s before the last frame")
        for name, gaps in rep["gaps"].items():
            for a, b in gaps:
                lines.append(f"ground truth {name}: gap of {(b - a) * 1e-9:.3f} s from {a} ns")
        if self.missing:
            counts = ", ".join(f"{k} {v}" for k, v in sorted(self.missing.items()))
            lines.append(f"{sum(self.missing.values())} frames have no ground truth ({counts})")
        return lines


def _pose_track(reader: Any, topic: str, path: Path) -> Track:
    from rosbags.highlevel import AnyReaderError

    info = reader.topics.get(topic)
    if info is None:
        listing = ", ".join(f"{n} [{i.msgtype}]" for n, i in sorted(reader.topics.items()))
        raise TopicError(f"{path}: no ground-truth pose topic {topic}; the bag has: {listing}")
    if info.msgtype != POSE_TYPE:
        raise TopicError(
            f"{path}: ground-truth topic {topic} has type {info.msgtype}, expected {POSE_TYPE}"
        )
    stamps: list[int] = []
    positions: list[tuple[float, float, float]] = []
    connections = [c for c in reader.connections if c.topic == topic]
    try:
        for connection, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            p = msg.pose.position
            stamps.append(stamp_ns(msg.header))
            positions.append((float(p.x), float(p.y), float(p.z)))
    except (AnyReaderError, OSError, ValueError, KeyError, IndexError, AssertionError) as exc:
        from cbgraph.sources.errors import BagError

        raise BagError(f"{path}: cannot read {topic} (truncated or corrupt?): {exc}") from exc
    return Track(
        topic,
        np.asarray(stamps, dtype=np.int64),
        np.asarray(positions, dtype=np.float64).reshape(-1, 3),
    )


def ground_truth_from_bag(
    reader: Any, camera_topic: str, body_topic: str, max_gap_s: float, path: Path
) -> GroundTruth | None:
    """Ground truth from two pose topics; None when neither topic is in the bag.

    One present without the other is an error naming the missing one.
    """
    if not camera_topic or not body_topic:
        return None
    present = [t for t in (camera_topic, body_topic) if t in reader.topics]
    if not present:
        return None
    camera = _pose_track(reader, camera_topic, path)
    body = _pose_track(reader, body_topic, path)
    return GroundTruth(
        f"{path}: {camera_topic} - {body_topic}", max_gap_s, camera=camera, body=body
    )


def ground_truth_from_csv(path: Path, max_gap_s: float) -> GroundTruth:
    """Ground truth from a CSV with header `t_ns,distance_m` (integer ns, metres)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise GroundTruthError(f"{path}: cannot read ground truth: {exc.strerror or exc}") from exc
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip() for c in rows[0]] != ["t_ns", "distance_m"]:
        raise GroundTruthError(f"{path}: the header must be 't_ns,distance_m'")
    stamps: list[int] = []
    values: list[float] = []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != 2:
            raise GroundTruthError(f"{path}: line {line}: expected 2 columns, got {len(row)}")
        try:
            stamps.append(int(row[0]))
            values.append(float(row[1]))
        except ValueError:
            raise GroundTruthError(
                f"{path}: line {line}: expected an integer t_ns and a number distance_m, got {row}"
            ) from None
    track = Track(str(path), np.asarray(stamps, dtype=np.int64), np.asarray(values).reshape(-1, 1))
    return GroundTruth(str(path), max_gap_s, distance=track)
