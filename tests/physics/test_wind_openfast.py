"""Wind fields and rotor averages against the OpenFAST v5 / TurbSim reference runs.

References: shared/data/openfast (README §3.1, §3.2). The ``.outb`` files are read with
openfast-io directly, independently of towerwind's io subpackage.
"""

from __future__ import annotations

import numpy as np
import pytest
from openfast_io.FAST_output_reader import FASTOutputFile
from scipy.signal import butter, sosfiltfilt

from towerwind.wind import (
    hub_height_wind,
    iec_turbulence_parameters,
    kaimal_spectrum,
    read_bts,
    read_wind_npz,
    rotor_effective_wind_speed,
)

pytestmark = pytest.mark.openfast

# Geometry from each case's input_deck (ElastoDyn OverHang/ShftTilt/PreCone/HubRad, AeroDyn
# blade file) and README §2: (hub height, tip radius, hub radius, overhang, tilt, precone, file).
CASES = {
    "NREL5MW_U14_TIB_s1401": (90.0, 63.0, 1.5, 5.0191, 5.0, -2.5,
                              "NRELOffshrBsline5MW_AeroDyn_blade.dat"),
    "WP1.5MW_U14_TIB_s2401": (84.29, 35.0, 1.75, 3.3, 5.0, 0.0, "WP_Baseline_AeroDyn_blade.dat"),
}


@pytest.fixture(scope="module")
def outputs(openfast_dir):
    return {case: FASTOutputFile(str(openfast_dir / case / f"{case}.outb")).toDataFrame()
            for case in CASES}


@pytest.fixture(scope="module")
def fields(openfast_dir):
    return {case: read_bts(openfast_dir / case / f"{case}.bts") for case in CASES}


def _blade_span(path):
    lines = path.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if "NumBlNds" in line)
    n = int(lines[i].split()[0])
    return np.array([float(line.split()[0]) for line in lines[i + 3 : i + 3 + n]])


def _quantum(series):
    # OutFileFmt=2 stores int16 with a per-channel scale: step = range / 65535.
    return (series.max() - series.min()) / 65535.0


@pytest.mark.parametrize("case", list(CASES))
def test_bts_and_npz_hold_the_same_u(openfast_dir, fields, case):
    npz = read_wind_npz(openfast_dir / case / f"{case}_wind_u.npz")
    bts = fields[case]
    np.testing.assert_allclose(npz.u.values, bts.u.values, atol=1e-5)
    np.testing.assert_allclose(npz.y.values, bts.y.values, atol=1e-6)
    np.testing.assert_allclose(npz.z.values, bts.z.values, atol=1e-6)
    assert npz.attrs["time_offset_s"] == pytest.approx(bts.attrs["time_offset_s"], abs=1e-9)
    assert npz.attrs["hub_height"] == pytest.approx(CASES[case][0], abs=1e-4)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("source", ["bts", "npz"])
def test_hub_point_reproduces_wind1velx(openfast_dir, outputs, fields, case, source):
    df = outputs[case]
    t = df["Time_[s]"].values
    field = fields[case] if source == "bts" else read_wind_npz(
        openfast_dir / case / f"{case}_wind_u.npz")
    ref = df["Wind1VelX_[m/s]"].values
    got = hub_height_wind(field, time=t)
    rms = np.sqrt(np.mean((got.values - ref) ** 2))
    # Uniform int16 quantisation alone gives rms = step/sqrt(12); allow one full step.
    assert rms < _quantum(ref), rms
    if source == "bts":
        for comp, chan in (("v", "Wind1VelY_[m/s]"), ("w", "Wind1VelZ_[m/s]")):
            ref_c = df[chan].values
            got_c = hub_height_wind(field, time=t, component=comp).values
            assert np.sqrt(np.mean((got_c - ref_c) ** 2)) < _quantum(ref_c)


def test_wrong_time_alignment_would_be_detected(outputs, fields):
    # Guard on the test above: without time_offset_s the error is orders of magnitude larger.
    case = "NREL5MW_U14_TIB_s1401"
    df = outputs[case]
    field = fields[case].copy()
    field.attrs["time_offset_s"] = 0.0
    got = hub_height_wind(field, time=df["Time_[s]"].values[:50000])
    ref = df["Wind1VelX_[m/s]"].values[:50000]
    assert np.sqrt(np.mean((got.values - ref) ** 2)) > 100 * _quantum(ref)


