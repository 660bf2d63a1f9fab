"""Tests of mwd.scenarios: the five thesis cases load with the thesis' parameters, and bad
scenario files are rejected naming the key.

Outside references: thesis Tables 5-2 (initial errors), 5-3 (aiding accuracy),
5-5 and 5-6 (outage windows) and section 5.3 (speeds, shocks); the angle random
walk's growth sigma = N sqrt(T) per axis (IEEE Std 952-1997, annex C); a gyro
bias c_G f (eq. 4.8) on every axis is a rotation rate c_G g about the vertical."""

import math

import numpy as np
import pytest

from mwd import scenarios
from mwd.units import DEG, G0


def test_the_five_cases():
    c = {i: scenarios.load_scenario(f"case{i}") for i in range(1, 6)}
    assert [c[i].schedule.speed for i in range(1, 6)] == [0.1, 0.1, 0.2, 0.2, 0.1]
    assert c[2].aiding.outages[0] == (2000.0, 2060.0) and c[2].aiding.outages[-1] == (11000.0, 11060.0)  # Table 5-5
    assert c[4].aiding.outages[0] == (1200.0, 1260.0) and c[4].aiding.outages[-1] == (7100.0, 7160.0)  # Table 5-6
    assert c[1].aiding.outages == () and c[3].aiding.outages == ()
    peaks = sorted(round(s.peak / G0) for s in c[5].environment.shocks)
    assert peaks == [600, 800, 1000]  # section 5.3.3
    assert {s.duration for s in c[5].environment.shocks} == {0.1}
    a = c[1].aiding
    assert (a.md_sigma, a.zupt_sigma, a.heading_sigma) == (0.2, 0.01, pytest.approx(1 * DEG))  # Table 5-3
    assert list(c[1].position_error) == [0.2, 0.2, 0.2]  # Table 5-2
    assert c[1].model.name == "Thesis Table 5-1"


P = {"plan": "thesis_table_5_4.yaml"}


