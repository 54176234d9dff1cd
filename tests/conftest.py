"""Shared fixtures: where the read-only reference data lives.

The OpenFAST references and the thesis data are at ``../shared/data`` from the
project root (CI has the same copy); ``TOWERWIND_SHARED_DATA`` overrides it.
Tests that need them fail (not skip) when they are absent, so a missing copy can
never pass silently.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest
from threadpoolctl import threadpool_limits

matplotlib.use("Agg")

# Tests run two xdist workers on two cores: threaded BLAS on top of that
# oversubscribes the machine (10-20x slower identification, measured).
threadpool_limits(1)

ROOT = Path(__file__).resolve().parents[1]


def _shared_data() -> Path:
    env = os.environ.get("TOWERWIND_SHARED_DATA")
    return Path(env) if env else (ROOT.parent / "shared" / "data")


SHARED_DATA = _shared_data()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not (SHARED_DATA / "README.md").is_file():
        pytest.fail(f"reference data not found at {SHARED_DATA} (set TOWERWIND_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def openfast_dir(shared_data: Path) -> Path:
    return shared_data / "openfast"
