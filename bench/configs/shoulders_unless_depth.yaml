# bench/configs/shoulders.yaml with the shoulders standing in only on a frame without a depth
# reading its history vouches for (`keypoint_check.on_tilt: shoulders_unless_depth`). Written
# after shoulders.yaml's sweep had been read: it cost the `undershoot` family 4.6% (12.12 ->
# 12.68 cm), lying people whose depth was good and whose shoulder reading, calibrated by a
# scale not yet taught, pulled the estimate (development seeds 13, 16, 18: persons x1.05-1.11).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/shoulders_unless_depth.yaml --seeds 20
extends: default
# default.yaml's on_tilt since 2026-12-23; with edge_prior_m 0, the default as measured.
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
    edge_prior_m: 0.0   # as measured: before default.yaml's 0.1 (2026-12-23)
  keypoint_check:
    on_tilt: shoulders_unless_depth
    shoulders_taught_sigma: 0.0   # as measured: before default.yaml's 0.05
