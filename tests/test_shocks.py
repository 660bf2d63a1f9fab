"""Tests of mwd.shocks: saturation detection, intervals, coasting and inflation worked by hand; the gate's
thresholds against the published chi-square table; the gate in the compiled EKF against the Python EKF; a
shock while drilling found at its time and its damage removed.

Outside references: the 99.9 % quantiles of chi-square with 1 and 3 degrees of freedom, 10.828 and 16.266,
are those of the standard tables (e.g. NIST/SEMATECH e-Handbook of Statistical Methods, §1.3.6.7.4, upper
critical values of the chi-square distribution). The Table 5-1 g-sensitivity (5 deg/h/g) and the STIM300's
10 g accelerometer range are the preset's, from the thesis and the datasheet.
"""

from dataclasses import replace

import numpy as np
import pytest

from mwd import filters, imu, scenarios, sensors, shocks
from mwd.units import DEG, G0, HOUR
from mwd.updates import KIND_NAMES


def _still(n=300, dt=0.01):
    """n samples at rest: 0.001 rad/s about z, 9.8 m/s^2 along y."""
    t = dt * np.arange(1, n + 1)
    return imu.IMUData(t, np.tile([0.0, 0.0, 1e-3 * dt], (n, 1)), np.tile([0.0, 9.8 * dt, 0.0], (n, 1)), dt)


def test_a_single_saturated_pulse_is_found_and_nothing_else():
    model = sensors.load_preset("thesis_table_5_1")
    data = _still()
    rng = model.accel.range  # 10 g
    data.dv[150, 0] = rng * data.dt  # clipped at the range
    data.dv[151, 0] = 0.999 * rng * data.dt  # a large reading below the range is not a shock
    flags = shocks.saturated(data, model)
    assert np.flatnonzero(flags).tolist() == [150]
    # a gyro reading at its 400 deg/s range, negative, is one too
    data.dtheta[40, 2] = -400 * DEG * data.dt
    assert np.flatnonzero(shocks.saturated(data, model)).tolist() == [40, 150]
    # a unit without a range has no saturation
    assert not shocks.saturated(data, sensors.SensorModel()).any()


def test_intervals_merge_within_the_guard_and_end_after_it():
    flags = np.zeros(1000, bool)
    flags[[100, 101, 105, 600]] = True  # 100-105 within 0.1 s of each other; 600 alone
    spans = shocks.intervals(flags, 0.01, guard_s=0.1)
    # first span: samples 100..105, ending 0.1 s (10 samples) after the last -> [100, 116)
    assert spans.tolist() == [[100, 116], [600, 611]]
    assert shocks.intervals(np.zeros(10, bool), 0.01, 0.1).shape == (0, 2)


def test_coasting_holds_the_mean_increment_before_the_interval():
    data = _still(300)
    data.dv[90:100, 1] += 0.001 * np.arange(10)  # a changing force over the window before the span
    out = shocks.coast(data, [[100, 110]], window_s=0.1)
    np.testing.assert_array_equal(out.dv[100:110], np.tile(data.dv[90:100].mean(axis=0), (10, 1)))
    np.testing.assert_array_equal(out.dv[:100], data.dv[:100])
    np.testing.assert_array_equal(out.dv[110:], data.dv[110:])
    assert data.dv[100, 1] == 9.8 * data.dt  # the input is not changed
    # samples of an earlier span are not part of the window
    out2 = shocks.coast(data, [[95, 100], [100, 105]], window_s=0.1)
    np.testing.assert_array_equal(out2.dv[100], data.dv[90:95].mean(axis=0))


def test_inflation_by_hand_for_the_table_5_1_unit():
    model = sensors.load_preset("thesis_table_5_1")
    add = shocks.inflation(model, 10, 0.01, 1000 * G0)
    # attitude: 5 deg/h/g x 1000 g for 0.1 s = 500 deg/h * 0.1 s; coasting: 1 deg/s x 0.1 s
    att = (5 * DEG / HOUR / G0 * 1000 * G0 * 0.1) ** 2 + (1 * DEG * 0.1) ** 2
    np.testing.assert_allclose(add[6:9], att, rtol=1e-12)
    np.testing.assert_allclose(add[9:12], (0.01 * DEG / HOUR / G0 * 1000 * G0) ** 2, rtol=1e-12)  # 10 deg/h
    np.testing.assert_allclose(add[12:15], (1e-6 * 1000 * G0) ** 2, rtol=1e-12)  # 1 ppm of 1000 g
    assert not add[:6].any()
    no_coast = shocks.inflation(model, 10, 0.01, 1000 * G0, coasted=False)
    np.testing.assert_allclose(no_coast[6:9], (5 * DEG / HOUR * 1000 * 0.1) ** 2, rtol=1e-12)


def test_gate_thresholds_are_the_chi_square_table():
    th = shocks.gate_thresholds([3, 1, 3, 3, 1, 0], 0.999)
    np.testing.assert_allclose(th[:5], [16.266, 10.828, 16.266, 16.266, 10.828], atol=1e-3)
    assert th[5] == np.inf  # a kind without rows is never rejected


def test_detection_settings_are_checked():
    with pytest.raises(ValueError, match="probability"):
        shocks.ShockDetection(probability=1.5)
    with pytest.raises(ValueError, match="max_consecutive"):
        shocks.ShockDetection(max_consecutive=0)
    with pytest.raises(ValueError, match=r"s\.yaml: shock_detection: probability: 7"):
        scenarios.scenario_from_dict({"name": "x", "plan": "thesis_table_5_4.yaml",
                                      "shock_detection": {"probability": 7}}, source="s.yaml")


