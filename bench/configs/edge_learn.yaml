# default.yaml (before 2026-12-22's edge) with the depth's lasting error near the image's sides learnt from its
# disagreement with the calibrated keypoint (depth_noise.edge_band_fraction,
# estimators/edge.py): within 10% of the width of either side, the prior 0 m counting as
# 1 s of readings at a side. The band is a round share written before the sweep, not the
# simulation's (docs/variance.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/edge_learn.yaml
extends: history6.yaml
# default.yaml's setting since 2026-12-22; this file reruns it with the 6-reading history.
estimator:
  depth_noise:
    edge_band_fraction: 0.1
    edge_learn_s: 1.0
