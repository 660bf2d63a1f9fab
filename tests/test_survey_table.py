"""survey.csv (mwd.survey_table) and how the survey command reads it.

The ellipse and the HLA rotation are checked against covariances worked by
hand: for ``[[a, b], [b, c]] = [[5, 2], [2, 2]]`` m^2 the eigenvalues are
``3.5 +- 2.5`` = 6 and 1 m^2, the major axis at ``atan2(4, 3) / 2`` =
26.565 deg from North; a horizontal hole heading East has its highside along
-Vertical, its lateral along -North and its along-hole axis along East.
"""

import io

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import run_cli
from mwd import filters, survey, survey_table
from mwd.units import DEG

COLUMNS = ["solution", "MD", "Inc", "Azi", "TVD", "North", "East", "sigma_north_m", "sigma_east_m", "sigma_tvd_m",
           "ellipse_major_m", "ellipse_minor_m", "ellipse_major_azi_deg", "sigma_highside_m", "sigma_lateral_m",
           "sigma_along_m"]


def _solution(inc_deg, azi_deg, cov):
    n = len(inc_deg)
    return survey_table.SurveySolution("forward", np.arange(n) * 30.0, np.asarray(inc_deg) * DEG,
                                       np.asarray(azi_deg) * DEG, np.zeros((n, 3)), np.asarray(cov, float))


def test_ellipse_and_hla_worked_by_hand():
    C = np.array([[5.0, 2.0, 0.5], [2.0, 2.0, -0.3], [0.5, -0.3, 9.0]])
    df = survey_table.survey_frame([_solution([90.0, 0.0], [90.0, 0.0], [C, C])])
    assert list(df.columns) == COLUMNS
    r = df.iloc[0]
    assert r.ellipse_major_m == pytest.approx(np.sqrt(6.0), rel=1e-12)
    assert r.ellipse_minor_m == pytest.approx(1.0, rel=1e-12)
    assert r.ellipse_major_azi_deg == pytest.approx(26.56505117707799, abs=1e-9)
    assert (r.sigma_north_m, r.sigma_east_m, r.sigma_tvd_m) == pytest.approx((np.sqrt(5), np.sqrt(2), 3.0))
    # horizontal, heading East: highside -V, lateral -N, along-hole E
    assert (r.sigma_highside_m, r.sigma_lateral_m, r.sigma_along_m) == pytest.approx((3.0, np.sqrt(5), np.sqrt(2)))
    # vertical, azimuth 0: highside N, lateral E, along-hole V
    v = df.iloc[1]
    assert (v.sigma_highside_m, v.sigma_lateral_m, v.sigma_along_m) == pytest.approx((np.sqrt(5), np.sqrt(2), 3.0))


def test_ellipse_axis_in_the_second_quadrant_and_circle():
    # major axis at 120 deg: the covariance R diag(16, 4) R^T, R the rotation by 120 deg from North to East
    th = 120 * DEG
    u, w = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
    C2 = 16 * np.outer(u, u) + 4 * np.outer(w, w)
    major, minor, azi = survey_table.horizontal_ellipse(C2)
    assert (major, minor, azi) == pytest.approx((4.0, 2.0, 120.0))
    major, minor, _ = survey_table.horizontal_ellipse(np.eye(2) * 0.25)
    assert (major, minor) == pytest.approx((0.5, 0.5))


def test_hla_along_hole_axis_is_the_survey_direction():
    inc, azi = np.array([10.0, 47.0, 130.0]) * DEG, np.array([5.0, 208.2, 300.0]) * DEG
    U = survey_table.hla_axes(inc, azi)
    np.testing.assert_allclose(U[:, 2], survey.direction_nev(inc, azi), atol=1e-15)
    np.testing.assert_allclose(U @ U.transpose(0, 2, 1), np.repeat(np.eye(3)[None], 3, 0), atol=1e-15)


def test_filter_covariance_turned_from_enu_to_nev(site):
    P = np.zeros((1, 15, 15))
    P[0, :3, :3] = np.diag([1.0, 4.0, 9.0])  # East, North, Up
    P[0, 0, 2] = P[0, 2, 0] = 0.6  # East-Up: East-Down is -0.6
    q = np.array([[1.0, 0.0, 0.0, 0.0]])
    est = filters.Estimates(np.zeros(1), q, np.zeros((1, 3)), np.array([[site.lat, site.lon, site.h]]),
                            np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 15)), cov=P)
    s = survey_table.from_estimates("forward", est, site, [0], [0.0])
    np.testing.assert_allclose(s.cov_nev[0], [[4.0, 0.0, 0.0], [0.0, 1.0, -0.6], [0.0, -0.6, 9.0]])
    np.testing.assert_allclose(s.nev[0], 0.0, atol=1e-9)


