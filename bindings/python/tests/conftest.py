"""Shared fixtures. The library comes from $HANDTRACK_LIBRARY (or the
package's own lookup); the CLI from $HANDTRACK_CLI or, for a build tree,
<build>/tools/httrack beside <build>/src/libhandtrack.so."""

import os
import pathlib
import shutil

import numpy as np
import pytest

import handtrack as ht

REPO = pathlib.Path(__file__).resolve().parents[3]
LIB = pathlib.Path(ht.library_path).resolve() if os.sep in ht.library_path else None
BUILD = LIB.parent.parent if LIB is not None and LIB.parent.name == "src" else None

# Tracking settings small enough for a test, shared by the Python and CLI runs.
FAST = {"alternations": 1, "max_evals_palm": 120, "max_evals_fingers": 240}


def cli_path():
    env = os.environ.get("HANDTRACK_CLI")
    if env:
        return env if os.path.exists(env) else None
    if BUILD is not None and (BUILD / "tools" / "httrack").exists():
        return str(BUILD / "tools" / "httrack")
    return shutil.which("httrack")


@pytest.fixture(scope="session")
def cli():
    p = cli_path()
    if p is None:
        pytest.skip("httrack CLI not found (set HANDTRACK_CLI)")
    return p


@pytest.fixture(scope="session")
def camera():
    return ht.Camera.default()


@pytest.fixture(scope="module", params=["c", "auto"])
def backend(request):
    return request.param


@pytest.fixture(scope="module")
def tracker(camera):
    with ht.Tracker(camera, backend="c") as t:
        yield t


def sample_pose(**kw):
    p = ht.Pose()
    for k, v in kw.items():
        setattr(p, k, v)
    return p


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(20240611)