@pytest.mark.parametrize("d, message", [
    ({**P, "colour": 1}, "scenario: colour: unknown key"),
    ({**P, "aiding": {"md_sigma_m": "big"}}, r"scenario: aiding\.md_sigma_m: expected a number, got 'big' \(text\)"),
    ({**P, "aiding": {"outages_s": [[5]]}},
     r"aiding\.outages_s\[1\]: expected 2 numbers \[start, end\] in seconds, got 1"),
    ({**P, "aiding": {"outages_s": [[100, 120, 999]]}}, r"aiding\.outages_s\[1\]: expected 2 numbers .*got 3"),
    ({**P, "aiding": {"outages_s": 100}},
     r"aiding\.outages_s: expected a list of \[start, end\] pairs .*got 100 \(int\)"),
    ({**P, "aiding": {"outages_s": [[100, 160], [300, 200]]}},
     r"aiding\.outages_s\[2\]: \[300, 200\]: the end must come after the start"),
    ({**P, "aiding": {"outages_s": [[1000, 1100], [100, 160], [1050, 1200]]}},
     r"aiding\.outages_s\[3\]: \[1050, 1200\] overlaps outages_s\[1\] \[1000, 1100\]"),
    ({**P, "aiding": {"outages_s": [[100, 160], [99000, 99060]]}},
     r"aiding\.outages_s\[2\]: \[99000, 99060\] s ends after the run, which ends at 1\d{4}\.\d s"),
    ({**P, "aiding": {"outages_s": [[-60, 10]]}}, r"aiding\.outages_s\[1\]\[1\]: must not be negative"),
    ({**P, "aiding": {"cupt_while_drilling": "false"}},
     r"aiding\.cupt_while_drilling: expected true or false, got 'false' \(text\)"),
    ({**P, "aiding": {"heading_mode": "often"}}, r"aiding\.heading_mode: 'often' must be one of epoch, station"),
    ({**P, "aiding": {"velocity_form": "sideways"}}, r"aiding\.velocity_form: 'sideways' must be one of vector"),
    ({**P, "sensors": {"terms": ["wobble"]}}, r"sensors\.terms\[1\]: 'wobble' must be one of vibration, shock"),
    ({**P, "sensors": {"terms": 5}}, r"sensors\.terms: expected a list of error terms, got 5 \(int\)"),
    ({**P, "sensors": {"preset": 5}}, r"sensors\.preset: expected a preset name or file, got 5 \(int\)"),
    ({**P, "sensors": {"preset": "nope"}}, r"scenario: sensors\.preset: 'nope' not found \(presets: adxrs150"),
    ({**P, "environment": {"shocks": [{"start_s": 1, "peak_g": 5, "axis": "w"}]}},
     r"environment\.shocks\[1\]\.axis: 'w' must be one of x, y, z"),
    ({**P, "environment": {"shocks": 5}}, r"environment\.shocks: expected a list of shocks, got 5 \(int\)"),
    ({**P, "environment": {"shocks": [{"start_s": 1, "peak_g": 5, "axis": "x", "count": 2.7}]}},
     r"environment\.shocks\[1\]\.count: expected a whole number, got 2\.7"),
    ({**P, "environment": {"shocks": [{"start_s": 1, "peak_g": 5, "axis": "x", "width_s": 1}]}},
     r"environment\.shocks\[1\]\.width_s: unknown key"),
    ({**P, "environment": {"vibration_drilling_mps2": -1}},
     r"environment\.vibration_drilling_mps2: must not be negative, got -1"),
    ({**P, "environment": {"vibration_band_hz": [2, 80]}},
     r"environment\.vibration_band_hz: \[2, 80\] Hz must have low < high < 50 Hz"),
    ({**P, "schedule": {"rate_hz": 4}}, r"schedule\.rate_hz: 4 Hz samples too slowly for the default vibration band"),
    ({**P, "initial": {"alignment_s": 1e6}},
     r"initial\.alignment_s: 1e\+06 s is longer than the stationary start, schedule\.initial_s 600 s"),
    ({**P, "schedule": {"initial_s": 300}, "initial": {"alignment_s": 400}},
     r"initial\.alignment_s: 400 s is longer than the stationary start, schedule\.initial_s 300 s"),
    ({**P, "initial": {"position_error_m": [0.2, 0.2]}}, r"initial\.position_error_m: expected 3 numbers"),
    ({**P, "filter": {"q_vel": -1}}, r"filter\.q_vel: must be positive, got -1"),
    ({**P, "seed": -3}, r"seed: must be at least 0, got -3"),
    ({**P, "seed": 1.5}, r"seed: expected a whole number, got 1\.5"),
    ({}, "scenario: plan: missing"),
    ({"plan": 5}, r"scenario: plan: expected a plan file name, got 5 \(int\)"),
    ({"plan": ["a", "b"]}, r"scenario: plan: expected a plan file name, got \['a', 'b'\] \(list\)"),
    ({**P, "date": "2040-01-01"}, r"scenario: date: 2040-01-01 is outside the IGRF-14"),
    ({**P, "date": "2018-02-30"}, r"scenario: date: '2018-02-30' is not a date"),
    ({**P, "schedule": 5}, r"scenario: schedule: expected a mapping of keys, got 5 \(int\)"),
    ({**P, "schedule": {"speed_mps": 1e-7}},
     r"scenario: schedule: speed 1e-07 m/s, rate_hz 100 Hz: the run would last .* samples, more than the limit"),
    ([1, 2], r"scenario: expected a mapping \(a scenario\), got \[1, 2\] \(list\)"),
])
def test_bad_scenarios_name_the_key(d, message):
    with pytest.raises(ValueError, match=message):
        scenarios.scenario_from_dict(d)


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("text, message", [
    ("plan: thesis_table_5_4.yaml\ndate: 2018-02-30\n",
     r"x\.yaml: date: '2018-02-30' is not a date of the form YYYY-MM-DD \(day is out of range for month\)"),
    ("plan: thesis_table_5_4.yaml\naiding:\n  md_sigma_m: 0.2\n  md_sigma_m: 0.3\n",
     r"x\.yaml: aiding\.md_sigma_m: duplicated key \(lines 3 and 4\)"),
    ("plan: thesis_table_5_4.yaml\naiding: {outages_s: [[100, 120, 999]]}\n",
     r"x\.yaml: aiding\.outages_s\[1\]: expected 2 numbers"),
])
def test_bad_scenario_files_name_the_file_and_key(tmp_path, text, message):
    with pytest.raises(ValueError, match=message):
        scenarios.load_scenario(_write(tmp_path / "x.yaml", text))


