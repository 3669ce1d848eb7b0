# default.yaml (2026-12-23) with the overshoot's prior at 0.2 m per metre past 4 m over a
# 0.1 floor, as overshoot_prior02_floor01.yaml, but the prior weighing as 0.25 s of readings
# instead of 1 s (`overshoot_learn_s`): each frame's evidence is weighed by its information
# on the overshoot, so where the scale is taught the readings overrule the wide prior four
# times sooner, and where it is not (a person never within 4 m) the prior stands. Written
# before its sweep ran.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_prior02_floor01_fast.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
    edge_prior_m: 0.0   # as measured: before default.yaml's 0.1 (2026-12-23)
    overshoot_sigma_per_m: 0.2
    overshoot_learn_floor: fixed
    overshoot_learn_floor_per_m: 0.1
    overshoot_learn_s: 0.25
  keypoint_check:
    on_tilt: shoulders_unless_depth   # as measured: before default.yaml's shoulders_standby
    shoulders_taught_sigma: 0.0       # as measured: before default.yaml's 0.05
