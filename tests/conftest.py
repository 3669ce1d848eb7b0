"""Suite-wide settings. Under CI (CI=true) every hypothesis test draws the same examples
each run: a landing never hangs on a new draw. Local runs draw fresh examples (and keep the
failing ones in .hypothesis/), which is where new failures are found and then fixed."""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI") == "true":
    settings.load_profile("ci")

# Exported models (the OpenVINO pose model of `frontend.pose.backend: auto`) are cached
# outside the user's own cache, and reused across runs of the suite.
os.environ.setdefault(
    "CBGRAPH_CACHE_DIR", os.path.join(tempfile.gettempdir(), "cbgraph-test-cache")
)


@pytest.fixture()
def load_bench(monkeypatch: pytest.MonkeyPatch) -> Callable[[str], ModuleType]:
    """`load_bench(name)`: the script bench/NAME.py imported as a module, in `sys.modules`
    for the test's duration (its dataclasses look their module up there)."""

    def load(name: str) -> ModuleType:
        path = Path(__file__).resolve().parents[1] / "bench" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        monkeypatch.setitem(sys.modules, spec.name, module)
        spec.loader.exec_module(module)
        return module

    return load
