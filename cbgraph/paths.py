"""Where the repository's shipped data lives (configs, intrinsics, sample inputs)."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["CONFIG_DIR", "DATA_DIR", "REPO_ROOT", "config_path", "shipped_configs"]

REPO_ROOT = Path(__file__).resolve().parents[1]
DATA_DIR = REPO_ROOT / "data"
# A checkout (or editable install) reads data/configs; a wheel installs the same files
# under <prefix>/share/cbgraph/configs (pyproject's data-files).
CONFIG_DIR = (
    DATA_DIR / "configs"
    if (DATA_DIR / "configs" / "default.yaml").exists()
    else Path(sys.prefix) / "share" / "cbgraph" / "configs"
)


def shipped_configs() -> tuple[str, ...]:
    """The names of the shipped configs (`default`, `jetson`, `paper`)."""
    return tuple(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))


def config_path(name: str | Path, relative_to: Path | None = None) -> Path:
    """A config file: `name` as a path if that file exists, else a shipped config by name
    (`paper` or `paper.yaml`). A relative path is taken from `relative_to` (a folder) when
    given, else from the working directory. A name that is neither is returned as a path,
    so that reading it fails naming it."""
    path = Path(name).expanduser()
    if relative_to is not None and not path.is_absolute():
        path = relative_to / path
    if path.is_file():
        return path
    text = str(name)
    if "/" not in text and "\\" not in text:
        shipped = CONFIG_DIR / (text if text.endswith(".yaml") else f"{text}.yaml")
        if shipped.is_file():
            return shipped
    return path
