"""Regenerate data/results/survey_*.parquet: the Monte Carlo draws of chapter 7.3 (survey mode).

    .venv/bin/python tools/results_survey.py [--name case1_survey] [--runs N] [--parts DIR]
    .venv/bin/python tools/results_survey.py --smoother


Each configuration of mwd.survey_mode.RESULT_JOBS runs its draws one after the other (seeds from 1): one
INS run with the smoother per draw, and the station-only MWD survey of the same draws
(mwd.survey_mode.survey_draw). Finished draws are kept in --parts, so an interrupted job resumes; the draws
of the existing cache (same package version, scenario hash and filter) are taken as finished ones, after the
last of them reruns bit for bit (mwd.survey_mode.write_results), unless --fresh.
--smoother: the outage Cases 2 and 4 (truth mode) with the EKF and its smoother, seeds 1-20, what makes
each run's position RMS (mwd.survey_mode.write_smoother_results).
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mwd import survey_mode  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--name", action="append", help="configuration(s) of RESULT_JOBS (default all)")
    ap.add_argument("--runs", type=int, help="number of draws (default the job's)")
    ap.add_argument("--parts", help="folder keeping each finished draw (default _build/results_survey/<name>)")
    ap.add_argument("--fresh", action="store_true", help="run every draw again, not taking the cache's")
    ap.add_argument("--smoother", action="store_true", help="the smoother on the outage cases instead")
    args = ap.parse_args(argv)
    if args.smoother:
        path = survey_mode.write_smoother_results(progress=lambda c, s: print(f"{c}: seed {s}", flush=True))
        print(f"wrote {path}")
        return
    for name in args.name or list(survey_mode.RESULT_JOBS):
        path = survey_mode.write_results(name, args.runs, args.parts, from_cache=not args.fresh,
                                         progress=lambda i, n: print(f"{name}: draw {i}/{n}", flush=True))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
