"""Shared pieces of the online tests (`helpers.py`, handed out as the `kit` fixture):
frames on a manual clock and a front end whose work moves that clock, so the loop's time
is simulated, never waited for."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest


def _load_helpers() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "online_test_helpers", Path(__file__).with_name("helpers.py")
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


HELPERS = _load_helpers()


@pytest.fixture
def kit() -> ModuleType:
    return HELPERS
