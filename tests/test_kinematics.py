"""Tests of mwd.kinematics: the drilling schedule and the reference trajectory.

Outside references: constant-acceleration kinematics (v = a t, s = a t^2 / 2);
the thesis' schedule facts (stands every 30 m, stops of at least 5 minutes,
section 2.3.4.2; Case 2 outages up to 11,060 s, so the 0.1 m/s run must last
longer); WGS-84 ECEF geometry, against which the reference velocity is
checked by central differences of the ECEF position.
"""

import numpy as np
import pytest

from mwd import attitude, earth, kinematics
from mwd.kinematics import DRILLING, STATIONARY, DrillingSchedule


def test_motion_profile_stands_stops_and_speeds():
    s = DrillingSchedule(speed=0.1, accel=0.01, stop_duration=300, initial_stationary=600, final_stationary=120)
    prof = kinematics.motion_profile(0.0, 95.0, s)
    st = prof.stations
    assert list(st.md_m) == [0.0, 30.0, 60.0, 90.0, 95.0]
    assert np.allclose((st.t_end_s - st.t_start_s).to_numpy(), [600, 300, 300, 300, 120])
    # a 30 m stand: 10 s to reach 0.1 m/s over 0.5 m, 290 s of cruise, 10 s to stop
    assert st.t_start_s[1] - st.t_end_s[0] == pytest.approx(310.0)
    t = np.linspace(0, prof.t_end, 200001)
    md, v, a, mode = prof.evaluate(t)
    assert v.max() == pytest.approx(0.1) and v.min() == 0.0
    assert np.all(np.diff(md) >= -1e-12) and md[-1] == pytest.approx(95.0)
    assert np.all(v[mode == STATIONARY] == 0)
    # a stand shorter than v^2/a (1 m here) cannot reach full speed: triangular profile, peak sqrt(a d)
    tiny = kinematics.motion_profile(0.0, 0.04, s)
    t_peak = 600 + np.sqrt(0.04 / 0.01)
    _, v2, _, _ = tiny.evaluate(np.array([t_peak]))
    assert v2[0] == pytest.approx(np.sqrt(0.01 * 0.04), rel=1e-9)


def test_case_runs_outlast_the_case_2_outages(case1_reference):
    # thesis Case 2 has outages up to 11,060 s; the 0.1 m/s run lasts longer
    assert case1_reference.t[-1] > 11060
    assert 1.5e6 < len(case1_reference) < 2.0e6
    assert len(case1_reference.stations) == 28  # surface + 26 stands of 30 m + TD


def test_schedule_validation():
    with pytest.raises(ValueError, match="speed: must be a positive number"):
        DrillingSchedule(speed=0.0)
    with pytest.raises(ValueError, match="stop_duration"):
        DrillingSchedule(stop_duration=-1)
    with pytest.raises(ValueError, match="speed option: 4"):
        DrillingSchedule.from_speed_option(4)
    assert DrillingSchedule.from_speed_option(3).speed == 0.2


def test_reference_velocity_is_the_derivative_of_position(case1_reference):
    ref = case1_reference
    idx = np.arange(1, len(ref) - 1, 1231)
    r = earth.ecef_from_geodetic(ref.lat, ref.lon, ref.h)
    v_e = (r[idx + 1] - r[idx - 1]) / (2 * ref.dt)
    v_n = np.einsum("nij,nj->ni", earth.C_en(ref.lat[idx], ref.lon[idx]), v_e)
    # central differences are exact to O(dt^2 jerk); accelerations switch at phase changes
    assert np.abs(v_n - ref.v_n[idx]).max() < 1e-6


def test_tool_axis_points_along_the_velocity_and_rests_at_stations(case1_reference):
    ref = case1_reference
    drilling = np.nonzero((ref.mode == DRILLING) & (ref.md_rate > 0.05))[0][::997]
    y_n = ref.C_bn(drilling)[:, :, 1]
    u = ref.v_n[drilling] / np.linalg.norm(ref.v_n[drilling], axis=1, keepdims=True)
    assert np.abs(np.sum(y_n * u, axis=1) - 1).max() < 1e-12
    st = ref.stations.iloc[5]
    k = (ref.t >= st.t_start_s + 1) & (ref.t <= st.t_end_s - 1)
    assert np.all(ref.v_n[k] == 0) and np.ptp(ref.q_bn[k], axis=0).max() == 0
    assert np.allclose(ref.md[k], st.md_m)


