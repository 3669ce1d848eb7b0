# paper.yaml with Algorithm 1's S-H derivative filter on the keypoint branch, as the paper
# words it (a derivative beyond the fastest approach, no noise allowance). For measuring
# the filter's effect: python bench/held_out.py --development --config bench/configs/paper_sh_filter.yaml
extends: paper
estimator:
  keypoint_derivative:
    enabled: true
    max_rate_mps: 3.0
    k_sigma: 0.0
