"""Identity scenes: real people cut from real photos (ultralytics' `bus.jpg` and
`zidane.jpg`, and `../shared/data/five_people` for people seen from behind), composited
into moving sequences at 15 frames per second, with the truth of where the target is.

Scenes (`SCENES`):
- `crossing_front` / `crossing_behind`: the target and another person walk across each
  other, the other passing in front of / behind the target;
- `occluded_1s` / `occluded_3s`: a pillar slides over the standing target and hides it
  for 1 s / 3 s (BoT-SORT keeps a lost track 30 frames: 2 s here), another person stands by;
- `leave_5s`: the target walks out of the left edge, stays away 5 s and comes back from
  the right edge, past where the other person stands;
- `from_behind`: two people of `five_people` (seen from behind, no face) cross;
- `lookalikes`: zidane.jpg's two men, both in dark suits, cross, the other in front.

A person is drawn as the rectangle cut around them in the photo (the detected box, narrowed
to their confident keypoints and a third of that width on each side, so that an arm
stretched across the photo does not bring a neighbour along); the truth is that
rectangle on the canvas and the fraction of it that is visible (in the frame, not covered
by what is drawn after it). `score` compares a front end's per-frame target box with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.frontend.measurement import PersonObservation
from cbgraph.frontend.target import iou

__all__ = [
    "CAMERA",
    "FPS",
    "SCENES",
    "Scene",
    "SceneFrame",
    "SceneScore",
    "Sprite",
    "make_scene",
    "person_crop",
    "scene_cast",
    "scene_people",
    "score",
    "sprites_from_photo",
]

FPS = 15.0
WIDTH, HEIGHT = 640, 480
# The colour camera the scenes are seen with (pixels): what a front end over them is built for.
CAMERA = CameraIntrinsics(WIDTH, HEIGHT, 500.0, 500.0, WIDTH / 2, HEIGHT / 2)
FLOOR_Y = 450
VISIBLE_FRACTION = 0.6  # a target less visible than this is not expected to be found
SCENES = (
    "crossing_front",
    "crossing_behind",
    "occluded_1s",
    "occluded_3s",
    "leave_5s",
    "from_behind",
    "lookalikes",
)

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class Sprite:
    """A person's rectangle cut from a photo (BGR)."""

    image: NDArray[np.uint8]
    source: str


@dataclass(frozen=True)
class SceneFrame:
    """One composited frame: the image, the target's rectangle (None when it is not in the
    frame at all), the fraction of it that can be seen, and the other people's rectangles."""

    image: NDArray[np.uint8]
    target_box: Box | None
    target_visible: float
    other_boxes: tuple[Box, ...]

    @property
    def target_expected(self) -> bool:
        return self.target_box is not None and self.target_visible >= VISIBLE_FRACTION


@dataclass(frozen=True)
class Scene:
    name: str
    frames: tuple[SceneFrame, ...]
    returns: tuple[int, ...]  # frames where the target becomes expected again after a gap

    @property
    def fps(self) -> float:
        return FPS


def person_crop(person: PersonObservation) -> Box:
    """The rectangle to cut around a detected person: its box, narrowed to the x extent of
    its confident head, shoulder and hip keypoints and a third of that each side."""
    x0, y0, x1, y1 = person.box_xyxy_px
    keep = [i for i in (*range(7), 11, 12) if person.keypoint_conf[i] >= 0.5]
    if len(keep) >= 2:
        xs = person.keypoints_xy_px[keep, 0]
        lo, hi = float(xs.min()), float(xs.max())
        margin = (hi - lo) / 3
        x0, x1 = max(x0, lo - margin), min(x1, hi + margin)
    return (x0, y0, x1, y1)


def sprites_from_photo(
    image_bgr: NDArray[np.uint8], people: Sequence[PersonObservation], source: str
) -> list[Sprite]:
    """The people of a photo as sprites (`person_crop`), left to right."""
    out = []
    for x0, y0, x1, y1 in sorted((person_crop(p) for p in people), key=lambda b: b[0]):
        h, w = image_bgr.shape[:2]
        c0, r0 = max(0, math.floor(x0)), max(0, math.floor(y0))
        c1, r1 = min(w, math.ceil(x1)), min(h, math.ceil(y1))
        out.append(Sprite(np.ascontiguousarray(image_bgr[r0:r1, c0:c1]), source))
    return out


def _scaled(sprite: Sprite, height_px: int) -> NDArray[np.uint8]:
    import cv2

    s = height_px / sprite.image.shape[0]
    interpolation = cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR
    return np.asarray(
        cv2.resize(sprite.image, None, fx=s, fy=s, interpolation=interpolation), dtype=np.uint8
    )


