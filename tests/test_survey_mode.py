"""Survey mode (``aiding.station_coordinates: survey``, mwd.survey_mode): no reference reaches the aiding, the
depth and reference terms carry the ISCWSA magnitudes, the station-only MWD survey shares the INS's draws."""

import json
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import run_cli
from mwd import iscwsa, montecarlo, scenarios, survey_mode
from mwd.magnetics import field_at
from mwd.paths import DATA_DIR
from mwd.survey import Survey
from mwd.units import DEG

SCENARIO = "case1_survey"


@pytest.fixture(scope="module")
def scn():
    return scenarios.load_scenario(SCENARIO)


@pytest.fixture(scope="module")
def shared(scn):
    return scenarios.error_free(scn)


@pytest.fixture(scope="module")
def run(scn, shared):
    return scenarios.run(scn, "ekf", seed=3, shared=shared, full_cov=True, smooth=True)


def test_default_is_truth_and_cases_keep_it():
    assert scenarios.load_scenario("case1").aiding.station_coordinates == "truth"
    assert scenarios.load_scenario("case1").survey is None
    for name in ("case1_survey", "case3_survey", "j_well_survey"):
        s = scenarios.load_scenario(name)
        assert s.aiding.station_coordinates == "survey"
        assert s.survey.terms == survey_mode.SHARED_GROUPS


def test_chunks_without_a_chain_are_the_plain_ones():
    assert survey_mode.chunk_ranges(4500, 2000) == [(0, 2000), (2000, 4000), (4000, 4500)]


def test_no_reference_reaches_the_aiding(scn, shared, run):
    # the measurements the filter starts from hold no station coordinate, survey or sigma of the true path
    meas = run.measurements
    chain = meas.survey
    assert chain is not None
    assert np.isnan(meas.station_pos).all() and np.isnan(meas.station_inc).all()
    assert np.isnan(meas.station_sigma).all()
    # a different true path below the tie-on (the azimuths turned by 20 deg): the filter's run is the same,
    # bit for bit, because only the tie-on of the path is read
    w = shared.well_m
    other = replace(w, azi=np.mod(w.azi + np.where(w.md > w.md[0], 20 * DEG, 0.0), 2 * np.pi))
    assert isinstance(other, Survey) and not np.array_equal(other.azi, w.azi)
    alt = replace(shared, well_m=other)
    res2 = scenarios.run(scn, "ekf", seed=3, shared=alt, full_cov=True, smooth=True)
    np.testing.assert_array_equal(res2.estimates.pos, run.estimates.pos)
    np.testing.assert_array_equal(res2.estimates.q, run.estimates.q)
    # and in truth mode the same change does move the filter
    truth = replace(scn, aiding=replace(scn.aiding, station_coordinates="truth"))
    a = scenarios.run(truth, "ekf", seed=3, shared=shared)
    b = scenarios.run(truth, "ekf", seed=3, shared=alt)
    assert not np.array_equal(a.estimates.pos, b.estimates.pos)


def test_cupt_is_the_chain_of_the_filters_own_stations(scn, run):
    meas, est = run.measurements, run.estimates
    chain = meas.survey
    k0 = int(round(scn.alignment_s * run.ref.rate_hz))
    epochs = np.nonzero(meas.k > k0)[0]
    idx = chain.survey_epochs(epochs)
    inc, azi, pos = chain.listing(est.q[idx])
    done = np.isfinite(chain.inc)  # every station but the last (its survey ends the run)
    assert done[:-1].all()
    np.testing.assert_array_equal(chain.inc[done], inc[done])
    np.testing.assert_array_equal(chain.pos[done], pos[done])
    # the chain is minimum curvature from the tie-on through those surveys, as mwd.iscwsa computes it
    start = chain.tie + (meas.station_md[0] - chain.tie_md) * np.array(
        [math.sin(inc[0]) * math.cos(azi[0]), math.sin(inc[0]) * math.sin(azi[0]), math.cos(inc[0])])
    np.testing.assert_allclose(pos, iscwsa.mcm_positions(meas.station_md, inc, azi, start), atol=1e-9)


