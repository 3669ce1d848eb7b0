# default.yaml (2026-12-23, `on_tilt: shoulders_standby`) with a shoulder reading kept even
# where a trusted depth stands in, once the person's scale is known to a sigma of 0.05 (half
# its prior, 0.1; `keypoint_check.shoulders_taught_sigma`). What led here: `shoulders.yaml`
# (the shoulders on every tilted frame) had the lowest postures RMSE of the three on-tilt
# settings (39.99 cm on development seeds 0-19, 7-10 m lowest too) and failed the rule only
# on the slight undershoot family (+4.6%), through people lying far away whose shoulder
# reading was calibrated by a scale the run never taught (docs/depth-bias.md). 0.05: a round
# value chosen before its sweep; a taught scale sits at about 0.02.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/shoulders_taught.yaml --seeds 20
extends: default
# default.yaml's own setting since 2026-12-23: this file reruns it.
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
  keypoint_check:
    shoulders_taught_sigma: 0.05
