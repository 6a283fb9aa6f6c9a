"""Shared fixtures: one headless GL context per test session, checked between
tests; sample scenes built once; NaN-producing RuntimeWarnings from skypoint
raise (pyproject filterwarnings)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from helpers import CITIES

# Subprocesses (`python -m skypoint ...`) must not put the source tree first
# on sys.path: the tests exercise the installed package.
os.environ["PYTHONSAFEPATH"] = "1"


@pytest.fixture(scope="session")
def gl_ctx():
    """The process's one offscreen moderngl context (EGL, llvmpipe on CI)."""
    from skypoint.gl.context import shared_context

    return shared_context()


@pytest.fixture(autouse=True)
def _gl_error_check(request):
    """After every GL test, the context must hold no pending GL error."""
    yield
    if request.node.get_closest_marker("gl") is not None:
        from skypoint.gl.context import shared_context

        err = shared_context().error
        assert err == "GL_NO_ERROR", f"GL error left behind by {request.node.name}: {err}"


@pytest.fixture(scope="session")
def townscape():
    from skypoint.samples.townscape import townscape_sample

    return townscape_sample(0)


@pytest.fixture(scope="session")
def small_boxes():
    from skypoint.samples.boxes import boxes_sample

    return boxes_sample(3000, seed=1)


@pytest.fixture(scope="session")
def cities() -> Path:
    """The real city models (see _city_models)."""
    assert CITIES.is_dir(), f"city models not found at {CITIES} (set SKYPOINT_CITIES)"
    return CITIES


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
