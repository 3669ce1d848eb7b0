"""Inference backends: torch, OpenVINO and ONNX Runtime give the same people, and the same
S-H lengths within 1%, on real photos; `cbgraph export`; the two-stage form with a real
detection checkpoint."""

from __future__ import annotations

import platform
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cbgraph.frontend import backends
from cbgraph.frontend.backends import choose_backend, export_model, openvino_folder, runtime_of
from cbgraph.frontend.config import FrontendConfig, PoseConfig, TrackerConfig
from cbgraph.frontend.errors import InputError, WeightsNotFoundError
from cbgraph.frontend.pose import PoseNetwork, resolve_weights
from cbgraph.frontend.shline import ShLine, sh_line_from_keypoints
from cbgraph.sources.errors import DependencyMissingError

pytest.importorskip("ultralytics")
X86 = platform.machine().lower() in ("x86_64", "amd64")


def sh_lengths(people, shape) -> list[float | None]:  # type: ignore[no-untyped-def]
    """Each person's S-H length in pixels (None without a line), people left to right."""
    out: list[float | None] = []
    for p in sorted(people, key=lambda p: p.box_xyxy_px[0]):
        line = sh_line_from_keypoints(p.keypoints_xy_px, p.keypoint_conf, 0.5, image_shape=shape)
        out.append(line.sh_px if isinstance(line, ShLine) else None)
    return out


@pytest.fixture(scope="module")
def torch_net() -> PoseNetwork:
    net = PoseNetwork(PoseConfig(backend="torch"))
    assert net.runtime == "torch" and net.loaded == net.weights
    return net


@pytest.fixture(scope="module")
def openvino_net() -> PoseNetwork:
    pytest.importorskip("openvino")
    net = PoseNetwork(PoseConfig(backend="openvino"))
    assert net.runtime == "openvino" and openvino_folder(net.loaded) == net.loaded
    return net


@pytest.fixture(scope="module")
def onnx_net(tmp_path_factory: pytest.TempPathFactory) -> PoseNetwork:
    pytest.importorskip("onnxruntime")
    out = export_model(resolve_weights(None), "onnx", tmp_path_factory.mktemp("onnx"))
    assert out.name == "yolo11n-pose.onnx"
    net = PoseNetwork(PoseConfig(weights=out))
    assert net.runtime == "onnx"
    return net


def photos(bus_image, zidane_image, five_people):  # type: ignore[no-untyped-def]
    return {"bus.jpg": bus_image, "zidane.jpg": zidane_image, "five_people": five_people[0]}


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["openvino_net", "onnx_net"])
def test_backend_sh_lengths_match_torch_within_1_percent(  # type: ignore[no-untyped-def]
    request, backend, torch_net, bus_image, zidane_image, five_people
) -> None:
    net = request.getfixturevalue(backend)
    lines_seen = 0
    for name, image in photos(bus_image, zidane_image, five_people).items():
        ref = torch_net.detect(image)
        got = net.detect(image)
        assert len(got) == len(ref), name
        ref_sh, got_sh = sh_lengths(ref, image.shape[:2]), sh_lengths(got, image.shape[:2])
        assert [r is None for r in ref_sh] == [g is None for g in got_sh], name
        for r, g in zip(ref_sh, got_sh, strict=True):
            if r is not None and g is not None:
                assert abs(g - r) / r < 0.01, (name, r, g)
                lines_seen += 1
    # bus.jpg's two whole people, five_people's lines: the comparison is not empty
    assert lines_seen >= 4


def test_auto_is_openvino_on_an_x86_cpu_with_openvino_and_torch_elsewhere() -> None:
    assert choose_backend("torch", "cpu") == "torch"
    assert choose_backend("auto", "0") == "torch"
    assert choose_backend("auto", "cuda:0") == "torch"
    has_openvino = not backends.missing_packages("openvino")
    assert choose_backend("auto", "cpu") == ("openvino" if X86 and has_openvino else "torch")
    with pytest.raises(InputError, match=r"openvino runs on the CPU, but device is '0'"):
        choose_backend("openvino", "0")


def test_missing_openvino_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(backends, "_installed", lambda module: module != "openvino")
    assert choose_backend("auto", "cpu") == "torch"
    with pytest.raises(DependencyMissingError, match=r'pip install "cbgraph\[export\]"'):
        choose_backend("openvino", "cpu")
    with pytest.raises(DependencyMissingError, match=r"export to openvino needs openvino"):
        export_model(resolve_weights(None), "openvino", Path("unused"))


def test_runtime_of_each_form(tmp_path: Path) -> None:
    assert runtime_of(Path("m.pt")) == "torch"
    assert runtime_of(Path("m.onnx")) == "onnx"
    assert runtime_of(Path("m.engine")) == "engine"
    assert runtime_of(Path("m_openvino_model/m.xml")) == "openvino"
    assert runtime_of(tmp_path) == "openvino"


