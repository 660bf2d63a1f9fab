"""Consistency ablations (mwd.ablation): the switches they use, and the cache rerun bit for bit."""

from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from mwd import ablation, aiding, montecarlo, scenarios
from mwd.kinematics import DRILLING
from mwd.units import wrap_pi


@pytest.fixture(scope="module")
def short_run(short_scenario):
    scn = replace(short_scenario, velocity_truth="vibrating",
                  aiding=replace(short_scenario.aiding, heading_per_stop=True, heading_sigma_from_sensors=True))
    shared, measured, meas, _ = scenarios.measure(scn, 3)
    return scn, shared, measured, meas


def test_each_ablation_changes_its_own_switch_only():
    base = scenarios.load_scenario("case1_consistent_md")
    assert montecarlo.scenario_hash(ablation.ablated(base, "baseline")) == montecarlo.scenario_hash(base)
    hashes = {n: montecarlo.scenario_hash(ablation.ablated(base, n)) for n in ablation.ABLATIONS}
    assert len(set(hashes.values())) == len(hashes)  # every ablation is another scenario
    assert ablation.ablated(base, "no_g_sensitivity").terms == tuple(t for t in base.terms if t != "g_sensitivity")
    assert ablation.ablated(base, "heading_white").aiding == replace(base.aiding, heading_error="white")
    assert ablation.ablated(base, "vibration_remainder").velocity_truth == "vibrating_band"
    hb = ablation.ablated(base, "heading_bias_state").filter
    assert hb == replace(base.filter, heading_bias_state=True, heading_white=hb.heading_white)
    vib = ablation.ablated(base, "vibration_consider")
    assert vib.filter == replace(base.filter, consider_vibration=True)
    assert vib.aiding == replace(base.aiding, zupt_sigma=ablation.quiet_zupt_sigma(base))
    assert vib.aiding.zupt_sigma < base.aiding.zupt_sigma
    # the remedied scenario files are the ablation "remedies" of the consistent ones
    for c in ablation.CASES:
        assert montecarlo.scenario_hash(scenarios.load_scenario(c.replace("_md", "_hb"))) == \
            montecarlo.scenario_hash(ablation.ablated(scenarios.load_scenario(c), "remedies"))
    # the switches' defaults are today's scenarios: the case files parse to their old hashes (bit-identity)
    assert base.aiding.heading_error == "sensors" and aiding.AidingConfig().heading_error == "sensors"
    with pytest.raises(ValueError, match="ablation: 'nope'"):
        ablation.ablated(base, "nope")
    with pytest.raises(ValueError, match="no sensor term 'g_sensitivity'"):
        ablation.ablated(replace(base, terms=("noise",)), "no_g_sensitivity")


def test_scenario_files_take_the_new_switches(short_scenario):
    d = {"plan": "thesis_table_5_4.yaml", "velocity_truth": "vibrating_band", "aiding": {"heading_error": "white"}}
    scn = scenarios.scenario_from_dict(d)
    assert scn.velocity_truth == "vibrating_band" and scn.aiding.heading_error == "white"
    with pytest.raises(ValueError, match="heading_error"):
        scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml", "aiding": {"heading_error": "pink"}})
    with pytest.raises(ValueError, match="velocity_truth"):
        scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml", "velocity_truth": "band"})


def test_white_headings_have_the_filters_variance(short_run):
    """Heading minus true heading: zero-mean and of the per-update variance the filter gives (n sigma^2 with
    heading_per_stop), and independent from second to second (the measured ones share one error per stop)."""
    scn, shared, _, meas = short_run
    w = aiding.white_headings(meas, shared.ref, np.random.default_rng(11))
    ok = np.isfinite(meas.epoch_heading) & ~np.asarray(meas.epoch_heading_is_bearing, bool)
    from mwd.attitude import inc_azi_tf_from_C_bn
    _, azi, _ = inc_azi_tf_from_C_bn(shared.ref.C_bn(meas.k[ok]))
    sid = np.asarray(meas.station_id)[ok]
    every = (np.asarray(meas.mode) != DRILLING) & np.isfinite(meas.epoch_heading)
    n = np.bincount(np.asarray(meas.station_id)[every])[sid]
    z = wrap_pi(w.epoch_heading[ok] - azi) / (meas.heading_sigma[sid] * np.sqrt(n))
    assert z.size > 500
    # chi-square of the normalized errors inside its two-sided 99.9 % interval
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], z.size)
    assert lo < np.sum(z ** 2) < hi
    assert abs(np.corrcoef(z[1:], z[:-1])[0, 1]) < 0.1
    # the sensors' own headings: nearly one error per stop (strongly correlated second to second)
    e = wrap_pi(meas.epoch_heading[ok] - azi)
    assert np.corrcoef(e[1:], e[:-1])[0, 1] > 0.5
    # the rest of the measurements is untouched
    np.testing.assert_array_equal(w.md, meas.md)
    np.testing.assert_array_equal(np.isfinite(w.epoch_heading), np.isfinite(meas.epoch_heading))


def test_the_band_velocity_truth_leaves_no_remainder_at_rest(short_run):
    """The vibration velocity integrated keeps a slow remainder at the stops; kept to the band it does not."""
    scn, shared, measured, _ = short_run
    ref = shared.ref
    raw = scenarios.vibration_truth(scn, measured)
    band = scenarios.vibration_truth(replace(scn, velocity_truth="vibrating_band"), measured)
    rest = (np.asarray(ref.mode) != DRILLING) & (ref.t > scn.schedule.initial_stationary + 60)
    rms = lambda v: float(np.sqrt(np.mean(v[rest] ** 2)))  # noqa: E731
    v_rest = aiding.vibration_velocity_rms(scn.environment.vibration_stationary, scn.environment.vibration_band)
    # kept to the band, the tool at rest moves by its stationary vibration only (aiding.vibration_velocity_rms);
    # the plain integral carries a remainder from the last stop of drilling on top
    assert 0.8 * v_rest < rms(band) < 1.2 * v_rest
    assert rms(raw) > 1.3 * rms(band)
    assert scenarios.vibration_truth(replace(scn, velocity_truth="mean"), measured) is None


