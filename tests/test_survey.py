"""Tests of mwd.survey against published tables and independent libraries.

Sources:
* Bourgoyne, Millheim, Chenevert and Young (1991), Applied Drilling
  Engineering, the comparison reproduced as thesis Table 3-1;
* wellpathpy 0.5 (minimum curvature, tangential, balanced tangential,
  average angle, radius of curvature) and welleng (MinCurve positions and
  arc interpolation), independent implementations;
* the analytic circle: a constant-rate build is a circle of radius
  R = course / (rate in rad), so TVD = R sin I and departure = R (1 - cos I).
"""

import numpy as np
import pytest
import wellpathpy
from hypothesis import given, settings, strategies as st
from welleng.utils import MinCurve

from mwd import reference, survey
from mwd.survey import Survey, SurveyError
from mwd.units import DEG

# Thesis Table 3-1 (Bourgoyne et al. 1991): method -> (TVD ft, North ft), from data/reference/
_T31 = reference.thesis_table("3-1")
TABLE_3_1 = {m: (row.tvd_ft, row.north_ft) for m, row in _T31.iterrows()}


def bourgoyne_well():
    """0-2000 ft every 100 ft, building 3 deg/100 ft from vertical to 60 deg, due north."""
    md = np.arange(0.0, 2001.0, 100.0)
    return Survey.from_degrees(md, 0.03 * md, np.zeros_like(md), units="ft", tie_on=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("method", [m for m in TABLE_3_1 if m != "mercury"])
def test_table_3_1_five_rows(method):
    # The table prints two decimals; half a unit of the last digit plus the
    # table's own rounding of intermediate sums: 0.01 ft.
    p = bourgoyne_well().positions(method)
    tvd, north = TABLE_3_1[method]
    assert p[-1, 2] == pytest.approx(tvd, abs=0.01)
    assert p[-1, 0] == pytest.approx(north, abs=0.01)
    assert p[-1, 1] == pytest.approx(0.0, abs=1e-9)


def test_table_3_1_mercury_row_is_not_a_mercury_result():
    # Mercury = balanced tangential + L/2 * sum(t2 - t1): for this well TVD
    # moves by -L/4 and North by +L sin(60)/2 for any tool length L. The
    # table's row moves TVD by +0.01 and North by +0.17 from its balanced
    # tangential row: no single L does both, which the book explains.
    s = bourgoyne_well()
    bt = s.positions("balanced-tangential")[-1]
    for L in (0.0, 0.4, 15.0):
        p = s.positions("mercury", tool_length=L)[-1]
        assert p[2] - bt[2] == pytest.approx(-L / 4, abs=1e-9)
        assert p[0] - bt[0] == pytest.approx(L * np.sin(60 * DEG) / 2, abs=1e-9)


def test_circle_is_exact_for_mcm_and_radius_of_curvature():
    s = bourgoyne_well()
    R = 100.0 / (3.0 * DEG)
    for m in ("mcm", "radius-of-curvature"):
        p = s.positions(m)
        np.testing.assert_allclose(p[:, 2], R * np.sin(s.inc), atol=1e-9)
        np.testing.assert_allclose(p[:, 0], R * (1 - np.cos(s.inc)), atol=1e-9)
    np.testing.assert_allclose(s.dls()[1:], 3.0, atol=1e-12)


def random_listing(rng, n=25):
    md = np.concatenate([[0.0], np.cumsum(rng.uniform(5.0, 40.0, n - 1))])
    inc = np.clip(np.cumsum(rng.normal(0, 4, n)) + 30, 0.5, 120)  # passes 90 deg
    azi = np.mod(np.cumsum(rng.normal(0, 6, n)) + 350, 360)  # crosses north
    return md, inc, azi


def test_mcm_against_wellpathpy_and_welleng():
    rng = np.random.default_rng(7)
    md, inc, azi = random_listing(rng)
    p = Survey.from_degrees(md, inc, azi, tie_on=(0, 0, 0)).positions("mcm")
    tvd, n, e, dls = wellpathpy.mincurve.minimum_curvature(md, inc, azi, course_length=30)
    np.testing.assert_allclose(p, np.column_stack([n, e, tvd]), atol=1e-8)
    np.testing.assert_allclose(survey.dls(md, inc * DEG, azi * DEG)[1:], dls[1:], atol=1e-9)
    w = MinCurve(md, inc * DEG, azi * DEG)
    np.testing.assert_allclose(p, w.poss[:, [1, 0, 2]], atol=1e-8)


def test_straight_line_methods_and_roc_against_wellpathpy():
    rng = np.random.default_rng(11)
    md, inc, azi = random_listing(rng)
    azi = np.mod(azi + 130.0, 360.0)  # around 120 deg: wellpathpy averages azimuths without wrapping
    assert np.all(np.abs(np.diff(azi)) < 180)
    s = Survey.from_degrees(md, inc, azi, tie_on=(0, 0, 0))
    for ours, choice in (("tangential", "high"), ("average-angle", "avg")):
        tvd, n, e = wellpathpy.tan.tan_method(md, inc, azi, choice=choice)
        np.testing.assert_allclose(s.positions(ours), np.column_stack([n, e, tvd]), atol=1e-8)
    tvd, n, e = wellpathpy.tan.tan_method(md, inc, azi, choice="bal")
    np.testing.assert_allclose(s.positions("balanced-tangential"), np.column_stack([n, e, tvd]), atol=1e-8)
    tvd, n, e = wellpathpy.rad_curv.radius_curvature(md, inc, azi)
    np.testing.assert_allclose(s.positions("radius-of-curvature"), np.column_stack([n, e, tvd]), atol=1e-6)


def test_azimuth_through_north_is_handled():
    # 350 -> 10 deg is a 20 deg right turn, not a 340 deg left one
    md = np.array([0.0, 30.0])
    a = Survey.from_degrees(md, [45, 45], [350, 10], tie_on=(0, 0, 0))
    b = Survey.from_degrees(md, [45, 45], [-10, 10], tie_on=(0, 0, 0))
    c = Survey.from_degrees(md, [45, 45], [190, 170], tie_on=(0, 0, 0))
    for m in survey.METHODS:
        if m == "mercury":
            continue
        pa, pb, pc = a.positions(m)[-1], b.positions(m)[-1], c.positions(m)[-1]
        np.testing.assert_allclose(pa, pb, atol=1e-12)
        # mirror image through the east axis
        np.testing.assert_allclose(pa, [-pc[0], pc[1], pc[2]], atol=1e-9, err_msg=m)
        if m != "tangential":  # the others are symmetric about the mean azimuth (north)
            assert pa[1] == pytest.approx(0.0, abs=1e-9) and pa[0] > 0


def test_ratio_factor_series_matches_closed_form_at_switch():
    b = survey.RF_SERIES_LIMIT
    closed = 2 / b * np.tan(b / 2)
    assert survey.ratio_factor(b * (1 - 1e-12)) == pytest.approx(closed, rel=1e-15, abs=2e-16)
    assert survey.ratio_factor(0.0) == 1.0
    x = np.linspace(1e-6, b, 50)
    np.testing.assert_allclose(survey.ratio_factor(x), 2 / x * np.tan(x / 2), rtol=2e-14)


def test_dogleg_eq_3_1_matches_vector_angle():
    rng = np.random.default_rng(3)
    i1, i2 = rng.uniform(0, np.pi, (2, 200))
    a1, a2 = rng.uniform(0, 2 * np.pi, (2, 200))
    t1, t2 = survey.direction_nev(i1, a1), survey.direction_nev(i2, a2)
    ref = np.arccos(np.clip(np.sum(t1 * t2, -1), -1, 1))
    np.testing.assert_allclose(survey.dogleg(i1, a1, i2, a2), ref, atol=1e-7)


def test_interpolation_matches_welleng():
    rng = np.random.default_rng(5)
    md, inc, azi = random_listing(rng, 12)
    s = Survey.from_degrees(md, inc, azi, tie_on=(0, 0, 0))
    q = np.sort(rng.uniform(md[0], md[-1], 40))
    i, a, p, _ = s.at(q)
    w = MinCurve(md, inc * DEG, azi * DEG)
    np.testing.assert_allclose(p, w.interpolate(q)[:, [1, 0, 2]], atol=1e-8)
    wi, wa = w.inc_azi_at(q)
    np.testing.assert_allclose(i, wi, atol=1e-10)
    np.testing.assert_allclose(np.mod(a - wa + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-10)


def test_interpolation_outside_range_and_resample():
    s = bourgoyne_well()
    with pytest.raises(ValueError, match="outside the survey's range"):
        s.at(2100.0)
    r = s.resample(30.0)
    assert r.md[0] == 0 and r.md[-1] == 2000 and np.all(np.diff(r.md) <= 30.0 + 1e-12)
    R = 100.0 / (3.0 * DEG)
    np.testing.assert_allclose(r.positions()[:, 2], R * np.sin(r.inc), atol=1e-9)


# --------------------------- properties (hypothesis) -------------------------

angles_inc = st.floats(0.0, 179.0)
angles_azi = st.floats(-720.0, 720.0)
lengths = st.floats(0.5, 200.0)


@st.composite
def courses(draw, n_max=6):
    n = draw(st.integers(2, n_max))
    dmd = [draw(lengths) for _ in range(n - 1)]
    md = np.concatenate([[draw(st.floats(0, 3000))], np.zeros(n - 1)])
    md[1:] = md[0] + np.cumsum(dmd)
    inc = np.array([draw(angles_inc) for _ in range(n)])
    azi = np.array([draw(angles_azi) for _ in range(n)])
    # keep doglegs away from 180 deg, where a course has no unique arc
    t = survey.direction_nev(inc * DEG, azi * DEG)
    if np.any(np.sum(t[1:] * t[:-1], -1) < -0.99):
        inc = np.clip(inc, 0, 60)
    return md, inc, azi


@settings(max_examples=150, deadline=None)
@given(courses())
def test_interpolating_at_a_station_returns_the_station(c):
    md, inc, azi = c
    s = Survey.from_degrees(md, inc, azi)
    i, a, p, _ = s.at(md)
    np.testing.assert_allclose(p, s.positions(), atol=1e-9)
    np.testing.assert_allclose(i, s.inc, atol=1e-12)
    t_ours = survey.direction_nev(i, a)
    np.testing.assert_allclose(t_ours, survey.direction_nev(s.inc, s.azi), atol=1e-12)


@settings(max_examples=150, deadline=None)
@given(st.floats(0.0, 180.0), angles_azi, st.lists(lengths, min_size=1, max_size=8))
def test_straight_hold_gives_straight_line(inc, azi, dmd):
    md = np.concatenate([[0.0], np.cumsum(dmd)])
    s = Survey.from_degrees(md, np.full(md.size, inc), np.full(md.size, azi), tie_on=(0, 0, 0))
    t = survey.direction_nev(inc * DEG, azi * DEG)
    for m in survey.METHODS:
        kw = {"tool_length": min(dmd) / 2} if m == "mercury" else {}
        np.testing.assert_allclose(s.positions(m, **kw), md[:, None] * t, atol=1e-9 * max(1, md[-1]))
    np.testing.assert_allclose(s.dls(), 0.0, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(courses(n_max=2), st.floats(0.0, 1.0))
def test_splitting_a_course_and_chaining_the_halves_gives_the_whole(c, frac):
    md, inc, azi = c
    s = Survey.from_degrees(md, inc, azi)
    m = md[0] + frac * (md[1] - md[0])
    if not (md[0] < m < md[1]):
        return
    i_m, a_m, p_m, _ = s.at(m)
    split = Survey(np.array([md[0], m, md[1]]), np.array([s.inc[0], i_m[0], s.inc[1]]),
                   np.array([s.azi[0], a_m[0], s.azi[1]]), tie_on=s.tie_on)
    np.testing.assert_allclose(split.positions()[-1], s.positions()[-1], atol=1e-8 * max(1.0, md[1] - md[0]))
    np.testing.assert_allclose(split.positions()[1], p_m[0], atol=1e-9 * max(1.0, md[1]))
    # the dogleg splits in proportion to the course length (one circle)
    beta = survey.dogleg(s.inc[0], s.azi[0], s.inc[1], s.azi[1])
    b1 = survey.dogleg(s.inc[0], s.azi[0], i_m[0], a_m[0])
    assert b1 == pytest.approx(frac * beta, abs=1e-7)


# ------------------------------- bad input ------------------------------------

@pytest.mark.parametrize(
    "md, inc, azi, message",
    [
        ([0, 10, 10], [0, 1, 2], [0, 0, 0], "row 3, column MD"),
        ([0, 10, 20], [0, 181, 2], [0, 0, 0], "row 2, column Inc"),
        ([0, 10, 20], [0, -1, 2], [0, 0, 0], "row 2, column Inc"),
        ([0, 10, 20], [0, 1, np.nan], [0, 0, 0], "row 3, column Inc"),
        ([0, 10, 20], [0, 1, 2], [0, np.inf, 0], "row 2, column Azi"),
        ([], [], [], "no survey stations"),
    ],
)
def test_bad_listings_name_row_and_column(md, inc, azi, message):
    with pytest.raises(SurveyError, match=message):
        Survey.from_degrees(md, inc, azi)


def test_unknown_method_and_units():
    s = bourgoyne_well()
    with pytest.raises(ValueError, match="method: unknown survey method 'spline'"):
        s.positions("spline")
    with pytest.raises(ValueError, match="units: unknown length unit 'yd'"):
        Survey.from_degrees([0, 1], [0, 0], [0, 0], units="yd")
    with pytest.raises(ValueError, match="tool_length"):
        s.positions("mercury", tool_length=150.0)


def test_csv_round_trip_and_errors(tmp_path):
    s = bourgoyne_well()
    f = tmp_path / "s.csv"
    survey.write_survey_csv(s, f)
    r = survey.read_survey_csv(f, units="ft", tie_on=(0, 0, 0))
    np.testing.assert_allclose(r.positions(), s.positions(), atol=1e-4)
    bad = tmp_path / "bad.csv"
    bad.write_text("MD,Inc\n0,0\n")
    with pytest.raises(SurveyError, match=r"bad.csv: missing column Azi"):
        survey.read_survey_csv(bad)
    bad.write_text("md , INC, azi\n0,0,0\n10,abc,0\n")
    with pytest.raises(SurveyError, match=r"bad.csv, row 2, column Inc: 'abc' is not a number"):
        survey.read_survey_csv(bad)


def test_listing_step_limit_gives_the_row_count():
    assert survey.check_listing_step(0.0, 100.0, 30.0) == 5  # 0, 30, 60, 90 and the last depth
    assert len(survey.listing_grid(0.0, 100.0, 30.0)) == 5
    with pytest.raises(ValueError, match=r"--step: 1e-06 over MD 0 to 100 would list 100,000,002 rows, more than "
                                         r"the limit of 10,000,000"):
        survey.check_listing_step(0.0, 100.0, 1e-6, "--step")
    s = Survey.from_degrees([0, 1e300], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="step: 30 over MD 0 to 1e\\+300 would list"):
        s.listing(step=30)
