"""The README's two set-up commands are what CI runs, and its main job is the demo."""

from __future__ import annotations

import re

from conftest import ROOT


def _setup_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Set-up: two commands", 1)[1].split("\n## ", 1)[0]
    return [b.strip() for b in re.findall(r"```bash\n(.*?)```", section, flags=re.S)]


def test_exactly_two_setup_commands():
    cmds = _setup_commands()
    assert len(cmds) == 2
    assert all("\n" not in c for c in cmds), "each set-up command is one line"
    assert "towerwind demo" in cmds[0]
    assert "pytest" in cmds[1]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "set -euo pipefail" in ci
    assert _setup_commands()[1] in ci.splitlines()


def test_the_online_example_runs_and_gives_a_wind(tmp_path, monkeypatch):
    """The README's controller-loop snippet, run as written on a small WindPACT model."""
    import math

    import numpy as np
    from _tower_models import one_mode_tower_model

    from towerwind.estimate import TowerModel
    from towerwind.turbine import load_turbine

    text = (ROOT / "README.md").read_text()
    section = text.split("Online, in a controller loop", 1)[1]
    code = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]
    d = one_mode_tower_model().to_dict()
    d.update(turbine="windpact-1.5mw", input_offset=1.0e5, input_scale=2.0e4,
             output_offset=[0.15], output_scale=[0.03])
    TowerModel.from_dict(d).to_json(tmp_path / "tower.json")
    monkeypatch.chdir(tmp_path)
    # WindPACT above rated: 18 m/s, 20.46 rpm, about 10 deg, rated generator torque
    samples = [(0.15 + 0.005 * math.sin(0.02 * k), 20.46, 10.0, 8.4e3) for k in range(200)]
    ns = {"turbine": load_turbine("windpact-1.5mw"), "samples": samples}
    exec(compile(code, "README.md", "exec"), ns)
    assert np.isfinite(ns["e"].thrust) and np.isfinite(ns["e"].wind), ns["e"]
    assert 5.0 < ns["e"].wind < 40.0 and 5.0 < ns["wind"] < 40.0
