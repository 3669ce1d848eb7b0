"""Inference backends for the YOLO models: torch, OpenVINO, ONNX Runtime, TensorRT.

A `.pt` checkpoint runs on torch, or on OpenVINO after an export that is made once and
cached (`cached_export`). Exported models are loaded as they are: an OpenVINO model folder
(`<name>_openvino_model/`, or its `.xml`), an `.onnx` file, a TensorRT `.engine`.
`export_model` wraps ultralytics' exporter (`cbgraph export`). Its packages come from the
`export` extra (openvino, onnx, onnxslim, onnxruntime); TensorRT comes with JetPack or
NVIDIA's wheels, on a machine with a CUDA GPU. A missing one is a `DependencyMissingError`
that names it: ultralytics would otherwise try to pip-install it in the middle of a run.

`frontend.pose.backend`: `torch`, `openvino`, or `auto`, which is OpenVINO on an x86-64 CPU
where the `openvino` package is installed, and torch elsewhere (a GPU, a Jetson, no
openvino). The measured ratio is in bench/results/frontend.md.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
import shutil
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Literal

from cbgraph.frontend.errors import InputError
from cbgraph.sources.errors import DependencyMissingError

__all__ = [
    "EXPORT_FORMATS",
    "Backend",
    "ExportFormat",
    "cache_dir",
    "cached_export",
    "choose_backend",
    "export_model",
    "openvino_folder",
    "runtime_of",
]

Backend = Literal["auto", "torch", "openvino"]
ExportFormat = Literal["openvino", "onnx", "engine"]
EXPORT_FORMATS: tuple[ExportFormat, ...] = ("openvino", "onnx", "engine")

# The Python packages each export format needs (import name, pip name).
_NEEDS: dict[str, tuple[tuple[str, str], ...]] = {
    "openvino": (("openvino", "openvino"),),
    "onnx": (("onnx", "onnx"), ("onnxslim", "onnxslim"), ("onnxruntime", "onnxruntime")),
    "engine": (("tensorrt", "tensorrt"), ("onnx", "onnx")),
}
_HOW = {
    "openvino": 'pip install "cbgraph[export]"',
    "onnx": 'pip install "cbgraph[export]"',
    "engine": "TensorRT comes with JetPack on a Jetson (docs/jetson.md), or NVIDIA's "
    "`tensorrt` wheels on a machine with a CUDA GPU",
}
_X86 = ("x86_64", "amd64", "i686", "i386")


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def missing_packages(fmt: str) -> list[str]:
    """The pip names of the packages `fmt` needs that are not installed."""
    return [pip for module, pip in _NEEDS[fmt] if not _installed(module)]


def choose_backend(backend: Backend, device: str) -> Literal["torch", "openvino"]:
    """The runtime for a `.pt` checkpoint: `auto` is OpenVINO on an x86-64 CPU with the
    `openvino` package installed, torch otherwise.

    Raises:
        DependencyMissingError: `openvino` asked for and not installed.
        InputError: `openvino` asked for with a GPU device.
    """
    if backend == "torch":
        return "torch"
    on_cpu = str(device).lower() == "cpu"
    if backend == "openvino":
        if not on_cpu:
            raise InputError(
                f"frontend.pose.backend: openvino runs on the CPU, but device is {device!r}"
            )
        if missing_packages("openvino"):
            raise DependencyMissingError(
                f"frontend.pose.backend: openvino needs the openvino package; {_HOW['openvino']}"
            )
        return "openvino"
    x86 = platform.machine().lower() in _X86
    return "openvino" if on_cpu and x86 and not missing_packages("openvino") else "torch"


def openvino_folder(path: Path) -> Path | None:
    """`path` as an OpenVINO model folder (the folder itself, or the folder of its `.xml`),
    or None when it is not one: a folder holding exactly one `.xml` model with its `.bin`."""
    folder = path.parent if path.suffix == ".xml" else path
    if not folder.is_dir():
        return None
    xmls = sorted(folder.glob("*.xml"))
    if len(xmls) != 1 or not xmls[0].with_suffix(".bin").is_file():
        return None
    return folder


def runtime_of(path: Path) -> Literal["torch", "openvino", "onnx", "engine"]:
    """The runtime that loads the model at `path`, by its form."""
    if path.suffix == ".onnx":
        return "onnx"
    if path.suffix == ".engine":
        return "engine"
    if path.suffix == ".xml" or path.is_dir():
        return "openvino"
    return "torch"


def _check_exportable(fmt: str, device: str) -> None:
    missing = missing_packages(fmt)
    if missing:
        raise DependencyMissingError(
            f"export to {fmt} needs {', '.join(missing)}, not installed; {_HOW[fmt]}"
        )
    if fmt == "engine":
        import torch

        if not torch.cuda.is_available() or str(device).lower() == "cpu":
            raise DependencyMissingError(
                "export to engine needs a CUDA GPU (TensorRT builds the engine for the GPU "
                "it runs on); none is available here"
                if not torch.cuda.is_available()
                else "export to engine needs a GPU device (--device 0), not cpu"
            )


def export_model(
    weights: Path,
    fmt: ExportFormat,
    output: Path,
    *,
    imgsz: int = 640,
    half: bool = False,
    int8: bool = False,
    device: str = "cpu",
    task: str = "pose",
    dynamic: bool | None = None,
) -> Path:
    """Export the `.pt` checkpoint `weights` to `fmt` in the folder `output`, and return
    the model to configure as `frontend.pose.weights` (or `detector_weights`): an
    `<name>_openvino_model/` folder, an `.onnx` or an `.engine` file.

    `dynamic` (None: true for openvino and onnx, false for engine) exports a model that
    takes any input size: it then sees the same letterboxed image as torch (the long side
    `imgsz`, the short side padded to a multiple of 32), and finds the same boxes and
    keypoints. A fixed-size model pads every frame to `imgsz` x `imgsz`, which moves the
    keypoints by a few pixels (S-H lengths 2-3% off torch's on bus.jpg).

    Raises:
        InputError: `weights` is not a `.pt` file, or ultralytics' export failed.
        DependencyMissingError: a package the format needs is missing (or, for `engine`,
            a CUDA GPU).
    """
    from cbgraph.frontend.pose import load_model

    if fmt not in EXPORT_FORMATS:
        raise InputError(f"export format {fmt!r}: expected one of {', '.join(EXPORT_FORMATS)}")
    if weights.suffix != ".pt" or not weights.is_file():
        raise InputError(f"export: {weights} is not a .pt checkpoint")
    if half and int8:
        raise InputError("export: --half and --int8 exclude each other")
    _check_exportable(fmt, device)
    output.mkdir(parents=True, exist_ok=True)
    # ultralytics writes next to its input: export a copy inside `output`.
    work = Path(tempfile.mkdtemp(prefix=".export-", dir=output))
    try:
        source = work / weights.name
        shutil.copy2(weights, source)
        model = load_model(source, task)
        try:
            produced = Path(
                str(
                    model.export(
                        format=fmt,
                        imgsz=imgsz,
                        device=device,
                        dynamic=fmt != "engine" if dynamic is None else dynamic,
                        **_precision(half, int8),
                    )
                )
            )
        except Exception as exc:
            raise InputError(
                f"export of {weights} to {fmt} failed: {type(exc).__name__}: {exc}"
            ) from exc
        target = output / produced.name
        if target.exists():
            shutil.rmtree(target) if target.is_dir() else target.unlink()
        shutil.move(str(produced), str(target))
        return target
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _precision(half: bool, int8: bool) -> dict[str, object]:
    """The exporter's precision arguments: ultralytics 8.4 takes `quantize` (16, 8) and
    warns on `half` / `int8`, which older versions take."""
    from cbgraph.frontend.checkpoint import import_ultralytics

    if not (half or int8):
        return {}
    if "quantize" in import_ultralytics().cfg.DEFAULT_CFG_DICT:
        return {"quantize": 8 if int8 else 16}
    return {"int8": True} if int8 else {"half": True}


def cache_dir() -> Path:
    """Where exported models are kept: `$CBGRAPH_CACHE_DIR`, else `$XDG_CACHE_HOME/cbgraph`,
    else `~/.cache/cbgraph`."""
    explicit = os.environ.get("CBGRAPH_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "cbgraph"


def cached_export(weights: Path, fmt: ExportFormat, *, imgsz: int, half: bool = False) -> Path:
    """`export_model` made once per checkpoint content, size and precision, and reused:
    the cache key is the checkpoint's SHA-256, so a changed file is exported again."""
    digest = hashlib.sha256(weights.read_bytes()).hexdigest()[:16]
    key = f"{weights.stem}-{digest}-{fmt}-{imgsz}-dynamic{'-fp16' if half else ''}"
    folder = cache_dir() / "models" / key
    done = folder / "model.txt"
    if done.is_file():
        found = folder / done.read_text(encoding="utf-8").strip()
        if found.exists():
            return found
    print(
        f"cbgraph: exporting {weights.name} to {fmt} once (a few seconds), cached in {folder}",
        file=sys.stderr,
    )
    with _quiet_ultralytics():
        produced = export_model(weights, fmt, folder, imgsz=imgsz, half=half)
    done.write_text(produced.name + "\n", encoding="utf-8")  # written last: a complete export
    return produced


@contextmanager
def _quiet_ultralytics() -> Iterator[None]:
    """ultralytics' exporter logs a page per export: warnings only, while it runs."""
    import logging
    import warnings

    from cbgraph.frontend.checkpoint import import_ultralytics

    logger = import_ultralytics().utils.LOGGER
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # torch.jit.trace's deprecation
            yield
    finally:
        logger.setLevel(level)
