"""Speed and memory of the Case 1 filter runs, and the package's UKF against a naive filterpy UKF.

Case 1 (data/scenarios/case1.yaml): the Table 5-4 S-well at 0.1 m/s, 100 Hz,
all external updates; about 1.7 million IMU samples. Targets:

1. end to end (generation, sensor errors, aiding and alignment, filter)
   <= 6 s with the full UKF, <= 2.5 s with the reduced UKF and <= 1.2 s with the EKF. One warm-up run of the UKF
   (numba compiles or loads its cache on first use), then the best of two
   runs of each filter (the first EKF run loads the compiled EKF loop of
   ``mwd._ekf``; the best of two leaves that out).
2. the package's UKF at least 80x (goal with one numba thread; its floor is about 100x) and the
   reduced-cost UKF (:mod:`mwd.reduced`) at least 300x faster than filterpy's
   ``UnscentedKalmanFilter`` written the naive way - ``fx`` called once per
   sigma point per IMU sample through the package's single-state
   mechanization, ``predict()`` at every sample, ``update()`` once a second
   with a position measurement - over a 200 s drilling stretch of Case 1
   (20,000 samples). The naive filter is timed over the first
   ``NAIVE_SECONDS`` of the stretch and extrapolated linearly (its cost per
   sample does not depend on where it is). The package's full UKF, reduced
   UKF and EKF then run over the same stretch through
   :func:`mwd.filters.run_filter` with Case 1's own updates there (MD
   velocity and CUPT; the compiled loops read the tabulated measurements, so
   the position fix is for the full UKF's Python loop only), best of 2, with
   numba's threads and with one.
3. memory: peak RSS after the Case 1 UKF run and the bytes per IMU sample
   of the arrays a run keeps.

Figures depend on the machine and on its load: numba's ``parallel=True``
kernels lose badly when other processes hold the cores, so the script
prints the load average and numba's thread count first and repeats the
200 s comparison with ``numba.set_num_threads(1)``; ``--one-thread`` also
repeats the Case 1 runs (once each) that way.

Run: ``.venv/bin/python benchmarks/bench_filters.py [--one-thread] [--stretch-only] [--record]``
(``--stretch-only``: one EKF run of Case 1 for the data, then the comparison over the stretch only;
``--record``: also write the figures and their goals to ``benchmarks/records/bench_filters.json``, which
chapter 5 part 3 shows, see ``benchmarks/record.py``).
"""

import dataclasses
import math
import os
import resource
import sys
import time

import numba
import numpy as np

from mwd import earth, filters, scenarios, strapdown, updates
from mwd._kernels.strapdown import mech_step
from mwd.kinematics import DRILLING

#: the goals (end to end in s; filter time reduced / full UKF; speed ratios to naive filterpy, one thread;
#: peak RSS growth in bytes per IMU sample)
GOAL_S = {"ukf": 6.0, "ukf-reduced": 2.5, "ekf": 1.2}
GOAL_SHARE = 0.2
GOAL_RATIO = {"ukf": 80, "ukf-reduced": 300}
GOAL_BYTES = 250
LABEL = {"ukf": "full UKF", "ukf-reduced": "reduced UKF", "ekf": "EKF"}
WINDOW_S = 200.0      # the comparison stretch
NAIVE_SECONDS = 5.0   # how much of it the naive filterpy UKF is actually run over
PROBE_CALLS = 20      # calls per fx variant and repeat when measuring the per-call cost
PROBE_REPEATS = 10


def rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


class _Light:
    """What the report needs of a run."""

    def __init__(self, timings, rms):
        self.timings, self.rms = timings, rms


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def print_timings(label, res, total, target):
    tm = res.timings
    parts = "  ".join(f"{k} {v:5.2f}" for k, v in tm.items())
    print(f"{label:<9} {parts}  ->  total {total:6.2f} s   (target <= {target:g} s)")


def arrays_nbytes(*objs):
    n = 0
    for o in objs:
        for v in vars(o).values():
            if isinstance(v, np.ndarray):
                n += v.nbytes
    return n


# --------------------------------------------------------------------------
# 1 and 3: Case 1 end to end, memory
# --------------------------------------------------------------------------

