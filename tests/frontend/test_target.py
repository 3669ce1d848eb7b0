"""The target lock on synthetic sequences of person observations (no network)."""

from __future__ import annotations

import numpy as np

from cbgraph.frontend.config import TargetConfig
from cbgraph.frontend.measurement import PersonObservation
from cbgraph.frontend.target import TargetLock, iou

SHAPE = (480, 640)


def at(cx: float, h: float, tid: int | None) -> PersonObservation:
    """A person box centred at (cx, 240), h px tall, h/3 wide."""
    w = h / 3
    return PersonObservation(
        (cx - w / 2, 240 - h / 2, cx + w / 2, 240 + h / 2), 0.9, np.zeros((17, 2)), np.ones(17), tid
    )


def test_iou_hand_worked() -> None:
    # two 10x10 boxes overlapping by 5x10: 50 / (100 + 100 - 50)
    assert iou((0, 0, 10, 10), (5, 0, 15, 10)) == 50 / 150
    assert iou((0, 0, 1, 1), (2, 2, 3, 3)) == 0.0


def test_selection_policies() -> None:
    people = [at(100, 200, 7), at(330, 150, 2), at(500, 300, 5)]
    assert TargetLock(TargetConfig(select="largest")).update(people, SHAPE).track_id == 5
    assert TargetLock(TargetConfig(select="center")).update(people, SHAPE).track_id == 2
    assert TargetLock(TargetConfig(select="first")).update(people, SHAPE).track_id == 2
    face = TargetLock(TargetConfig(select="face"))
    assert face.update(people, SHAPE).status == "none"  # no face matched yet
    d = face.update(people, SHAPE, {0: 0.41, 2: 0.55})
    assert (d.track_id, d.status, d.note) == (7, "acquired", "face distance 0.410")


def test_no_person() -> None:
    d = TargetLock().update([], SHAPE)
    assert (d.person, d.status, d.note) == (None, "none", "no person in the frame")


def test_same_id_returns_after_a_short_loss() -> None:
    lock = TargetLock(TargetConfig(lost_frames=5))
    assert lock.update([at(300, 200, 1), at(100, 100, 2)], SHAPE).status == "acquired"
    for k in range(1, 4):
        d = lock.update([at(100, 100, 2)], SHAPE)
        assert (d.person, d.status, d.frames_lost) == (None, "lost", k)
    d = lock.update([at(310, 200, 1), at(100, 100, 2)], SHAPE)
    assert (d.track_id, d.status) == (1, "reacquired")
    assert lock.update([at(312, 200, 1)], SHAPE).status == "tracking"


def test_new_id_by_continuity_only_after_lost_frames() -> None:
    lock = TargetLock(TargetConfig(lost_frames=3, max_jump=0.1))
    lock.update([at(300, 200, 1), at(550, 200, 2)], SHAPE)
    # the tracker gave the target a new id (9) at the same place; person 2 stays far away
    for _ in range(3):
        assert lock.update([at(305, 200, 9), at(550, 200, 2)], SHAPE).status == "lost"
    d = lock.update([at(305, 200, 9), at(550, 200, 2)], SHAPE)
    assert (d.track_id, d.status) == (9, "reacquired")
    assert d.note == "re-acquired by position and size after 4 frames lost"
    assert lock.switches == 1


def test_no_candidate_passes_continuity_stays_lost() -> None:
    lock = TargetLock(TargetConfig(lost_frames=1, max_jump=0.1, max_size_ratio=1.5))
    lock.update([at(300, 200, 1)], SHAPE)
    # same place but half the height, and the right height but far away: neither qualifies
    for _ in range(5):
        d = lock.update([at(300, 90, 4), at(600, 200, 5)], SHAPE)
        assert d.status == "lost" and d.person is None
    assert d.note == "target id 1 not seen for 5 frames"


