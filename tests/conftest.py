"""Shared fixtures.  Rendering runs headless on the CPU (Mesa llvmpipe through EGL)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("TWIN_QUIET", "1")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# The gating suite is deterministic: hypothesis draws the same examples on every run (a
# random draw once failed CI on a case no change had touched). HYPOTHESIS_PROFILE=explore
# draws fresh ones to look for new failures; a failure found there becomes an explicit test.
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def db_url(tmp_path):
    """A fresh SQLite inventory URL in a temporary directory."""
    return f"sqlite:///{tmp_path / 'twin.db'}"
