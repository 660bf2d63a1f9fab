"""Regenerate data/results/heading_while_drilling*.csv: the Monte Carlo draws of chapter 8's heading section.

    .venv/bin/python tools/results_hwd.py [--workers 2]

Each configuration of mwd.heading.RESULT_JOBS runs its draws (seeds from 1) with its filter on Dask
(mwd.montecarlo.run_draws). heading_while_drilling.csv keeps one row per draw; its header records the package
version, each scenario's hash and the heading-NEES verdict over all kept epochs of all draws;
heading_while_drilling_epochs.csv keeps, every 30 s, the azimuth RMS over the draws and the average heading NEES
with its bounds. mwd.heading.read_results refuses files whose hashes or version no longer match the package.
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mwd import heading  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    print(f"wrote {heading.write_results(workers=args.workers)}")


if __name__ == "__main__":
    main()
