# default.yaml with the depth history of the keypoint check twice as long (12 valid
# readings, 0.4 s at 30 Hz, against 6): a reflection vouches for itself only once it has
# lasted longer than half the history, and the simulation's reflections last 0.2 s on
# average, so with 6 a typical one becomes the history after 4 frames and the check then
# drops the good keypoint (what led here: on follow seed 3, walking at 3.1-3.6 s, the
# estimate followed a 0.4 s reflection 0.8 m long while the keypoint disagreed; 0.4 s is
# longer than half of 12 readings too, and that run is unchanged).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/history12.yaml --seeds 20
extends: default
# default.yaml's setting since 2026-12-22; with on_tilt: drop, the default of that day.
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
    history: 12
