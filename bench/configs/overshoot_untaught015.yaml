# default.yaml (2026-12-23) with the overshoot carried in the reported variance at a sigma
# of at least 0.15 m per metre past the start while the person's scale is not yet taught
# (its sigma above 0.05): an uncalibrated keypoint cannot show the overshoot, so the 0.1
# prior then speaks for cameras it has not seen (docs/depth-bias.md, "A wide overshoot in
# the variance until the scale is taught"). The estimate is unchanged.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_untaught015.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.15
    overshoot_taught_scale_sigma: 0.05
