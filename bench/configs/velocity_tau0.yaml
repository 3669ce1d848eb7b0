# default.yaml (2026-12-23) with a constant-velocity smoother (smoother.velocity_tau_s 0: no
# reversion of the rate to 0): a diagnostic of the closed loop, not a candidate (the
# reversion was kept for the coasts through gaps at range, docs/paper-mapping.md). It shows
# how much of the smoother's follow gap to the EKF the reversion makes: the controller's
# derivative term reads the estimate's rate, which the reversion shrinks while the person
# and the drone move apart or together.
#   PYTHONPATH=. python bench/follow.py --first-seed 4 --config bench/configs/velocity_tau0.yaml --output /tmp/tau0
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
  smoother:
    velocity_tau_s: 0.0
