"""The target's identity beyond track ids: an appearance model, its capture and the
operator's confirmation (the paper's Algorithm 1). Rules in docs/frontend.md.

- The model: the target's body appearance (`cbgraph.frontend.appearance`) and, with
  `face.enabled`, its face descriptor (`cbgraph.frontend.face`). `scores` gives every
  checked person's distance to it on one scale: the face's where a face is seen (scaled so
  that `face.threshold` maps onto `identity.threshold`), else the body's.
- Capture: with no reference image, the current target's appearance is captured (face if
  visible, body always) and the identity is `unconfirmed` until the operator confirms it
  (`confirm: auto` confirms at once, for recordings). A reference image is the operator's
  choice: that identity is `confirmed` from the start, its body model captured on the
  first frame the face picks the target.
- Learning: the body model moves `learn_rate` towards the target's appearance on each
  unambiguous frame where it is within `learn_below`; never while the identity is in doubt.
- Others (`others`): the body appearance of every other tracked person, kept by track id
  from frames where their box does not touch the target's (`remember_others`, at most
  `MAX_OTHERS`).
  A person who looks more like one of them than like the target is not the target: its
  distance is 1. Two people dressed alike (zidane.jpg's two men in dark suits are 0.26
  apart, below `threshold`) are then still told apart, each by its nearest model.
- Confirmation: `request(True | False)` may come from any thread (a console, a ROS topic);
  it is applied at the start of the next frame. A rejection forgets the model and bans
  the rejected track id, so that the lock captures someone else.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from cbgraph.frontend.appearance import Appearance, appearance_distance, describe_body
from cbgraph.frontend.config import IdentityConfig
from cbgraph.frontend.measurement import PersonObservation
from cbgraph.frontend.target import iou

if TYPE_CHECKING:
    from cbgraph.frontend.face import FaceIdentifier

__all__ = ["IdentityEvent", "IdentityState", "TargetIdentity"]

IdentityState = Literal["none", "unconfirmed", "confirmed"]
MAX_OTHERS = 16


@dataclass(frozen=True)
class IdentityEvent:
    """A change of the identity: `captured`, `confirmed` or `rejected`, at frame `frame`
    (0-based, as the front end counts them) stamped `t_ns`, of track `track_id`; `how`
    says by what (`face and body`, `body`, `auto`, `operator`, `reference image`)."""

    kind: Literal["captured", "confirmed", "rejected"]
    frame: int
    t_ns: int
    track_id: int | None
    how: str


def _describe(image_bgr: NDArray[np.uint8], person: PersonObservation) -> Appearance:
    return describe_body(
        image_bgr, person.box_xyxy_px, person.keypoints_xy_px, person.keypoint_conf
    )


class TargetIdentity:
    """The target's appearance model and its confirmation state (module rules).

    Args:
        config: the `frontend.identity` section.
        face: the face identifier when `face.enabled` (its reference, if any, given).
        face_threshold: `face.threshold`, the face distance that maps onto `threshold`.
    """

    def __init__(
        self,
        config: IdentityConfig | None = None,
        face: FaceIdentifier | None = None,
        face_threshold: float = 0.6,
    ) -> None:
        self.config = config or IdentityConfig()
        self.face = face
        self.face_threshold = face_threshold
        self.body: Appearance | None = None
        self.state: IdentityState = "none"
        self.events: list[IdentityEvent] = []
        self.banned_ids: set[int] = set()
        self._requests: list[bool] = []
        self._guard = threading.Lock()
        self._descriptors: dict[int, Appearance] = {}
        self.others: dict[int, Appearance] = {}  # track id -> body appearance
        if face is not None and face.reference is not None:
            self.state = "confirmed"
            self.events.append(IdentityEvent("confirmed", 0, 0, None, "reference image"))

    @property
    def has_model(self) -> bool:
        """Whether there is anything to compare people with."""
        return self.body is not None or (self.face is not None and self.face.reference is not None)

    @property
    def confirmed(self) -> bool:
        return self.state == "confirmed"

    def scores(
        self,
        image_bgr: NDArray[np.uint8],
        people: Sequence[PersonObservation],
        *,
        check_faces: bool,
    ) -> dict[int, float]:
        """Index into `people` -> distance to the model (0-1 scale, `threshold` decides),
        for every person that could be compared; faces only when `check_faces`. A person
        nearer one of the `others` than the target's body model is at distance 1."""
        self._descriptors = {}
        out: dict[int, float] = {}
        for i, p in enumerate(people):
            distance: float | None = None
            if self.config.body:
                desc = _describe(image_bgr, p)
                self._descriptors[i] = desc
                if self.body is not None:
                    distance = appearance_distance(desc, self.body)
                    if distance is not None and self._nearer_someone_else(desc, distance):
                        distance = 1.0
            if check_faces and self.face is not None and self.face.reference is not None:
                d_face = self.face.distance(image_bgr, p.box_xyxy_px)
                if d_face is not None:
                    distance = min(1.0, d_face * self.config.threshold / self.face_threshold)
            if distance is not None:
                out[i] = distance
        return out

    def _nearer_someone_else(self, desc: Appearance, to_target: float) -> bool:
        for other in self.others.values():
            d = appearance_distance(desc, other)
            if d is not None and d < to_target:
                return True
        return False

    def remember_others(
        self,
        image_bgr: NDArray[np.uint8],
        people: Sequence[PersonObservation],
        target_index: int,
    ) -> None:
        """Keep the appearance of every tracked person but the target whose box does not
        touch the target's (a clean view of them), by track id; the newest `MAX_OTHERS`."""
        if not (self.config.body and self.config.others):
            return
        target = people[target_index].box_xyxy_px
        for i, p in enumerate(people):
            if i == target_index or p.track_id is None or iou(p.box_xyxy_px, target) > 0.0:
                continue
            self.others.pop(p.track_id, None)
            self.others[p.track_id] = self._descriptor(image_bgr, people, i)
        while len(self.others) > MAX_OTHERS:
            self.others.pop(next(iter(self.others)))

    def _descriptor(
        self, image_bgr: NDArray[np.uint8], people: Sequence[PersonObservation], index: int
    ) -> Appearance:
        desc = self._descriptors.get(index)
        return desc if desc is not None else _describe(image_bgr, people[index])

    def capture(
        self,
        image_bgr: NDArray[np.uint8],
        people: Sequence[PersonObservation],
        index: int,
        frame: int,
        t_ns: int,
    ) -> str:
        """Take `people[index]` (the target) as the model: its body always (when `body`),
        its face when one is visible and there is no face reference. Returns the note
        for the frame ("" when nothing was captured)."""
        person = people[index]
        parts = []
        face = self.face
        if face is not None and face.reference is None:
            parts += ["face"] if face.capture_reference(image_bgr, person.box_xyxy_px) else []
        if self.config.body and self.body is None:
            self.body = self._descriptor(image_bgr, people, index)
            parts.append("body")
        if not parts:
            return ""
        how = " and ".join(parts)
        if self.state == "confirmed":  # a reference image's identity gains its body model
            return f"target's {how} appearance captured (identity confirmed by the reference)"
        self.events.append(IdentityEvent("captured", frame, t_ns, person.track_id, how))
        if self.config.confirm == "auto":
            self.state = "confirmed"
            self.events.append(IdentityEvent("confirmed", frame, t_ns, person.track_id, "auto"))
            return f"no reference: captured the target's {how} (confirmed automatically)"
        self.state = "unconfirmed"
        return f"no reference: captured the target's {how}; the operator must confirm it"

    def learn(
        self,
        image_bgr: NDArray[np.uint8],
        people: Sequence[PersonObservation],
        index: int,
        *,
        check_faces: bool = False,
    ) -> None:
        """Move the body model towards `people[index]`'s appearance by `learn_rate`; on a
        face-check frame, take the target's face if there is no face reference yet."""
        if check_faces and self.face is not None and self.face.reference is None:
            self.face.capture_reference(image_bgr, people[index].box_xyxy_px)
        if self.body is None or not self.config.body:
            return
        self.body = self.body.blend(
            self._descriptor(image_bgr, people, index), self.config.learn_rate
        )

    def request(self, confirm: bool) -> None:
        """The operator's answer (True: this is the target; False: it is not), from any
        thread; applied at the start of the next frame (`apply_requests`)."""
        with self._guard:
            self._requests.append(bool(confirm))

    def apply_requests(self, frame: int, t_ns: int, track_id: int | None) -> tuple[list[str], bool]:
        """Apply the operator's answers in order: a note per answer, and whether one was a
        rejection (which forgets the model and bans `track_id`; the caller resets the lock)."""
        with self._guard:
            requests, self._requests = self._requests, []
        notes = []
        rejected = False
        for confirm in requests:
            if confirm:
                if self.state == "unconfirmed":
                    self.state = "confirmed"
                    event = IdentityEvent("confirmed", frame, t_ns, track_id, "operator")
                    self.events.append(event)
                    notes.append("the operator confirmed the target")
                else:
                    notes.append(f"confirmation ignored: the identity is {self.state}")
                continue
            rejected = True
            self.events.append(IdentityEvent("rejected", frame, t_ns, track_id, "operator"))
            if track_id is not None:
                self.banned_ids.add(track_id)
            self.body = None
            self.others.clear()
            if self.face is not None and self.face.captured:
                self.face.reference = None
                self.face.captured = False
            self.state = (
                "confirmed" if self.face is not None and self.face.reference is not None else "none"
            )
            notes.append(f"the operator rejected the target (track {track_id}): capturing again")
        return notes, rejected
