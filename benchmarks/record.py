"""A benchmark's figures, kept as a record that the book reads (``benchmarks/records/<script>.json``).

A script run with ``--record`` writes, beside what it prints, one JSON file:
when and on what it was measured (UTC time, the commit and whether the
working tree had changes, the CPU count, numba's threads, the load average
at the start and at the end), and its figures, each with its label, value,
unit and, where an issue set one, its goal. Chapter 5 part 3 shows the
goals against these figures (:func:`mwd.metrics.goal_table`); a figure
changes in the book only when the script is run again and its record
committed.
"""

import datetime
import json
import os
import subprocess
from pathlib import Path

RECORDS = Path(__file__).resolve().parent / "records"


def _commit():
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


class Record:
    """The figures of one benchmark run; :meth:`write` saves them with the conditions of the run."""

    def __init__(self, script: str):
        import numba

        self.script = script
        self.meta = {"script": script, "commit": _commit(), "cpus": os.cpu_count(),
                     "numba_threads": numba.get_num_threads(), "load_start": round(os.getloadavg()[0], 2),
                     "started_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")}
        self.figures = []

    def add(self, key: str, label: str, value: float, unit: str, goal: float | None = None,
            goal_is: str = "max"):
        """One figure; ``goal_is`` ``"max"`` (the value should be at most the goal) or ``"min"`` (at least)."""
        if goal_is not in ("max", "min"):
            raise ValueError(f"benchmark record {self.script}: figure {key!r}: goal_is {goal_is!r}: "
                             "expected 'max' or 'min'")
        self.figures.append({"key": key, "label": label, "value": float(value), "unit": unit,
                             "goal": None if goal is None else float(goal), "goal_is": goal_is})

    def write(self, path: Path | None = None) -> Path:
        """Write the record (atomically: a temporary file renamed), ``RECORDS/<script stem>.json`` by default."""
        path = Path(path) if path is not None else RECORDS / (Path(self.script).stem + ".json")
        path.parent.mkdir(parents=True, exist_ok=True)
        body = dict(self.meta, load_end=round(os.getloadavg()[0], 2), figures=self.figures)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(body, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, path)
        print(f"record written to {path}")
        return path
