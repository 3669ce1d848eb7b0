"""The vision front end: pose, tracking, target lock, face identity, the S-H line, depth
along it and the monocular distance, ending in one `estimators.Measurement` per frame.

Modules (import them directly; this package imports nothing heavy so that
`cbgraph.config` can load `frontend.config` without torch):

- `shline`: S-H line from COCO keypoints; depth samples along it; statistics and sigma.
- `monocular`: the paper's eq. 1 and the pinhole model; fits for `cbgraph calibrate`.
- `measurement`: keypoints + aligned depth -> `Measurement`; depth registration.
- `pose`, `tracking`, `target`, `face`: ultralytics YOLO11-pose, trackers, target lock, dlib.
- `config`: the `frontend:` configuration section.
"""

__all__: list[str] = []
