# default.yaml as it was before the keypoint check's depth history grew to 12 readings
# (2026-12-22): 6 readings. The comparisons measured against that default build on this
# file, so that their documented numbers rerun as measured; the development sweep's
# default.yaml row before the change:
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/history6.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
    edge_prior_m: 0.0   # as measured: before default.yaml's 0.1 (2026-12-23)
  keypoint_check:
    on_tilt: drop   # as measured: before default.yaml's shoulders (2026-12-23)
    history: 6
