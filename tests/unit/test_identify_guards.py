"""identify refuses too little data, names a gappy validation record, and warns once
about a short horizon, about a mode it reports."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.exceptions import InputDataError
from towerwind.io import read_record, record_from_arrays, write_record
from towerwind.sysid import IdentificationWarning, identify_n4sid, identify_tower
from towerwind.sysid.identify import _slowest_oscillation
from towerwind.sysid.synthetic import two_mode_tower_data
from towerwind.sysid.tower import MIN_IDENTIFICATION_SECONDS

U11 = Path("/work/shared/data/openfast/NREL5MW_U11_TIB_s1101/NREL5MW_U11_TIB_s1101.outb")


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


def _synthetic(seconds, dt=0.05, seed=1):
    u, y, _ = two_mode_tower_data(int(round(seconds / dt)), dt=dt, seed=seed)
    t = np.arange(u.size) * dt
    return record_from_arrays(t, {"RtAeroFxh": u, "TTDspFA": y}, source=f"synthetic {seed}")


@pytest.mark.skipif(not U11.exists(), reason="OpenFAST reference records not available")
def test_short_openfast_record_is_refused_naming_the_usable_duration():
    # the acceptance tester's 90-s record: 30 s after the 60-s start-up cut gave 0.237 Hz
    ds = read_record(U11).sel(time=slice(0.0, 90.0))
    with pytest.raises(InputDataError) as exc:
        identify_tower(ds, turbine="nrel-5mw")
    msg = str(exc.value)
    assert "30 s usable" in msg and "60-90 s" in msg
    assert f"minimum is {MIN_IDENTIFICATION_SECONDS:g} s" in msg
    assert "1501 at 50 Hz after --decimate 2" in msg
    assert "longer record" in msg


def test_window_below_the_minimum_is_refused_and_at_it_accepted():
    ds = _synthetic(MIN_IDENTIFICATION_SECONDS + 20.0)
    with pytest.raises(InputDataError, match="too little data"):
        identify_tower(ds, t_min=0.0, t_max=MIN_IDENTIFICATION_SECONDS - 5.0, decimate=1,
                       order=4)
    # 130 s: above the minimum and 52 periods of the 0.4-Hz mode, but below 180 s: a warning
    with pytest.warns(IdentificationWarning, match="only 130 s to identify on"):
        m = identify_tower(ds, t_min=0.0, t_max=130.0, decimate=1, order=4)
    assert m.is_stable()


def test_too_few_periods_of_the_identified_slowest_mode_is_refused_on_a_short_window():
    # a 0.1-Hz tower: 150 s are only 15 periods, though above the duration minimum
    u, y, _ = two_mode_tower_data(4000, dt=0.05, seed=2, frequencies_hz=(0.10, 1.2))
    t = np.arange(u.size) * 0.05
    ds = record_from_arrays(t, {"RtAeroFxh": u, "TTDspFA": y}, source="slow tower")
    with pytest.raises(InputDataError, match=r"slowest lightly damped mode \(0\.1\d* Hz\)"
                                             r".*50 periods"):
        identify_tower(ds, t_min=0.0, t_max=150.0, decimate=1, order=4)
    # from 180 s on the tower mode is reliable and a slow mode only warned (200 s here)
    with pytest.warns(IdentificationWarning, match=r"\(0\.1\d* Hz\) has only 20 periods"):
        identify_tower(ds, t_min=0.0, decimate=1, order=4)


def test_nan_in_the_validation_record_names_the_validation_record(tmp_path):
    train = write_record(_synthetic(300.0, seed=1), tmp_path / "train.nc")
    bad = _synthetic(300.0, seed=2)
    bad["TTDspFA"][3000:3100] = np.nan
    val = write_record(bad, tmp_path / "val_gappy.nc")
    r = CliRunner().invoke(app, ["identify", str(train), "--t-min", "0", "--decimate", "1",
                                 "--order", "4", "--validate", str(val),
                                 "--out", str(tmp_path / "m.json")])
    assert isinstance(r.exception, InputDataError), r.output
    msg = str(r.exception)
    assert msg.startswith("validation record") and "val_gappy.nc" in msg
    assert "TTDspFA has 100 NaN" in msg and "gap-free in the scored channels" in msg
    assert not (tmp_path / "m.json").exists()


def test_short_horizon_warns_once_about_a_reported_mode():
    # 100 Hz and a 0.4-Hz mode: the automatic horizon (capped at 150) covers 0.6 of its
    # period; the first pass's own (biased) slowest mode must not draw a second warning
    u, y, _ = two_mode_tower_data(30000, dt=0.01, seed=3, frequencies_hz=(0.25, 2.7))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = identify_n4sid(u, y, 0.01, order=4)
    horizon = [str(w.message) for w in caught if issubclass(w.category, IdentificationWarning)
               and "horizon" in str(w.message)]
    assert len(horizon) == 1, horizon
    f_slow = _slowest_oscillation(m.A, m.B, m.C, m.dt)
    reported = [d["frequency_hz"] for d in m.modes()]
    assert min(abs(f - f_slow) for f in reported) < 1e-9
    assert f"({f_slow:.3g} Hz)" in horizon[0] and "largest automatic horizon" in horizon[0]