def test_openvino_folder_is_resolved_and_an_empty_one_refused(tmp_path: Path) -> None:
    folder = tmp_path / "m_openvino_model"
    folder.mkdir()
    with pytest.raises(WeightsNotFoundError, match=r"not an OpenVINO model folder"):
        resolve_weights(folder)
    (folder / "m.xml").write_text("<net/>")
    with pytest.raises(WeightsNotFoundError, match=r"not an OpenVINO model folder"):
        resolve_weights(folder)  # no .bin beside the .xml
    (folder / "m.bin").write_bytes(b"\0")
    assert resolve_weights(folder) == folder
    assert resolve_weights(folder / "m.xml") == folder


def test_engine_export_says_what_it_needs() -> None:
    pytest.importorskip("torch")
    if not backends.missing_packages("engine"):
        pytest.skip("TensorRT is installed here")
    with pytest.raises(DependencyMissingError, match=r"export to engine needs tensorrt"):
        export_model(resolve_weights(None), "engine", Path("unused"), device="0")


def test_export_refuses_what_is_not_a_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"is not a \.pt checkpoint"):
        export_model(tmp_path / "m.onnx", "openvino", tmp_path)
    with pytest.raises(InputError, match=r"--half and --int8 exclude each other"):
        export_model(resolve_weights(None), "openvino", tmp_path, half=True, int8=True)


def test_cached_export_is_made_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, openvino_net: PoseNetwork
) -> None:
    monkeypatch.setenv("CBGRAPH_CACHE_DIR", str(tmp_path))
    weights = resolve_weights(None)
    first = backends.cached_export(weights, "openvino", imgsz=640)
    assert first.parent.parent == tmp_path / "models" and openvino_folder(first) == first

    def no_second_export(*args: object, **kwargs: object) -> Path:
        raise AssertionError("exported again")

    monkeypatch.setattr(backends, "export_model", no_second_export)
    assert backends.cached_export(weights, "openvino", imgsz=640) == first


def test_exported_weights_switch_reid_off_with_a_note(openvino_net: PoseNetwork) -> None:
    from cbgraph.frontend.tracking import tracker_setup

    setup = tracker_setup(TrackerConfig(with_reid=True), openvino_net.loaded)
    assert not setup.reid
    assert setup.notes == (
        "ReID disabled: model: auto reads features from a PyTorch .pt model, and with "
        "openvino weights ultralytics would download a ReID model (set "
        "frontend.pose.backend: torch to keep ReID)",
    )
    assert tracker_setup(TrackerConfig(with_reid=True), resolve_weights(None)).reid


@pytest.mark.slow
def test_two_stage_with_a_real_detector_finds_the_people(  # type: ignore[no-untyped-def]
    tmp_path: Path, bus_image, zidane_image
) -> None:
    from cbgraph.camera import CameraIntrinsics
    from cbgraph.frontend.person_detector import person_detector_from_pose
    from cbgraph.frontend.runner import VisionFrontend

    detector = person_detector_from_pose(resolve_weights(None), tmp_path / "person-det.pt")
    det = PoseNetwork(PoseConfig(backend="torch"), detector, task="detect")
    assert det.model.task == "detect"
    base = FrontendConfig()
    cfg = replace(
        base, tracker=replace(base.tracker, kind="none", stages="two", detector_weights=detector)
    )
    for image, people in ((bus_image, 4), (zidane_image, 2)):
        found = det.detect(image)
        assert len(found) == people, len(found)
        # a detector gives boxes only: no keypoint is confident
        assert all(float(np.max(p.keypoint_conf)) == 0.0 for p in found)
        h, w = image.shape[:2]
        fe = VisionFrontend(cfg, CameraIntrinsics(w, h, 1000.0, 1000.0, w / 2, h / 2))
        assert fe.detector.task == "detect"
        result = fe.process(0, image, None)
        assert len(result.people) == people
        # the target's keypoints come from the pose pass on its crop
        analysis = result.report.analysis
        assert analysis is not None
        assert float(np.max(analysis.person.keypoint_conf)) > 0.9


def test_export_command_says_what_an_engine_needs(capsys: pytest.CaptureFixture[str]) -> None:
    from cbgraph.cli.main import main

    if not backends.missing_packages("engine"):
        pytest.skip("TensorRT is installed here")
    assert main(["export", "--format", "engine", "--output", "unused"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cbgraph export: error: export to engine needs tensorrt")
    assert "JetPack" in err


@pytest.mark.slow
def test_export_command_writes_a_model_the_front_end_loads(  # type: ignore[no-untyped-def]
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bus_image
) -> None:
    pytest.importorskip("openvino")
    from cbgraph.cli.main import main

    assert main(["export", "--format", "openvino", "--output", str(tmp_path)]) == 0
    folder = tmp_path / "yolo11n-pose_openvino_model"
    assert f"frontend.pose.weights: {folder.resolve()}" in capsys.readouterr().out
    net = PoseNetwork(PoseConfig(weights=folder))
    assert net.runtime == "openvino" and net.loaded == folder
    assert len(net.detect(bus_image)) == 4
