"""Tests of the command line (mwd.cli): output, and one-line errors with status 2.

Reference values: thesis Table 3-1 (Bourgoyne et al. 1991) for the survey
command; the IGRF-14 field (checked in test_magnetics) for the others.
"""

import io
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from mwd import data_path


def run(*args):
    p = subprocess.run([sys.executable, "-m", "mwd", *map(str, args)], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


BOURGOYNE = data_path("bourgoyne_build_3deg_per_100ft.csv")
SENSORS = data_path("sensor_survey_example.csv")


def test_survey_mcm_reproduces_table_3_1():
    code, out, err = run("survey", BOURGOYNE, "--units", "ft", "--tie-on", "0,0,0")
    assert code == 0 and err == ""
    df = pd.read_csv(io.StringIO(out))
    assert list(df.columns) == ["MD", "Inc", "Azi", "TVD", "North", "East", "DLS"]
    assert df.TVD.iloc[-1] == pytest.approx(1653.99, abs=0.01)
    assert df.North.iloc[-1] == pytest.approx(954.93, abs=0.01)
    assert df.DLS.iloc[1:].to_numpy() == pytest.approx(3.0)  # deg/100 ft


def test_survey_default_tie_on_and_other_methods():
    code, out, _ = run("survey", BOURGOYNE, "--units", "ft", "--method", "tangential", "--tie-on", "0,0,0")
    assert code == 0
    assert pd.read_csv(io.StringIO(out)).TVD.iloc[-1] == pytest.approx(1628.61, abs=0.01)
    code, out, _ = run("survey", BOURGOYNE, "--units", "ft")
    df = pd.read_csv(io.StringIO(out))
    assert df.TVD.iloc[0] == df.MD.iloc[0] == 0  # first station's TVD = its MD
    code, out, _ = run("survey", BOURGOYNE, "--method", "mercury", "--tool-length", "0.0", "--units", "ft")
    assert pd.read_csv(io.StringIO(out)).TVD.iloc[-1] == pytest.approx(1653.61, abs=0.01)


def test_survey_step_resamples_along_arcs(tmp_path):
    code, out, _ = run("survey", BOURGOYNE, "--units", "ft", "--step", "30")
    assert code == 0
    df = pd.read_csv(io.StringIO(out))
    assert df.MD.iloc[-1] == 2000 and np.allclose(np.diff(df.MD.iloc[:-1]), 30)
    R = 100 / np.radians(3)
    np.testing.assert_allclose(df.TVD, R * np.sin(np.radians(df.Inc)), atol=1e-3)
    np.testing.assert_allclose(df.DLS.iloc[1:], 3.0, atol=1e-4)
    # metres: DLS per 30 m
    f = tmp_path / "m.csv"
    f.write_text("MD,Inc,Azi\n100,0,0\n130,3,45\n")
    code, out, _ = run("survey", f)
    assert pd.read_csv(io.StringIO(out)).DLS.iloc[1] == pytest.approx(3.0, abs=1e-4)


@pytest.mark.parametrize(
    "content, args, message",
    [
        ("MD,Inc\n0,0\n", [], "missing column Azi"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n10,6,0\n", [], "row 3, column MD"),
        ("MD,Inc,Azi\n0,0,0\n10,185,0\n", [], "row 2, column Inc"),
        ("MD,Inc,Azi\n0,0,0\n10,,0\n", [], "row 2, column Inc"),
        ("MD,Inc,Azi\n0,0,0\n10,nan,0\n", [], "row 2, column Inc"),
        ("MD,Inc,Azi\n0,0,0\n10,x,0\n", [], "row 2, column Inc: 'x' is not a number"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n", ["--method", "spline"], "invalid choice: 'spline'"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n", ["--units", "yd"], "invalid choice: 'yd'"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n", ["--step", "-3"], "--step"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n", ["--step", "3", "--method", "tangential"], "step"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n", ["--tie-on", "1,2"], "--tie-on"),
        ("MD,Inc,Azi\n0,0,0\n10,5,0\n", ["--method", "mercury", "--tool-length", "50"], "tool_length"),
        ("", [], "not a readable CSV"),
    ],
)
def test_survey_bad_input_is_one_line_and_status_2(tmp_path, content, args, message):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    code, out, err = run("survey", f, *args)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and message in err
    assert "Traceback" not in err
    if "row" in message or "column" in message:
        assert "bad.csv" in err


def test_missing_file():
    code, out, err = run("survey", "no/such.csv")
    assert (code, out) == (2, "") and "no/such.csv: no such file" in err and err.count("\n") == 1


def test_sensor_survey_recovers_the_stations():
    code, out, err = run("sensor-survey", SENSORS, "--lat", "51.2123", "--lon", "-114.0248", "--height-m", "1119",
                         "--date", "2018-01-01")
    assert code == 0, err
    df = pd.read_csv(io.StringIO(out))
    assert list(df.columns) == ["Inc", "AziMag", "Toolface", "AziTrue"]
    # the file was written from I = 0, 5, 15, 30, 50, 50, 45, 40 deg, true azimuth 208 deg
    np.testing.assert_allclose(df.Inc, [0, 5, 15, 30, 50, 50, 45, 40], atol=1e-3)
    np.testing.assert_allclose(df.AziTrue.iloc[1:], 208.0, atol=2e-3)
    np.testing.assert_allclose(df.Toolface.iloc[1:], [0, 90, 180, 270, 10, 200, 330], atol=1e-3)
    code, out, _ = run("sensor-survey", SENSORS)
    assert list(pd.read_csv(io.StringIO(out)).columns) == ["Inc", "AziMag", "Toolface"]


@pytest.mark.parametrize(
    "content, args, message",
    [
        ("fx,fy,fz,Bx,By\n0,-9.8,0,0,1\n", [], "missing column Bz"),
        ("fx,fy,fz,Bx,By,Bz\n0,-9.8,0,0,1,1\n0,nan,0,1,1,1\n", [], "row 2, column fy"),
        ("fx,fy,fz,Bx,By,Bz\n0,0,0,0,1,1\n", [], "row 1, columns fx/fy/fz"),
        ("fx,fy,fz,Bx,By,Bz\n0,-9.8,0,0,1,1\n", ["--lat", "51"], "give all three"),
        ("fx,fy,fz,Bx,By,Bz\n0,-9.8,0,0,1,1\n", ["--lat", "51", "--lon", "0", "--date", "2040-01-01"],
         "outside the IGRF-14"),
    ],
)
def test_sensor_survey_bad_input(tmp_path, content, args, message):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    code, out, err = run("sensor-survey", f, *args)
    assert (code, out) == (2, "") and message in err and err.count("\n") == 1


def test_magnetic_command():
    code, out, err = run("magnetic", "--lat", "51.2123", "--lon", "-114.0248", "--height-m", "1119",
                         "--date", "2018-01-01")
    assert code == 0 and err == ""
    df = pd.read_csv(io.StringIO(out))
    assert list(df.columns) == ["declination_deg", "dip_deg", "total_field_nT"]
    assert 13.5 < df.declination_deg[0] < 15.5 and 72.5 < df.dip_deg[0] < 74.5


@pytest.mark.parametrize(
    "args, message",
    [
        (["--lat", "95", "--lon", "0", "--date", "2018-01-01"], "lat_deg: 95"),
        (["--lat", "51", "--lon", "0", "--date", "1850-01-01"], "1850-01-01 is outside"),
        (["--lat", "51", "--lon", "0", "--date", "yesterday"], "'yesterday' is not a date"),
        (["--lat", "51", "--lon", "0"], "--date"),
        (["--lat", "abc", "--lon", "0", "--date", "2018-01-01"], "--lat"),
    ],
)
def test_magnetic_bad_input(args, message):
    code, out, err = run("magnetic", *args)
    assert (code, out) == (2, "") and message in err and err.count("\n") == 1


TABLE_5_4 = data_path("thesis_table_5_4.yaml")


def test_plan_command_lists_the_table_5_4_well():
    code, out, err = run("plan", TABLE_5_4)
    assert code == 0 and err == ""
    df = pd.read_csv(io.StringIO(out), keep_default_na=False)
    assert list(df.columns) == ["MD", "Inc", "Azi", "TVD", "North", "East", "DLS", "Point"]
    pts = df[df.Point != ""].set_index("Point")
    assert list(pts.index) == ["KOP", "EOB", "DOP", "EOD", "TD"]
    # thesis Table 5-4 read as 2.8 deg/10 m (R = 10 m / 2.8 deg) gives an S-well of about 803 m MD
    assert pts.loc["TD", "MD"] == pytest.approx(803.1, abs=0.1)
    assert pts.loc["DOP", "TVD"] == pytest.approx(357.74, abs=1e-3)
    assert pts.loc["TD", "TVD"] == pytest.approx(607.06, abs=1e-3)
    grid = df[df.Point == ""].MD.to_numpy()
    assert np.allclose(np.diff(grid)[:5], 30.0)


def test_plan_command_errors(tmp_path):
    bad = tmp_path / "p.yaml"
    bad.write_text("type: build-hold\nunits: m\nkop_tvd: 300\nbuild_rate: -2\ntarget_tvd: 1000\n"
                   "target_north: 500\ntarget_east: 0\n")
    code, out, err = run("plan", bad)
    assert (code, out) == (2, "") and "build_rate" in err and err.count("\n") == 1
    bad.write_text("type: [unclosed\n")
    code, out, err = run("plan", bad)
    assert (code, out) == (2, "") and "p.yaml" in err and err.count("\n") == 1
    code, out, err = run("plan", tmp_path / "none.yaml")
    assert (code, out) == (2, "") and "none.yaml" in err


def test_trajectory_command_writes_reference_and_imu(tmp_path):
    code, out, err = run("trajectory", TABLE_5_4, "--speed", "0.2", "--rate", "10", "--stop-s", "60",
                         "--out", tmp_path / "run", "--date", "2018-01-01")
    assert code == 0, err
    assert out.count("\n") == 1 and "samples at 10 Hz" in out
    ref = pd.read_csv(tmp_path / "run" / "reference.csv")
    im = pd.read_csv(tmp_path / "run" / "imu.csv")
    assert len(im) == len(ref) - 1
    assert {"t_s", "md_m", "lat_deg", "ve_mps", "qw", "inc_deg", "mode"} <= set(ref.columns)
    assert {"dtheta_x_rad", "dv_y_mps", "mag_z_nT"} <= set(im.columns)
    assert ref.md_m.iloc[-1] == pytest.approx(803.09, abs=0.01)
    # at rest in the vertical hole, the y accelerometer reads -g dt
    assert im.dv_y_mps.iloc[0] == pytest.approx(-9.8083 * 0.1, rel=1e-4)


def test_trajectory_command_errors(tmp_path):
    no_surface = tmp_path / "plan.yaml"
    no_surface.write_text("\n".join(line for line in TABLE_5_4.read_text().splitlines()
                                    if not line.startswith("surface_")))
    code, out, err = run("trajectory", no_surface, "--out", tmp_path / "x")
    assert (code, out) == (2, "") and "surface location" in err and err.count("\n") == 1
    code, out, err = run("trajectory", TABLE_5_4, "--speed", "-1", "--out", tmp_path / "y")
    assert (code, out) == (2, "") and "speed" in err and err.count("\n") == 1
    assert not (tmp_path / "y" / "reference.csv").exists()
    code, out, err = run("trajectory", TABLE_5_4, "--speed-option", "7", "--out", tmp_path / "z")
    assert (code, out) == (2, "") and "speed-option" in err


def test_simulate_command_writes_rms_and_estimates(tmp_path, short_scenario):
    import yaml

    scn = tmp_path / "short.yaml"
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                         "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\n"
                         "target_north: -80\ntarget_east: -60\n")
    scn.write_text(yaml.safe_dump({"name": "short", "plan": str(plan_file), "seed": 1,
                                   "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300}}))
    code, out, err = run("simulate", scn, "--filter", "ekf", "--out", tmp_path / "run")
    assert code == 0, err
    assert "lat_m" in out and "wrote" in out
    rms = pd.read_csv(tmp_path / "run" / "rms.csv")
    assert list(rms.columns) == ["lat_m", "lon_m", "height_m", "vn_mps", "ve_mps", "vd_mps", "inclination_deg",
                                 "toolface_deg", "azimuth_deg"]
    est = pd.read_csv(tmp_path / "run" / "estimates.csv")
    assert {"t_s", "lat_deg", "sigma_att_u"} <= set(est.columns)
    assert (tmp_path / "run" / "errors.png").exists()


def test_simulate_command_errors(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text("plan: thesis_table_5_4.yaml\nschedule: {speed_mps: fast}\n")
    code, out, err = run("simulate", bad)
    assert (code, out) == (2, "") and "schedule.speed_mps" in err and err.count("\n") == 1
    code, out, err = run("simulate", tmp_path / "none.yaml")
    assert (code, out) == (2, "") and "none.yaml" in err
