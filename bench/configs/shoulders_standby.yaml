# default.yaml (2026-12-23) with the shoulder reading standing by a trusted depth reading
# (`keypoint_check.on_tilt: shoulders_standby`): a tilted frame with a depth its history
# vouches for still drops the tilted keypoint, but where the estimator's gate then rejects
# that depth, the shoulder reading takes its place. What led here (a one-off diagnostic of
# the closed loop, outdoor_postures seed 3 of bench/follow.py's table): a person lying at 5 m,
# a second surface at 4.4 m that the history vouched for for 3 frames, taken; the smoother's
# rate went to -2.5 m/s, the gate then rejected 13 good depth readings in a row while the
# keypoint was dropped for the tilt, so the estimate coasted to 3.94 m (truth 5.1 m) and
# the drone backed off at 2.1 m/s. With `shoulders_unless_depth` a frame whose only depth is
# gated has no reading at all. Written before its sweep.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/shoulders_standby.yaml --seeds 20
extends: default
# default.yaml's on_tilt since 2026-12-23; with shoulders_taught_sigma 0, the default as measured.
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
  keypoint_check:
    on_tilt: shoulders_standby
    shoulders_taught_sigma: 0.0   # as measured: before default.yaml's 0.05
