"""Suite-wide settings. Under CI (CI=true) every hypothesis test draws the same examples
each run: a landing never hangs on a new draw. Local runs draw fresh examples (and keep the
failing ones in .hypothesis/), which is where new failures are found and then fixed."""

from __future__ import annotations

import os
import tempfile

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI") == "true":
    settings.load_profile("ci")

# Exported models (the OpenVINO pose model of `frontend.pose.backend: auto`) are cached
# outside the user's own cache, and reused across runs of the suite.
os.environ.setdefault(
    "CBGRAPH_CACHE_DIR", os.path.join(tempfile.gettempdir(), "cbgraph-test-cache")
)