def test_attitude_cross_covariance_diagonal(run):
    est, meas = run.estimates, run.measurements
    k0 = int(round(run.scenario.alignment_s * run.ref.rate_hz))
    idx = meas.survey.survey_epochs(np.nonzero(meas.k > k0)[0])[:6]
    C = survey_mode.attitude_cross_covariance(est.moments, idx)
    for a, i in enumerate(idx):
        np.testing.assert_allclose(C[a, a], est.cov[i, 6:9, 6:9], rtol=1e-12)
    np.testing.assert_allclose(C[1, 4], C[4, 1].T)
    Cs = survey_mode.attitude_cross_covariance(est.moments, idx, run.smoothed.cov)
    for a, i in enumerate(idx):
        np.testing.assert_allclose(Cs[a, a], run.smoothed.cov[i, 6:9, 6:9], rtol=1e-12)


def test_attitude_cross_covariance_of_the_cross_form_is_the_transitions(run):
    # the UKF keeps the cross-covariance C_l = P_l-1|l-1 Phi_l^T instead of Phi_l; for the EKF's own moments
    # written in that form the covariances between the stations' attitude errors must come out the same
    est, meas = run.estimates, run.measurements
    k0 = int(round(run.scenario.alignment_s * run.ref.rate_hz))
    idx = meas.survey.survey_epochs(np.nonzero(meas.k > k0)[0])[:5]
    m = est.moments
    sl = slice(0, idx.max() + 2)
    link = np.zeros_like(m.link[sl])
    link[1:] = m.P_filt[sl][:-1] @ np.swapaxes(m.link[sl][1:], 1, 2)
    cross = replace(m, link_kind="cross", link=link, P_filt=m.P_filt[sl], P_pred=m.P_pred[sl])
    for smoothed in (None, run.smoothed.cov):
        a = survey_mode.attitude_cross_covariance(m, idx, smoothed)
        b = survey_mode.attitude_cross_covariance(cross, idx, smoothed)
        if smoothed is None:  # the forward stations' errors correlate, far above the tolerance below
            assert np.abs(a[0, 1]).max() > 1e-3 * np.abs(a[1, 1]).max()
        np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-9 * np.abs(a).max())
    with pytest.raises(ValueError, match="link_kind"):
        survey_mode.attitude_cross_covariance(replace(m, link_kind="none"), idx)


