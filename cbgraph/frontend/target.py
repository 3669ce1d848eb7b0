"""The target lock: which tracked person is the one the UAV follows. Pure numpy.

Rules (documented in docs/frontend.md, tested in tests/frontend/test_target.py):

1. Acquire: with no lock, the person chosen by `target.select` (`largest` box height,
   `center` nearest the image centre, `first` lowest track id, `face` best face match below
   the threshold) becomes the target; its track id is locked.
2. Track: while the locked id is present, it is the target. The lock keeps the id when two
   people cross (the tracker's association decides); the frame is flagged `ambiguous` when
   another box overlaps the target's by more than `ambiguity_iou`, when a tracked person
   whose box touched the target's in the previous frame is gone (hidden behind or in front
   of the target: people crossing), or when the locked id's box jumps farther than
   `max_jump` (an id switch is likely).
3. Lost: when the locked id is missing, the target is lost (no measurement). If the same id
   returns it is re-acquired at once. After `lost_frames` frames without it, the best other
   candidate is taken: by face match when face scores are given, else by continuity (its
   centre within `max_jump` x image diagonal of the last seen centre, its box height within
   `max_size_ratio` of the last height; nearest wins). With no candidate passing, the target
   stays lost until one does, or until `reset()` (an operator re-lock, as in the paper).
4. Untracked people (track_id None, tracker `none`): the lock matches by continuity every frame.
5. Identity (`identity`: each checked person's distance to the target's appearance model,
   `cbgraph.frontend.identity`; `IdentityConfig` holds the thresholds). With a model:
   - acquiring or re-acquiring takes only a person nearer than `threshold` (the nearest),
     never whoever is largest; a strong match (within `learn_below`) is taken at once, a
     weaker one after `lost_frames`;
   - while tracking, when the locked track is farther than `threshold` and another person
     is nearer by `margin`, the tracker swapped ids: the lock moves to that person
     (`reacquired`, counted in `swaps_undone`);
   - a locked track farther than `reject` is not reported as the target (the target is
     hidden behind someone who took its id): the frame counts as lost.
   Banned track ids (an operator's rejection) are never selected.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from cbgraph.frontend.config import IdentityConfig, TargetConfig
from cbgraph.frontend.measurement import PersonObservation

__all__ = ["TargetDecision", "TargetLock", "TargetStatus", "iou"]

TargetStatus = Literal["none", "acquired", "tracking", "lost", "reacquired"]


def iou(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    """Intersection over union of two (x0, y0, x1, y1) boxes."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


@dataclass(frozen=True)
class TargetDecision:
    """The lock's answer for one frame.

    person: the target (None when there is none this frame). status: see the module rules.
    ambiguous: another person overlaps the target or its box jumped; `note` says which.
    """

    person: PersonObservation | None
    track_id: int | None
    status: TargetStatus
    ambiguous: bool = False
    frames_lost: int = 0
    note: str = ""


