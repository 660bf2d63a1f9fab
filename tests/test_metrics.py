"""Tests of mwd.metrics: errors of the reference against itself are zero, RMS is the root
mean square, and the thesis' Tables 5-7 and 5-8 are transcribed as printed."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from mwd import filters, metrics
from mwd.kinematics import DRILLING, STATIONARY


def test_reference_has_no_error(case1_reference):
    ref = case1_reference
    k = np.arange(100, len(ref), 1000)
    est = filters.Estimates(ref.t[k], ref.q_bn[k], ref.v_n[k], np.column_stack([ref.lat[k], ref.lon[k], ref.h[k]]),
                            np.zeros((k.size, 3)), np.zeros((k.size, 3)), np.zeros((k.size, 15)))
    e = metrics.navigation_errors(ref, est)
    vals = e[list(metrics.RMS_COLUMNS)].to_numpy()
    assert np.nanmax(np.abs(vals)) < 1e-6
    assert e.azimuth_deg.isna().any() and e.azimuth_deg.notna().any()  # undefined in the vertical section


def test_rms_and_windows():
    e = pd.DataFrame({"t_s": np.arange(4.0), **{c: [3.0, 4.0, np.nan, 0.0] for c in metrics.RMS_COLUMNS}})
    r = metrics.rms(e)
    assert r.lat_m == pytest.approx(np.sqrt((9 + 16 + 0) / 3))
    assert metrics.rms(e, 1, 2).lat_m == pytest.approx(4.0)


def test_thesis_tables_as_printed():
    u, k = metrics.thesis_table("ukf"), metrics.thesis_table("ekf")
    assert list(u.columns) == list(metrics.RMS_COLUMNS) and list(u.index) == [f"Case {i}" for i in range(1, 6)]
    assert u.loc["Case 1", "lat_m"] == 0.068 and u.loc["Case 2", "lon_m"] == 2.60  # thesis Table 5-7
    assert k.loc["Case 4", "height_m"] == 2.84 and k.loc["Case 1", "azimuth_deg"] == 0.27  # Table 5-8


def test_outage_growth():
    t = np.arange(0.0, 400.0)
    err = np.where((t >= 100) & (t < 160), (t - 100) * 0.1, 0.05)
    e = pd.DataFrame({"t_s": t, "lat_m": err, "lon_m": 0.0})
    g = metrics.outage_growth(e, [(100.0, 160.0)])
    assert g.loc[0, "largest inside (m)"] == pytest.approx(5.9)
    assert g.loc[0, "at start (m)"] == pytest.approx(0.05)


def test_vertical_well_errors_follow_the_zero_inclination_rule(site):
    # a well that never leaves the vertical: the estimate's body z points 2 deg clockwise of the truth and is
    # tilted by 0.5 deg; by mwd.attitude's rule azimuth is 0 and the toolface is the bearing of body z
    from mwd import attitude, kinematics
    from mwd.units import DEG

    ref = kinematics.stationary_reference(site, 20.0, rate_hz=10.0, azimuth=30 * DEG)
    k = np.arange(0, len(ref), 10)
    q = attitude.quat_from_inc_azi_tf(np.full(k.size, 0.5 * DEG), np.full(k.size, 40 * DEG),
                                      np.full(k.size, 352 * DEG))
    est = filters.Estimates(ref.t[k], q, ref.v_n[k], np.column_stack([ref.lat[k], ref.lon[k], ref.h[k]]),
                            np.zeros((k.size, 3)), np.zeros((k.size, 3)), np.zeros((k.size, 15)))
    e = metrics.navigation_errors(ref, est)
    # the tilted body z: h cos T + r sin T at I = 0.5, A = 40, T = -8 deg; its bearing is nearly A + T = 32 deg
    i, a, t = 0.5 * DEG, 40 * DEG, -8 * DEG
    z = np.cos(t) * np.array([np.cos(i) * np.cos(a), np.cos(i) * np.sin(a)]) + np.sin(t) * np.array(
        [-np.sin(a), np.cos(a)])
    expected = np.degrees(np.arctan2(z[1], z[0])) - 30.0
    np.testing.assert_allclose(e.toolface_deg, expected, atol=1e-9)
    assert abs(expected - 2.0) < 1e-3
    np.testing.assert_array_equal(e.azimuth_deg, 0.0)
    assert metrics.rms(e).toolface_deg == pytest.approx(abs(expected))
    assert e.inclination_deg.to_numpy() == pytest.approx(0.5)


def test_outage_growth_share_drilling():
    t = np.arange(0.0, 400.0)
    e = pd.DataFrame({"t_s": t, "lat_m": 0.1, "lon_m": 0.0})
    mode = np.where((t >= 100) & (t < 130), DRILLING, STATIONARY)  # half of the 100-160 s outage drilling
    g = metrics.outage_growth(e, [(100.0, 160.0), (300.0, 320.0)], measurements=SimpleNamespace(t=t, mode=mode))
    assert list(g["drilling (%)"]) == [50.0, 0.0]


def test_span_prints_the_range_once_when_both_ends_print_alike():
    assert metrics.span([0.079, 0.071, 0.075], ".2f") == "0.07–0.08"
    assert metrics.span([0.5, 0.5004], ".2f") == "0.50"
    with pytest.raises(ValueError, match="span: values must be finite"):
        metrics.span([1.0, float("nan")], ".2f")
