"""The paper's single-source and fused errors against motion capture (Tables I-III), the
targets the simulation's sensor models are held to (`bench/accuracy.py`,
`bench/single_source.py`)."""

from __future__ import annotations

# The paper's Tables I-III (cm): |mean error|, RMSE, std for keypoint / depth / fused.
PAPER_RESULTS_CM = {
    "discrete": {
        "keypoint": (10.45, 20.24, 17.34),
        "depth": (13.01, 34.35, 31.79),
        "fused": (0.83, 17.16, 17.14),
    },
    "continuous": {
        "keypoint": (9.68, 20.41, 17.97),
        "depth": (8.55, 26.80, 25.40),
        "fused": (6.02, 21.48, 20.61),
    },
    "lateral": {
        "keypoint": (4.09, 22.90, 22.53),
        "depth": (7.22, 30.80, 29.94),
        "fused": (0.61, 20.07, 20.06),
    },
}
