#!/usr/bin/env bash
# Install cbgraph with every extra and run the test suite (the README's test command).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh test
export YOLO_OFFLINE=1 MPLBACKEND=Agg
python -m pytest -q "$@"
