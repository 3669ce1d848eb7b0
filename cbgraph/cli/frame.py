"""`cbgraph frame`: the front end on one colour/depth pair, every person reported."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from cbgraph.cli.options import add_config_option

# What OpenCV's imwrite can write (it picks the format by the extension).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "frame",
        help="run the vision front end on one colour/depth pair",
        description="Detect people with YOLO11-pose in C.png, build each S-H line, sample the "
        "aligned depth D.png along it and print, per person: box, the four S-H keypoints "
        "with confidences, sh_px, keypoint_m of each monocular model, depth_m, its sigma and "
        "the valid sample count.",
    )
    p.add_argument("--color", type=Path, required=True, help="colour image (PNG/JPEG)")
    p.add_argument("--depth", type=Path, default=None, help="16-bit depth PNG aligned to colour")
    for name in ("fx", "fy", "cx", "cy"):
        p.add_argument(f"--{name}", type=float, required=True, help=f"colour intrinsics {name}, px")
    p.add_argument(
        "--depth-scale", type=float, default=0.001, help="metres per depth unit (0.001: mm)"
    )
    add_config_option(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--annotate", type=Path, default=None, help="write the S-H lines on colour | depth here"
    )
    p.set_defaults(func=run)


def _person_record(i: int, a: Any) -> dict[str, Any]:
    from cbgraph.frontend.shline import KEYPOINT_NAMES, SH_KEYPOINTS

    p = a.person
    rec: dict[str, Any] = {
        "index": i,
        "track_id": p.track_id,
        "box_xyxy_px": [round(v, 1) for v in p.box_xyxy_px],
        "score": round(p.score, 3),
        "keypoints": {
            KEYPOINT_NAMES[k].replace(" ", "_"): {
                "xy_px": [round(float(v), 1) for v in p.keypoints_xy_px[k]],
                "confidence": round(float(p.keypoint_conf[k]), 3),
            }
            for k in SH_KEYPOINTS
        },
        "sh_px": round(a.line.sh_px, 2) if a.line else None,
        "sh_line_partial": a.line.partial if a.line else None,
        "sh_line_missing": a.line_missing.detail if a.line_missing else None,
        "keypoint_m": {
            m.model: (round(m.distance_m, 3) if m.distance_m is not None else None)
            for m in a.all_monocular
        },
        "keypoint_sigma_m": {
            m.model: (round(m.sigma_m, 3) if m.sigma_m is not None else None)
            for m in a.all_monocular
        },
        "keypoint_reason": {m.model: m.reason for m in a.all_monocular if m.reason},
        "depth_m": round(a.depth_m, 3) if a.depth_m is not None else None,
        "depth_sigma_m": round(a.depth_sigma_m, 4) if a.depth_sigma_m is not None else None,
        "depth_valid_count": a.samples.n_valid if a.samples is not None else 0,
        "depth_samples": a.samples.n_total if a.samples is not None else 0,
        "depth_reason": a.depth_reason,
    }
    return rec


def _text(rec: dict[str, Any], statistic: str) -> str:
    lines = [
        f"person {rec['index']}: track {rec['track_id'] if rec['track_id'] is not None else '-'}, "
        f"box {rec['box_xyxy_px']}, score {rec['score']}"
    ]
    for name, kp in rec["keypoints"].items():
        lines.append(f"  {name:15s} {kp['xy_px']}  conf {kp['confidence']}")
    if rec["sh_px"] is None:
        lines.append(f"  no S-H line: {rec['sh_line_missing']}")
        return "\n".join(lines)
    lines.append(
        f"  sh_px {rec['sh_px']}" + (" (partial: one side)" if rec["sh_line_partial"] else "")
    )
    for model, d in rec["keypoint_m"].items():
        if d is None:
            lines.append(f"  keypoint_m[{model}] -: {rec['keypoint_reason'].get(model)}")
        else:
            lines.append(f"  keypoint_m[{model}] {d} m (sigma {rec['keypoint_sigma_m'][model]} m)")
    if rec["depth_m"] is None:
        lines.append(f"  depth_m -: {rec['depth_reason']}")
    else:
        lines.append(
            f"  depth_m ({statistic}) {rec['depth_m']} m, sigma {rec['depth_sigma_m']} m, "
            f"{rec['depth_valid_count']}/{rec['depth_samples']} valid samples"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import os

    os.environ.setdefault("YOLO_OFFLINE", "1")

    from cbgraph.camera import CameraIntrinsics
    from cbgraph.config import load_config
    from cbgraph.errors import InputError
    from cbgraph.frontend.annotate import annotate
    from cbgraph.frontend.measurement import MeasurementBuilder, check_depth_matches, depth_from_png
    from cbgraph.frontend.pose import PoseNetwork, read_color, read_depth
    from cbgraph.io.json_files import json_text

    if args.annotate is not None and args.annotate.suffix.lower() not in IMAGE_SUFFIXES:
        raise InputError(
            f"--annotate {args.annotate}: the file needs an image extension "
            f"({', '.join(IMAGE_SUFFIXES)}) to say its format"
        )
    config = load_config(args.config)
    color = read_color(args.color)
    h, w = color.shape[:2]
    intrinsics = CameraIntrinsics(w, h, args.fx, args.fy, args.cx, args.cy)
    depth_m = None
    if args.depth is not None:
        depth_m = depth_from_png(read_depth(args.depth), args.depth_scale)
        check_depth_matches(depth_m.shape, (h, w))
    net = PoseNetwork(config.frontend.pose)
    people = net.detect(color)
    builder = MeasurementBuilder(config.frontend, intrinsics, config.estimator.depth_noise)
    analyses = [builder.analyse(p, depth_m, all_models=True) for p in people]
    records = [_person_record(i, a) for i, a in enumerate(analyses)]
    statistic = config.frontend.depth.statistic
    if args.json:
        print(
            json_text({"image": str(args.color), "people": records, "depth_statistic": statistic}),
            end="",
        )
    else:
        print(f"{args.color}: {len(records)} person(s); depth statistic {statistic}")
        for rec in records:
            print(_text(rec, statistic))
    if args.annotate is not None:
        import cv2

        image = annotate(color, depth_m, analyses, config.frontend.depth.max_m)
        args.annotate.parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(args.annotate), image):
            raise OSError(f"cannot write {args.annotate}")
        print(f"annotated image: {args.annotate}", file=sys.stderr)
    return 0
