"""The real Kinect frame with five people (../shared/data/five_people): depth along each
S-H line against the torso's depth, and the pinhole distance against that depth."""

from __future__ import annotations

import numpy as np

from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.measurement import MeasurementBuilder


def torso_median_m(depth_m: np.ndarray, kp: np.ndarray) -> float:
    """Independent reference: the median non-zero depth of the box between the shoulders
    and the hips, shrunk by a quarter of its width on each side (to stay off the arms)."""
    xs = kp[[5, 6, 11, 12], 0]
    ys = kp[[5, 6, 11, 12], 1]
    x0, x1 = xs.min(), xs.max()
    inset = 0.25 * (x1 - x0)
    region = depth_m[
        round(ys[:2].mean()) : round(ys[2:].mean()) + 1,
        round(x0 + inset) : round(x1 - inset) + 1,
    ]
    return float(np.median(region[region > 0]))


def test_five_people_depth_along_line_and_pinhole(five_people, five_people_people) -> None:  # type: ignore[no-untyped-def]
    _color, depth_m, intrinsics = five_people
    assert len(five_people_people) == 5
    builder = MeasurementBuilder(FrontendConfig(), intrinsics)
    rows = []
    for p in sorted(five_people_people, key=lambda q: q.box_xyxy_px[0]):
        a = builder.analyse(p, depth_m, all_models=True)
        assert a.line is not None and not a.line.partial
        assert a.depth_m is not None and a.samples is not None
        # the line is sampled once per pixel of its length (the paper's 50-350)
        assert a.samples.n_total == round(a.line.sh_px) + 1
        assert a.samples.n_valid > 0.9 * a.samples.n_total
        reference = torso_median_m(depth_m, p.keypoints_xy_px)
        assert abs(a.depth_m - reference) < 0.03
        pinhole = a.all_monocular[0]
        assert pinhole.model == "pinhole" and pinhole.distance_m is not None
        # the paper's eq. 1 is out of its range at these S-H lengths (< 179.4 px)
        assert (
            a.all_monocular[1].reason is not None
            and "out of the paper model's range" in a.all_monocular[1].reason
        )
        rows.append((a.line.sh_px, a.depth_m, reference, pinhole.distance_m))
    table = np.array(rows)
    err = table[:, 3] - table[:, 1]
    print(
        "\nfive_people: sh_px, depth along line (m), torso median (m), pinhole L=0.50 (m), error (m)"
    )
    for (sh, d, ref, pin), e in zip(rows, err, strict=False):
        print(f"  {sh:6.1f} {d:6.3f} {ref:6.3f} {pin:6.3f} {e:+6.3f}")
    print(
        f"  pinhole - depth: mean {err.mean():+.3f} m, mean |err| {np.abs(err).mean():.3f} m, max |err| {np.abs(err).max():.3f} m"
    )
    # DESIGN.md: within a few cm to about 0.2 m (people's S-H lengths differ by about 6%)
    assert np.abs(err).max() < 0.25
    assert np.abs(err).mean() < 0.12
    # torsos at roughly 1.8 to 2.8 m (the data's README)
    assert table[:, 1].min() > 1.7 and table[:, 1].max() < 2.9


def test_five_people_shoulder_ratio_reads_upright(five_people, five_people_people) -> None:  # type: ignore[no-untyped-def]
    """The real people's shoulder width over S-H length, as YOLO11n-pose places the joints:
    0.52-0.67 (printed), below `keypoint_check.upright_width_ratio` (0.9), so upright frames
    teach `on_tilt: shoulders` its ratio, and well below a square-on skeleton's 0.76 (the
    reason estimators/shoulders.py learns r per person rather than assuming one)."""
    _color, depth_m, intrinsics = five_people
    builder = MeasurementBuilder(FrontendConfig(), intrinsics)
    ratios = []
    for p in five_people_people:
        line = builder.analyse(p, depth_m).line
        assert line is not None and line.shoulder_width_px is not None
        ratios.append(line.shoulder_width_px / line.sh_px)
    print("\nfive_people shoulder width / S-H length:", *(f"{r:.3f}" for r in sorted(ratios)))
    assert min(ratios) > 0.5 and max(ratios) < 0.7