@pytest.fixture(scope="module")
def cache():
    return ablation.read_results()


def test_the_cache_is_current_and_complete(cache):
    assert cache.runs >= 30
    jobs = set(zip(cache.table.case, cache.table.ablation))
    # every case under the baseline and the ablations chapter 5 part 4 discusses
    discussed = ("baseline", "vibration_remainder", "no_vibration", "heading_white", "no_g_sensitivity",
                 "heading_station", "from_sensors", "attitude_rest_noise", "heading_bias_state", "vibration_consider",
                 "remedies")
    assert {(c, n) for c in ablation.CASES for n in discussed} <= jobs
    assert (cache.draws.groupby(["case", "ablation"]).size() == cache.runs).all()
    assert cache.draws.positive_definite.all()


def test_cached_ablation_draws_rerun_bit_for_bit(cache):
    """Two draws of the heading ablation of Case 3 rerun: their RMS and mean NEES are the cached ones exactly."""
    case, name = "case3_consistent_md", "heading_white"
    scn = ablation.ablated(scenarios.load_scenario(case), name)
    shared = scenarios.error_free(scn)
    out = [montecarlo.draw(scn, "ekf", s, shared) for s in (1, 2)]
    import pandas as pd
    rows = ablation.draw_rows(pd.DataFrame([r for r, _ in out]), pd.concat([e for _, e in out]))
    want = cache.draws[(cache.draws.case == case) & (cache.draws.ablation == name) & cache.draws.seed.isin([1, 2])]
    want = want.drop(columns=["case", "ablation"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(rows.reset_index(drop=True), want, check_exact=True, check_dtype=False)


def test_attitude_noise_at_rest_only_lowers_the_rest_epochs():
    """q_att_rest: the filter runs with it, and every drilling epoch gets back the difference to q_att."""
    from mwd.filters import ATT
    mode = np.array([DRILLING, 0, 0, DRILLING])
    extra = scenarios.mode_attitude_noise(mode, 5e-4, 4e-4, 1.0)
    np.testing.assert_allclose(extra[[0, 3]][:, ATT], (5e-4 ** 2 - 4e-4 ** 2))
    assert not extra[[1, 2]].any() and not np.delete(extra, np.r_[ATT], axis=1).any()
    with pytest.raises(ValueError, match="q_att_rest"):
        scenarios.mode_attitude_noise(mode, 4e-4, 5e-4, 1.0)
    d = {"plan": "thesis_table_5_4.yaml", "filter": {"q_att_rest": 4e-4}}
    assert scenarios.scenario_from_dict(d).q_att_rest == 4e-4
    with pytest.raises(ValueError, match="q_att_rest"):
        scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml", "filter": {"q_att_rest": 1e-3}})
    base = scenarios.load_scenario("case1_consistent_md")
    q = ablation.quiet_attitude_noise(base)
    g = base.model.gyro
    assert q == pytest.approx(g.white_noise * (1 + g.vibration_noise * base.environment.vibration_stationary))
    assert q < base.filter.q_att


def test_adding_to_the_cache_keeps_the_old_jobs_byte_for_byte(tmp_path):
    """write_results(add=True) with no new job rewrites the cache to the same bytes: its old jobs are kept as read."""
    import shutil

    from mwd.paths import DATA_DIR

    src = DATA_DIR / "results"
    for f in (ablation.TABLE_FILE, ablation.DRAWS_FILE, ablation.EPOCHS_FILE):
        shutil.copy(src / f, tmp_path / f)
    old = ablation.read_results(tmp_path)
    first, last = old.meta["seeds"].split("-")
    ablation.write_results({}, range(int(first), int(last) + 1), tmp_path, add=True)
    for f in (ablation.TABLE_FILE, ablation.DRAWS_FILE, ablation.EPOCHS_FILE):
        assert (tmp_path / f).read_bytes() == (src / f).read_bytes(), f
    with pytest.raises(ValueError, match="seeds '1-30', the new jobs' '1-20'"):
        ablation.write_results({}, range(1, 21), tmp_path, add=True)


def test_the_caches_share_and_the_readers_rows_come_from_its_table():
    cache = ablation.read_results()
    t = cache.table
    row = t[(t.case == "case1_consistent_md") & (t.ablation == "baseline") & (t.group == "velocity")
            & (t["mode"] == "at rest")].iloc[0]
    assert cache.share("case1_consistent_md", "baseline", "velocity", "at rest", "below_pct") == row.below_pct
    with pytest.raises(ValueError, match="no row of case1_consistent_md/none"):
        cache.share("case1_consistent_md", "none", "velocity")
    terms = ablation.term_table(cache, "case1_consistent_md", names=["no_vibration"])
    rows = ablation.term_rows(terms, {"no_vibration": "no vibration"})
    base = cache.share("case1_consistent_md", "baseline", "heading")
    without = cache.share("case1_consistent_md", "no_vibration", "heading")
    assert rows.iloc[0]["heading (%)"] == f"{base:.0f} → {without:.0f}"
    assert rows.iloc[0]["kind"] == "truth" and rows.iloc[0]["change"] == "no vibration"
