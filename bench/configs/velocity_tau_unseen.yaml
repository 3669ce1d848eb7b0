# default.yaml with the velocity's reversion to 0 (smoother.velocity_tau_s) acting only over
# frames without a usable reading: constant velocity while the person is seen, so that a
# steady walk or the drone's own approach is not pulled towards a stop (a lag the follow
# controller closes on); a gap still levels off as before.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/velocity_tau_unseen.yaml
extends: history6.yaml
estimator:
  smoother:
    velocity_tau_unseen_only: true