@pytest.mark.parametrize("case", list(CASES))
def test_blade_point_average_tracks_rtvavgxh(openfast_dir, outputs, fields, case):
    hub, tip, rh, overhang, tilt, precone, blade_file = CASES[case]
    df = outputs[case]
    t = df["Time_[s]"].values
    keep = t >= 60.0  # README §6: discard the start-up transient
    radii = rh + _blade_span(openfast_dir / case / "input_deck" / blade_file)
    rews = rotor_effective_wind_speed(
        fields[case], hub, tip, rh, "blade_points", azimuth_deg=df["Azimuth_[deg]"].values,
        time=t, node_radii=radii, x=-overhang, precone_deg=precone, shaft_tilt_deg=tilt,
        along_shaft=True,
    ).values[keep]
    ref = df["RtVAvgxh_[m/s]"].values[keep]
    corr = np.corrcoef(rews - rews.mean(), ref - ref.mean())[0, 1]
    # RtVAvgxh is the same node average but of the disturbed inflow (tower potential flow for the
    # 5MW) minus the nodes' structural velocity (tower fore-aft, blade flap), which are small
    # against turbulence of ~2 m/s std: expect a near-identical signal.
    assert corr > 0.97, corr
    assert abs(np.mean(ref - rews)) < 0.02 * np.mean(ref)
    assert np.std(ref) == pytest.approx(np.std(rews), rel=0.05)


def test_rotation_direction_matches_openfast(outputs, fields):
    # The 3P content of the node average depends on the sense of rotation; only the OpenFAST
    # sense (clockwise looking downwind) reproduces RtVAvgxh's 3P band.
    case = "WP1.5MW_U14_TIB_s2401"
    hub, tip, rh, overhang, tilt, _, _ = CASES[case]
    df = outputs[case]
    t = df["Time_[s]"].values
    keep = t >= 60.0
    az = df["Azimuth_[deg]"].values
    sos = butter(4, [0.7, 1.4], btype="bandpass", fs=100.0, output="sos")  # 3P = 1.02 Hz
    ref = sosfiltfilt(sos, df["RtVAvgxh_[m/s]"].values)[keep]
    corr = {}
    for sense in (1.0, -1.0):
        rews = rotor_effective_wind_speed(
            fields[case], hub, tip, rh, "blade_points", azimuth_deg=sense * az, time=t,
            node_radii=np.linspace(rh, tip, 17), x=-overhang, shaft_tilt_deg=tilt)
        corr[sense] = np.corrcoef(sosfiltfilt(sos, rews.values)[keep], ref)[0, 1]
    assert corr[1.0] > 0.6 and corr[1.0] > corr[-1.0] + 0.4, corr


def test_area_average_is_smoother_than_hub_point(outputs, fields):
    # The disk average filters the small eddies, so it has less variance than the hub point and
    # correlates better with AeroDyn's rotor average than the hub point does.
    case = "NREL5MW_U14_TIB_s1401"
    hub, tip, rh, overhang, *_ = CASES[case]
    df = outputs[case]
    t = df["Time_[s]"].values
    keep = t >= 60.0
    area = rotor_effective_wind_speed(fields[case], hub, tip, rh, x=-overhang, time=t).values[keep]
    point = df["Wind1VelX_[m/s]"].values[keep]
    ref = df["RtVAvgxh_[m/s]"].values[keep]
    assert np.std(area) < 0.85 * np.std(point)
    assert np.corrcoef(area, ref)[0, 1] > np.corrcoef(point, ref)[0, 1] + 0.05


@pytest.mark.parametrize("comp", ["v", "w"])
def test_turbsim_v_w_variance_equals_our_discretised_kaimal(fields, comp):
    # TurbSim's IEC v and w are incoherent unit-amplitude random-phase sums, so the grid-mean
    # variance equals sum_k S(f_k) df over its FFT (13440 steps of 0.05 s, from the TurbSim .sum)
    # to within the 12 samples TurbSim drops: an independent check of sigma_2, sigma_3, L_2, L_3.
    p = iec_turbulence_parameters(14.0, 90.0, turbulence_class="B")
    k = {"v": 1, "w": 2}[comp]
    n_fft, dt = 13440, 0.05
    df = 1.0 / (n_fft * dt)
    f = np.arange(1, n_fft // 2) * df
    expected = np.sum(kaimal_spectrum(f, p.sigma[k], p.length_scale[k], 14.0)) * df
    realized = fields["NREL5MW_U14_TIB_s1401"][comp].var("time").values.mean()
    assert realized == pytest.approx(expected, rel=2e-3)


def test_npz_only_case_hub_point(openfast_dir):
    case = "WP1.5MW_U25_TI12_s2501"
    df = FASTOutputFile(str(openfast_dir / case / f"{case}.outb")).toDataFrame()
    field = read_wind_npz(openfast_dir / case / f"{case}_wind_u.npz")
    assert field.attrs["time_offset_s"] == pytest.approx(-45.0 / 25.0, abs=1e-5)
    ref = df["Wind1VelX_[m/s]"].values
    got = hub_height_wind(field, time=df["Time_[s]"].values).values
    assert np.sqrt(np.mean((got - ref) ** 2)) < _quantum(ref)
