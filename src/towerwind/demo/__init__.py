"""The end-to-end demo: aero -> identification -> inverse aero -> estimation -> evaluation.

:func:`run_demo` runs the chain on the built-in simulator (or on OpenFAST records)
with a stage cache and writes a self-contained report; ``towerwind demo`` is its
command line. See ``docs/demo.md``.
"""

from __future__ import annotations

from towerwind.demo.cache import StageCache
from towerwind.demo.report import build_report, thesis_comparison
from towerwind.demo.runner import DemoResult, DemoSettings, discover_openfast, run_demo

__all__ = ["DemoResult", "DemoSettings", "StageCache", "build_report", "discover_openfast",
           "run_demo", "thesis_comparison"]
