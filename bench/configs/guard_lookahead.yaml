# default.yaml (2026-12-23) with the follow controller's minimum-distance guard judging the
# distance 0.5 s ahead at the estimate's closing rate (`control.guard_lookahead_s`): the
# drone's velocity answers a command with a 0.4 s time constant and its acceleration is
# limited to 4 m/s^2, so a guard on the present distance trips when it can no longer stop
# outside 3 m. 0.5 s: a round value a little above that time constant, written before it
# was measured. Chosen on the follow tuning seeds 4-7 with the truth oracle as well as both
# estimators (the guard is the controller's, not the estimator's).
#   PYTHONPATH=. python bench/follow.py --first-seed 4 --config bench/configs/guard_lookahead.yaml --output /tmp/lookahead
extends: default
control:
  guard_lookahead_s: 0.5
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  depth_noise:
    overshoot_untaught_sigma_per_m: 0.0   # as measured: before default.yaml's 0.15 (2026-12-23)
