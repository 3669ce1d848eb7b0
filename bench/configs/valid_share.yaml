# default.yaml with a line that is mostly without depth giving no reading
# (frontend.depth.min_valid_share; cbgraph.frontend.shline.unreadable), for the development
# sweep: PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/valid_share.yaml
extends: overshoot_prior.yaml
frontend:
  depth:
    min_valid_share: 0.5
