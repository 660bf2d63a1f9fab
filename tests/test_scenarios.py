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


@pytest.mark.parametrize("d, message", [
    ({"plan": "thesis_table_5_4.yaml", "colour": 1}, "colour: unknown key"),
    ({"plan": "thesis_table_5_4.yaml", "aiding": {"md_sigma_m": "big"}}, r"aiding.md_sigma_m: 'big' is not a number"),
    ({"plan": "thesis_table_5_4.yaml", "aiding": {"outages_s": [[5]]}}, r"outages_s\[0\]"),
    ({"plan": "thesis_table_5_4.yaml", "sensors": {"terms": ["wobble"]}}, "unknown term 'wobble'"),
    ({"plan": "thesis_table_5_4.yaml", "environment": {"shocks": [{"start_s": 1, "peak_g": 5, "axis": "w"}]}},
     r"shocks\[0\].axis"),
    ({"plan": "thesis_table_5_4.yaml", "seed": -3}, "seed"),
    ({"plan": "thesis_table_5_4.yaml", "aiding": {"heading_mode": "often"}}, "heading_mode: 'often'"),
    ({}, "plan: missing"),
    ({"plan": "thesis_table_5_4.yaml", "date": "2040-01-01"}, "outside the IGRF-14"),
])
def test_bad_scenarios_name_the_key(d, message):
    with pytest.raises(ValueError, match=message):
        scenarios.scenario_from_dict(d)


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
    with pytest.raises(ValueError, match="terms: unknown error term 'wobble'"):
        scenarios.stand_drift(short_scenario, terms=("wobble",))
    with pytest.raises(ValueError, match="stands"):
        scenarios.stand_drift(short_scenario, terms=("noise",), stands=[500])
    with pytest.raises(ValueError, match="seeds"):
        scenarios.monte_carlo(short_scenario, "ekf", seeds=[])


def test_monte_carlo_rows_are_the_single_runs(short_scenario):
    mc = scenarios.monte_carlo(short_scenario, "ekf", seeds=[3, 4])
    assert list(mc.index) == [3, 4]
    one = scenarios.run(short_scenario, "ekf", seed=4).rms
    np.testing.assert_array_equal(mc.loc[4].to_numpy(), one.to_numpy())
    assert not np.array_equal(mc.loc[3].to_numpy(), mc.loc[4].to_numpy())
