"""Run the Monte Carlo jobs the book reads and write their cache in data/results (``make results``).

Usage: ``python tools/make_results.py [JOB ...] [--workers W] [--work DIR] [--list]``

Each job of :data:`mwd.results.JOBS` (all of them by default, or those
named) runs with :func:`mwd.montecarlo.run_job` into ``DIR/<job>`` (default
``_build/montecarlo``; ``--resume`` semantics: an interrupted job continues
where it stopped), then :func:`mwd.results.write` reduces it to the cache
files. A job whose cache is current is skipped unless ``--force``. The
thesis cases take about 5 s (EKF) and 12 s (UKF) per draw on one core.
"""

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mwd import montecarlo, results, scenarios  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("jobs", nargs="*", help=f"jobs to run (default all: {', '.join(results.JOBS)})")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    ap.add_argument("--work", default=str(ROOT / "_build" / "montecarlo"), help="folder of the jobs' draws")
    ap.add_argument("--force", action="store_true", help="rerun a job whose cache is current")
    ap.add_argument("--list", action="store_true", help="list the jobs and whether their cache is current")
    args = ap.parse_args(argv)
    names = args.jobs or list(results.JOBS)
    bad = [n for n in names if n not in results.JOBS]
    if bad:
        print(f"make_results: unknown job {bad[0]!r} (jobs: {', '.join(results.JOBS)})", file=sys.stderr)
        return 2
    current = set(results.available())
    if args.list:
        for n in names:
            j = results.JOBS[n]
            print(f"{n:24s} {j.runs:4d} draws  {'current' if n in current else 'missing or stale'}")
        return 0
    for n in names:
        if n in current and not args.force:
            print(f"{n}: cache current, skipped")
            continue
        job = results.JOBS[n]
        scn = scenarios.load_scenario(job.scenario)
        out = Path(args.work) / n
        t0 = time.perf_counter()
        draws, epochs = montecarlo.run_job(scn, job.filter, job.runs, out, first_seed=job.first_seed,
                                           workers=args.workers, resume=True)
        man = results.write(job, draws, epochs)
        print(f"{n}: {job.runs} draws in {time.perf_counter() - t0:.0f} s, covariance positive definite in "
              f"{man['positive_definite']} of {job.runs}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
