# default.yaml (2026-12-23) with a prior of 0.1 m on the depth's lasting error at a side of
# the image (`depth_noise.edge_prior_m`, weighing as `edge_learn_s` = 1 s of readings there)
# instead of 0 m. What led here (a one-off diagnostic on development seeds 10-15, lateral):
# at 2-4 m the NEES is 1.7-2.3 in every family, the unbiased ones included; a person near a
# side reads +-13 cm off at a 3-4 cm sigma, and a keypoint sigma of about 12 cm at 2.5 m
# cannot show that to the fit, which stays near its prior of 0. 0.1 m: a round value, half
# of what the keypoint's sigma at 2.5 m can still move either way. Written before its sweep.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/edge_prior01.yaml --seeds 20
extends: default
# default.yaml's own setting since 2026-12-23; with on_tilt pinned, the default as measured.
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
    edge_prior_m: 0.1
  keypoint_check:
    on_tilt: shoulders_unless_depth   # as measured: before default.yaml's shoulders_standby
    shoulders_taught_sigma: 0.0       # as measured: before default.yaml's 0.05