def _linear_gaussian(seed, n=15, epochs=10, m=5, measured=(0, 2, 3, 5, 8)):
    """A linear-Gaussian model x_k = Phi_k x_k-1 + w_k, y_k = H_k x_k + v_k (measured epochs only), its Kalman
    filter and RTS smoother, and the filter errors as a linear map of all the noises."""
    rng = np.random.default_rng(seed)

    def spd(k, floor):
        a = rng.standard_normal((k, k))
        return a @ a.T / k + floor * np.eye(k)

    P0 = spd(n, 0.5)
    Phi = [None] + [np.eye(n) + 0.3 * rng.standard_normal((n, n)) / math.sqrt(n) for _ in range(epochs - 1)]
    Q = [None] + [spd(n, 0.05) for _ in range(epochs - 1)]
    H = {k: rng.standard_normal((m, n)) for k in measured}
    R = {k: spd(m, 0.2) for k in measured}
    # the noises z = [x0 - m0, w_1 ... w_N-1, v_k of the measured epochs] and their covariance
    blocks = [P0] + Q[1:] + [R[k] for k in measured]
    dims = [b.shape[0] for b in blocks]
    off = np.concatenate([[0], np.cumsum(dims)])
    Sz = np.zeros((off[-1], off[-1]))
    for b, o in zip(blocks, off):
        Sz[o:o + b.shape[0], o:o + b.shape[0]] = b
    P_pred = np.empty((epochs, n, n))
    P_filt = np.empty((epochs, n, n))
    L = np.zeros((epochs, n, off[-1]))  # filter error e_k|k = L_k z
    Lp = np.zeros((n, off[-1]))
    Lp[:, :n] = np.eye(n)
    P = P0
    for k in range(epochs):
        if k:
            P = Phi[k] @ P_filt[k - 1] @ Phi[k].T + Q[k]
            Lp = Phi[k] @ L[k - 1]
            Lp[:, off[k]:off[k] + n] += np.eye(n)
        P_pred[k] = P
        if k in H:
            K = P @ H[k].T @ np.linalg.inv(H[k] @ P @ H[k].T + R[k])
            IKH = np.eye(n) - K @ H[k]
            P = IKH @ P @ IKH.T + K @ R[k] @ K.T  # Joseph form
            o = off[epochs + list(measured).index(k)]
            L[k] = IKH @ Lp
            L[k][:, o:o + m] -= K
        else:
            L[k] = Lp
        P_filt[k] = P
    # RTS smoother (Rauch, Tung & Striebel 1965)
    Ps = P_filt.copy()
    for k in range(epochs - 2, -1, -1):
        G = P_filt[k] @ Phi[k + 1].T @ np.linalg.inv(P_pred[k + 1])
        Ps[k] = P_filt[k] + G @ (Ps[k + 1] - P_pred[k + 1]) @ G.T
    # batch information form: the block-tridiagonal information matrix of the whole trajectory
    J = np.zeros((epochs * n, epochs * n))
    blk = lambda i, j: (slice(i * n, (i + 1) * n), slice(j * n, (j + 1) * n))  # noqa: E731
    J[blk(0, 0)] += np.linalg.inv(P0)
    for k in range(1, epochs):
        Qi = np.linalg.inv(Q[k])
        J[blk(k, k)] += Qi
        J[blk(k - 1, k - 1)] += Phi[k].T @ Qi @ Phi[k]
        J[blk(k - 1, k)] -= Phi[k].T @ Qi
        J[blk(k, k - 1)] -= Qi @ Phi[k]
    for k in measured:
        J[blk(k, k)] += H[k].T @ np.linalg.inv(R[k]) @ H[k]
    joint = np.linalg.inv(J).reshape(epochs, n, epochs, n).transpose(0, 2, 1, 3)  # joint[i, j] = Cov(x_i, x_j)
    forward = np.einsum("iaz,zy,jby->ijab", L, Sz, L)  # Cov(e_i|i, e_j|j)
    return Phi, P_pred, P_filt, Ps, joint, forward


