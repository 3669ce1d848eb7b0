"""Where the repository's shipped data lives (configs, intrinsics, sample inputs)."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["CONFIG_DIR", "DATA_DIR", "REPO_ROOT", "config_path"]

REPO_ROOT = Path(__file__).resolve().parents[1]
DATA_DIR = REPO_ROOT / "data"
# A checkout (or editable install) reads data/configs; a wheel installs the same files
# under <prefix>/share/cbgraph/configs (pyproject's data-files).
CONFIG_DIR = (
    DATA_DIR / "configs"
    if (DATA_DIR / "configs" / "default.yaml").exists()
    else Path(sys.prefix) / "share" / "cbgraph" / "configs"
)


def config_path(name: str) -> Path:
    """A shipped config by name (`default`, `paper`, `jetson`) or a path as given."""
    candidate = CONFIG_DIR / f"{name}.yaml"
    return candidate if candidate.exists() else Path(name)
