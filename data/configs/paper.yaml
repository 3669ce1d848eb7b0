# The paper's system as published: Algorithm 3's EKF with Algorithm 2's derivative gate,
# the paper's noise constants (Q = diag(0.02, 0.8), R = 0.018). Built on default.yaml (bag
# topics, online loop, simulation, controller); every estimator and front-end key in which
# the paper differs from it is set here, cbgraph's own guards switched off.
extends: default
estimator:
  kind: ekf
  on_bad_stamp: error
  gate:
    kind: paper          # Algorithm 2: |dz/dt| > 1.25 x |mean of the last 10 dz/dt|
    paper_factor: 1.25
    paper_window: 10
    recover: false       # beyond the paper (chi2 only): off, as published
    recover_max_rate_mps: 0.0  # beyond the paper (with recover): off
    restart_after: 0     # beyond the paper (a jump of both sensors restarts): off
  keypoint_check:
    enabled: false       # beyond the paper: off, as published
  depth_bias:
    enabled: false       # beyond the paper (the overshoot as an estimated state): off
  consider:
    enabled: false       # beyond the paper (the errors every frame shares in the variance): off
  keypoint_derivative:   # Algorithm 1's S-H derivative filter (off: the baseline rule chose without it; its effect: bench/results/sh-filter/)
    enabled: false
    max_rate_mps: 3.0
    k_sigma: 0.0         # as the paper words it: the derivative alone
  depth_noise:
    kind: paper
    paper_variance_m2: 0.018
    overshoot_sigma_per_m: 0.0   # beyond the paper (the overshoot's uncertainty): off
    overshoot_learn_s: 0.0       # beyond the paper (the overshoot's sigma learnt): off
    overshoot_learn_weights: interval
    overshoot_learn_bands_m: 0.0
    overshoot_learn_bands_grow: false
    edge_band_fraction: 0.0      # beyond the paper (the depth's error near the sides): off
    overshoot_untaught_sigma_per_m: 0.0  # beyond the paper (a wide overshoot while untaught): off
  keypoint_noise:
    kind: proportional
    relative: 0.06
    floor_m: 0.05
  ekf:
    # The baseline rule of docs/paper-mapping.md (lowest mean online RMSE over the paper's
    # indoor scenarios on the selection seeds 100-104, among every variant x on_gated_depth
    # with Algorithm 2's gate) chooses, on the simulation calibrated to the paper's single
    # sources, the keypoint distance as the prediction (Algorithm 1's "C-B approximation"
    # feeding Algorithm 3), so that a depth reading Algorithm 2 flags is replaced by the
    # keypoint. Before the calibration the rule chose constant_velocity / skip.
    # bench/accuracy.py reruns the rule and warns when this file is no longer its choice;
    # every other reading stays selectable.
    variant: keypoint_replaces_prediction
    on_gated_depth: skip
    q_p_m2: 0.02
    q_v_m2ps2: 0.8
    q_per_second: false
    max_gap_s: null      # beyond the paper (a new track after a gap): off, as published
  scale:
    enabled: false       # beyond the paper (the person's size estimated): off, as published
# The paper's front end: eq. 1 monocular model, mean depth of the S-H line pixels, the
# estimator's constant noise (no per-frame sigmas).
frontend:
  tracker:
    kind: botsort
    stages: two          # the paper: the tracked box is cropped and passed to YOLO11-pose
  target:
    select: face
  face:
    enabled: true        # with no reference image the current target's face is captured
  shline:
    min_confidence: 0.5
    on_partial: refuse
  depth:
    statistic: mean
    sigma: none
    second_surface: false  # beyond the paper (a line's second surface): off, the whole line's mean
  monocular:
    kind: paper
    sigma: none
    paper:
      # Eq. 1's pixels are the authors' 1280x720 D435i colour image (fx about 919 px): S-H
      # lengths are rescaled by 919 / fx, so eq. 1 answers at 640x480 and 848x480 too.
      reference_fx_px: 919.0
      low: {a: -48.03, b: 179.4, c: 401.0}
      high: {a: -240.2, b: 47.3, c: 1457.0}
      split_px: 200.0