def case1_one_thread(scn):
    nt = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        print(f"Case 1 with numba.set_num_threads(1) instead of {nt} (one run each, diagnostic):")
        for name, target in GOAL_S.items():
            print_timings(name.upper(), *timed(lambda: scenarios.run(scn, name)), target)
    finally:
        numba.set_num_threads(nt)


def case1(scn, rec=None):
    base_rss = rss_mib()
    res, t_warm = timed(lambda: scenarios.run(scn, "ukf"))
    peak = rss_mib()
    print(f"warm-up UKF run (incl. numba compile/cache load): {t_warm:.2f} s")

    best = {}
    for name in ("ukf", "ukf-reduced", "ekf"):
        runs = []
        for _ in range(2):
            r, t = timed(lambda: scenarios.run(scn, name))
            # keep the timings and the RMS only: a run's arrays are ~800 MB, and a process holding
            # several of them runs the next one markedly slower (fresh pages to fault in)
            runs.append((_Light(r.timings, r.rms), t))
            del r
        best[name] = min(runs, key=lambda r: r[1])
    print("Case 1 end to end, best of 2 (s):")
    for name, label in (("ukf", "UKF"), ("ukf-reduced", "UKF-red"), ("ekf", "EKF")):
        print_timings(label, *best[name], GOAL_S[name])
    share = best["ukf-reduced"][0].timings["filter"] / best["ukf"][0].timings["filter"]
    print(f"  filter time reduced / full UKF: {share:.3f}   (goal <= {GOAL_SHARE:g})")
    if rec is not None:
        for name in GOAL_S:
            light, total = best[name]
            rec.add(f"case1_{name}_s", f"Case 1 end to end, {LABEL[name]}", total, "s", GOAL_S[name])
            for part, t in light.timings.items():
                rec.add(f"case1_{name}_{part.replace(' ', '_')}_s", f"Case 1, {LABEL[name]}: {part}", t, "s")
        rec.add("case1_filter_share", "Case 1 filter time, reduced / full UKF", share, "", GOAL_SHARE)
    print(f"  position RMS (lat, lon, height) m: UKF {best['ukf'][0].rms.iloc[:3].round(3).tolist()}, "
          f"EKF {best['ekf'][0].rms.iloc[:3].round(3).tolist()}")

    n = len(res.measured.imu)
    kept = arrays_nbytes(res.ref, res.measured, res.measured.imu)
    filt = arrays_nbytes(res.measurements, res.estimates)
    print("memory:")
    print(f"  IMU samples                      {n:,}")
    print(f"  peak RSS after the Case 1 UKF run  {peak:7.0f} MiB   (before the run {base_rss:.0f} MiB: "
          f"interpreter, numpy, numba, filterpy)")
    print(f"  peak RSS growth per sample        {(peak - base_rss) * 2**20 / n:7.0f} B")
    if rec is not None:
        rec.add("case1_samples", "Case 1 IMU samples", n, "")
        rec.add("memory_bytes_per_sample", "Case 1 memory per IMU sample (full UKF)",
                (peak - base_rss) * 2**20 / n, "B", GOAL_BYTES)
    print(f"  reference + measured (IMU, mag, temperature, vibration) arrays  "
          f"{kept / 2**20:6.0f} MiB = {kept / n:4.0f} B/sample")
    print(f"  measurements + estimates (per 1 Hz epoch, not per sample)       "
          f"{filt / 2**20:6.1f} MiB = {filt / n:4.1f} B/sample")
    return res


# --------------------------------------------------------------------------
# 2: the package's UKF against a naive filterpy UKF
# --------------------------------------------------------------------------

