# default.yaml reading one surface per line (no `frontend.depth.second_surface`): the front
# end before the two surfaces, for comparison on the development worlds:
#   python bench/held_out.py --development --config bench/configs/one_surface.yaml
extends: overshoot_prior.yaml
frontend:
  depth:
    second_surface: false
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
  consider:
    enabled: false       # as measured (bench/results/development/): before the consider analysis
  smoother:
    accel_sigma_mps2: 1.0
    velocity_tau_s: 0.0    # as measured (bench/results/development/): default.yaml's then
