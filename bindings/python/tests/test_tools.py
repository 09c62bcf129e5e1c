"""The README's tool commands run as printed: a script under tools/ that
imports handtrack finds the build tree's library without HANDTRACK_LIBRARY
(tools/tool_common.py), and init_experiment.py's table has its rows."""

import os
import subprocess
import sys

import pytest

from conftest import REPO

BUILD_LIB = REPO / "build" / "src" / "libhandtrack.so"


@pytest.mark.skipif(not BUILD_LIB.exists(), reason="no build/src/libhandtrack.so in this tree")
def test_a_tool_script_finds_the_build_trees_library():
    env = {k: v for k, v in os.environ.items() if k != "HANDTRACK_LIBRARY"}
    r = subprocess.run([sys.executable, str(REPO / "tools" / "init_experiment.py"), "--frames",
                        "1", "--seed", "3"], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| 3 |")]
    assert len(rows) == 2 and rows[-1].startswith("| 3 | 0..60 deg | 1 |"), r.stdout
    assert "Renderer: " in r.stdout
