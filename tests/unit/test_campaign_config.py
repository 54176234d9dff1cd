"""Campaign configuration: validated before any work, errors name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from towerwind.campaign import load_campaign
from towerwind.exceptions import ConfigurationError

MINIMAL = """\
turbine: windpact-1.5mw
duration: 120            # s per case
wind_speeds: [14, 18]    # m/s
turbulence_intensities: [0.12, 0.16]
seeds: [1, 2]
methods: [rls]
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "campaign.yaml"
    p.write_text(text)
    return p


def test_minimal_form_is_valid(tmp_path: Path):
    cfg = load_campaign(_write(tmp_path, MINIMAL))
    cases = cfg.cases()
    assert len(cases) == 8
    assert {(c.wind_speed, c.turbulence_intensity, c.seed) for c in cases} == {
        (u, ti, s) for u in (14, 18) for ti in (0.12, 0.16) for s in (1, 2)
    }
    # documented defaults
    assert cfg.measurement == "TTDspFA" and cfg.dt == 0.01 and cfg.spinup == 30.0


def test_unknown_key_named(tmp_path: Path):
    with pytest.raises(ConfigurationError, match="unknown key 'wind_speed'"):
        load_campaign(_write(tmp_path, MINIMAL + "wind_speed: 3\n"))


def test_unknown_nested_key_named(tmp_path: Path):
    text = MINIMAL + "identification:\n  duraton: 100\n"
    with pytest.raises(ConfigurationError, match="unknown key 'identification.duraton'"):
        load_campaign(_write(tmp_path, text))


def test_empty_seed_list(tmp_path: Path):
    with pytest.raises(ConfigurationError, match="seeds is empty"):
        load_campaign(_write(tmp_path, MINIMAL.replace("seeds: [1, 2]", "seeds: []")))


def test_unknown_turbine(tmp_path: Path):
    text = MINIMAL.replace("windpact-1.5mw", "acme-9mw")
    with pytest.raises(ConfigurationError, match="turbine: .*acme-9mw"):
        load_campaign(_write(tmp_path, text))


def test_wind_speed_outside_operating_range(tmp_path: Path):
    text = MINIMAL.replace("[14, 18]", "[14, 31]")
    with pytest.raises(ConfigurationError, match="31 m/s is outside.*cut-out 25"):
        load_campaign(_write(tmp_path, text))


def test_ti_in_percent_rejected(tmp_path: Path):
    text = MINIMAL.replace("[0.12, 0.16]", "[12, 16]")
    with pytest.raises(ConfigurationError, match="turbulence intensity 12.* fraction"):
        load_campaign(_write(tmp_path, text))


def test_unknown_method(tmp_path: Path):
    with pytest.raises(ConfigurationError, match="unknown method"):
        load_campaign(_write(tmp_path, MINIMAL.replace("[rls]", "[magic]")))


def test_missing_required_key(tmp_path: Path):
    with pytest.raises(ConfigurationError, match="missing required key 'duration'"):
        load_campaign(_write(tmp_path, MINIMAL.replace("duration: 120", "")))


def test_missing_file(tmp_path: Path):
    with pytest.raises(ConfigurationError, match="not found"):
        load_campaign(tmp_path / "none.yaml")
