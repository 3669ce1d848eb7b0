"""The target identity: capture, confirmation by the operator (from another thread),
rejection, learning; on painted people (no network)."""

from __future__ import annotations

import threading

import numpy as np

from cbgraph.frontend.config import IdentityConfig
from cbgraph.frontend.identity import TargetIdentity
from cbgraph.frontend.measurement import PersonObservation


def scene() -> tuple[np.ndarray, list[PersonObservation]]:
    """Two painted people: red over blue at x 40-80, green over grey at x 140-180."""
    img = np.full((200, 240, 3), 128, dtype=np.uint8)
    img[20:110, 40:80] = (0, 0, 255)
    img[110:190, 40:80] = (255, 0, 0)
    img[20:110, 140:180] = (0, 255, 0)
    img[110:190, 140:180] = (90, 90, 90)
    people = [
        PersonObservation((40, 0, 80, 200), 0.9, np.zeros((17, 2)), np.zeros(17), 1),
        PersonObservation((140, 0, 180, 200), 0.9, np.zeros((17, 2)), np.zeros(17), 2),
    ]
    return img, people


def test_capture_waits_for_the_operator_then_confirms() -> None:
    img, people = scene()
    ident = TargetIdentity(IdentityConfig(confirm="operator"))
    assert (ident.state, ident.has_model) == ("none", False)
    note = ident.capture(img, people, 0, frame=3, t_ns=99)
    assert note == "no reference: captured the target's body; the operator must confirm it"
    assert ident.state == "unconfirmed" and ident.has_model
    scores = ident.scores(img, people, check_faces=False)
    assert scores[0] == 0.0 and scores[1] == 1.0  # no colour in common
    # the answer comes from another thread and is applied on the next frame
    t = threading.Thread(target=ident.request, args=(True,))
    t.start()
    t.join()
    assert ident.state == "unconfirmed"
    notes, rejected = ident.apply_requests(frame=5, t_ns=200, track_id=1)
    assert (notes, rejected, ident.state) == (
        ["the operator confirmed the target"],
        False,
        "confirmed",
    )
    assert [(e.kind, e.frame, e.how) for e in ident.events] == [
        ("captured", 3, "body"),
        ("confirmed", 5, "operator"),
    ]


def test_auto_confirmation_and_rejection() -> None:
    img, people = scene()
    ident = TargetIdentity(IdentityConfig(confirm="auto"))
    assert ident.capture(img, people, 1, frame=0, t_ns=0) == (
        "no reference: captured the target's body (confirmed automatically)"
    )
    assert ident.state == "confirmed"
    ident.request(False)
    notes, rejected = ident.apply_requests(frame=2, t_ns=5, track_id=2)
    assert rejected and notes == ["the operator rejected the target (track 2): capturing again"]
    assert (ident.state, ident.has_model, ident.banned_ids) == ("none", False, {2})
    # a confirmation with nothing captured is ignored, and said so
    ident.request(True)
    assert ident.apply_requests(3, 6, None) == (
        ["confirmation ignored: the identity is none"],
        False,
    )


def test_learning_moves_the_model_by_the_learning_rate() -> None:
    img, people = scene()
    ident = TargetIdentity(IdentityConfig(learn_rate=0.5))
    ident.capture(img, people, 0, 0, 0)
    assert ident.body is not None
    before = ident.body.torso.copy()
    ident.scores(img, people, check_faces=False)
    ident.learn(img, people, 1)  # half-way towards the other person's colours
    after = ident.body.torso
    assert np.allclose(after, 0.5 * before + 0.5 * ident._descriptors[1].torso)
    assert abs(after.sum() - 1.0) < 1e-12