def _background(seed: int) -> NDArray[np.uint8]:
    import cv2

    rng = np.random.default_rng(seed)
    noise = rng.integers(70, 170, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    return np.asarray(cv2.GaussianBlur(noise, (0, 0), 5), dtype=np.uint8)


def _paste(canvas: NDArray[np.uint8], img: NDArray[np.uint8], cx: float) -> Box:
    """Paste `img` with its bottom on the floor, centred at `cx`; its full rectangle."""
    h, w = img.shape[:2]
    left = round(cx - w / 2)
    top = FLOOR_Y - h
    c0, c1 = max(0, left), min(WIDTH, left + w)
    if c1 > c0:
        canvas[top : top + h, c0:c1] = img[:, c0 - left : c1 - left]
    return (float(left), float(top), float(left + w), float(top + h))


def _visible(box: Box, covers: Sequence[Box]) -> float:
    """The fraction of `box` inside the canvas and under none of `covers`."""
    x0, y0, x1, y1 = (round(v) for v in box)
    area = (x1 - x0) * (y1 - y0)
    if area <= 0:
        return 0.0
    mask = np.zeros((HEIGHT, WIDTH), dtype=bool)
    mask[max(0, y0) : max(0, y1), max(0, x0) : max(0, x1)] = True
    for c in covers:
        a0, b0, a1, b1 = (round(v) for v in c)
        mask[max(0, b0) : max(0, b1), max(0, a0) : max(0, a1)] = False
    return float(mask.sum()) / area


def _frame(
    background: NDArray[np.uint8],
    layers: Sequence[tuple[str, NDArray[np.uint8] | None, float]],
) -> SceneFrame:
    """Draw `layers` back to front: (`target` | `other` | `pillar`, image or None, cx)."""
    canvas = background.copy()
    drawn: list[tuple[str, Box]] = []
    for kind, img, cx in layers:
        if img is None:
            continue
        drawn.append((kind, _paste(canvas, img, cx)))
    target = next(((i, b) for i, (k, b) in enumerate(drawn) if k == "target"), None)
    others = tuple(b for k, b in drawn if k == "other")
    if target is None:
        return SceneFrame(canvas, None, 0.0, others)
    i, box = target
    visible = _visible(box, [b for _, b in drawn[i + 1 :]])
    in_frame = box[2] > 0 and box[0] < WIDTH
    return SceneFrame(canvas, box if in_frame else None, visible if in_frame else 0.0, others)


def _pillar(height: int, width: int) -> NDArray[np.uint8]:
    pillar = np.full((height, width, 3), 95, dtype=np.uint8)
    pillar[:, ::8] = 60  # some texture: not a person
    return pillar


def make_scene(name: str, target: Sprite, other: Sprite, *, seed: int = 0) -> Scene:
    """The scene `name` (see `SCENES`) with `target` and `other` as its people."""
    bg = _background(seed)
    a = _scaled(target, 300)
    b = _scaled(other, 285)
    frames: list[SceneFrame] = []
    if name in ("crossing_front", "crossing_behind", "from_behind", "lookalikes"):
        n = 50
        for k in range(n):
            ax = 110 + 420 * min(k, 40) / 40
            bx = 530 - 420 * min(k, 40) / 40
            order: list[tuple[str, NDArray[np.uint8] | None, float]] = [
                ("target", a, ax),
                ("other", b, bx),
            ]
            if name == "crossing_behind":
                order.reverse()
            frames.append(_frame(bg, order))
    elif name in ("occluded_1s", "occluded_3s"):
        hidden = round(FPS * (1 if name == "occluded_1s" else 3))
        pillar = _pillar(FLOOR_Y - 60, 200)
        before, slide, after = 15, 6, 20
        ax, bx = 220.0, 470.0
        total = before + slide + hidden + slide + after
        for k in range(total):
            # the pillar comes in from the left edge, covers the target, and leaves again
            if k < before:
                px = -150.0
            elif k < before + slide:
                px = -150 + (ax + 150) * (k - before + 1) / slide
            elif k < before + slide + hidden:
                px = ax
            elif k < before + 2 * slide + hidden:
                px = ax - (ax + 150) * (k - before - slide - hidden + 1) / slide
            else:
                px = -150.0
            frames.append(_frame(bg, [("other", b, bx), ("target", a, ax), ("pillar", pillar, px)]))
    elif name == "leave_5s":
        bx = 330.0
        walk, away = 12, round(5 * FPS)
        for k in range(15 + walk + away + walk + 20):
            if k < 15:
                at: float | None = 160.0
            elif k < 15 + walk:
                at = 160 - 320 * (k - 14) / walk  # out of the left edge
            elif k < 15 + walk + away:
                at = None
            elif k < 15 + 2 * walk + away:
                at = 800 - 320 * (k - 14 - walk - away) / walk  # in from the right edge
            else:
                at = 480.0
            layers: list[tuple[str, NDArray[np.uint8] | None, float]] = [("other", b, bx)]
            if at is not None:
                layers.append(("target", a, at))
            frames.append(_frame(bg, layers))
    else:
        raise ValueError(f"unknown scene {name!r}; known scenes: {', '.join(SCENES)}")
    returns = tuple(
        k
        for k in range(1, len(frames))
        if frames[k].target_expected
        and not frames[k - 1].target_expected
        and any(not f.target_expected for f in frames[max(0, k - 8) : k])
        and sum(not f.target_expected for f in frames[:k]) >= round(0.5 * FPS)
    )
    return Scene(name, tuple(frames), returns)


def _is_box(reported: Box, truth: Box, others: Sequence[Box]) -> bool:
    """`reported` is the person drawn in `truth`: its centre inside it, and it overlaps
    `truth` more than any other person's rectangle."""
    cx, cy = (reported[0] + reported[2]) / 2, (reported[1] + reported[3]) / 2
    inside = truth[0] <= cx <= truth[2] and truth[1] <= cy <= truth[3]
    mine = iou(reported, truth)
    return inside and all(mine > iou(reported, o) for o in others)


@dataclass(frozen=True)
class SceneScore:
    """How a front end kept the target in a scene.

    accuracy: the fraction of the frames where the target is expected (visible at least
        `VISIBLE_FRACTION`) on which the reported target is the target.
    wrong_frames: frames on which another person was reported as the target.
    reacquire_s: per return after a gap, seconds until the target is reported again
        (inf: never).
    """

    name: str
    expected_frames: int
    right_frames: int
    wrong_frames: int
    reacquire_s: tuple[float, ...]

    @property
    def accuracy(self) -> float:
        return self.right_frames / self.expected_frames if self.expected_frames else 1.0


def score(scene: Scene, reported: Sequence[Box | None]) -> SceneScore:
    """Score a front end's target box per frame (None: no target) against the truth."""
    if len(reported) != len(scene.frames):
        raise ValueError(f"{len(reported)} reported boxes for {len(scene.frames)} frames")
    right = wrong = expected = 0
    good: list[bool] = []
    for f, r in zip(scene.frames, reported, strict=True):
        is_target = (
            r is not None and f.target_box is not None and _is_box(r, f.target_box, f.other_boxes)
        )
        is_other = (
            r is not None
            and not is_target
            and any(
                _is_box(
                    r, o, [b for b in (f.target_box, *f.other_boxes) if b is not None and b != o]
                )
                for o in f.other_boxes
            )
        )
        good.append(is_target)
        if f.target_expected:
            expected += 1
            right += is_target
        wrong += is_other
    times = []
    for k in scene.returns:
        after = [j for j in range(k, len(good)) if good[j]]
        times.append((after[0] - k) / FPS if after else math.inf)
    return SceneScore(scene.name, expected, right, wrong, tuple(times))


def scene_people(
    detect: Callable[[NDArray[np.uint8]], Sequence[PersonObservation]],
    five_people_rgb: Path | None,
) -> dict[str, list[Sprite]]:
    """The sprites of each photo, left to right: `bus` (the people whose shoulders and hips
    are all seen), `zidane` (both men), from ultralytics' assets, and `five_people` (when
    its image is given, the people whose shoulders and hips are all seen), their people
    found by `detect` (image -> people)."""
    import importlib.resources

    from cbgraph.frontend.pose import read_color

    def whole(people: Sequence[PersonObservation]) -> list[PersonObservation]:
        return [p for p in people if p.keypoint_conf[[5, 6, 11, 12]].min() > 0.8]

    out: dict[str, list[Sprite]] = {}
    assets = importlib.resources.files("ultralytics") / "assets"
    bus = read_color(Path(str(assets / "bus.jpg")))
    out["bus"] = sprites_from_photo(bus, whole(detect(bus)), "bus")
    zidane = read_color(Path(str(assets / "zidane.jpg")))
    out["zidane"] = sprites_from_photo(
        zidane, [p for p in detect(zidane) if p.score >= 0.5], "zidane"
    )
    if five_people_rgb is not None:
        img = read_color(five_people_rgb)
        out["five_people"] = sprites_from_photo(img, whole(detect(img)), "five_people")
    return out


def scene_cast(sprites: dict[str, list[Sprite]], name: str) -> tuple[Sprite, Sprite]:
    """(target, other) of scene `name`: bus.jpg's first two people; five_people's second
    and fourth from the left for `from_behind`; zidane.jpg's left and right man for
    `lookalikes`."""
    if name == "from_behind":
        return sprites["five_people"][1], sprites["five_people"][3]
    if name == "lookalikes":
        return sprites["zidane"][0], sprites["zidane"][1]
    return sprites["bus"][0], sprites["bus"][1]