def test_toolface_turns_only_while_drilling(case1_reference):
    ref = case1_reference
    sched = ref.schedule
    dtf = np.diff(ref.tf)
    stationary = (ref.mode[1:] == STATIONARY) & (ref.mode[:-1] == STATIONARY)
    assert np.all(dtf[stationary] == 0)
    cruise = (ref.mode[1:] == DRILLING) & np.isclose(ref.md_rate[1:], sched.speed) & np.isclose(ref.md_rate[:-1], sched.speed)
    assert np.allclose(dtf[cruise], sched.toolface_rate * ref.dt, rtol=1e-9)


def test_reference_matches_plain_numpy(case1_reference, s_well, site):
    # the compiled kernel against the package's numpy functions
    ref = case1_reference
    idx = np.arange(0, len(ref), 4999)
    inc, azi, pos, _ = s_well.at(ref.md[idx])
    lat, lon, h = earth.geodetic_from_local(pos, site)
    R = earth.C_en(lat, lon) @ earth.C_en(site.lat, site.lon).T
    q = attitude.quat_from_C(R @ attitude.C_bn_from_inc_azi_tf(inc, azi, ref.tf[idx]))
    np.testing.assert_allclose(ref.q_bn[idx], q, atol=1e-14)
    np.testing.assert_allclose(ref.lat[idx], lat, atol=1e-14)
    np.testing.assert_allclose(ref.h[idx], h, atol=1e-6)
    # the surface-vertical and local-vertical inclinations differ by < 2e-4 rad per km of departure
    i_loc, _, _ = attitude.inc_azi_tf_from_C_bn(ref.C_bn(idx))
    departure = np.hypot(ref.pos_w[idx, 0], ref.pos_w[idx, 1])
    assert np.all(np.abs(i_loc - ref.inc[idx]) <= 2e-4 * departure / 1000 + 1e-12)


def test_reference_to_frame_columns(case1_reference):
    df = case1_reference.slice(0, 10).to_frame()
    assert tuple(df.columns) == kinematics.REFERENCE_COLUMNS and len(df) == 10


def test_planner_well_equals_the_geometric_construction(s_well):
    from conftest import s_well_survey

    ref = s_well_survey()
    md = np.linspace(0, ref.md[-1], 500)
    np.testing.assert_allclose(s_well.md[-1], ref.md[-1], atol=1e-9)
    np.testing.assert_allclose(s_well.at(md)[2], ref.at(md)[2], atol=1e-8)


def test_schedule_errors_name_the_fields(s_well, site):
    with pytest.raises(kinematics.ScheduleError, match=r"toolface_rate: must be a non-negative number \(rad/s\)") as e:
        DrillingSchedule(toolface_rate=-1.0)
    assert e.value.fields == ("toolface_rate",) and e.value.rule == "must be a non-negative number (rad/s)"
    with pytest.raises(kinematics.ScheduleError, match="rate_hz"):
        DrillingSchedule(rate_hz="fast")


def test_runs_too_long_are_refused_before_allocating(s_well, site):
    # 803.09 m at 1e-7 m/s: 8.03e9 s of drilling plus 26 stops of 300 s, 600 s at the start and 300 s at TD
    slow = DrillingSchedule(speed=1e-7)
    prof = kinematics.motion_profile(s_well.md[0], s_well.md[-1], slow)
    with pytest.raises(kinematics.ScheduleError, match=r"need 803,088,707,028 samples, more than the limit") as e:
        kinematics.reference_trajectory(s_well, slow, site)
    assert e.value.fields == ("speed", "rate_hz")
    assert prof.t_end == pytest.approx((s_well.md[-1] - s_well.md[0]) / 1e-7 + 26 * 300 + 900, rel=1e-6)
    with pytest.raises(kinematics.ScheduleError, match=r"stand_length: .* 803,087,837,028 stands"):
        kinematics.motion_profile(s_well.md[0], s_well.md[-1], DrillingSchedule(stand_length=1e-9))
    fast = DrillingSchedule(speed=0.2)
    n = kinematics.sample_count(kinematics.motion_profile(s_well.md[0], s_well.md[-1], fast), fast)
    assert n == len(kinematics.reference_trajectory(s_well, fast, site))
