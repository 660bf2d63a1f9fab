"""Speed of the trajectory, error-free IMU and strapdown kernels on the thesis' Case 1 run.

Case 1: the reconstructed Table 5-4 S-well drilled at 0.1 m/s, 100 Hz,
stops of 300 s every 30 m: about 1.7 million samples. Targets:
generation (reference + error-free IMU) <= 2 s; one free-inertial
trajectory over the whole run <= 1 s; 31 states together <= 10 s.
Times are the best of three runs after a warm-up call (numba compiles on
first use; the compile time is printed separately).
"""

import time

import numpy as np

from mwd import earth, imu, kinematics, strapdown
from mwd.survey import Survey
from mwd.units import DEG


def case1_well():
    try:
        from mwd import plan_file

        return plan_file.load_plan(__import__("mwd").data_path("thesis_table_5_4.yaml")).survey_m()
    except (ImportError, AttributeError, ValueError):
        R = 10.0 / (2.8 * DEG)
        kop, eob = 29.54, 29.54 + R * 50 * DEG
        dop = eob + (357.74 - kop - R * np.sin(50 * DEG)) / np.cos(50 * DEG)
        eod = dop + R * 10 * DEG
        td = eod + (607.06 - 357.74 - R * (np.sin(50 * DEG) - np.sin(40 * DEG))) / np.cos(40 * DEG)
        return Survey.from_degrees([0, kop, eob, dop, eod, td], [0, 0, 50, 50, 40, 40], [208.1] * 6, tie_on=(0, 0, 0))


def best(fn, n=3):
    out, ts = None, []
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, min(ts)


def main():
    well = case1_well()
    site = earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0)
    sched = kinematics.DrillingSchedule(speed=0.1)
    t0 = time.perf_counter()
    ref = kinematics.reference_trajectory(well, sched, site)
    im = imu.ideal_imu(ref)
    strapdown.free_inertial_from_reference(ref, im, 0, 10)
    q = np.tile(ref.q_bn[0], (2, 1)); v = np.tile(ref.v_n[0], (2, 1))
    p = np.tile([ref.lat[0], ref.lon[0], ref.h[0]], (2, 1)); z = np.zeros((2, 3))
    strapdown.propagate_batch(q, v, p, z.copy(), z.copy(), im.dtheta[:10], im.dv[:10], im.dt)
    print(f"first calls incl. numba compile/cache load: {time.perf_counter() - t0:.2f} s")

    ref, t_ref = best(lambda: kinematics.reference_trajectory(well, sched, site))
    im, t_imu = best(lambda: imu.ideal_imu(ref))
    n = len(ref)
    print(f"Case 1 run: {n:,} samples, {ref.t[-1] / 3600:.2f} h, {len(ref.stations)} stations")
    print(f"reference trajectory      {t_ref:6.3f} s")
    print(f"error-free IMU            {t_imu:6.3f} s")
    print(f"generation total          {t_ref + t_imu:6.3f} s   (target <= 2 s)")
    _, t_one = best(lambda: strapdown.free_inertial_from_reference(ref, im, out_every=100))
    print(f"free inertial, 1 state    {t_one:6.3f} s   (target <= 1 s; {t_one / n * 1e9:.0f} ns/step)")
    m = 31

    def batch():
        q = np.tile(ref.q_bn[0], (m, 1)); v = np.tile(ref.v_n[0], (m, 1))
        p = np.tile([ref.lat[0], ref.lon[0], ref.h[0]], (m, 1)); z = np.zeros((m, 3))
        strapdown.propagate_batch(q, v, p, z.copy(), z.copy(), im.dtheta, im.dv, im.dt)
        return q

    _, t_b = best(batch, n=2)
    print(f"free inertial, {m} states  {t_b:6.3f} s   (target <= 10 s; {t_b / n / m * 1e9:.0f} ns/state-step)")


if __name__ == "__main__":
    main()
