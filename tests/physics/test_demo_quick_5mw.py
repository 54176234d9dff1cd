"""``towerwind demo --quick --turbine nrel-5mw``: the quick chain on the slower 5 MW tower.

With a 200-s identification record the automatic order choice ended unstable (spectral
radius 1.009) and the run failed at the estimation stage; one run (~25 s) guards it.
"""

from __future__ import annotations

import json
import math

import numpy as np
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.sysid import StateSpaceModel


def test_quick_5mw_demo_completes_with_a_stable_sensible_model(tmp_path):
    out = tmp_path / "d5"
    res = CliRunner().invoke(app, ["demo", "--quick", "--turbine", "nrel-5mw", "--out",
                                   str(out), "--no-progress"])
    assert res.exit_code == 0, f"demo failed:\n{res.output}\n{res.exception!r}"
    s = json.loads((out / "summary.json").read_text())
    ident = s["identification"]
    f_id, f_sim = ident["tower_fa"]["frequency_hz"], s["modal"]["tower_fa"]["frequency_hz"]
    assert abs(f_id / f_sim - 1) < 0.04, (f_id, f_sim)  # 0.325 Hz in the simulator
    assert ident["vaf_percent"] > 60 and ident["vaf_validation_percent"] > 60
    model = StateSpaceModel.from_json(out / "identify" / "model.json")
    assert np.max(np.abs(np.linalg.eigvals(model.A))) < 1
    for test in s["tests"].values():
        rmse = test["estimates"]["RtVAvgxh_fused-dyn_est"]["wind_rmse_mps"]
        assert math.isfinite(rmse) and rmse < 1.5, rmse
