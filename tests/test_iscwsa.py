"""The ISCWSA term tables and the station-only MWD Monte Carlo.

Outside references:

* welleng 0.30 (``welleng.survey.Survey`` with ``error_model="ISCWSA MWD
  Rev5.11"`` and ``"MWD+IFR1+SAG+MS"``, and its model files
  ``welleng/errors/tool_codes/*.yaml``): the magnitudes of the term tables,
  and the 1-sigma highside, lateral, along-hole and TVD at TD of the thesis
  well (Table 5-4, 28 stations) and of the 3,000 m J well, each term alone
  as well as all together;
* closed forms a reader can check by hand: a declination error on a straight
  hold moves TD laterally by ``MD sin(I) delta``; a depth scale error moves it
  along the hole by ``eps MD``; an axial interference ``dB`` turns the azimuth
  by ``-dB sin I sin A_m / B_h`` to first order (Williamson 2000, SPE 67616);
  sag turns the inclination by ``eps sin(I)^(1/4)``.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from mwd import iscwsa, magnetics, plan_file, sensors
from mwd.survey import Survey
from mwd.units import DEG

welleng = pytest.importorskip("welleng")

DATE = "2018-01-01"
WELLENG_FILES = {"ISCWSA MWD Rev5.11": "ISCWSA MWD Rev5.11.yaml", "MWD+IFR1+SAG+MS": "A010Mc.yaml"}


def welleng_covariances(md, inc, azi, field, location, date, model="ISCWSA MWD Rev5.11"):
    """welleng's ISCWSA covariances of the stations (m, rad): NEV and HLA (n, 3, 3), and each term's NEV at TD.

    welleng's ``SurveyHeader`` takes degrees and is given the same field; its
    covariances are North-East-Vertical (down) and highside-lateral-along.
    """
    import warnings

    header = welleng.survey.SurveyHeader(
        latitude=location.lat / DEG, longitude=location.lon / DEG, altitude=location.h, survey_date=date,
        azi_reference="true", b_total=field.total, dip=field.dip / DEG, declination=field.declination / DEG,
        deg=True, depth_unit="meters")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = welleng.survey.Survey(md=md, inc=inc / DEG, azi=azi / DEG, header=header, error_model=model)
    terms = {k: np.asarray(e.cov_NEV)[-1] for k, e in s.err.errors.errors.items()}
    return {"cov_nev": np.asarray(s.cov_nev), "cov_hla": np.asarray(s.cov_hla), "terms": terms}


def _well(which):
    name = {"thesis": "thesis_table_5_4.yaml", "j3000": "example_j_well_3000m.yaml"}[which]
    plan = plan_file.load_plan(Path(__file__).resolve().parents[1] / "data" / name)
    md, inc, azi = iscwsa.plan_stations(plan, step=30.0)
    return plan, md, inc, azi


@pytest.fixture(scope="module")
def wells():
    out = {}
    for which in ("thesis", "j3000"):
        plan, md, inc, azi = _well(which)
        out[which] = (plan, md, inc, azi, magnetics.field_at(plan.surface, DATE))
    return out


def test_thesis_well_has_the_28_stations_and_the_field_of_the_text(wells):
    plan, md, inc, azi, f = wells["thesis"]
    assert md.size == 28 and md[0] == 0.0 and md[-1] == pytest.approx(plan.td)
    # IGRF 2018-01-01 at the thesis' surface location, as the chapter quotes it
    assert f.declination / DEG == pytest.approx(14.21, abs=0.01)
    assert f.dip / DEG == pytest.approx(73.38, abs=0.01)
    assert f.total == pytest.approx(56125, abs=1)


@pytest.mark.parametrize("name", list(WELLENG_FILES))
def test_term_tables_carry_welleng_model_files(name):
    src = Path(welleng.__file__).parent / "errors" / "tool_codes" / WELLENG_FILES[name]
    codes = yaml.safe_load(src.read_text())["codes"]
    model = iscwsa.load_error_model(name)
    assert sorted(model.names()) == sorted(codes)
    for t in model.terms:
        c = codes[t.name]
        assert t.magnitude == c["magnitude"] and t.propagation == c["propagation"] and t.unit == c["unit"]


@pytest.mark.parametrize("which", ["thesis", "j3000"])
@pytest.mark.parametrize("name", list(WELLENG_FILES))
def test_monte_carlo_reproduces_welleng_sigma_at_td(wells, which, name):
    plan, md, inc, azi, f = wells[which]
    sd = iscwsa.simulate_stations(md, inc, azi, f, iscwsa.load_error_model(name), 500, rng=7)
    ref = welleng_covariances(md, inc, azi, f, plan.surface, DATE, name)
    ours = np.r_[sd.sigma_hla()[-1], sd.sigma_nev()[-1, 2]]
    theirs = np.r_[np.sqrt(np.diag(ref["cov_hla"][-1])), np.sqrt(ref["cov_nev"][-1, 2, 2])]
    np.testing.assert_allclose(ours, theirs, rtol=0.15)
    if which == "thesis" and name == "ISCWSA MWD Rev5.11":
        # the numbers the chapter quotes from welleng: H 3.21, L 5.12, A 0.81, TVD 2.07 m
        np.testing.assert_allclose(theirs, [3.21, 5.12, 0.81, 2.07], atol=0.006)


@pytest.mark.parametrize("which", ["thesis", "j3000"])
def test_each_term_alone_matches_welleng(wells, which):
    """Term by term (the TI parts of a sensor pair together): the NEV sigma at TD within 10 %.

    XYM3E and XYM4E are compared as a pair: the model ties their axes to north
    and east (its weighting uses the azimuth where the physics has the
    toolface), the simulation turns them with the tool's toolface.
    """
    plan, md, inc, azi, f = wells[which]
    model = iscwsa.load_error_model("ISCWSA MWD Rev5.11")
    ref = welleng_covariances(md, inc, azi, f, plan.surface, DATE)
    sources = {}
    for t in model.terms:
        key = "XYM3E+XYM4E" if t.name in ("XYM3E", "XYM4E") else t.source
        sources.setdefault(key, []).append(t.name)
    for key, names in sources.items():
        sd = iscwsa.simulate_stations(md, inc, azi, f, model.select(names), 1000, rng=3)
        ours = np.linalg.norm(sd.sigma_nev()[-1])
        theirs = np.sqrt(np.trace(sum(ref["terms"][n] for n in names)))
        assert ours == pytest.approx(theirs, rel=0.10), key


def _hold(inc_deg=30.0, azi_deg=45.0, td=1000.0):
    md = np.arange(0.0, td + 1, 100.0)
    return md, np.full(md.size, inc_deg * DEG), np.full(md.size, azi_deg * DEG)


FIELD = magnetics.MagneticField(10 * DEG, 70 * DEG, 55000.0)


def _one(name, weighting, magnitude, propagation="systematic", unit="rad"):
    return iscwsa.ErrorModel("one", (iscwsa.ErrorTerm(name, weighting, magnitude, unit, propagation),))


def test_declination_error_on_a_hold_moves_td_laterally_by_md_sin_inc_delta():
    md, inc, azi = _hold()
    sd = iscwsa.simulate_stations(md, inc, azi, FIELD, _one("DEC", "AZ", 0.005, "global"), 500, rng=1)
    delta = sd.azi_meas[:, -1] - azi[-1]
    np.testing.assert_allclose(sd.azi_meas - azi, np.repeat(delta[:, None], md.size, 1), atol=1e-12)
    lateral = sd.errors_hla[:, -1, 1]
    np.testing.assert_allclose(lateral, md[-1] * np.sin(inc[-1]) * np.sin(delta), rtol=1e-9)
    assert np.std(lateral) == pytest.approx(md[-1] * np.sin(inc[-1]) * 0.005, rel=0.1)


def test_depth_scale_error_moves_td_along_the_hole_by_eps_md():
    md, inc, azi = _hold()
    sd = iscwsa.simulate_stations(md, inc, azi, FIELD, _one("DSF", "DSF", 5e-4, unit="-"), 200, rng=2)
    eps = sd.md_meas[:, 1] / md[1] - 1
    e = sd.errors_hla[:, -1]
    np.testing.assert_allclose(e[:, 2], eps * md[-1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(e[:, :2], 0.0, atol=1e-9)


def test_axial_interference_turns_azimuth_by_williamson_first_order():
    md, inc, azi = _hold(50.0, 80.0)
    sd = iscwsa.simulate_stations(md, inc, azi, FIELD, _one("AMIL", "AMIL", 100.0, unit="nT"), 200, rng=4)
    d_azi = sd.azi_meas[:, -1] - azi[-1]
    dB = sd.extra["draws"]["AMIL"][:, 0, 0]
    first_order = -dB * np.sin(inc[-1]) * np.sin(azi[-1] - FIELD.declination) / FIELD.horizontal
    np.testing.assert_allclose(d_azi, first_order, rtol=0.03, atol=1e-5)


def test_sag_turns_inclination_by_eps_sin_quarter_power():
    md = np.arange(0.0, 901, 100.0)
    inc = np.linspace(0.0, 80.0, md.size) * DEG
    azi = np.full(md.size, 30 * DEG)
    sd = iscwsa.simulate_stations(md, inc, azi, FIELD, _one("SAGE", "SAGE", 0.003), 100, rng=5)
    d_inc = sd.inc_meas - inc
    eps = d_inc[:, -1] / np.sin(inc[-1]) ** 0.25
    np.testing.assert_allclose(d_inc[:, 1:], eps[:, None] * np.sin(inc[1:]) ** 0.25, rtol=1e-3, atol=1e-9)


def test_error_free_model_gives_the_true_survey_and_draws_follow_the_seed():
    md, inc, azi = _hold()
    sd = iscwsa.simulate_stations(md, inc, azi, FIELD, iscwsa.ErrorModel("none", ()), 10, rng=1)
    np.testing.assert_allclose(sd.errors_nev, 0.0, atol=1e-9)
    np.testing.assert_allclose(sd.inc_meas, np.broadcast_to(inc, sd.inc_meas.shape), atol=1e-12)
    m = iscwsa.load_error_model()
    a = iscwsa.simulate_stations(md, inc, azi, FIELD, m, 20, rng=11)
    b = iscwsa.simulate_stations(md, inc, azi, FIELD, m, 20, rng=11)
    c = iscwsa.simulate_stations(md, inc, azi, FIELD, m, 20, rng=12)
    np.testing.assert_array_equal(a.pos, b.pos)
    assert not np.allclose(a.pos, c.pos)


def test_td_inside_welleng_95_percent_ellipse_in_the_binomial_share(wells):
    plan, md, inc, azi, f = wells["j3000"]
    n = 1000
    sd = iscwsa.simulate_stations(md, inc, azi, f, iscwsa.load_error_model(), n, rng=21)
    ref = welleng_covariances(md, inc, azi, f, plan.surface, DATE)
    share = iscwsa.share_inside_ellipse(sd.errors_nev[:, -1, :2], ref["cov_nev"][-1])
    half = 1.96 * np.sqrt(0.95 * 0.05 / n)
    assert 0.95 - half - 0.01 <= share <= 0.95 + half + 0.01


def test_ellipse_axes_of_a_known_covariance():
    c = np.diag([9.0, 4.0, 1.0])
    rot = np.array([[np.cos(0.3), -np.sin(0.3), 0], [np.sin(0.3), np.cos(0.3), 0], [0, 0, 1]])
    major, minor, az = iscwsa.horizontal_ellipse(rot @ c @ rot.T)
    assert (major, minor, az) == pytest.approx((3.0, 2.0, 0.3))


def test_stations_solution_is_the_listing_python_m_mwd_survey_gives():
    plan = plan_file.load_plan(Path(__file__).resolve().parents[1] / "data" / "thesis_table_5_4.yaml")
    frame, sd = iscwsa.mwd_stations(plan, sensors.load_preset("thesis_table_5_1"), n_draws=100, rng=5, draw=3)
    assert list(frame.columns) == list(iscwsa.STATION_COLUMNS) and (frame.solution == "stations").all()
    listing = Survey.from_degrees(frame.MD, frame.Inc, frame.Azi).listing()
    np.testing.assert_allclose(frame[["TVD", "North", "East"]], listing[["TVD", "North", "East"]], atol=1e-9)
    # the Table 5-1 sensors replace the model's sensor terms; the shared terms stay
    names = sd.model.names()
    assert "T51-ABZ" in names and "ABZ" not in names and "DEC-OS" in names and "AMIL" in names
    assert (frame.sigma_lateral_m.iloc[-1] > 0) and frame.ellipse_major_m.iloc[-1] >= frame.ellipse_minor_m.iloc[-1]


def test_bad_tables_and_names_raise_value_error(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("term,weighting,magnitude,unit,propagation\nX,NOPE,1,rad,random\n")
    with pytest.raises(ValueError, match=r"bad.csv, row 1, field weighting"):
        iscwsa.read_error_model(p)
    p.write_text("term,weighting,magnitude,unit,propagation\nX,AZ,-1,rad,random\n")
    with pytest.raises(ValueError, match=r"row 1, field magnitude"):
        iscwsa.read_error_model(p)
    with pytest.raises(ValueError, match="not a term"):
        iscwsa.load_error_model().select(["NOPE"])
    with pytest.raises(ValueError, match="model"):
        iscwsa.load_error_model("no such model")


def test_simulate_mwd_stations_writes_survey_csv_that_python_m_mwd_survey_reads(tmp_path, wells):
    import pandas as pd

    from conftest import run_cli

    out = tmp_path / "run"
    code, _, err = run_cli("simulate", "case1", "--filter", "mwd-stations", "--out", out)
    assert code == 0, err
    frame = pd.read_csv(out / "survey.csv")
    assert list(frame.columns) == list(iscwsa.STATION_COLUMNS) and len(frame) == 28
    code, _, err = run_cli("survey", out / "survey.csv")
    assert code == 0, err
    # the Rev5.11 shared terms with the Table 5-1 sensors: lateral at TD within 20 % of welleng's Rev5.11
    plan, md, inc, azi, f = wells["thesis"]
    ref = welleng_covariances(md, inc, azi, f, plan.surface, DATE)
    assert frame.sigma_lateral_m.iloc[-1] == pytest.approx(np.sqrt(ref["cov_hla"][-1, 1, 1]), rel=0.2)


def test_term_magnitudes_in_the_units_a_reader_knows():
    from mwd.units import DEG

    t = iscwsa.ErrorTerm("DEC-U", "AZ", 0.36 * DEG, "rad", iscwsa.PROPAGATIONS[0])
    assert t.magnitude_text() == "0.36°"
    assert iscwsa.ErrorTerm("ABZ", "ABZ", 0.004, "m/s2", iscwsa.PROPAGATIONS[0]).magnitude_text() == "0.408 mg"
    assert iscwsa.ErrorTerm("ASZ", "ASZ", 0.0005, "-", iscwsa.PROPAGATIONS[0]).magnitude_text() == "500 ppm"