class TargetLock:
    """Keeps the target's identity across frames (rules in the module docstring)."""

    def __init__(
        self, config: TargetConfig | None = None, identity: IdentityConfig | None = None
    ) -> None:
        self.config = config or TargetConfig()
        self.identity = identity or IdentityConfig()
        self.banned_ids: set[int] = set()
        self.swaps_undone = 0
        self.reacquired_by_appearance = 0
        self.reset()

    def reset(self) -> None:
        self.locked_id: int | None = None
        self.locked = False
        self.last_center: tuple[float, float] | None = None
        self.last_height: float | None = None
        self.frames_lost = 0
        self.ambiguous_frames = 0
        self.switches = 0
        self.touching_ids: set[int] = set()

    def _banned(self, p: PersonObservation) -> bool:
        return p.track_id is not None and p.track_id in self.banned_ids

    def _diag(self, image_shape: tuple[int, int]) -> float:
        return math.hypot(image_shape[0], image_shape[1])

    def _select(
        self,
        everyone: Sequence[PersonObservation],
        image_shape: tuple[int, int],
        face_distance: Mapping[int, float] | None,
        have_reference: bool,
    ) -> tuple[PersonObservation | None, str]:
        """The first lock by `select` among the people whose track ids are not banned;
        `face_distance` is keyed by the index into `everyone`."""
        people = [p for p in everyone if not self._banned(p)]
        sel = self.config.select
        if sel == "face" and not have_reference:
            return (
                max(people, key=lambda p: p.box_height_px),
                "no reference: the largest person, to be captured",
            )
        if sel == "face":
            if face_distance:
                scored = [
                    (face_distance[i], p)
                    for i, p in enumerate(everyone)
                    if i in face_distance and not self._banned(p)
                ]
                if scored:
                    d, p = min(scored, key=lambda s: s[0])
                    return p, f"face distance {d:.3f}"
            return None, "no face matches the reference"
        if sel == "first":
            with_id = [p for p in people if p.track_id is not None]
            if with_id:
                return min(with_id, key=lambda p: p.track_id or 0), "lowest track id"
            return people[0], "first detection"
        if sel == "center":
            cy, cx = image_shape[0] / 2.0, image_shape[1] / 2.0
            return (
                min(
                    people,
                    key=lambda p: math.hypot(p.box_center_px[0] - cx, p.box_center_px[1] - cy),
                ),
                "nearest the image centre",
            )
        return max(people, key=lambda p: p.box_height_px), "largest box"

    def _continuity(
        self, people: Sequence[PersonObservation], image_shape: tuple[int, int]
    ) -> PersonObservation | None:
        if self.last_center is None or self.last_height is None:
            return None
        c = self.config
        limit = c.max_jump * self._diag(image_shape)
        best: tuple[float, PersonObservation] | None = None
        for p in people:
            dist = math.hypot(
                p.box_center_px[0] - self.last_center[0], p.box_center_px[1] - self.last_center[1]
            )
            ratio = max(p.box_height_px, 1e-9) / max(self.last_height, 1e-9)
            in_reach = dist <= limit and 1.0 / c.max_size_ratio <= ratio <= c.max_size_ratio
            if in_reach and (best is None or dist < best[0]):
                best = (dist, p)
        return best[1] if best else None

    def _take(
        self,
        p: PersonObservation,
        status: TargetStatus,
        note: str,
        others: Sequence[PersonObservation],
        image_shape: tuple[int, int],
    ) -> TargetDecision:
        jumped = False
        if self.last_center is not None and status == "tracking":
            dist = math.hypot(
                p.box_center_px[0] - self.last_center[0], p.box_center_px[1] - self.last_center[1]
            )
            jumped = dist > self.config.max_jump * self._diag(image_shape)
        rest = [o for o in others if o is not p]
        overlap = max((iou(p.box_xyxy_px, o.box_xyxy_px) for o in rest), default=0.0)
        present = {o.track_id for o in rest if o.track_id is not None}
        hidden = sorted(self.touching_ids - present) if status == "tracking" else []
        self.touching_ids = {
            o.track_id
            for o in rest
            if o.track_id is not None and iou(p.box_xyxy_px, o.box_xyxy_px) > 0
        }
        ambiguous = jumped or overlap > self.config.ambiguity_iou or bool(hidden)
        notes = [note] if note else []
        if overlap > self.config.ambiguity_iou:
            notes.append(f"another person overlaps the target (IoU {overlap:.2f})")
        if hidden:
            notes.append(
                f"person {', '.join(map(str, hidden))} vanished next to the target (occlusion)"
            )
        if jumped:
            notes.append("the target's box jumped (possible id switch)")
        if ambiguous:
            self.ambiguous_frames += 1
        self.locked = True
        self.locked_id = p.track_id
        self.last_center = p.box_center_px
        self.last_height = p.box_height_px
        self.frames_lost = 0
        return TargetDecision(p, p.track_id, status, ambiguous, 0, "; ".join(notes))

    def _nearest(
        self,
        people: Sequence[PersonObservation],
        identity: Mapping[int, float],
        limit: float,
        exclude: int | None = None,
    ) -> tuple[int, float] | None:
        """The person nearest the appearance model within `limit`: (index, distance)."""
        best: tuple[int, float] | None = None
        for i, d in identity.items():
            if i == exclude or i >= len(people) or self._banned(people[i]):
                continue
            if d <= limit and (best is None or d < best[1]):
                best = (i, d)
        return best

    def update(
        self,
        people: Sequence[PersonObservation],
        image_shape: tuple[int, int],
        face_distance: Mapping[int, float] | None = None,
        identity: Mapping[int, float] | None = None,
        *,
        have_reference: bool = True,
    ) -> TargetDecision:
        """The target in this frame.

        Args:
            people: this frame's persons (with track ids when tracked).
            image_shape: (H, W) pixels.
            face_distance: index into `people` -> face descriptor distance to the reference,
                for the people whose faces were checked and matched (below the threshold).
            identity: index into `people` -> distance to the target's appearance model
                (rule 5), for the people checked this frame; None: there is no model (or
                it is not checked this frame).
            have_reference: False when there is no reference of any kind yet: `select:
                face` then takes the largest person, to be captured.
        """
        allowed = [p for p in people if not self._banned(p)]
        if not self.locked:
            if not allowed:
                note = (
                    f"only rejected people in the frame ({len(people)}: track ids banned by "
                    "the operator)"
                    if people
                    else "no person in the frame"
                )
                return TargetDecision(None, None, "none", note=note)
            if identity is not None:
                match = self._nearest(people, identity, self.identity.threshold)
                if match is None:
                    return TargetDecision(None, None, "none", note="nobody looks like the target")
                return self._take(
                    people[match[0]],
                    "acquired",
                    f"appearance distance {match[1]:.3f}",
                    people,
                    image_shape,
                )
            p, why = self._select(people, image_shape, face_distance, have_reference)
            if p is None:
                return TargetDecision(None, None, "none", note=why)
            return self._take(p, "acquired", why, people, image_shape)

        mismatch = ""
        if self.locked_id is not None:
            same = [i for i, p in enumerate(people) if p.track_id == self.locked_id]
            if same:
                i = same[0]
                d_t = identity.get(i) if identity is not None else None
                if identity is not None and d_t is not None and d_t > self.identity.threshold:
                    other = self._nearest(people, identity, self.identity.threshold, exclude=i)
                    if other is not None and d_t - other[1] >= self.identity.margin:
                        self.swaps_undone += 1
                        q = people[other[0]]
                        return self._take(
                            q,
                            "reacquired",
                            f"id swap undone: track {q.track_id} looks like the target "
                            f"({other[1]:.3f}), track {self.locked_id} does not ({d_t:.3f})",
                            people,
                            image_shape,
                        )
                if d_t is None or d_t <= self.identity.reject:
                    status: TargetStatus = "tracking" if self.frames_lost == 0 else "reacquired"
                    return self._take(people[i], status, "", people, image_shape)
                mismatch = (
                    f"track {self.locked_id} no longer looks like the target "
                    f"(appearance distance {d_t:.3f})"
                )
        else:
            cont = self._continuity(people, image_shape)
            if cont is not None:
                return self._take(
                    cont, "tracking", "matched by position and size", people, image_shape
                )

        self.frames_lost += 1
        if identity is not None:
            # Only someone who looks like the target: at once when the match is strong.
            limit = (
                self.identity.threshold
                if self.frames_lost > self.config.lost_frames
                else self.identity.learn_below
            )
            exclude = next((i for i, p in enumerate(people) if p.track_id == self.locked_id), None)
            match = self._nearest(people, identity, limit, exclude=exclude)
            if match is not None:
                self.switches += 1
                self.reacquired_by_appearance += 1
                return self._take(
                    people[match[0]],
                    "reacquired",
                    f"re-acquired by appearance (distance {match[1]:.3f}) "
                    f"after {self.frames_lost} frames lost",
                    people,
                    image_shape,
                )
        elif self.frames_lost > self.config.lost_frames and allowed:
            candidate: PersonObservation | None = None
            why = ""
            if face_distance:
                scored = [
                    (face_distance[i], p)
                    for i, p in enumerate(people)
                    if i in face_distance and not self._banned(p)
                ]
                if scored:
                    d, candidate = min(scored, key=lambda s: s[0])
                    why = (
                        f"re-acquired by face (distance {d:.3f}) "
                        f"after {self.frames_lost} frames lost"
                    )
            if candidate is None:
                candidate = self._continuity(allowed, image_shape)
                why = f"re-acquired by position and size after {self.frames_lost} frames lost"
            if candidate is not None:
                self.switches += 1
                return self._take(candidate, "reacquired", why, people, image_shape)
        return TargetDecision(
            None,
            self.locked_id,
            "lost",
            frames_lost=self.frames_lost,
            note=mismatch or f"target id {self.locked_id} not seen for {self.frames_lost} frames",
        )