def test_detection_on_a_quiet_run_changes_nothing(short_scenario, short_run):
    # no saturation: no interval, no coasting, no inflation - the same run, bit for bit
    on = replace(short_scenario, shock_detection=shocks.ShockDetection(enabled=True))
    a = short_run("ekf")
    b = scenarios.run(on, "ekf")
    np.testing.assert_array_equal(a.estimates.pos, b.estimates.pos)
    np.testing.assert_array_equal(a.estimates.sigma, b.estimates.sigma)
    assert len(b.shock_log.intervals_s) == 0 and b.shock_log.rejected == []


def test_the_compiled_ekf_gates_as_the_python_ekf(short_scenario):
    # a tight gate (50 %) rejects many updates: both EKF paths must reject the same ones
    det = shocks.ShockDetection(gate=True, probability=0.6, max_consecutive=2)
    scn = replace(short_scenario, shock_detection=det)
    a = scenarios.run(scn, "ekf")
    b = scenarios.run(scn, "ekf", filter_options={"compiled": False})
    assert a.estimates.rejected.sum() > 50
    np.testing.assert_array_equal(a.estimates.rejected, b.estimates.rejected)
    assert a.estimates.updates == b.estimates.updates
    np.testing.assert_allclose(a.estimates.pos[:, 2], b.estimates.pos[:, 2], rtol=0, atol=1e-5)
    np.testing.assert_allclose(a.estimates.sigma, b.estimates.sigma, rtol=1e-5)
    # never more than max_consecutive rejections of one kind in a row
    for c in range(len(KIND_NAMES)):
        r = a.estimates.rejected[:, c].astype(int)
        runs = np.diff(np.flatnonzero(np.diff(np.r_[0, r, 0])))[::2] if r.any() else [0]
        assert max(runs) <= 2
    # the log names time and kind of each rejection
    t, kind, nis = a.shock_log.rejected[0]
    i = int(np.flatnonzero(a.estimates.t == t)[0])
    assert a.estimates.rejected[i, KIND_NAMES.index(kind)] and nis > 0


def test_a_shock_while_drilling_is_found_and_its_damage_removed(short_scenario, short_run):
    ref = scenarios.error_free(short_scenario).ref
    drilling = np.flatnonzero(ref.mode == 1)
    t0 = float(ref.t[drilling[len(drilling) // 2]])
    env = replace(short_scenario.environment,
                  shocks=(sensors.Shock(start=t0, peak=1000 * G0, axis=0, duration=0.1, count=3, interval=6.0),))
    hit = replace(short_scenario, environment=env)
    off = scenarios.run(hit, "ekf")
    on = scenarios.run(replace(hit, shock_detection=shocks.ShockDetection(enabled=True)), "ekf")
    iv = on.shock_log.intervals_s
    assert len(iv) == 3
    np.testing.assert_allclose(iv[:, 0], t0 + 6.0 * np.arange(3), atol=0.011)
    quiet = short_run("ekf").rms
    pos = ["lat_m", "lon_m", "height_m"]
    assert (off.rms[pos] - quiet[pos]).max() > 2 * (on.rms[pos] - quiet[pos]).max()


def test_run_filter_checks_the_recovery_arrays(short_scenario):
    with pytest.raises(ValueError, match="inflate: shape"):
        filters._check_recovery(np.zeros((3, 15)), None, 4)
    with pytest.raises(ValueError, match="gate: shape"):
        filters._check_recovery(None, np.zeros(2), 4)


def test_a_shock_outside_the_run_is_refused_and_simulate_prints_the_shock_log(tmp_path, capsys, short_scenario):
    import yaml

    from mwd import cli

    plan = tmp_path / "plan.yaml"
    plan.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                    "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\n"
                    "target_north: -80\ntarget_east: -60\n")
    base = {"name": "short", "plan": str(plan), "seed": 1,
            "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300}}
    late = tmp_path / "late.yaml"
    late.write_text(yaml.safe_dump({**base, "environment": {"shocks": [
        {"start_s": 1e6, "peak_g": 1000, "axis": "x"}]}}))
    assert cli.main(["simulate", str(late)]) == 2
    err = capsys.readouterr().err
    assert "late.yaml: environment.shocks[1].start_s" in err and "after the run ends" in err
    assert err.count("\n") == 1
    t0 = float(scenarios.error_free(short_scenario).ref.t[-1]) / 2
    hit = tmp_path / "hit.yaml"
    hit.write_text(yaml.safe_dump({**base, "environment": {"shocks": [
        {"start_s": t0, "peak_g": 1000, "axis": "x"}]}, "shock_detection": {"enabled": True, "gate": True}}))
    assert cli.main(["simulate", str(hit), "--filter", "ekf"]) == 0
    out = capsys.readouterr().out
    assert "shock intervals: 1" in out and "rejected updates:" in out


def test_the_cached_shock_draws_are_what_the_package_computes():
    # data/results/shocks.csv (tools/results_shocks.py): rerun seed 1 of the detecting Case 5b and compare
    from mwd import montecarlo

    table = shocks.read_results()
    stored = table[(table.label == "Case 5b, detection") & (table.seed == 1)].iloc[0]
    row, _ = montecarlo.draw(shocks.job_scenario("case5b_detect", None), "ekf", 1)
    for k, v in row.items():
        if k in montecarlo.MACHINE_COLUMNS or k in ("divergence",):
            continue
        assert stored[k] == v, k
