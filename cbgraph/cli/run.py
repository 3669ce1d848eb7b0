"""`cbgraph run`: the whole pipeline over a recorded bag (ROS 1 or ROS 2)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cbgraph.cli.options import add_config_option, add_confirm_option

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "run",
        help="run front end + estimator over a recorded bag",
        description="Read colour, aligned depth and camera_info from BAG (a ROS 2 bag directory "
        "or a ROS 1 .bag), run the front end and the estimator, and write into DIR: "
        "measurements.csv, estimates_<kind>.csv, frames.csv, bag_<kind>/ (ROS 2 bag of the "
        "estimates), summary.json and, with ground truth, table.md and plot.png.",
    )
    add_config_option(p)
    p.add_argument("--input", type=Path, required=True, metavar="BAG", help="input bag")
    p.add_argument("--output", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--estimator",
        action="append",
        default=None,
        metavar="KIND",
        help="override estimator.kind (ekf, smoother); repeat to run several on the same frames",
    )
    p.add_argument(
        "--ground-truth",
        type=Path,
        default=None,
        metavar="CSV",
        help="ground truth CSV t_ns,distance_m (default: the pose topics in the bag)",
    )
    p.add_argument("--max-frames", type=int, default=None, help="stop after N frames")
    p.add_argument(
        "--bag-storage",
        choices=("mcap", "sqlite3"),
        default="mcap",
        help="storage of the output bag (default mcap)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_confirm_option(p)
    p.add_argument(
        "--strict",
        action="store_true",
        help="stop at the first frame that cannot be decoded (default: count it, go on)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import os

    from cbgraph.cli.options import with_confirm
    from cbgraph.config import load_config, with_estimator
    from cbgraph.pipeline.offline import run_offline

    os.environ.setdefault("YOLO_OFFLINE", "1")
    config = with_confirm(load_config(args.config), args.confirm)
    kinds = args.estimator or [config.estimator.kind]
    for kind in kinds:
        with_estimator(config, kind)  # validates the name against the registry
    result = run_offline(
        config,
        args.input,
        args.output,
        kinds=kinds,
        ground_truth_csv=args.ground_truth,
        max_frames=args.max_frames,
        progress=not args.no_progress,
        bag_storage=args.bag_storage,
        strict=args.strict,
    )
    print_result(result)
    return 0


def print_result(result) -> None:  # type: ignore[no-untyped-def]
    """The counts, warnings and table of a run, as `cbgraph run` and `cbgraph demo` print them."""
    c = result.counts
    print(
        f"frames read {c.get('frames_read', 0)}, processed {c.get('processed', 0)}, "
        f"unpaired colour {c.get('unpaired_color', 0)} / depth {c.get('unpaired_depth', 0)}, "
        f"without person {c.get('without_person', 0)}, no S-H line {c.get('no_sh_line', 0)}, "
        f"no ground truth {c.get('no_ground_truth', 0)}"
    )
    for kind, e in c.get("estimators", {}).items():
        print(
            f"  {kind}: depth used {e['depth_used']}, gated {e['depth_gated']}, "
            f"keypoint used {e['keypoint_used']}"
        )
    identity = c.get("identity")
    if identity and identity.get("events"):
        events = ", ".join(
            f"{e['kind']} at frame {e['frame']} ({e['how']}, track {e['track_id']})"
            for e in identity["events"]
        )
        print(
            f"target identity: {identity['state']} ({events}); swaps undone "
            f"{identity['swaps_undone']}, re-acquired by appearance "
            f"{identity['reacquired_by_appearance']}"
        )
    for line in result.warnings:
        print(f"warning: {line}")
    if result.table:
        print(result.table_markdown())
    print(f"outputs in {result.outputs.directory} ({json.dumps(str(result.outputs.summary_json))})")
