# default.yaml as it is: for `--stream-frontend`, the stream from default.yaml's own front
# end (median depth with per-frame sigmas from the samples, the pinhole model's sigma)
# instead of the paper's front end that the tables use:
#   python bench/held_out.py --development --stream-frontend bench/configs/own_frontend.yaml
extends: default
