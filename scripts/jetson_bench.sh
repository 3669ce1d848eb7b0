#!/usr/bin/env bash
# On a Jetson (JetPack 6, cbgraph installed as docs/jetson.md says): build the TensorRT FP16
# engine of the packaged YOLO11n-pose on this device, then run the online benchmark with it
# (the sample recording through the whole loop, and the bare engine on the same frames).
# Figures: bench/results/online_cuda.json and .md, with the GPU's name.
#   bash scripts/jetson_bench.sh [MODEL_DIR]      (default MODEL_DIR: models/)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-models}"
export YOLO_OFFLINE=1
cbgraph export --format engine --half --imgsz 640 --device 0 --output "$out"
engine="$(realpath "$out")/yolo11n-pose.engine"
cfg="$(mktemp --suffix=.yaml)"
trap 'rm -f "$cfg"' EXIT
printf 'extends: jetson\nfrontend:\n  pose:\n    weights: %s\n' "$engine" >"$cfg"
PYTHONPATH=. python bench/online.py --device cuda --only loop --config "$cfg"
echo "engine: $engine; figures: bench/results/online_cuda.md"
