"""Issue 13: does the target stay the target? The whole front end (YOLO11n-pose, BoT-SORT, the
target lock and its identity) on the scenes of `cbgraph.sample.scenes`, composited from real
people (bus.jpg; zidane.jpg for two men dressed alike; five_people for people seen from
behind), with and without each part.

Per scene and variant: identity accuracy (frames where the target is visible and reported,
over the frames where it is visible), frames where another person is reported as the target,
seconds to re-acquire after each return, id swaps undone, and the identity's share of the
front end's time outside the network.

    PYTHONPATH=. python bench/identity.py                 # writes bench/results/identity.md
    PYTHONPATH=. python bench/identity.py --variants full,no_body

Variants:
- `full`: default.yaml's front end (body appearance, checked every frame);
- `no_body`: `identity.body: false`, track ids and position only (the lock as it was);
- `no_others`: the target's model alone, without the other people's (`identity.others:
  false`);
- `no_periodic`: the body checked only when the lock is unsure (lost, ambiguous, a new track
  id), not every frame (`identity.every_n_frames: 100000`);
- `face_only`: `identity.body: false`, face recognition on (captured from the target);
- `face_and_body`: both.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import os
import platform
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from cbgraph.frontend.config import FrontendConfig  # noqa: E402
from cbgraph.sample.scenes import (  # noqa: E402
    CAMERA,
    FPS,
    SCENES,
    SceneScore,
    make_scene,
    scene_cast,
    scene_people,
    score,
)

K = CAMERA
FIVE_PEOPLE = REPO.parent / "shared" / "data" / "five_people" / "five_people_rgb.png"
VARIANTS = ("full", "no_body", "no_others", "no_periodic", "face_only", "face_and_body")


def variant_config(name: str) -> FrontendConfig:
    base = FrontendConfig()
    ident, face = base.identity, base.face
    if name == "no_body":
        ident = replace(ident, body=False)
    elif name == "no_others":
        ident = replace(ident, others=False)
    elif name == "no_periodic":
        ident = replace(ident, every_n_frames=100_000)
    elif name == "face_only":
        ident, face = replace(ident, body=False), replace(face, enabled=True)
    elif name == "face_and_body":
        face = replace(face, enabled=True)
    elif name != "full":
        raise ValueError(f"unknown variant {name!r}; known: {', '.join(VARIANTS)}")
    return replace(base, identity=ident, face=face)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--output", type=Path, default=REPO / "bench" / "results" / "identity.md")
    args = ap.parse_args(argv)
    os.environ.setdefault("YOLO_OFFLINE", "1")
    from cbgraph.frontend.config import PoseConfig
    from cbgraph.frontend.pose import PoseNetwork
    from cbgraph.frontend.runner import VisionFrontend

    net = PoseNetwork(PoseConfig())
    sprites = scene_people(net.detect, FIVE_PEOPLE if FIVE_PEOPLE.is_file() else None)
    scenes = {
        name: make_scene(name, *scene_cast(sprites, name))
        for name in SCENES
        if name != "from_behind" or "five_people" in sprites
    }

    rows = []
    pooled: dict[str, list[SceneScore]] = {}
    for variant in args.variants.split(","):
        config = variant_config(variant)
        for name, scene in scenes.items():
            fe = VisionFrontend(config, K)
            boxes = []
            other_s = network_s = 0.0
            t0 = time.perf_counter()
            for k, frame in enumerate(scene.frames):
                r = fe.process(round(k * 1e9 / FPS), frame.image, None)
                boxes.append(r.target.person.box_xyxy_px if r.target.person else None)
                other_s += r.other_s
                network_s += r.network_s
            wall = time.perf_counter() - t0
            s = score(scene, boxes)
            pooled.setdefault(variant, []).append(s)
            reacq = ", ".join("never" if math.isinf(t) else f"{t:.2f}" for t in s.reacquire_s)
            rows.append(
                f"| {variant} | {name} | {100 * s.accuracy:.1f} ({s.right_frames}/"
                f"{s.expected_frames}) | {s.wrong_frames} | {reacq or '-'} | "
                f"{fe.lock.swaps_undone} | {fe.lock.reacquired_by_appearance} | "
                f"{other_s / max(network_s, 1e-9):.3f} |"
            )
            print(rows[-1], f"({wall:.1f} s)", flush=True)
    summary = []
    for variant, scores in pooled.items():
        right = sum(s.right_frames for s in scores)
        expected = sum(s.expected_frames for s in scores)
        wrong = sum(s.wrong_frames for s in scores)
        times = [t for s in scores for t in s.reacquire_s]
        worst = max(times) if times else math.nan
        worst_scene = 100 * min(s.accuracy for s in scores)
        summary.append(
            f"| {variant} | {100 * right / expected:.1f} | {worst_scene:.1f} "
            f"| {wrong} | {'never' if math.isinf(worst) else f'{worst:.2f}'} |"
        )
    command = "PYTHONPATH=. python bench/identity.py " + shlex.join(argv or sys.argv[1:])
    text = "\n".join(
        [
            "# Target identity on composited real people (issue 13)",
            "",
            f"`{command.strip()}` ({dt.date.today()}, {platform.machine()}, "
            f"{os.cpu_count()} CPUs; scenes at {FPS:.0f} frames/s: `cbgraph.sample.scenes`).",
            "Targets: identity right on >= 98% of the frames where the target is visible "
            "(at least 60% of it), no frame with another person reported as the target, "
            "re-acquired within 1 s of each return.",
            "",
            "| variant | accuracy, pooled % | worst scene % | frames with another person | "
            "worst re-acquisition s |",
            "|---|---|---|---|---|",
            *summary,
            "",
            "Per scene (identity time: the front end's time outside the network, which holds "
            "the identity checks, as a share of the network's):",
            "",
            "| variant | scene | accuracy % | frames with another person | re-acquired after s "
            "| swaps undone | re-acquired by appearance | non-network / network time |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
