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


def _mapping(**over) -> dict:
    base = {"turbine": "windpact-1.5mw", "duration": 60.0, "wind_speeds": [18.0]}
    return {**base, **over}


def test_grid_sized_to_the_rotor():
    # 120 m (thesis) covers the 70-m WindPACT rotor, not the 126-m NREL 5 MW one
    assert load_campaign(_mapping()).grid_width == 120.0
    assert load_campaign(_mapping(turbine="nrel-5mw", wind_speeds=[12.0])).grid_width == 145.0
    assert load_campaign(_mapping(turbine="nrel-5mw", wind_speeds=[12.0],
                                  grid_width=160)).grid_width == 160.0


def test_nrel_5mw_case_field_covers_the_rotor(monkeypatch):
    """The settings run_case simulates the 5 MW with give a field covering its rotor."""
    from towerwind import pipeline
    from towerwind.campaign import cases
    from towerwind.turbine import load_turbine
    from towerwind.wind.rotor_average import check_field_covers_rotor

    cfg = load_campaign(_mapping(turbine="nrel-5mw", wind_speeds=[12.0]))
    seen = {}

    class Stop(Exception):
        pass

    def capture(*args, **kwargs):
        seen.update(kwargs)
        raise Stop

    monkeypatch.setattr(cases, "load_calibration", lambda *a: {})
    monkeypatch.setattr(pipeline, "simulate_case", capture)
    spec = cfg.cases()[0].model_dump(mode="json")
    with pytest.raises(Stop):
        cases.run_case(spec, cfg.model_dump(mode="json"), "unused.json")
    t = load_turbine("nrel-5mw")
    field = pipeline.case_field(t, 12.0, 0.16, 2.0, 1, grid_width=seen["grid_width"],
                                grid_points=seen["grid_points"])
    check_field_covers_rotor(field, t.rotor.hub_height, t.rotor.tip_radius)  # no raise


def test_grid_width_must_cover_rotor_and_stay_above_ground():
    with pytest.raises(ConfigurationError, match="grid_width 120 m does not cover the rotor"):
        load_campaign(_mapping(turbine="nrel-5mw", wind_speeds=[12.0], grid_width=120))
    with pytest.raises(ConfigurationError, match="grid_width 190 m .* below ground"):
        load_campaign(_mapping(turbine="nrel-5mw", wind_speeds=[12.0], grid_width=190))


def test_identification_minimum_names_the_key():
    from towerwind.sysid.tower import RELIABLE_IDENTIFICATION_SECONDS

    with pytest.raises(ConfigurationError, match="identification.duration.*at least 180 s") as e:
        load_campaign(_mapping(identification={"duration": 150}))
    assert "--t-min" not in str(e.value)
    cfg = load_campaign(_mapping(identification={"duration": RELIABLE_IDENTIFICATION_SECONDS}))
    assert cfg.identification.duration == 180.0


def test_accelerometer_refuses_static_level_methods():
    with pytest.raises(ConfigurationError,
                       match=r"\['rls', 'augmented'\].*YawBrTAxp.*methods: \[fused\]"):
        load_campaign(_mapping(measurement="YawBrTAxp", methods=["rls", "augmented", "fused"]))
    # its default methods can run on it; a deflection keeps the thesis's rls
    assert load_campaign(_mapping(measurement="YawBrTAxp")).methods == ["fused"]
    assert load_campaign(_mapping()).methods == ["rls"]
    assert load_campaign(_mapping(measurement="YawBrTAxp",
                                  methods=["fused", "rotor-ekf"])).methods == ["fused",
                                                                              "rotor-ekf"]
