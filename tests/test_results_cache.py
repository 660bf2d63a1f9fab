"""The Monte Carlo results cache (mwd.results, data/results) and the scenario hash it is checked with."""

import dataclasses
import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from mwd import aiding, montecarlo, results, scenarios


@pytest.fixture(scope="module")
def case1():
    return scenarios.load_scenario("case1")


def _extended(obj, name, default):
    """``obj`` as an instance of its class with one more field ``name`` (default ``default``) at its default:
    what a later version of the package that adds an option looks like to an old scenario."""
    cls = type(obj)
    new = dataclasses.make_dataclass(cls.__name__, [(name, type(default), dataclasses.field(default=default))],
                                     bases=(cls,), frozen=cls.__dataclass_params__.frozen)
    kw = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}
    return new(**kw), new


def test_the_hash_ignores_options_added_later_at_their_default(case1):
    h = montecarlo.scenario_hash(case1)
    ext, cls = _extended(case1.aiding, "station_source", "plan")
    assert montecarlo.scenario_hash(replace(case1, aiding=ext)) == h
    ext_f, _ = _extended(case1.filter, "lever_arm_state", False)
    assert montecarlo.scenario_hash(replace(case1, filter=ext_f)) == h
    # the same option set to another value changes it
    changed = cls(**{**{f.name: getattr(ext, f.name) for f in dataclasses.fields(ext)}, "station_source": "gps"})
    assert montecarlo.scenario_hash(replace(case1, aiding=changed)) != h


def test_the_hash_follows_what_makes_the_draws(case1):
    h = montecarlo.scenario_hash(case1)
    # name, description, source and the single-run seed do not change a Monte Carlo draw
    assert montecarlo.scenario_hash(replace(case1, name="x", description="y", source="z", seed=77)) == h
    # every value that does changes the hash, also one set explicitly to a default-differing value and back
    for other in (replace(case1, aiding=replace(case1.aiding, md_sigma=0.3)),
                  replace(case1, aiding=replace(case1.aiding, heading_per_stop=True)),
                  replace(case1, filter=replace(case1.filter, q_att=4e-4)),
                  replace(case1, velocity_truth="vibrating"),
                  replace(case1, position_error=case1.position_error + [0, 0, 1e-12]),
                  replace(case1, terms=case1.terms[:-1]),
                  replace(case1, model=replace(case1.model, gyro=replace(case1.model.gyro, bias=3e-5)))):
        assert montecarlo.scenario_hash(other) != h
    # a value written into the file equal to the default is the same scenario as one left out
    d = scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml"})
    e = scenarios.scenario_from_dict({"plan": "thesis_table_5_4.yaml",
                                      "aiding": {"heading_per_stop": False, "md_sigma_m": 0.2}})
    assert montecarlo.scenario_hash(d) == montecarlo.scenario_hash(e)
    assert aiding.AidingConfig().md_sigma == 0.2


