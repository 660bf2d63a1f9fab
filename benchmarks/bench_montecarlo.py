"""Draws per minute of a Monte Carlo job of Case 1 with 1 and 2 Dask workers, EKF and UKF.

Case 1 (data/scenarios/case1.yaml): about 1.7 million IMU samples a draw.
Targets on a 2-core machine: 100 EKF draws in at most 3 minutes (33 draws a
minute) and 100 UKF draws in at most 15 minutes (6.7 a minute).

For each filter and worker count the script runs a job of a few draws
(``--ekf-draws``, ``--ukf-draws``) on a fresh ``LocalCluster`` (one
single-threaded worker process each), all draws on the workers: the time
counts the error-free part computed in this process, the cluster's start,
scattering the error-free part to the workers and the draws. It prints the
draws per minute over the whole job and over the draws alone (from the
first to the last result, what a long job tends to), the time 100 draws
would take at that rate (an extrapolation), and the peak memory of the
worker processes. The numba cache is warmed first by one draw in this
process (not timed).

Figures depend on the machine and on its load: run it on an idle machine.

Run: ``.venv/bin/python benchmarks/bench_montecarlo.py [--ekf-draws 12] [--ukf-draws 4]``
"""

import argparse
import os
import time

from mwd import montecarlo, scenarios


def job(scn, filter_name, seeds, workers):
    t0 = time.perf_counter()
    stamps = []

    def done(row, epochs):
        stamps.append(time.perf_counter())

    res = montecarlo.run_draws(scn, filter_name, seeds, workers=workers, on_result=done, local_first=False)
    total = time.perf_counter() - t0
    first_to_last = stamps[-1] - stamps[0] if len(stamps) > 1 else float("nan")
    mem = max(r["peak_memory_mb"] for r, _ in res)
    return total, first_to_last, mem


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ekf-draws", type=int, default=12)
    ap.add_argument("--ukf-draws", type=int, default=4)
    ap.add_argument("--scenario", default="case1")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores")
    scn = scenarios.load_scenario(a.scenario)
    for filter_name, n in (("ekf", a.ekf_draws), ("ukf", a.ukf_draws)):
        if n < 1:
            continue
        t = time.perf_counter()
        row, _ = montecarlo.draw(scn, filter_name, 1)  # warms the numba cache the workers load
        print(f"{scn.name} {filter_name.upper()}: one draw in this process {time.perf_counter() - t:.1f} s "
              f"(peak memory {row['peak_memory_mb']:.0f} MB)")
        for workers in (1, 2):
            seeds = list(range(1001, 1001 + n))
            total, steady, mem = job(scn, filter_name, seeds, workers)
            rate = 60.0 * n / total
            steady_rate = 60.0 * (n - 1) / steady if n > 1 else float("nan")
            print(f"  {workers} worker(s), {n} draws: {total:.1f} s, {rate:.1f} draws/min "
                  f"({steady_rate:.1f} draws/min from first to last result); 100 draws ~ "
                  f"{100 / steady_rate:.1f} min (extrapolated); worker peak memory {mem:.0f} MB")


if __name__ == "__main__":
    main()
