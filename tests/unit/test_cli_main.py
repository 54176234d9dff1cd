"""``python -m towerwind`` is the command line."""

from __future__ import annotations

import subprocess
import sys


def test_python_dash_m_runs_the_command_line():
    r = subprocess.run([sys.executable, "-m", "towerwind", "--help"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "identify" in r.stdout
