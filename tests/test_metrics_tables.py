"""Tests of the reader's RMS tables of mwd.metrics and of the estimate-and-reference frame the
chapter 5 result figures draw: the reference recovered from a run's errors is the true one."""

import numpy as np
import pandas as pd
import pytest

from mwd import attitude, filters, metrics
from mwd.units import DEG


def _book():
    rng = np.random.default_rng(3)
    return pd.DataFrame(rng.uniform(0.01, 3.0, (2, 9)), index=["Case 1", "Case 3"],
                        columns=list(metrics.RMS_COLUMNS))


def test_reader_table_stacks_book_over_thesis_with_units():
    book, thesis = _book(), metrics.thesis_table("ukf")
    t = metrics.reader_table(book, thesis, "attitude")
    assert list(t.columns) == ["case", "run", "inc. (°)", "toolface (°)", "azimuth (°)"]
    assert list(t.run) == ["this book", "thesis", "ratio"] * 2
    assert list(t.case) == ["Case 1", "", "", "Case 3", "", ""]
    # thesis row as printed in Table 5-7 (Case 3: azimuth 0.22 deg)
    assert t.iloc[4]["azimuth (°)"] == f"{thesis.loc['Case 3', 'azimuth_deg']:g}" == "0.22"
    assert t.iloc[3]["inc. (°)"] == f"{book.loc['Case 3', 'inclination_deg']:#.3g}"
    r = book.loc["Case 1", "toolface_deg"] / thesis.loc["Case 1", "toolface_deg"]
    assert t.iloc[2]["toolface (°)"] == f"{r:.2f}"


def test_reader_table_groups_and_errors():
    book, thesis = _book(), metrics.thesis_table("ekf")
    assert list(metrics.reader_table(book, thesis, "position", ratio=False).columns[2:]) == ["N (m)", "E (m)",
                                                                                              "height (m)"]
    assert len(metrics.reader_table(book, thesis, "velocity", ratio=False)) == 4
    with pytest.raises(ValueError, match="group"):
        metrics.reader_table(book, thesis, "heading")
    with pytest.raises(ValueError, match="Case 9"):
        metrics.reader_table(book.rename(index={"Case 3": "Case 9"}), thesis, "position")
    missing = book.copy()
    missing.loc["Case 1", "azimuth_deg"] = np.nan
    assert metrics.reader_table(missing, thesis, "attitude").iloc[0]["azimuth (°)"] == "–"


def test_markdown_table():
    t = metrics.reader_table(_book(), metrics.thesis_table("ukf"), "velocity")
    md = metrics.markdown_table(t).splitlines()
    assert md[0] == "| case | run | vN (m/s) | vE (m/s) | vD (m/s) |"
    assert md[1] == "| --- | --- | ---: | ---: | ---: |"
    assert len(md) == 2 + len(t)
    assert md[2].split(" | ")[2] == t.iloc[0, 2]


def test_estimate_and_reference_recovers_the_truth(case1_reference):
    ref = case1_reference
    k = np.arange(50_000, len(ref), 20_000)  # past the vertical section: azimuth and toolface defined
    rng = np.random.default_rng(5)
    tilt = rng.normal(0.0, 0.2 * DEG, (k.size, 3))
    q = np.array([attitude.quat_multiply(attitude.quat_from_rotvec(d), q0) for d, q0 in zip(tilt, ref.q_bn[k])])
    pos = np.column_stack([ref.lat[k] + 1e-7, ref.lon[k] - 2e-7, ref.h[k] + 0.3])
    est = filters.Estimates(ref.t[k], q, ref.v_n[k] + 0.01, pos, np.zeros((k.size, 3)), np.zeros((k.size, 3)),
                            np.zeros((k.size, 15)))
    e = metrics.navigation_errors(ref, est)
    f = metrics.estimate_and_reference(est, e, ref.origin)
    np.testing.assert_allclose(f[["lat_m_ref", "lon_m_ref", "height_m_ref"]], ref.pos_w[k], atol=1e-6)
    np.testing.assert_allclose(f.vn_mps_ref, ref.v_n[k, 1], atol=1e-12)
    np.testing.assert_allclose(f.vd_mps_ref, -ref.v_n[k, 2], atol=1e-12)
    inc, azi, _ = attitude.inc_azi_tf_from_C_bn(ref.C_bn(k))  # the truth of navigation_errors
    np.testing.assert_allclose(f.inclination_deg_ref, inc / DEG, atol=1e-9)
    d_azi = (f.azimuth_deg_ref - azi / DEG + 180.0) % 360.0 - 180.0
    assert np.abs(d_azi).max() < 1e-9
    assert np.abs(f.lat_m_est - f.lat_m_ref).max() > 0.1  # the estimate is not the reference
    with pytest.raises(ValueError, match="rows"):
        metrics.estimate_and_reference(est, e.iloc[1:], ref.origin)
