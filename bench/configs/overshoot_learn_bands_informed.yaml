# overshoot_learn_bands.yaml with each frame weighed by its information on the overshoot
# (depth_noise.overshoot_learn_weights: information): a keypoint whose scale is not well
# taught can hide or mimic an overshoot, so such frames count little and the prior stands
# (docs/depth-bias.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_learn_bands_informed.yaml
extends: overshoot_learn_bands.yaml
estimator:
  depth_noise:
    overshoot_learn_weights: information
