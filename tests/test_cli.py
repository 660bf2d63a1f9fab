"""Tests of the command line (mwd.cli): output, and one-line errors with status 2.

Reference values: thesis Table 3-1 (Bourgoyne et al. 1991) for the survey
command; the IGRF-14 field (checked in test_magnetics) for the others.
"""

import io
import warnings

import numpy as np
import pandas as pd
import pytest

from conftest import run_cli as run
from conftest import run_python_m
from mwd import data_path, reference


# the commands run in this process (conftest.run_cli calls mwd.cli.main, as python -m mwd does); a few run
# through a fresh interpreter (conftest.run_python_m) so that the entry point itself is tested


BOURGOYNE = data_path("bourgoyne_build_3deg_per_100ft.csv")
SENSORS = data_path("sensor_survey_example.csv")


def test_survey_mcm_reproduces_table_3_1():
    code, out, err = run_python_m("survey", BOURGOYNE, "--units", "ft", "--tie-on", "0,0,0")
    assert code == 0 and err == ""
    df = pd.read_csv(io.StringIO(out))
    assert list(df.columns) == ["MD", "Inc", "Azi", "TVD", "North", "East", "DLS"]
    table = reference.thesis_table("3-1")  # Table 3-1 (Bourgoyne et al. 1991), data/reference
    assert df.TVD.iloc[-1] == pytest.approx(table.loc["mcm", "tvd_ft"], abs=0.01)
    assert df.North.iloc[-1] == pytest.approx(table.loc["mcm", "north_ft"], abs=0.01)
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
    code, out, err = run_python_m("survey", "no/such.csv")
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
        (["--lat", "95", "--lon", "0", "--date", "2018-01-01"], "--lat: 95"),
        (["--lat", "51", "--lon", "361", "--date", "2018-01-01"], "--lon: 361.0 is outside [-180, 360]"),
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


# --- bad input and edge cases -------------------------------------------------------------------------------------


@pytest.mark.parametrize("command, content", [
    ("survey", "MD,Inc,Azi\n0,0,0,1\n10,5,0,2\n"),
    ("sensor-survey", "fx,fy,fz,Bx,By,Bz\n0,-9.8,0,0,1,1,7\n"),
])
def test_rows_longer_than_the_header_are_refused(tmp_path, command, content, capsys):
    # pandas would take the first column as the index and shift every column by one
    f = tmp_path / "long.csv"
    f.write_text(content)
    code, out, err = run(command, f)
    assert (code, out) == (2, "") and err.count("\n") == 1
    assert "long.csv, row 1:" in err and "fields, but the header names" in err


def test_two_columns_of_one_name_are_refused(tmp_path, capsys):
    f = tmp_path / "dup.csv"
    f.write_text("md,Inc,Azi,MD\n0,0,0,5\n10,5,0,15\n")
    code, out, err = run("survey", f)
    assert (code, out) == (2, "") and "columns md and MD both name column MD" in err and err.count("\n") == 1
    f.write_text("fx,fy,fz,Bx,By,Bz,bz\n0,-9.8,0,0,1,1,1\n")
    code, out, err = run("sensor-survey", f)
    assert (code, out) == (2, "") and "columns Bz and bz" in err


def test_rows_are_data_rows_from_1_everywhere(tmp_path, capsys):
    # the pandas tokenizer said "line 5" (a file line) for this; the package counts data rows, blank lines skipped
    f = tmp_path / "rows.csv"
    f.write_text("MD,Inc,Azi\n0,0,0\n\n10,5,0,9\n")
    code, _, err = run("survey", f)
    assert code == 2 and "rows.csv, row 2: 4 fields" in err and "line" not in err
    f.write_text("MD,Inc,Azi\n0,0,0\n\n10,5,0\n10,6,0\n")
    code, _, err = run("survey", f)
    assert code == 2 and "rows.csv, row 3, column MD" in err


@pytest.mark.parametrize("content, args, message", [
    ("MD,Inc,Azi\n-1e308,0,0\n1e308,5,0\n", [], "row 2, column MD: the course from -1e+308 to 1e+308 is longer"),
    ("MD,Inc,Azi\n0,0,0\n1.7e308,5,0\n", ["--tie-on", "1e308,0,0"], "row 2: the computed TVD is not a finite"),
])
def test_overflowing_depths_name_row_and_column(tmp_path, content, args, message, capsys):
    f = tmp_path / "big.csv"
    f.write_text(content)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way
        code, out, err = run("survey", f, *args)
    assert (code, out) == (2, "") and message in err and err.count("\n") == 1


