# default.yaml from 2026-12-18 until the consider analysis (docs/variance.md): the
# smoother's velocity reverting to 0 with a 1 s time constant (a person not seen is likelier
# to have stopped than to keep running), for the development worlds and the follow tuning
# seeds:
#   python bench/held_out.py --development --config bench/configs/velocity_tau1.yaml
#   python bench/follow.py --first-seed 4 --config bench/configs/velocity_tau1.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
  consider:
    enabled: false       # as measured (bench/results/development/): before the consider analysis
  smoother:
    velocity_tau_s: 1.0