def window(res):
    """Start of a 200 s drilling stretch: 10 s into the first drilling period, on a 1 Hz epoch."""
    ref = res.ref
    rate = int(round(ref.rate_hz))
    k = int(np.argmax(ref.mode == DRILLING)) + 10 * rate
    k = (k // rate) * rate
    n = int(WINDOW_S * rate)
    if not np.all(ref.mode[k:k + n + 1] == DRILLING):
        print("  (note: the stretch is not all drilling)")
    return k, n, rate


def position_fixes(ref, k, n, rate, rng, sigma=0.2):
    """North, East, TVD of the reference at every second of the stretch, with 0.2 m noise."""
    idx = k + rate * np.arange(1, n // rate + 1)
    return idx, ref.pos_w[idx] + rng.normal(0.0, sigma, (idx.size, 3))


def package_ukf(res, k, n, rate, fixes, own_updates=False):
    """filters.UKF over the stretch: a 1 Hz cycle, 31 sigma points through the compiled kernel per cycle."""
    ref, im, cfg = res.ref, res.measured.imu, res.scenario.filter
    x0 = filters.NavStates(ref.q_bn[k][None].copy(), ref.v_n[k][None].copy(),
                           np.array([[ref.lat[k], ref.lon[k], ref.h[k]]]), np.zeros((1, 3)), np.zeros((1, 3)))
    f = filters.UKF(x0, cfg)
    f.t = ref.t[k]
    origin = ref.origin
    meas = res.measurements
    R = np.eye(3) * 0.2**2
    h = lambda X: updates.h_position(X, origin)  # noqa: E731
    idx, z = fixes
    pos = np.empty((idx.size, 3))
    kp = k
    for i, kk in enumerate(idx):
        f.predict(im.dtheta[kp:kk], im.dv[kp:kk], im.dt, im.dtheta[kp - 1], im.dv[kp - 1], ref.t[kk])
        if own_updates:
            j = int(np.searchsorted(meas.k, kk))
            ups = updates.epoch_updates(meas, j, f.x, origin, meas.config)
        else:
            ups = [updates.Update("position", z[i], R, h, np.zeros(3, bool))]
        f.update(ups, ref.t[kk])
        pos[i] = updates.h_position(f.x, origin)[0]
        kp = kk
    return pos


def stretch_measurements(meas, k, n):
    """Case 1's measurements cut to the epochs up to IMU sample ``k + n`` (station and heading epochs beyond
    it dropped), so that :func:`mwd.filters.run_filter` from sample ``k`` runs over the stretch only."""
    j_end = int(np.searchsorted(meas.k, k + n, side="right"))
    per_epoch = {f.name: getattr(meas, f.name) for f in dataclasses.fields(meas)
                 if isinstance(getattr(meas, f.name), np.ndarray) and getattr(meas, f.name).shape[:1] == meas.t.shape}
    cut = {name: a[:j_end] for name, a in per_epoch.items()}
    cut["station_epoch"] = np.where(meas.station_epoch < j_end, meas.station_epoch, -1)
    cut["heading_epoch"] = np.where(meas.heading_epoch < j_end, meas.heading_epoch, -1)
    return dataclasses.replace(meas, **cut)


def package_filter(res, name, k, meas):
    """One of the package's filters (``scenarios.FILTERS``) over the stretch with Case 1's own updates."""
    ref, im, cfg = res.ref, res.measured.imu, res.scenario.filter
    x0 = filters.NavStates(ref.q_bn[k][None].copy(), ref.v_n[k][None].copy(),
                           np.array([[ref.lat[k], ref.lon[k], ref.h[k]]]), np.zeros((1, 3)), np.zeros((1, 3)))
    f = scenarios._FILTER_CLASSES[name](x0, cfg)
    f.t = ref.t[k]
    return filters.run_filter(f, im, meas, ref.origin, k)


def naive_filterpy(res, k, n_samples, rate, fixes, fx):
    """filterpy's UKF, 16 states [lat, lon, h, v_ENU, q_bn, b_g, b_a], predict() at every IMU sample."""
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    ref, im, cfg = res.ref, res.measured.imu, res.scenario.filter
    dt = im.dt
    R_M, R_N = earth.radii_of_curvature(ref.lat[k])
    rlat, rlon = R_M + ref.h[k], (R_N + ref.h[k]) * math.cos(ref.lat[k])
    origin = ref.origin

    def hx(x):  # position as North, East, TVD about the surface location, like the package's update
        return earth.local_from_geodetic(x[0:1], x[1:2], x[2:3], origin)[0]

    pts = MerweScaledSigmaPoints(16, alpha=cfg.alpha, beta=cfg.beta, kappa=cfg.kappa)
    ukf = UnscentedKalmanFilter(dim_x=16, dim_z=3, dt=dt, hx=hx, fx=fx, points=pts)
    ukf.x = np.r_[ref.lat[k], ref.lon[k], ref.h[k], ref.v_n[k], ref.q_bn[k], np.zeros(6)]
    p0 = np.asarray(cfg.p0)
    sq = 0.5 * p0[8]  # quaternion components: half the largest attitude sigma, on all four
    ukf.P = np.diag(np.r_[p0[1] / rlat, p0[0] / rlon, p0[2], p0[3:6], [sq] * 4, p0[9:15]] ** 2)
    qd = np.r_[cfg.q_pos / rlat, cfg.q_pos / rlon, cfg.q_pos, [cfg.q_vel] * 3, [0.5 * cfg.q_att] * 4,
               [cfg.q_bg] * 3, [cfg.q_ba] * 3] ** 2
    ukf.Q = np.diag(qd * dt)
    ukf.R = np.eye(3) * 0.2**2
    idx, z = fixes
    pos = []
    j = 0
    for kk in range(k, k + n_samples):
        ukf.predict(dth=im.dtheta[kk], dv=im.dv[kk], pdth=im.dtheta[kk - 1], pdv=im.dv[kk - 1])
        if j < idx.size and kk + 1 == idx[j]:
            ukf.update(z[j])
            pos.append(hx(ukf.x))
            j += 1
    return np.array(pos)


# the two ways a naive user would step one state with the package

_scratch = (np.empty(3), np.empty(3), np.empty(4), np.empty(4), np.empty((3, 3)))


def fx_mech_step(x, dt, dth, dv, pdth, pdv):
    """One sample of one sigma point through mech_step (plain-Python wrapper, numba dispatch per call)."""
    y = x.copy()
    y[6:10] /= np.linalg.norm(y[6:10])
    mech_step(y[6:10], y[3:6], y[0:3], dth - x[10:13] * dt, dv - x[13:16] * dt, pdth, pdv, dt, *_scratch)
    return y


def fx_propagate_batch(x, dt, dth, dv, pdth, pdv):
    """One sample of one sigma point through strapdown.propagate_batch with a batch of one state."""
    q = (x[6:10] / np.linalg.norm(x[6:10]))[None]
    v, p = x[3:6][None].copy(), x[0:3][None].copy()
    strapdown.propagate_batch(q, v, p, pdth[None].copy(), pdv[None].copy(), dth[None], dv[None], dt,
                              x[10:13][None], x[13:16][None])
    return np.r_[p[0], v[0], q[0], x[10:]]


def state_step_ns(res, states=31, samples=100, calls=20, repeats=7):
    """ns a state-step of the UKF's sigma-point propagation (strapdown.propagate_batch) on one thread."""
    im, ref = res.measured.imu, res.ref
    k = int(np.argmax(ref.mode == DRILLING)) + 1000
    rng = np.random.default_rng(1)

    def batch():
        q = np.repeat(ref.q_bn[k][None], states, axis=0)
        v = np.repeat(ref.v_n[k][None], states, axis=0)
        p = np.repeat(np.array([ref.lat[k], ref.lon[k], ref.h[k]])[None], states, axis=0)
        return (q, v, p, np.repeat(im.dtheta[k - 1][None], states, axis=0),
                np.repeat(im.dv[k - 1][None], states, axis=0))

    bg, ba = rng.normal(0, 1e-5, (states, 3)), rng.normal(0, 1e-3, (states, 3))
    dth, dv = im.dtheta[k:k + samples], im.dv[k:k + samples]
    nt = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        strapdown.propagate_batch(*batch(), dth, dv, im.dt, bg, ba)  # load the kernel
        best = math.inf
        for _ in range(repeats):
            xs = [batch() for _ in range(calls)]
            t0 = time.perf_counter()
            for x in xs:
                strapdown.propagate_batch(*x, dth, dv, im.dt, bg, ba)
            best = min(best, (time.perf_counter() - t0) / calls)
    finally:
        numba.set_num_threads(nt)
    return best / (states * samples) * 1e9


def comparison(res, rec=None):
    ref, im = res.ref, res.measured.imu
    k, n, rate = window(res)
    rng = np.random.default_rng(2)
    fixes = position_fixes(ref, k, n, rate, rng)
    print(f"comparison over {WINDOW_S:.0f} s of Case 1 drilling (t = {ref.t[k]:.0f}..{ref.t[k + n]:.0f} s, "
          f"{n:,} IMU samples, position fix N/E/TVD sigma 0.2 m once a second):")

    # per-call cost of the two single-state fx variants
    x = np.r_[ref.lat[k], ref.lon[k], ref.h[k], ref.v_n[k], ref.q_bn[k], np.zeros(6)]
    args = (im.dt, im.dtheta[k], im.dv[k], im.dtheta[k - 1], im.dv[k - 1])
    cost = {}
    for fn in (fx_mech_step, fx_propagate_batch):
        fn(x, *args)  # compile / load the cache
        ts = []
        for _ in range(PROBE_REPEATS):
            t0 = time.perf_counter()
            for _ in range(PROBE_CALLS):
                fn(x, *args)
            ts.append((time.perf_counter() - t0) / PROBE_CALLS)
        cost[fn] = (min(ts), float(np.median(ts)))
    fx = fx_mech_step
    print("  naive fx, one sigma point over one sample (best / median of "
          f"{PROBE_REPEATS} x {PROBE_CALLS} calls): via mech_step {cost[fx_mech_step][0] * 1e6:.0f} / "
          f"{cost[fx_mech_step][1] * 1e6:.0f} us, via strapdown.propagate_batch(m=1, K=1) "
          f"{cost[fx_propagate_batch][0] * 1e6:.0f} / {cost[fx_propagate_batch][1] * 1e6:.0f} us")
    print("    -> the naive filter uses mech_step: no parallel region per call, so the ratio below is not "
          "inflated by numba's thread start-up")

    # naive filterpy: time NAIVE_SECONDS of the stretch, extrapolate
    n_naive = int(NAIVE_SECONDS * rate)
    naive_filterpy(res, k, 10, rate, fixes, fx)  # warm-up (filterpy, scipy cholesky)
    pos_naive, t_naive = timed(lambda: naive_filterpy(res, k, n_naive, rate, fixes, fx))
    t_naive_200 = t_naive * n / n_naive

    # the package's UKF over the whole stretch, best of 2, with numba's default threads and with one

    def best2(own, threads):
        nt = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            return min((timed(lambda: package_ukf(res, k, n, rate, fixes, own)) for _ in range(2)),
                       key=lambda r: r[1])
        finally:
            numba.set_num_threads(nt)

    nt = numba.get_num_threads()
    pos_pkg, t_pkg = best2(False, nt)
    _, t_own = best2(True, nt)
    _, t_pkg1 = best2(False, 1)
    _, t_own1 = best2(True, 1)

    meas = stretch_measurements(res.measurements, k, n)

    def best2_filter(name, threads):
        nt_ = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            package_filter(res, name, k, meas)  # loads the compiled loop
            return min(timed(lambda: package_filter(res, name, k, meas))[1] for _ in range(2))
        finally:
            numba.set_num_threads(nt_)

    t_run = {(name, th): best2_filter(name, th) for name in ("ukf", "ukf-reduced", "ekf") for th in (nt, 1)}

    sigmas = 2 * 16 + 1
    print(f"  filterpy UnscentedKalmanFilter, naive: 16 states, {sigmas} sigma points, predict() at every IMU "
          f"sample ({sigmas} fx calls each), update() at 1 Hz")
    print(f"    timed over {NAIVE_SECONDS:.0f} s ({n_naive} samples, {n_naive * sigmas:,} fx calls): "
          f"{t_naive:.2f} s = {t_naive / n_naive * 1e3:.2f} ms/sample")
    print(f"    extrapolated to {WINDOW_S:.0f} s (linear in samples)                {t_naive_200:8.2f} s")
    print(f"  mwd filters.UKF: 15 error states, 31 sigma points propagated together through the compiled kernel "
          f"over 100 samples, predict + update at 1 Hz ({n // rate} cycles)")
    print(f"    {WINDOW_S:.0f} s, best of 2, numba threads:                    {nt:>8d}  {1:>8d}")
    print(f"    same position fix                                 {t_pkg:8.3f}  {t_pkg1:8.3f} s")
    print(f"    Case 1's own updates (MD velocity + CUPT) instead {t_own:8.3f}  {t_own1:8.3f} s")
    print(f"  speed ratio (naive filterpy / mwd UKF, same fix)    {t_naive_200 / t_pkg:8.0f}  "
          f"{t_naive_200 / t_pkg1:8.0f} x   (goal >= {GOAL_RATIO['ukf']} x with one thread)")
    print(f"  the package's filters over the same {WINDOW_S:.0f} s through filters.run_filter, Case 1's own updates "
          f"({meas.t.size - int(np.sum(meas.k <= k))} epochs), best of 2:")
    print(f"    {'':<34}{'threads':>8} {nt:>8d}  {1:>8d}    ratio to naive filterpy ({nt} / 1 thread)")
    rows = (("ukf", "full UKF (31 sigma points)", GOAL_RATIO["ukf"]),
            ("ukf-reduced", "reduced UKF (pre-integrated)", GOAL_RATIO["ukf-reduced"]), ("ekf", "EKF", None))
    for name, label, goal in rows:
        a, b = t_run[(name, nt)], t_run[(name, 1)]
        g = f"   (goal >= {goal} x with one thread)" if goal else ""
        print(f"    {label:<42}{a:8.3f}  {b:8.3f} s  {t_naive_200 / a:8.0f}  {t_naive_200 / b:8.0f} x{g}")
    print(f"    reduced / full UKF filter time (1 thread): {t_run[('ukf-reduced', 1)] / t_run[('ukf', 1)]:.3f}   "
          f"EKF / full UKF: {t_run[('ekf', 1)] / t_run[('ukf', 1)]:.3f}")
    if rec is not None:
        rec.add("ratio_ukf_same_fix", "full UKF vs naive filterpy, same fix",
                t_naive_200 / t_pkg1, "x", GOAL_RATIO["ukf"], "min")
        for name in GOAL_RATIO:
            rec.add(f"ratio_{name}_run_filter", f"{LABEL[name]} vs naive filterpy, own updates",
                    t_naive_200 / t_run[(name, 1)], "x", GOAL_RATIO[name], "min")
        ns = state_step_ns(res)
        print(f"  the UKF's sigma-point propagation on one thread: {ns:.0f} ns a state-step (31 states x 100 samples)")
        rec.add("state_step_ns", "sigma-point propagation per state and sample", ns, "ns")
    m = min(len(pos_naive), len(pos_pkg))
    if m:
        e_n = np.linalg.norm(pos_naive[:m] - ref.pos_w[fixes[0][:m]], axis=1).max()
        e_p = np.linalg.norm(pos_pkg[:m] - ref.pos_w[fixes[0][:m]], axis=1).max()
        e_200 = np.sqrt(np.mean(np.sum((pos_pkg - ref.pos_w[fixes[0]]) ** 2, axis=1)))
        print(f"  sanity: max position error over the first {m} s: filterpy {e_n:.3f} m, mwd {e_p:.3f} m; "
              f"mwd RMS over {WINDOW_S:.0f} s {e_200:.3f} m")


def main():
    t_start = time.perf_counter()
    rec = None
    if "--record" in sys.argv[1:]:
        if "--stretch-only" in sys.argv[1:]:
            sys.exit("bench_filters.py: --record needs the Case 1 runs: leave out --stretch-only")
        from record import Record

        rec = Record("bench_filters.py")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; numba {numba.get_num_threads()} threads; "
          f"the UKF's sigma points run on one thread (mwd.strapdown.propagate_batch)")
    scn = scenarios.load_scenario("case1")
    if "--stretch-only" in sys.argv[1:]:
        res = scenarios.run(scn, "ekf")
    else:
        res = case1(scn, rec)
    comparison(res, rec)
    if "--one-thread" in sys.argv[1:]:
        case1_one_thread(scn)
    print(f"numba threading layer {numba.threading_layer()}; load average now {os.getloadavg()[0]:.1f}; "
          f"whole script {time.perf_counter() - t_start:.0f} s")
    if rec is not None:
        rec.write()


if __name__ == "__main__":
    main()
