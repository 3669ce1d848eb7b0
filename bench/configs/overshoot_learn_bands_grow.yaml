# overshoot_learn_bands_informed.yaml with no band's sigma below a nearer band's fit
# (depth_noise.overshoot_learn_bands_grow): the overshoot per metre grows with range, so a
# band the person has not yet reached starts from what the nearer ones have seen
# (docs/depth-bias.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_learn_bands_grow.yaml
extends: overshoot_learn_bands_informed.yaml
estimator:
  depth_noise:
    overshoot_learn_bands_grow: true