def test_huge_sensor_readings_are_still_directions(tmp_path, capsys):
    f = tmp_path / "big.csv"
    f.write_text("fx,fy,fz,Bx,By,Bz\n1e200,-1e200,0,1e200,1e200,1e200\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, out, err = run("sensor-survey", f)
    assert code == 0 and err == ""
    assert pd.read_csv(io.StringIO(out)).Inc[0] == pytest.approx(45.0)  # atan2(|f_xz|, -fy)


@pytest.mark.parametrize("command", ["survey", "sensor-survey", "simulate", "plan"])
def test_a_folder_given_as_the_file(tmp_path, command, capsys):
    code, out, err = run(command, tmp_path)
    assert (code, out) == (2, "") and err.count("\n") == 1 and str(tmp_path) in err
    assert "folder" in err or "Is a directory" in err


@pytest.mark.parametrize("args, needed", [
    (["survey", BOURGOYNE, "--units", "ft", "--step", "1e-7"], "20,000,000,002 rows"),
    (["plan", TABLE_5_4, "--step", "1e-7"], "8,030,878,372 rows"),
    (["trajectory", TABLE_5_4, "--speed", "1e-9", "--out", "{tmp}/t"], "samples"),
    (["trajectory", TABLE_5_4, "--rate", "1e6", "--out", "{tmp}/t"], "samples"),
])
def test_runs_too_large_are_refused_up_front(tmp_path, args, needed, capsys):
    args = [str(a).replace("{tmp}", str(tmp_path)) for a in args]
    code, out, err = run(*args)
    assert (code, out) == (2, "") and err.count("\n") == 1
    assert needed in err and "limit" in err and "MemoryError" not in err
    assert not (tmp_path / "t").exists()


def test_scenario_too_slow_is_refused(tmp_path, capsys):
    f = tmp_path / "slow.yaml"
    f.write_text("plan: thesis_table_5_4.yaml\nschedule: {speed_mps: 1.0e-7}\n")
    code, out, err = run("simulate", f)
    assert (code, out) == (2, "") and err.count("\n") == 1
    assert "speed 1e-07 m/s" in err and "803,088,707,028 samples" in err and "limit of 50,000,000" in err


@pytest.mark.parametrize("args, message", [
    (["--stop-s", "-5"], "--stop-s -5 s: must be a non-negative number"),
    (["--rate", "0"], "--rate 0 Hz: must be a positive number"),
    (["--toolface-rate-deg-s", "-10"], "--toolface-rate-deg-s -10 deg/s: must be a non-negative number"),
    (["--initial-s", "inf"], "--initial-s inf s:"),
    (["--speed", "nan"], "--speed nan m/s:"),
    (["--speed", "1e-9"], "--speed 1e-09 m/s and --rate 100 Hz: the run would last"),
])
def test_trajectory_messages_name_the_options(tmp_path, args, message, capsys):
    code, out, err = run("trajectory", TABLE_5_4, *args, "--out", tmp_path / "t")
    assert (code, out) == (2, "") and message in err and err.count("\n") == 1
    for internal in ("rate_hz", "stop_duration", "toolface_rate:", "initial_stationary", "rad/s"):
        assert internal not in err


def test_simulate_seed_message_names_the_option(capsys):
    code, out, err = run("simulate", "case1", "--seed", "-1")
    assert (code, out) == (2, "") and "--seed: -1 must be a non-negative integer" in err


def test_magnetic_at_the_poles(capsys):
    # IGRF-14 from ppigrf's geocentric routine on the pole itself (theta = 0 or 180 deg, r = polar radius b):
    # Br and B_theta exist there, B_phi is 0/0. On the north pole, along meridian lon, north is -theta-hat(lon)
    # and east is theta-hat(lon + 90 deg), so the whole field is known without the package.
    import datetime as dt

    import ppigrf

    from mwd import earth

    date = dt.datetime(2020, 1, 1)
    for lat, theta in ((90, 0.0), (-90, 180.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            br, bth, _ = (float(np.ravel(v)[0]) for v in ppigrf.igrf_gc(earth.B / 1000.0, theta, 30.0, date))
            _, bth90, _ = (float(np.ravel(v)[0]) for v in ppigrf.igrf_gc(earth.B / 1000.0, theta, 30.0 + 90, date))
        horiz = np.hypot(bth, bth90)
        code, out, err = run("magnetic", "--lat", lat, "--lon", 30, "--date", "2020-01-01")
        assert code == 0 and err == ""
        row = pd.read_csv(io.StringIO(out)).iloc[0]
        assert row.total_field_nT == pytest.approx(np.hypot(br, horiz), abs=1e-3)
        assert row.dip_deg == pytest.approx(np.degrees(np.arctan2(-br, horiz)), abs=1e-4)
        if lat == 90:  # north = -theta-hat (meridian 30), east = north of meridian -60 = theta-hat of meridian 120
            assert row.declination_deg == pytest.approx(np.degrees(np.arctan2(bth90, -bth)), abs=1e-4)
        # the convention: north along the given meridian, so declination turns with longitude (+1 north, -1 south)
        code, out2, _ = run("magnetic", "--lat", lat, "--lon", 75, "--date", "2020-01-01")
        d2 = pd.read_csv(io.StringIO(out2)).declination_deg[0]
        assert (d2 - row.declination_deg + 180) % 360 - 180 == pytest.approx(45.0 if lat == 90 else -45.0, abs=1e-3)


def test_longitudes_east_of_180(tmp_path, capsys):
    west = run("magnetic", "--lat", "51.2123", "--lon", "-114.0248", "--date", "2018-01-01")
    east = run("magnetic", "--lat", "51.2123", "--lon", "245.9752", "--date", "2018-01-01")
    assert east[0] == 0 and east[1] == west[1]
    a = run("sensor-survey", SENSORS, "--lat", "51.2123", "--lon", "245.9752", "--date", "2018-01-01")
    b = run("sensor-survey", SENSORS, "--lat", "51.2123", "--lon", "-114.0248", "--date", "2018-01-01")
    assert a[0] == 0 and a[1] == b[1]
    plan = tmp_path / "east.yaml"
    plan.write_text(TABLE_5_4.read_text().replace("surface_lon: -114.0248", "surface_lon: 245.9752"))
    assert "245.9752" in plan.read_text()
    code, out, err = run("plan", plan)
    assert code == 0 and out == run("plan", TABLE_5_4)[1]


def _stamp(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_out_is_checked_before_computing(tmp_path, monkeypatch, capsys):
    from mwd import cli, scenarios

    f = tmp_path / "afile"
    f.write_text("not a folder")
    code, out, err = run("trajectory", TABLE_5_4, "--out", f)
    assert (code, out) == (2, "") and "--out:" in err and "is a file, not a folder" in err
    computed = []
    monkeypatch.setattr(scenarios, "run", lambda *a, **k: computed.append(1))
    assert cli.main(["simulate", "case1", "--out", str(f)]) == 2
    monkeypatch.setattr(cli.files.os, "access", lambda p, mode: False)  # a read-only folder (tests may run as root)
    assert cli.main(["simulate", "case1", "--out", str(tmp_path / "ro" / "run")]) == 2
    assert computed == []


def test_interrupted_trajectory_output_leaves_the_old_files(tmp_path, monkeypatch, capsys):
    from mwd import cli, kinematics

    out = tmp_path / "run"
    args = ["trajectory", str(TABLE_5_4), "--rate", "1", "--stop-s", "10", "--initial-s", "10", "--out", str(out)]
    assert cli.main(args) == 0
    old = _stamp(out)
    real = kinematics.Reference.to_frame

    def full_disk(self):
        df = real(self)

        class Broken(type(df)):
            def to_csv(self, fh, **kw):
                fh.write("t_s,md")
                raise OSError(28, "No space left on device")
        return Broken(df)

    monkeypatch.setattr(kinematics.Reference, "to_frame", full_disk)
    assert cli.main(args[:-1] + [str(out)]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert _stamp(out) == old and sorted(p.name for p in tmp_path.iterdir()) == ["run"]

    def ctrl_c(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(kinematics.Reference, "to_frame", ctrl_c)
    assert cli.main(args) == cli.EXIT_INTERRUPTED
    assert _stamp(out) == old and sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def _vertical_scenario(tmp_path):
    import yaml

    plan_file = tmp_path / "vertical.yaml"
    plan_file.write_text("name: vertical\ntype: segments\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                         "surface_elevation: 1119\nsegments:\n  - hold: 120\n")
    scn = tmp_path / "vert.yaml"
    scn.write_text(yaml.safe_dump({"name": "vertical", "plan": str(plan_file), "seed": 1,
                                   "schedule": {"speed_mps": 0.2, "stop_s": 60, "initial_s": 300}}))
    return scn


def test_simulate_vertical_well_and_figures_replaced_all_or_nothing(tmp_path, monkeypatch, capsys):
    from mwd import cli, plots

    scn = _vertical_scenario(tmp_path)
    out = tmp_path / "run"
    assert cli.main(["simulate", str(scn), "--filter", "ekf", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "nan" not in text.lower()
    rms = pd.read_csv(out / "rms.csv")
    est = pd.read_csv(out / "estimates.csv")
    assert rms.notna().all().all() and est[["toolface_deg", "azimuth_deg"]].notna().all().all()
    assert (est.azimuth_deg == 0).all() and rms.azimuth_deg[0] == 0  # the zero-inclination rule: azimuth 0
    assert 0 < rms.toolface_deg[0] < 5  # the heading (bearing of body z) error, a few tenths of a degree
    old = _stamp(out)

    def broken_figures(res, folder):
        (folder / "trajectory.png").write_bytes(b"half a figure")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plots, "save_result_figures", broken_figures)
    assert cli.main(["simulate", str(scn), "--filter", "ekf", "--seed", "2", "--out", str(out)]) == 2
    assert "cannot write the figures" in capsys.readouterr().err
    assert _stamp(out) == old and sorted(p.name for p in tmp_path.iterdir()) == ["run", "vert.yaml", "vertical.yaml"]


def test_trajectory_at_the_pole_with_magnetometer(tmp_path, capsys):
    plan = tmp_path / "pole.yaml"
    plan.write_text("name: pole\ntype: segments\nunits: m\nsurface_lat: 90\nsurface_lon: 30\nsurface_elevation: 0\n"
                    "segments:\n  - hold: 40\n")
    code, out, err = run("trajectory", plan, "--rate", "1", "--stop-s", "10", "--initial-s", "10",
                         "--date", "2020-01-01", "--out", tmp_path / "run")
    assert code == 0 and err == "", err
    im = pd.read_csv(tmp_path / "run" / "imu.csv")
    b = im[["mag_x_nT", "mag_y_nT", "mag_z_nT"]].to_numpy()
    assert np.isfinite(b).all()
    code, out, _ = run("magnetic", "--lat", 90, "--lon", 30, "--date", "2020-01-01")
    total = pd.read_csv(io.StringIO(out)).total_field_nT[0]
    assert np.linalg.norm(b[0]) == pytest.approx(total, abs=0.5)  # the field at the wellhead, in body axes


# --- simulate's speed: what it imports, the figures' child process, the smoother run after the forward pass ----------


def test_simulate_imports_neither_scipy_signal_nor_stats_nor_matplotlib():
    """The command's imports leave out what a run does not call (mwd._signal has scipy.signal's three functions)."""
    import subprocess
    import sys

    code = ("import sys; from mwd import cli; cli._import_numerics(); "
            "print([m for m in ('scipy.signal', 'scipy.stats', 'scipy.optimize', 'matplotlib') if m in sys.modules])")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "[]", p.stderr


def test_smooth_later_is_smooth_true(short_scenario):
    """simulate smooths after the forward run (scenarios.smooth_result): the numbers of run(smooth=True)."""
    from mwd import scenarios, survey_table

    now = scenarios.run(short_scenario, "ekf", smooth=True)
    later = scenarios.run(short_scenario, "ekf", smooth="later")
    assert later.smoothed is None and later.estimates.moments is not None
    assert np.array_equal(later.estimates.pos, now.estimates.pos)
    scenarios.smooth_result(later)
    for k in ("q", "v", "pos", "bg", "ba", "sigma", "cov"):
        assert np.array_equal(getattr(later.smoothed, k), getattr(now.smoothed, k)), k
    assert later.smoothed_rms.equals(now.smoothed_rms) and later.smoothed_errors.equals(now.smoothed_errors)
    assert survey_table.run_survey(later).equals(survey_table.run_survey(now))


def test_simulate_outputs_are_those_of_the_run_in_this_process(tmp_path):
    """The command's files, written by two processes, are byte for byte those of the run written here in order."""
    import warm_kernels
    import yaml

    from mwd import cli, files, metrics, plots, scenarios, survey_table

    scn_file = tmp_path / "short.yaml"
    scn_file.write_text(yaml.safe_dump({"name": "short", "plan": str(tmp_path / "plan.yaml"), "seed": 1,
                                        "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300},
                                        "sensors": {"preset": "thesis_table_5_1"}}))
    (tmp_path / "plan.yaml").write_text(warm_kernels.PLAN)  # the short well of conftest.short_scenario
    assert cli.main(["simulate", str(scn_file), "--filter", "ekf", "--out", str(tmp_path / "run")]) == 0
    res = scenarios.run(scenarios.load_scenario(scn_file), "ekf", smooth=True)
    table = res.rms.to_frame(name="x").T.reset_index(drop=True)[list(metrics.RMS_COLUMNS)]
    want = {"rms.csv": files.csv_text(table), "estimates.csv": files.csv_text(cli._estimates_frame(res)),
            "survey.csv": files.csv_text(survey_table.run_survey(res))}
    for name, text in want.items():
        assert (tmp_path / "run" / name).read_bytes() == text.encode(), name
    plots.save_result_figures(res, tmp_path / "here")  # the figures of the whole run, not of what the child got
    for name in ("trajectory.png", "errors.png"):
        assert (tmp_path / "run" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name


def _child_pids(monkeypatch):
    from mwd import cli

    pids = []
    real = cli._Child.__init__

    def init(self, *a, **k):
        real(self, *a, **k)
        pids.append(self.pid)

    monkeypatch.setattr(cli._Child, "__init__", init)
    return pids


def _reaped(pid):
    import os

    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


def test_figures_child_failures_leave_the_old_outputs(tmp_path, monkeypatch, capsys):
    """A bug in the figures' child, Ctrl-C or an error in this process: old outputs kept, the child reaped."""
    import os

    from mwd import cli, plots, scenarios

    scn = _vertical_scenario(tmp_path)
    out = tmp_path / "run"
    args = ["simulate", str(scn), "--filter", "ekf", "--out", str(out)]
    assert cli.main(args) == 0
    old = _stamp(out)
    pids = _child_pids(monkeypatch)
    leftovers = lambda: sorted(p.name for p in tmp_path.iterdir())  # noqa: E731

    def bug(res, folder):
        return 1 / 0

    monkeypatch.setattr(plots, "save_result_figures", bug)
    with pytest.raises(RuntimeError, match="ZeroDivisionError"):
        cli.main(args)
    assert _stamp(out) == old and leftovers() == ["run", "vert.yaml", "vertical.yaml"] and _reaped(pids[-1])

    def dies(res, folder):
        os._exit(3)

    monkeypatch.setattr(plots, "save_result_figures", dies)
    with pytest.raises(RuntimeError, match="ended with status"):
        cli.main(args)
    assert _stamp(out) == old and _reaped(pids[-1])

    def ctrl_c(res):
        raise KeyboardInterrupt

    monkeypatch.undo()
    pids = _child_pids(monkeypatch)
    monkeypatch.setattr(scenarios, "smooth_result", ctrl_c)  # Ctrl-C in this process, the child drawing
    assert cli.main(args) == cli.EXIT_INTERRUPTED
    assert "no output was written or changed" in capsys.readouterr().err
    assert _stamp(out) == old and leftovers() == ["run", "vert.yaml", "vertical.yaml"] and _reaped(pids[-1])

    def bad(res):
        raise ValueError("estimates: something wrong")

    monkeypatch.setattr(scenarios, "smooth_result", bad)
    assert cli.main(args) == 2
    assert "something wrong" in capsys.readouterr().err
    assert _stamp(out) == old and leftovers() == ["run", "vert.yaml", "vertical.yaml"] and _reaped(pids[-1])