@pytest.mark.parametrize("seed", [0, 1])
def test_attitude_cross_covariance_against_the_batch_and_the_noise_map(seed):
    """Covariances between the attitude errors (states 6:9) of different station epochs, forward and smoothed.

    Smoothed: the reference is the joint posterior covariance of all the epochs' states of a linear-Gaussian
    model from the batch information form (the block-tridiagonal information matrix of the trajectory inverted
    whole), whose diagonal blocks the Rauch, Tung & Striebel (1965) smoother reproduces and whose off-diagonal
    blocks are what the smoothed gains' products must give. Forward: the Kalman filter's errors written as a
    linear map of all the noises (initial error, process and measurement noises), their covariance computed
    directly. Both link kinds of :class:`mwd.smoother.ForwardMoments` (transition and cross)."""
    from mwd.smoother import ForwardMoments

    Phi, P_pred, P_filt, Ps, joint, forward = _linear_gaussian(seed)
    epochs = P_pred.shape[0]
    # the test's own filter and smoother are right: their covariances are the references' diagonal blocks
    for k in range(epochs):
        np.testing.assert_allclose(forward[k, k], P_filt[k], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(joint[k, k], Ps[k], rtol=1e-8, atol=1e-11)
    idx = np.array([7, 1, 4, 9, 2, 4])  # unsorted, one epoch twice, the last epoch among them
    A = slice(6, 9)
    ref_s = joint[np.ix_(idx, idx)][..., A, A]
    ref_f = forward[np.ix_(idx, idx)][..., A, A]
    # the blocks between two epochs are far from zero and not symmetric: a missing or transposed one shows
    for ref in (ref_s, ref_f):
        assert np.abs(ref[0, 1]).max() > 0.05 * np.abs(ref[0, 0]).max()
        assert np.abs(ref[0, 1] - ref[0, 1].T).max() > 0.01 * np.abs(ref[0, 1]).max()
    for kind in ("transition", "cross"):
        mom = ForwardMoments.empty(epochs, kind, P_filt)
        mom.P_pred[:] = P_pred
        mom.link[0] = np.nan
        for k in range(1, epochs):
            mom.link[k] = Phi[k] if kind == "transition" else P_filt[k - 1] @ Phi[k].T
        got_f = survey_mode.attitude_cross_covariance(mom, idx)
        got_s = survey_mode.attitude_cross_covariance(mom, idx, Ps)
        np.testing.assert_allclose(got_f, ref_f, rtol=1e-7, atol=1e-10 * np.abs(ref_f).max())
        np.testing.assert_allclose(got_s, ref_s, rtol=1e-7, atol=1e-10 * np.abs(ref_s).max())


def test_depth_terms_have_the_iscwsa_magnitudes():
    # ISCWSA MWD Rev5.11 as welleng 0.30 prints it (welleng/errors/tool_codes/ISCWSA MWD Rev5.11.yaml):
    # DRFR 0.35 m (random), DSFS 0.00056 (systematic), DSTG 2.5e-7 1/m (global)
    model = iscwsa.load_error_model("ISCWSA MWD Rev5.11")
    mags = {t.name: t.magnitude for t in model.terms}
    assert (mags["DRFR"], mags["DSFS"], mags["DSTG"]) == (0.35, 0.00056, 2.5e-07)
    cfg = survey_mode.SurveyConfig(terms=("depth",))
    f = field_at(scenarios.load_scenario("case1").plan.surface, "2018-01-01")
    md, tvd = np.array([100.0, 1000.0]), np.array([100.0, 800.0])
    e = np.array([survey_mode.draw_shared(cfg, 2, f, s).depth_error(md, tvd, np.array([0, 1]))
                  for s in range(3000)])
    want = np.sqrt(0.35**2 + (0.00056 * md) ** 2 + (2.5e-7 * md * tvd) ** 2)
    np.testing.assert_allclose(e.std(axis=0), want, rtol=0.06)
    # the reference error is per station, the scale and stretch per run: the difference of two stations
    d = e[:, 1] - e[:, 0]
    want_d = np.sqrt(2 * 0.35**2 + (0.00056 * 900) ** 2 + (2.5e-7 * (1000 * 800 - 100 * 100)) ** 2)
    assert abs(d.std() / want_d - 1) < 0.06


def test_declination_and_axial_interference_magnitudes():
    model = iscwsa.load_error_model("ISCWSA MWD Rev5.11")
    f = field_at(scenarios.load_scenario("case1").plan.surface, "2018-01-01")
    draws = [survey_mode.draw_shared(survey_mode.SurveyConfig(), 5, f, s) for s in range(2000)]
    run_terms = [t for t in model.terms if t.group == "declination" and not t.per_station]
    want = math.sqrt(sum((t.magnitude / (f.horizontal if t.weighting == "DBH" else 1.0)) ** 2 for t in run_terms))
    got = np.std([d.declination_run for d in draws])
    assert abs(got / want - 1) < 0.06
    assert abs(np.std([d.amil for d in draws]) / 220.0 - 1) < 0.06  # AMIL 220 nT
    # a group switched off draws nothing
    off = survey_mode.draw_shared(survey_mode.SurveyConfig(terms=("depth",)), 5, f, 1)
    assert off.declination_run == 0.0 and off.amil == 0.0


def test_mwd_stations_share_the_draws_of_the_ins(scn, shared, run):
    # the station-only MWD survey of seed 3 alone equals the one computed from the INS run of seed 3
    row, st = survey_mode.stations_draw(scn, 3, shared)
    sr = survey_mode.survey_result(run, ("stations",))
    inc, azi, pos, cov = sr.solutions["stations"]
    np.testing.assert_array_equal(st.err_n.to_numpy(), pos[:, 0] - sr.truth[:, 0])
    # and as a Monte Carlo filter choice, the same row
    mrow, _ = montecarlo.draw(scn, "mwd-stations", 3, shared)
    for c in ("stations_err_n", "stations_err_e", "stations_err_v"):
        assert mrow[c] == row[c]
    # another seed draws other errors
    row4, _ = survey_mode.stations_draw(scn, 4, shared)
    assert row4["stations_err_n"] != row["stations_err_n"]


def _case1_dict(**aiding):
    d = yaml.safe_load((DATA_DIR / "scenarios" / "case1.yaml").read_text())
    d["aiding"].update(aiding)
    return d


def test_bad_station_coordinates_names_file_key_value():
    with pytest.raises(ValueError) as e:
        scenarios.scenario_from_dict(_case1_dict(station_coordinates="maybe"), source="x.yaml")
    msg = str(e.value)
    assert "x.yaml" in msg and "station_coordinates" in msg and "maybe" in msg
    d = _case1_dict()
    d["survey"] = {"terms": ["declination", "tides"]}
    with pytest.raises(ValueError, match="tides"):
        scenarios.scenario_from_dict(d, source="y.yaml")


def test_cli_bad_station_coordinates_exits_2(tmp_path):
    p = tmp_path / "bad.yaml"
    d = _case1_dict(station_coordinates="maybe")
    d["plan"] = str(DATA_DIR / d["plan"])
    p.write_text(yaml.safe_dump(d))
    code, _, err = run_cli("simulate", p, "--filter", "ekf")
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and "station_coordinates" in lines[0] and "maybe" in lines[0]


def test_results_cache_reruns_one_draw_bit_for_bit(scn, shared):
    td, st, stamp = survey_mode.read_results("case1_survey")
    assert stamp["scenario_hash"] == montecarlo.scenario_hash(scn)
    row, stations = survey_mode.survey_draw(scn, 1, shared)
    first = td[td.seed == 1].iloc[0]
    for c, v in row.items():
        assert first[c] == v, c
    got = st[st.seed == 1].reset_index(drop=True)
    np.testing.assert_array_equal(got.err_n.to_numpy(), stations.err_n.to_numpy().astype(np.float32))


def test_survey_csv_rows_are_what_mwd_survey_computes(run, tmp_path):
    from mwd import survey

    frame = survey_mode.survey_result(run).frame()
    assert set(frame.solution) == {"stations", "forward", "smoothed"}
    p = tmp_path / "survey.csv"
    frame.to_csv(p, index=False)
    for sol in ("stations", "forward"):
        rows = frame[frame.solution == sol]
        s = survey.read_survey_csv(p, solution=sol)
        listing = s.listing()
        np.testing.assert_allclose(listing[["North", "East", "TVD"]].to_numpy(),
                                   rows[["North", "East", "TVD"]].to_numpy(), atol=2e-3)
        assert (rows.sigma_lateral_m.iloc[1:] > 0).all()  # the wellhead station is the tie-on


def test_cli_montecarlo_mwd_stations(tmp_path):
    code, out, err = run_cli("montecarlo", SCENARIO, "--filter", "mwd-stations", "--runs", 1, "--workers", 1,
                             "--out", tmp_path / "mc")
    assert code == 0, err
    assert "stations" in out and "lateral" in out
    draws, rows = montecarlo.read_results(tmp_path / "mc")
    assert len(draws) == 1 and (rows.method == "stations").all()


def test_compiled_ekf_is_the_python_ekf_in_survey_mode(short_scenario):
    # the station chain is fed back into the run at every stop: the compiled loop (cut into chunks at
    # those epochs) and filters.EKF's own predict/update loop (which fills the chain epoch by epoch)
    # must take the same coordinates and reach the same estimates and smoothed surveys
    scn = replace(short_scenario, aiding=replace(short_scenario.aiding, station_coordinates="survey"),
                  survey=survey_mode.SurveyConfig())
    shared = scenarios.error_free(scn)
    a = scenarios.run(scn, "ekf", seed=2, shared=shared, full_cov=True, smooth=True)
    b = scenarios.run(scn, "ekf", seed=2, shared=shared, full_cov=True, smooth=True,
                      filter_options={"compiled": False})
    assert a.estimates.updates == b.estimates.updates
    ca, cb = a.measurements.survey, b.measurements.survey
    assert np.isfinite(ca.inc[:-1]).all() and ca.inc.size > 5
    # not bit for bit (the two loops round differently): the station surveys agree to 2e-11 rad and
    # 1.4e-9 m on this run; the filter's states to the tolerances of
    # test_filters.test_compiled_ekf_is_the_python_ekf (rounding over thousands of epochs)
    np.testing.assert_allclose(ca.inc, cb.inc, rtol=0, atol=1e-9, equal_nan=True)  # rad
    np.testing.assert_allclose(ca.azi, cb.azi, rtol=0, atol=1e-9, equal_nan=True)  # rad
    np.testing.assert_allclose(ca.pos, cb.pos, rtol=0, atol=1e-7, equal_nan=True)  # m
    np.testing.assert_allclose(a.estimates.pos[:, :2], b.estimates.pos[:, :2], rtol=0, atol=1e-11)  # rad
    np.testing.assert_allclose(a.estimates.pos[:, 2], b.estimates.pos[:, 2], rtol=0, atol=1e-5)  # m
    np.testing.assert_allclose(a.estimates.q, b.estimates.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.estimates.sigma, b.estimates.sigma, rtol=1e-5)
    ra, rb = survey_mode.survey_result(a), survey_mode.survey_result(b)
    for m in survey_mode.METHODS:
        pa, pb = ra.solutions[m][2], rb.solutions[m][2]
        np.testing.assert_allclose(pa, pb, rtol=0, atol=1e-7)  # m
        np.testing.assert_allclose(ra.solutions[m][3], rb.solutions[m][3], rtol=1e-6, atol=1e-10)  # m^2
    # the smoother moves the INS survey (the check compares something that differs from the forward one)
    assert np.abs(ra.solutions["smoothed"][2] - ra.solutions["forward"][2]).max() > 1e-4


@pytest.mark.parametrize("name", ["case3_survey", "j_well_survey", "j_well_survey_isothermal"])
def test_cached_survey_runs_are_of_their_scenarios(name):
    td, st, stamp = survey_mode.read_results(name)
    scn = survey_mode.job_scenario(name)
    assert stamp["scenario_hash"] == montecarlo.scenario_hash(scn) and stamp["runs"] == len(td)
    assert list(td.seed) == list(range(1, len(td) + 1))
    methods = {"stations"} if survey_mode.RESULT_JOBS[name][1] == "mwd-stations" else set(survey_mode.METHODS)
    assert set(st.method) == methods and st.seed.nunique() == len(td)


def test_isothermal_keeps_every_draw_but_the_temperature():
    scn = scenarios.load_scenario("j_well_survey")
    iso = survey_mode.job_scenario("j_well_survey_isothermal")
    env, e0 = iso.environment, scn.environment
    assert env.surface_temperature == env.calibration_temperature == e0.calibration_temperature
    assert env.gradient == 0.0 and env.drilling_heating == 0.0
    assert montecarlo.scenario_hash(replace(iso, environment=e0)) == montecarlo.scenario_hash(scn)
    assert montecarlo.scenario_hash(iso) != montecarlo.scenario_hash(scn)


def test_case3_cache_reruns_one_draw_bit_for_bit():
    scn = scenarios.load_scenario("case3_survey")
    td, st, _ = survey_mode.read_results("case3_survey")
    row, _ = survey_mode.survey_draw(scn, 2, scenarios.error_free(scn))
    first = td[td.seed == 2].iloc[0]
    for c, v in row.items():
        assert first[c] == v, c


@pytest.fixture(scope="module")
def short_survey(short_scenario):
    return replace(short_scenario, aiding=replace(short_scenario.aiding, station_coordinates="survey"),
                   survey=survey_mode.SurveyConfig())


def _cache_frames(folder, name):
    f_td, f_st, f_js = survey_mode.results_files(name, folder)
    return pd.read_parquet(f_td), pd.read_parquet(f_st), json.loads(f_js.read_text())


def test_a_job_resumed_from_its_cache_writes_what_one_run_writes(short_survey, tmp_path, monkeypatch):
    # the parts of a job lost, its cache kept: the job takes the cached draws, reruns the last one bit for
    # bit, runs only the missing seeds, and the merged cache is the one a single run of all seeds writes
    monkeypatch.setitem(survey_mode.RESULT_JOBS, "short", ("short", "ekf", 2, None, True))
    monkeypatch.setattr(survey_mode, "job_scenario", lambda name: short_survey)
    merged, single = tmp_path / "merged", tmp_path / "single"
    merged.mkdir(), single.mkdir()
    survey_mode.write_results("short", 1, tmp_path / "lost", merged)
    ran = []
    survey_mode.write_results("short", 2, tmp_path / "resumed", merged, progress=lambda i, n: ran.append(i))
    assert ran == [2]
    survey_mode.write_results("short", 2, tmp_path / "one", single, from_cache=False)
    (td_a, st_a, js_a), (td_b, st_b, js_b) = _cache_frames(merged, "short"), _cache_frames(single, "short")
    assert js_a == js_b and js_a["runs"] == 2 and list(td_a.seed) == [1, 2]
    pd.testing.assert_frame_equal(td_a, td_b, check_exact=True)
    pd.testing.assert_frame_equal(st_a, st_b, check_exact=True)
    assert (st_a.dtypes[["err_n", "sigma_v"]] == np.float32).all()
    # a cache whose draw no longer reruns the same is refused before anything is run or written
    f_td = survey_mode.results_files("short", merged)[0]
    td_a.loc[1, "forward_err_n"] += 1e-12
    td_a.to_parquet(f_td)
    with pytest.raises(ValueError, match="seed 2 reruns to another TD row"):
        survey_mode.write_results("short", 3, tmp_path / "tampered", merged)
    assert pd.read_parquet(f_td).forward_err_n[1] == td_a.forward_err_n[1]
    # a cache of another scenario is not taken
    monkeypatch.setattr(survey_mode, "job_scenario", lambda name: replace(short_survey, terms=short_survey.terms[:-1]))
    assert survey_mode.parts_from_cache("short", tmp_path / "other", 2, single) == []


def test_j_well_cache_station_survey_reruns_bit_for_bit():
    # a J-well draw with the INS takes about 40 s; its station-only MWD survey reruns the same sensor,
    # field, interference, sag, misalignment and depth draws of that seed with no filter, so the cached
    # draws' station-only columns must come back bit for bit (station rows after the cache's float32)
    name = "j_well_survey"
    td, st, stamp = survey_mode.read_results(name)
    scn = survey_mode.job_scenario(name)
    assert stamp["scenario_hash"] == montecarlo.scenario_hash(scn)
    seed = int(td.seed.max())  # the newest draw the cache has
    row, stations = survey_mode.stations_draw(scn, seed, scenarios.error_free(scn))
    want = td[td.seed == seed].iloc[0]
    cols = [c for c in row if c.startswith("stations_")]
    assert len(cols) == 11
    for c in cols:
        assert np.float64(want[c]).tobytes() == np.float64(row[c]).tobytes(), c
    got = st[(st.seed == seed) & (st.method == "stations")].reset_index(drop=True)
    for c in ("md_m", "inc_rad", "azi_rad", "err_n", "err_e", "err_v", "sigma_n", "sigma_e", "sigma_v"):
        np.testing.assert_array_equal(got[c].to_numpy(), stations[c].to_numpy().astype(np.float32), err_msg=c)
