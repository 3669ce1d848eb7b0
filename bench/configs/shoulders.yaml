# default.yaml with a torso tilted towards the camera read from its shoulder width instead of
# dropped (`keypoint_check.on_tilt: shoulders`, estimators/shoulders.py): the person's own
# shoulder width over S-H length, learnt while upright, turns the shoulders into an S-H length.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/shoulders.yaml --seeds 20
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
    on_tilt: shoulders