def test_face_reacquires_after_lost_frames() -> None:
    lock = TargetLock(TargetConfig(lost_frames=2))
    lock.update([at(300, 200, 1)], SHAPE)
    people = [at(100, 150, 4), at(600, 200, 5)]
    lock.update(people, SHAPE)
    lock.update(people, SHAPE)
    d = lock.update(people, SHAPE, {0: 0.35})
    assert (d.track_id, d.status) == (4, "reacquired")


def test_crossing_keeps_the_id_and_flags_ambiguity() -> None:
    lock = TargetLock(TargetConfig(ambiguity_iou=0.3))
    flags = []
    for k in range(21):
        a = at(150 + 17 * k, 240, 1)  # the target walks right
        b = at(490 - 17 * k, 230, 2)  # another person walks left
        d = lock.update([a, b], SHAPE)
        assert d.track_id == 1
        flags.append(d.ambiguous)
    # boxes 80x240 and 76.7x230, centres 340 - 34k apart, b inside a vertically:
    # overlap width ow = 78.33 - |340 - 34k|, inter = 230 ow, union = 36833 - inter;
    # IoU > 0.3 <=> inter > 8500 <=> |340 - 34k| < 41.4 <=> k in 9..11
    assert [k for k, f in enumerate(flags) if f] == [9, 10, 11]
    assert lock.ambiguous_frames == 3


def test_id_jump_is_flagged() -> None:
    lock = TargetLock(TargetConfig(max_jump=0.1))
    lock.update([at(100, 200, 1)], SHAPE)
    d = lock.update([at(500, 200, 1)], SHAPE)
    assert d.ambiguous and d.note == "the target's box jumped (possible id switch)"


def test_untracked_people_are_followed_by_position() -> None:
    lock = TargetLock(TargetConfig(max_jump=0.1))
    lock.update([at(300, 200, None), at(550, 200, None)], SHAPE)
    d = lock.update([at(560, 200, None), at(310, 200, None)], SHAPE)
    assert d.status == "tracking" and d.person is not None and d.person.box_center_px[0] == 310


def test_a_person_vanishing_beside_the_target_is_flagged() -> None:
    lock = TargetLock()
    lock.update([at(300, 240, 1), at(370, 230, 2)], SHAPE)  # touching, IoU below 0.3
    d = lock.update([at(305, 240, 1)], SHAPE)  # person 2 hidden behind the target
    assert d.ambiguous and d.note == "person 2 vanished next to the target (occlusion)"
    assert not lock.update([at(310, 240, 1)], SHAPE).ambiguous


# --- rule 5: the appearance model (identity distances given per person index) ------------


def test_acquire_by_appearance_only() -> None:
    from cbgraph.frontend.config import IdentityConfig

    lock = TargetLock(TargetConfig(select="largest"), IdentityConfig(threshold=0.35))
    people = [at(100, 300, 1), at(400, 150, 2)]
    d = lock.update(people, SHAPE, identity={0: 0.6, 1: 0.2})
    # the model picks person 2 although person 1 is larger
    assert (d.track_id, d.status, d.note) == (2, "acquired", "appearance distance 0.200")
    nobody = TargetLock(TargetConfig(), IdentityConfig(threshold=0.35))
    assert nobody.update(people, SHAPE, identity={0: 0.6, 1: 0.4}).note == (
        "nobody looks like the target"
    )


def test_id_swap_is_undone_and_counted() -> None:
    from cbgraph.frontend.config import IdentityConfig

    lock = TargetLock(TargetConfig(), IdentityConfig(threshold=0.35, margin=0.1))
    lock.update([at(200, 200, 1), at(450, 200, 2)], SHAPE, identity={0: 0.1, 1: 0.7})
    # after a crossing the tracker gave id 1 to the other person: id 2 looks like the target
    d = lock.update([at(210, 200, 1), at(440, 200, 2)], SHAPE, identity={0: 0.7, 1: 0.12})
    assert (d.track_id, d.status, lock.swaps_undone) == (2, "reacquired", 1)
    assert d.note == (
        "id swap undone: track 2 looks like the target (0.120), track 1 does not (0.700)"
    )
    assert lock.update([at(445, 200, 2)], SHAPE, identity={0: 0.1}).status == "tracking"
    # too small a margin: no swap (0.40 - 0.34 < 0.1); still within reject: kept
    d = lock.update([at(445, 200, 2), at(200, 200, 1)], SHAPE, identity={0: 0.40, 1: 0.34})
    assert (d.track_id, d.status, lock.swaps_undone) == (2, "tracking", 1)