def test_errors_of_the_files_a_scenario_names_name_both(tmp_path):
    plan = _write(tmp_path / "plan.yaml", "type: build-hold\nunits: m\nkop_tvd: 20\nbuild_rate: -2\ntarget_tvd: 200\n"
                                          "target_north: 50\ntarget_east: 0\n")
    with pytest.raises(ValueError, match=r"x\.yaml: plan: .*plan\.yaml: build_rate: must be positive, got -2"):
        scenarios.load_scenario(_write(tmp_path / "x.yaml", f"plan: {plan}\n"))
    (tmp_path / "latin1.yaml").write_bytes("name: Caf\xe9\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"x\.yaml: sensors\.preset: .*latin1\.yaml: not UTF-8 text"):
        scenarios.load_scenario(_write(tmp_path / "x.yaml", f"plan: thesis_table_5_4.yaml\nsensors:\n"
                                                            f"  preset: {tmp_path / 'latin1.yaml'}\n"))
    (tmp_path / "latin1.yaml").write_bytes("plan: Caf\xe9\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin1\.yaml: not UTF-8 text \(byte 0xe9 at offset 9\)"):
        scenarios.load_scenario(tmp_path / "latin1.yaml")
    with pytest.raises(ValueError, match=r"is a folder, not a scenario file"):
        scenarios.load_scenario(tmp_path)


def test_left_out_keys_take_the_dataclass_defaults():
    from mwd import aiding, filters, kinematics, sensors

    scn = scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml"})
    assert scn.schedule == kinematics.DrillingSchedule()
    assert scn.environment == sensors.Environment()
    assert scn.aiding == aiding.AidingConfig()
    assert scn.filter == filters.FilterConfig()
    assert scn.terms == sensors.TERMS and scn.model == sensors.load_preset("thesis_table_5_1")


def test_the_default_vibration_band_follows_a_slow_imu(short_scenario):
    scn = scenarios.scenario_from_dict({**P, "schedule": {"rate_hz": 10}})
    assert scn.environment.vibration_band == (2.0, 4.0)  # 0.8 of the 5 Hz Nyquist frequency
    assert scenarios.scenario_from_dict({**P, "schedule": {"rate_hz": 60}}).environment.vibration_band == (2.0, 20.0)
    scn = scenarios.scenario_from_dict({**P, "environment": {"vibration_band_hz": [3, 15]}})
    assert scn.environment.vibration_band == (3.0, 15.0)
    # a run at 10 Hz goes through, with the filter told the vibration velocity of the 2-4 Hz band
    from dataclasses import replace

    slow = replace(short_scenario, schedule=replace(short_scenario.schedule, rate_hz=10.0),
                   environment=replace(short_scenario.environment, vibration_band=(2.0, 4.0)))
    res = scenarios.run(slow, "ekf")
    assert np.all(np.isfinite(res.rms.to_numpy()))
    # v_rms = level / (2 pi) sqrt((1/f1 - 1/f2) / (f2 - f1)) for a flat spectrum over f1-f2
    expected = 2.0 / (2 * math.pi) * math.sqrt((1 / 2 - 1 / 4) / (4 - 2))
    assert res.measurements.config.vibration_velocity == pytest.approx(expected, rel=1e-12)


def test_unknown_filter(short_scenario):
    with pytest.raises(ValueError, match="filter: 'pf'"):
        scenarios.run(short_scenario, "pf")


def test_stand_drift_follows_the_angle_random_walk_and_the_g_sensitivity():
    scn = scenarios.load_scenario("case1")
    d = scenarios.stand_drift(scn, terms=("noise", "g_sensitivity"), stands=range(8, 15), seeds=range(4))
    ref_stand = 30.0 / scn.schedule.speed + scn.schedule.speed / scn.schedule.accel  # cruise plus the two ramps
    N = scn.model.gyro.white_noise  # rad/sqrt(s)
    inc = 50.0 * DEG  # the hold of the Table 5-4 well at these stands
    sigma = N * math.sqrt(ref_stand)
    # inclination: one random-walk axis; azimuth: the vertical axis and the in-plane tilt seen through 1/sin(inc)
    assert d.loc["noise", "inclination_deg"] == pytest.approx(sigma / DEG, rel=0.3)  # 28 draws
    assert d.loc["noise", "azimuth_deg"] == pytest.approx(sigma / math.sin(inc) / DEG, rel=0.3)
    # g-sensitivity on every axis: c_G g about the vertical, whatever the string rotation does
    c_g = scn.model.gyro.g_sensitivity * 9.81
    assert d.loc["g_sensitivity", "azimuth_deg"] == pytest.approx(c_g * ref_stand / DEG, rel=0.05)
    assert d.loc["g_sensitivity", "inclination_deg"] < 0.05 * d.loc["g_sensitivity", "azimuth_deg"]


def test_stand_drift_and_monte_carlo_reject_bad_arguments(short_scenario):
    from mwd import montecarlo

    with pytest.raises(ValueError, match="terms: unknown error term 'wobble'"):
        scenarios.stand_drift(short_scenario, terms=("wobble",))
    with pytest.raises(ValueError, match="stands"):
        scenarios.stand_drift(short_scenario, terms=("noise",), stands=[500])
    with pytest.raises(ValueError, match="seeds"):
        montecarlo.rms_table(short_scenario, "ekf", seeds=[])


def test_monte_carlo_rows_are_the_single_runs(short_scenario):
    from mwd import montecarlo

    mc = montecarlo.rms_table(short_scenario, "ekf", seeds=[3, 4], workers=1)
    assert list(mc.index) == [3, 4]
    one = scenarios.run(short_scenario, "ekf", seed=4).rms
    np.testing.assert_array_equal(mc.loc[4].to_numpy(), one.to_numpy())
    assert not np.array_equal(mc.loc[3].to_numpy(), mc.loc[4].to_numpy())
