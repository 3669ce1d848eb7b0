"""Person tracking through ultralytics' trackers (BoT-SORT default, ByteTrack by config).

The tracker YAML is passed through to ultralytics as it is: the user's `tracker.yaml`, or the
shipped `botsort.yaml` / `bytetrack.yaml`. Re-identification (`with_reid: true`, BoT-SORT):
ultralytics 8.4's `model: auto` takes the appearance features from the detector's own head
(the Pose head is a Detect subclass), so no ReID model is downloaded; that needs a PyTorch
`.pt` model run by torch. With exported weights (OpenVINO, `.onnx`, `.engine`) ultralytics
would fetch a separate ReID model from the internet, so ReID is switched off there and a
note says so. The offline alternative, the `.pt` model run again by torch on every person's
crop (ultralytics' `ReID` encoder), costs more than the export saves: bench/frontend.py
measures it.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from cbgraph.frontend.backends import runtime_of
from cbgraph.frontend.config import TrackerConfig
from cbgraph.frontend.errors import InputError

__all__ = ["TrackerSetup", "tracker_setup"]


@dataclass(frozen=True)
class TrackerSetup:
    """What to pass to ultralytics `track(tracker=...)` (None: no tracking), and notes on
    what was changed from the configuration and why."""

    yaml: str | None
    reid: bool
    notes: tuple[str, ...] = field(default_factory=tuple)


def _shipped(kind: str) -> Path:
    from cbgraph.frontend.checkpoint import import_ultralytics

    ultralytics = import_ultralytics()
    return Path(str(ultralytics.__file__)).parent / "cfg" / "trackers" / f"{kind}.yaml"


def tracker_setup(config: TrackerConfig, weights: Path) -> TrackerSetup:
    """The tracker YAML for `config` with pose/detector `weights` (their suffix decides ReID)."""
    if config.kind == "none":
        return TrackerSetup(None, False)
    notes: list[str] = []
    if config.yaml is not None:
        p = Path(config.yaml)
        if not p.is_file():
            raise InputError(f"tracker YAML {p}: no such file")
        if config.with_reid:
            notes.append("with_reid ignored: the given tracker YAML is passed through as it is")
        return TrackerSetup(str(p), False, tuple(notes))
    shipped = _shipped(config.kind)
    if not config.with_reid:
        return TrackerSetup(str(shipped), False)
    if config.kind != "botsort":
        notes.append(f"with_reid ignored: {config.kind} has no re-identification (use botsort)")
        return TrackerSetup(str(shipped), False, tuple(notes))
    runtime = runtime_of(weights)
    if runtime != "torch":
        notes.append(
            f"ReID disabled: model: auto reads features from a PyTorch .pt model, and with "
            f"{runtime} weights ultralytics would download a ReID model (set "
            f"frontend.pose.backend: torch to keep ReID)"
        )
        return TrackerSetup(str(shipped), False, tuple(notes))
    import yaml

    data = yaml.safe_load(shipped.read_text(encoding="utf-8"))
    data["with_reid"] = True
    data["model"] = "auto"
    folder = Path(tempfile.mkdtemp(prefix="cbgraph-tracker-"))
    out = folder / "botsort_reid.yaml"
    out.write_text(yaml.safe_dump(data), encoding="utf-8")
    return TrackerSetup(str(out), True, tuple(notes))
