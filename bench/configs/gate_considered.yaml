# default.yaml (2026-12-24) with the gate judging a depth reading by the innovation variance
# the consider analysis promises (gate.variance: considered) instead of the estimator's own
# H P H^T + R, whose R counts the overshoot and the wavy error as if new each frame
# (docs/depth-bias.md, "A gate that judges by the promised variance").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/gate_considered.yaml --seeds 20
extends: default
estimator:
  gate:
    variance: considered
