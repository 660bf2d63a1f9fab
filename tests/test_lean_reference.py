"""The lean reference of a run (:class:`mwd.kinematics.LeanReference`) against the whole reference, bit for bit.

A run that computes its own error-free data keeps per sample only the reference arrays the rest of
the run reads and recomputes the others (at the epochs the metrics compare, at the magnetometer's
knots, or all of them when something reads one). Every figure must be what the whole reference
gives: the samples computed alone, the arrays filled in later, and the run's estimates and errors
against a run that shares the whole error-free part (:func:`mwd.scenarios.error_free`).
"""

from dataclasses import replace

import numpy as np
import pytest

from mwd import kinematics, scenarios

PER_SAMPLE = ("t", "md", "md_rate", "mode", "lat", "lon", "h", "pos_w", "v_n", "q_bn", "inc", "azi", "tf")


def _same(a, b, names=PER_SAMPLE):
    for name in names:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name


@pytest.fixture(scope="module")
def well(short_scenario):
    scn = short_scenario
    well_m = scn.plan.survey_m()
    return scn, well_m, kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface)


def test_samples_alone_are_the_whole_reference_at_them(well):
    scn, well_m, full = well
    rng = np.random.default_rng(5)
    n = len(full)
    idx = np.unique(np.r_[0, n - 1, rng.integers(0, n, 500), np.arange(100, n, 100)])
    _same(kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface, samples=idx), full.at(idx))
    with pytest.raises(ValueError, match="samples"):
        kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface, samples=np.array([n]))


def test_lean_reference_fills_in_what_it_left_out(well):
    scn, well_m, full = well
    recipe = lambda **kw: kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface, **kw)  # noqa: E731
    lean = kinematics.LeanReference.of(full, recipe, drop=kinematics.RECOMPUTED)
    assert set(lean.missing()) == set(kinematics.RECOMPUTED)
    idx = np.array([0, 7, 1234, len(full) - 1])
    _same(lean.at(idx), full.at(idx))
    assert lean.missing()  # computing some samples fills nothing in
    lean.v_n = None
    assert lean.q_bn is not full.q_bn and np.array_equal(lean.q_bn, full.q_bn)  # one read fills in all
    assert not lean.missing()
    _same(lean, full)
    with pytest.raises(ValueError, match="drop"):
        kinematics.LeanReference.of(full, recipe, drop=("t",))


@pytest.mark.parametrize("truth", ["mean", "vibrating"])
def test_a_run_with_the_lean_reference_is_the_shared_run(short_scenario, truth):
    scn = replace(short_scenario, velocity_truth=truth)
    shared = scenarios.error_free(scn)
    own = scenarios.run(scn, "ekf", smooth=True)
    other = scenarios.run(scn, "ekf", shared=shared, smooth=True)
    assert isinstance(own.ref, kinematics.LeanReference) and own.ref.missing()
    for a, b in ((own.estimates, other.estimates), (own.smoothed, other.smoothed)):
        for name in ("t", "pos", "v", "q", "sigma"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert own.errors.equals(other.errors) and own.smoothed_errors.equals(other.smoothed_errors)
    assert own.rms.equals(other.rms)
    assert (own.measured.vibration_velocity is None) == (truth == "mean")
    _same(own.ref, shared.ref)  # read whole, the lean reference is the whole one
