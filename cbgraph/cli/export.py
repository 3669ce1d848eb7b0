"""`cbgraph export`: the pose model (or any YOLO `.pt`) for OpenVINO, ONNX Runtime or
TensorRT, as a model `frontend.pose.weights` and `detector_weights` accept."""

from __future__ import annotations

import argparse
from pathlib import Path

from cbgraph.frontend.backends import EXPORT_FORMATS

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "export",
        help="export the pose model for OpenVINO, ONNX Runtime or TensorRT",
        description="Export a YOLO .pt (default: the packaged yolo11n-pose.pt) with "
        "ultralytics' exporter into DIR, and print the path to configure as "
        'frontend.pose.weights. openvino and onnx need `pip install "cbgraph[export]"`; '
        "engine needs TensorRT and a CUDA GPU (docs/jetson.md).",
    )
    p.add_argument("--weights", type=Path, default=None, metavar="W", help="a .pt checkpoint")
    p.add_argument("--format", choices=EXPORT_FORMATS, required=True)
    p.add_argument("--imgsz", type=int, default=640, metavar="N", help="input size (640)")
    p.add_argument("--half", action="store_true", help="FP16 weights")
    p.add_argument("--int8", action="store_true", help="INT8 quantisation (needs nncf/TRT)")
    p.add_argument("--device", default=None, help="cpu, or 0 for the GPU (engine: 0)")
    p.add_argument("--task", choices=("pose", "detect"), default="pose")
    p.add_argument(
        "--static",
        action="store_true",
        help="fixed imgsz x imgsz input (default for engine; openvino and onnx export a "
        "dynamic input that sees the same letterboxed frame as torch)",
    )
    p.add_argument("--output", type=Path, required=True, metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cbgraph.frontend.backends import export_model
    from cbgraph.frontend.pose import resolve_weights

    weights = resolve_weights(args.weights)
    device = args.device if args.device is not None else ("0" if args.format == "engine" else "cpu")
    out = export_model(
        weights,
        args.format,
        args.output,
        imgsz=args.imgsz,
        half=args.half,
        int8=args.int8,
        device=device,
        task=args.task,
        dynamic=False if args.static else None,
    )
    print(f"{weights} -> {out}")
    print(f"use it with: frontend.pose.weights: {out.resolve()} (imgsz {args.imgsz})")
    return 0