@pytest.fixture(scope="module")
def short_job(short_scenario, tmp_path_factory):
    d = tmp_path_factory.mktemp("cache")
    f = d / "short.yaml"
    f.write_text(json.dumps({"name": "short", "plan": str(_plan(d)),
                             "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300}}))
    job = results.Job(str(f), "ekf", 3, first_seed=5, bit_seeds=(6,))
    return job, d


def _plan(d):
    p = d / "plan.yaml"
    p.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                 "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\ntarget_north: -80\n"
                 "target_east: -60\n")
    return p


def test_the_cache_round_trip_and_its_refusals(short_job):
    job, d = short_job
    jobs = {job.name: job}
    out = d / "cache"
    scn = scenarios.load_scenario(job.scenario)
    draws, epochs = montecarlo.run_job(scn, "ekf", 3, d / "work", first_seed=5, workers=1)
    man = results.write(job, draws, epochs, out)
    assert man["positive_definite"] == 3 and man["scenario_hash"] == montecarlo.scenario_hash(scn)
    c = results.load(job.name, out, jobs)
    assert c.runs == 3 and list(c.draws.seed) == [5, 6, 7]
    assert set(c.epochs.seed) == {6}
    pd.testing.assert_frame_equal(c.epochs, epochs[epochs.seed == 6].reset_index(drop=True), check_exact=True)
    # the cached averages are those of all the draws' epochs
    full = montecarlo.nees_summary(epochs)
    pd.testing.assert_frame_equal(c.nees_verdict(), full, check_exact=True)
    avg = c.nees
    t = avg.index[5]
    assert avg.loc[t, "position"] == pytest.approx(epochs[epochs.t_s == t].nees_position.mean(), rel=1e-15)
    # a draw missing is refused when writing
    with pytest.raises(ValueError, match="the job wants 5-7"):
        results.write(job, draws.iloc[:2], epochs, out)
    # a changed scenario file: stale, with the remedy
    text = (d / "short.yaml").read_text()
    (d / "short.yaml").write_text(text.replace('"stop_s": 120', '"stop_s": 100'))
    try:
        with pytest.raises(ValueError, match=r"short_ekf\.json: stale cache: scenario .* now hashes .*make results"):
            results.load(job.name, out, jobs)
    finally:
        (d / "short.yaml").write_text(text)
    results.load(job.name, out, jobs)
    # another package version, another number of draws, a job not in the table, no cache
    m = json.loads((out / f"{job.name}.json").read_text())
    (out / f"{job.name}.json").write_text(json.dumps({**m, "package_version": "0.0.1"}))
    with pytest.raises(ValueError, match=r"stale cache: made by mwd 0\.0\.1"):
        results.load(job.name, out, jobs)
    (out / f"{job.name}.json").write_text(json.dumps(m))
    with pytest.raises(ValueError, match=r"stale cache: runs 3, the job table says 4"):
        results.load(job.name, out, {job.name: replace(job, runs=4)})
    with pytest.raises(ValueError, match=r"'nope' is not a cached job"):
        results.load("nope", out, jobs)
    with pytest.raises(ValueError, match=r"no cached results of case1_ekf; run `make results`"):
        results.load("case1_ekf", d / "empty")


def _science(row):
    return {k: v for k, v in row.items() if k not in montecarlo.MACHINE_COLUMNS}


@pytest.mark.parametrize("name", [n for n, j in results.JOBS.items() if j.bit_seeds])
def test_cached_draws_rerun_bit_for_bit(name):
    """Rerun the seeds whose epochs the cache keeps: the rows and epochs are the cached ones, bit for bit."""
    c = results.load(name)
    scn = c.scenario
    shared = scenarios.error_free(scn)
    for seed in c.job.bit_seeds:
        row, epochs = montecarlo.draw(scn, c.job.filter, seed, shared)
        cached = c.draws[c.draws.seed == seed].iloc[0].to_dict()
        for key, v in _science(row).items():
            w = cached[key]
            assert v == w or (v != v and w != w), (seed, key)
        pd.testing.assert_frame_equal(epochs.reset_index(drop=True),
                                      c.epochs[c.epochs.seed == seed].reset_index(drop=True), check_exact=True)


def test_every_job_is_cached_and_current():
    missing = [n for n in results.JOBS if n not in results.available()]
    assert not missing, f"stale or missing in data/results: {missing}; run make results"
    for n in results.JOBS:
        c = results.load(n)
        assert c.runs == c.job.runs and np.isfinite(c.nees.position).any()


def test_a_shared_run_is_made_once_per_store_and_equals_a_fresh_run(short_scenario, tmp_path, monkeypatch):
    """mwd.results.shared_summary: the second request reads the first's summary; other seeds or options are
    their own runs; without a store it is the plain run, bit for bit."""
    made = []
    real = scenarios.run

    def counting(scn, filter_name, **kw):
        made.append((filter_name, kw.get("seed"), kw.get("filter_options")))
        return real(scn, filter_name, **kw)

    monkeypatch.setattr(scenarios, "run", counting)
    first = results.shared_summary(short_scenario, "ekf", 3, store=tmp_path)
    again = results.shared_summary(short_scenario, "ekf", 3, store=tmp_path)
    assert made == [("ekf", 3, None)]
    pd.testing.assert_series_equal(first.rms, again.rms)
    np.testing.assert_array_equal(first.estimates.sigma, again.estimates.sigma)
    results.shared_summary(short_scenario, "ekf", 4, store=tmp_path)
    results.shared_summary(short_scenario, "ekf", 3, {"coupling": "start"}, store=tmp_path)
    assert len(made) == 3 and len(list(tmp_path.glob("*.pickle"))) == 3
    assert not list(tmp_path.glob("*.tmp"))  # written whole, then renamed
    monkeypatch.delenv(results.RUN_STORE_ENV, raising=False)
    plain = results.shared_summary(short_scenario, "ekf", 3)  # no store: a run of its own
    assert len(made) == 4
    pd.testing.assert_series_equal(plain.rms, first.rms)
    with pytest.raises(ValueError, match="filter: 'kf'"):
        results.shared_summary(short_scenario, "kf", 3, store=tmp_path)
    # a run its caller made (needing more of it than the summary) is stored as it is, nothing run again
    own = real(short_scenario, "ekf", seed=5)
    results.shared_summary(short_scenario, "ekf", 5, store=tmp_path, result=own)
    read = results.shared_summary(short_scenario, "ekf", 5, store=tmp_path)
    assert len(made) == 4
    pd.testing.assert_series_equal(read.rms, own.rms)
    np.testing.assert_array_equal(read.estimates.sigma, own.estimates.sigma)
    with pytest.raises(ValueError, match=r"result: a run of .*'ekf', seed 5, not of .*'ekf', seed 6"):
        results.shared_summary(short_scenario, "ekf", 6, store=tmp_path, result=own)
