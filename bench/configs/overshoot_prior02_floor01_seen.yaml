# overshoot_prior02_floor01.yaml (the prior 0.2 m per metre, the readings' floor 0.1) with
# the variance's bands bounded only by nearer bands that have seen readings weighing at
# least as much as their prior (`overshoot_learn_bands_grow_from: seen`): a near band
# that has learnt little stands at the wide prior and no longer bounds every band beyond
# it (docs/depth-bias.md, "A wider overshoot prior").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_prior02_floor01_seen.yaml --seeds 20
extends: overshoot_prior02_floor01.yaml
estimator:
  depth_noise:
    overshoot_learn_bands_grow_from: seen