def test_survey_frame_refuses_a_covariance_of_the_wrong_shape():
    with pytest.raises(ValueError, match="cov_nev"):
        survey_table.survey_frame([_solution([1.0, 2.0], [3.0, 4.0], np.zeros((2, 2, 2)))])


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    plan = d / "plan.yaml"
    plan.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                    "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\n"
                    "target_north: -80\ntarget_east: -60\n")
    scn = d / "short.yaml"
    scn.write_text(yaml.safe_dump({"name": "short", "plan": str(plan), "seed": 1,
                                   "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300}}))
    code, out, err = run_cli("simulate", scn, "--filter", "ekf", "--survey-step", "10", "--out", d / "run")
    assert code == 0, err
    return d, scn, pd.read_csv(d / "run" / "survey.csv")


def test_simulate_writes_survey_csv(simulated):
    d, _, df = simulated
    assert list(df.columns) == COLUMNS
    assert sorted(df.solution.unique()) == ["forward", "smoothed"]
    fw, sm = df[df.solution == "forward"], df[df.solution == "smoothed"]
    np.testing.assert_array_equal(fw.MD.to_numpy(), sm.MD.to_numpy())
    assert np.all(np.diff(fw.MD.to_numpy()) > 0)
    # every station of the run, plus the 10 m grid between them
    from mwd import scenarios

    ref = scenarios.error_free(scenarios.load_scenario(d / "short.yaml")).ref
    assert set(np.round(ref.stations.md_m, 6)) <= set(np.round(fw.MD, 6))
    st = ref.stations.md_m.to_numpy()
    grid = np.array([g for g in np.arange(0.0, st[-1], 10.0) if np.abs(st - g).min() > 1e-6])
    others = np.sort(np.setdiff1d(np.round(fw.MD, 6), np.round(st, 6)))
    assert others.size == grid.size and np.all((others >= grid) & (others < grid + 0.2 + 1e-9))  # 0.2 m/s, 1 Hz
    # the smoother's sigmas are no larger than the forward filter's, and the last epoch's are the same
    for c in ("sigma_north_m", "sigma_east_m", "sigma_tvd_m", "sigma_lateral_m"):
        assert np.all(sm[c].to_numpy() <= fw[c].to_numpy() * (1 + 1e-9))
    # positions are from the wellhead: TVD close to the plan's at TD
    assert fw.TVD.iloc[-1] == pytest.approx(220.0, abs=3.0)


def test_survey_command_reads_one_solution_of_survey_csv(simulated):
    d, _, df = simulated
    f = d / "run" / "survey.csv"
    code, out, err = run_cli("survey", f)
    assert (code, out) == (2, "") and err.count("\n") == 1 and "--solution" in err and "forward, smoothed" in err
    code, out, err = run_cli("survey", f, "--solution", "nowhere")
    assert (code, out) == (2, "") and "nowhere" in err and err.count("\n") == 1
    sm = df[df.solution == "smoothed"]
    code, out, err = run_cli("survey", f, "--solution", "smoothed", "--tie-on", "0,0,0")
    assert code == 0, err
    listing = pd.read_csv(io.StringIO(out))
    np.testing.assert_allclose(listing.MD, sm.MD, atol=1e-4)
    np.testing.assert_allclose(listing.Inc, sm.Inc, atol=1e-4)
    # minimum curvature through the smoothed angles lands within a metre of the smoothed positions
    assert np.abs(listing.TVD.to_numpy() - sm.TVD.to_numpy()).max() < 1.0
    sm = sm.reset_index(drop=True)
    assert np.hypot(listing.North - sm.North, listing.East - sm.East).max() < 1.0


def test_survey_solution_on_a_plain_listing_and_step_errors(tmp_path, simulated):
    from mwd import data_path

    code, out, err = run_cli("survey", data_path("bourgoyne_build_3deg_per_100ft.csv"), "--solution", "forward")
    assert (code, out) == (2, "") and "no solution column" in err and err.count("\n") == 1
    _, scn, _ = simulated
    code, out, err = run_cli("simulate", scn, "--filter", "ekf", "--survey-step", "-5", "--out", tmp_path / "r")
    assert (code, out) == (2, "") and "--survey-step" in err and not (tmp_path / "r").exists()