def test_a_locked_track_that_does_not_look_like_the_target_is_not_reported() -> None:
    from cbgraph.frontend.config import IdentityConfig

    lock = TargetLock(TargetConfig(lost_frames=5), IdentityConfig(reject=0.5, threshold=0.35))
    lock.update([at(300, 200, 1)], SHAPE, identity={0: 0.1})
    # the target is hidden behind someone the tracker now calls 1
    d = lock.update([at(305, 210, 1)], SHAPE, identity={0: 0.8})
    assert (d.person, d.status, d.frames_lost) == (None, "lost", 1)
    assert d.note == "track 1 no longer looks like the target (appearance distance 0.800)"
    # the target comes out under its old id
    d = lock.update([at(300, 200, 1)], SHAPE, identity={0: 0.15})
    assert (d.track_id, d.status) == (1, "reacquired")


def test_reacquired_by_appearance_never_by_size() -> None:
    from cbgraph.frontend.config import IdentityConfig

    cfg = IdentityConfig(threshold=0.35, learn_below=0.2)
    lock = TargetLock(TargetConfig(lost_frames=2), cfg)
    lock.update([at(300, 200, 1), at(500, 300, 2)], SHAPE, identity={0: 0.1, 1: 0.6})
    # the target leaves; the larger person 2 stays and never becomes the target
    for k in range(1, 6):
        d = lock.update([at(500, 300, 2)], SHAPE, identity={0: 0.6})
        assert (d.person, d.status, d.frames_lost) == (None, "lost", k)
    # the target comes back far away under a new id: a weak match waits for lost_frames
    # (passed already), a strong one is taken at once
    d = lock.update([at(500, 300, 2), at(60, 190, 7)], SHAPE, identity={0: 0.6, 1: 0.3})
    assert (d.track_id, d.status, lock.reacquired_by_appearance) == (7, "reacquired", 1)
    fresh = TargetLock(TargetConfig(lost_frames=10), cfg)
    fresh.update([at(300, 200, 1)], SHAPE, identity={0: 0.1})
    assert fresh.update([at(60, 190, 7)], SHAPE, identity={0: 0.3}).status == "lost"
    assert fresh.update([at(60, 190, 7)], SHAPE, identity={0: 0.15}).status == "reacquired"


def test_banned_ids_are_never_selected_and_face_without_reference_takes_the_largest() -> None:
    lock = TargetLock(TargetConfig(select="face"))
    people = [at(100, 200, 7), at(500, 300, 5)]
    d = lock.update(people, SHAPE, have_reference=False)
    assert (d.track_id, d.note) == (5, "no reference: the largest person, to be captured")
    lock.reset()
    lock.banned_ids.add(5)
    d = lock.update(people, SHAPE, have_reference=False)
    assert d.track_id == 7
    # Everyone present rejected: no target, and the note says why (not "no person").
    lock.reset()
    lock.banned_ids.add(7)
    d = lock.update(people, SHAPE, have_reference=False)
    assert (d.person, d.status) == (None, "none")
    assert d.note == "only rejected people in the frame (2: track ids banned by the operator)"


def test_face_selection_skips_a_banned_track_and_keeps_its_indices() -> None:
    lock = TargetLock(TargetConfig(select="face"))
    lock.banned_ids.add(7)
    people = [at(100, 200, 7), at(300, 200, 8), at(500, 300, 5)]
    # index 0 (banned) matches best; the face distances are indexed into all people
    d = lock.update(people, SHAPE, {0: 0.30, 1: 0.45, 2: 0.50})
    assert (d.track_id, d.note) == (8, "face distance 0.450")
