"""Execute the book's notebooks in parallel into the build's notebook cache.

Jupyter Book v1 executes notebooks one after the other. This script runs every
notebook of ``_toc.yml`` once, ``--jobs`` at a time, with the same executor
(``jupyter_cache``'s ``single_nb_execution``, in the notebook's own folder, the
timeout of ``_config.yml``), and stores the executed notebooks in a fresh
``_build/.jupyter_cache``; ``jupyter-book build`` (``execute_notebooks: cache``)
then takes their outputs from there instead of executing them again. The
executed notebooks are also written to ``_build/executed/`` (same relative
paths), for the checks of ``tests/test_notebooks.py``: in cache mode the
build's own copies in ``_build/jupyter_execute`` are the notebooks as read.

The cache is made anew on every run, so a build never shows the outputs of an
older package; so is ``_build/runs``, where the chapters of one build share
their single runs (:func:`mwd.results.shared_summary`, through the variable
``MWD_RUN_STORE``). The notebooks start longest first, by the seconds each took
in the last recorded build (``tools/notebook_seconds.json``, rewritten by
``--record``; a notebook not listed there starts first), so that the two
workers finish together. A notebook that fails stops the script with its traceback and
status 1, and leaves no cache behind (the build would then execute and report
it itself).

Each notebook runs in a worker process of its own (``maxtasksperchild=1``),
so the peak resident memory of its kernel, the worker's only child, is known:
the script prints it beside the seconds and writes every notebook's peak to
``_build/executed/kernel_peaks.json``, which ``tests/test_notebooks.py`` holds
to the book's memory budget (:data:`KERNEL_BUDGET_MB`).

Usage: ``python tools/execute_notebooks.py [--jobs N] [--root .] [--record]``
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import shutil
import sys
import time
from pathlib import Path

import nbformat
import yaml
from jupyter_cache import get_cache
from jupyter_cache.base import CacheBundleIn
from jupyter_cache.executors.utils import single_nb_execution

CACHE = Path("_build") / ".jupyter_cache"
EXECUTED = Path("_build") / "executed"
RUNS = Path("_build") / "runs"
SECONDS = Path("tools") / "notebook_seconds.json"
PEAKS = EXECUTED / "kernel_peaks.json"
#: the most memory (MiB, resident) a notebook's kernel may take: a reader's 8 GB laptop builds the book
KERNEL_BUDGET_MB = 2048


def toc_notebooks(root: Path) -> list[Path]:
    """The ``.ipynb`` files of ``_toc.yml``, in the order of the book."""
    toc = yaml.safe_load((root / "_toc.yml").read_text(encoding="utf-8"))
    files = [toc["root"]]

    def walk(node):
        if isinstance(node, dict):
            if "file" in node:
                files.append(node["file"])
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(toc.get("parts", toc.get("chapters", [])))
    return [root / f"{f}.ipynb" for f in files if (root / f"{f}.ipynb").exists()]


def longest_first(notebooks: list[Path], root: Path) -> list[Path]:
    """The notebooks by the seconds they took in the recorded build, longest first; unrecorded ones first."""
    try:
        seconds = json.loads((root / SECONDS).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        seconds = {}
    known = lambda p: seconds.get(p.relative_to(root).as_posix(), float("inf"))  # noqa: E731
    return sorted(notebooks, key=known, reverse=True)


def _execute(path: str, timeout: int) -> tuple[str, str, float, float, str | None]:
    """Execute one notebook; also returns its kernel's peak resident memory (MiB).

    The worker runs this once (a fresh process per notebook), so the largest
    child it waited for is this notebook's kernel (Linux reports KiB).
    """
    nb = nbformat.read(path, as_version=4)
    result = single_nb_execution(nb, cwd=str(Path(path).parent), timeout=timeout, allow_errors=False)
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return path, nbformat.writes(nb), result.time, peak_mb, result.exc_string if result.err is not None else None


def _execute_one(job: tuple[str, int]):
    return _execute(*job)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="notebooks executed at a time")
    parser.add_argument("--root", type=Path, default=Path("."), help="the book's folder (holds _toc.yml)")
    parser.add_argument("--record", action="store_true",
                        help=f"write each notebook's seconds to {SECONDS} (the order of later builds)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        print(f"execute_notebooks: --jobs: must be at least 1, got {args.jobs}", file=sys.stderr)
        return 2
    root = args.root.resolve()
    config = yaml.safe_load((root / "_config.yml").read_text(encoding="utf-8"))
    timeout = int(config.get("execute", {}).get("timeout", 900))
    notebooks = toc_notebooks(root)
    cache_dir = root / CACHE
    shutil.rmtree(cache_dir, ignore_errors=True)
    shutil.rmtree(root / EXECUTED, ignore_errors=True)
    shutil.rmtree(root / RUNS, ignore_errors=True)
    os.environ["MWD_RUN_STORE"] = str(root / RUNS)  # the kernels inherit it
    order = longest_first(notebooks, root)
    start = time.perf_counter()
    executed = {}
    # a fresh (forked) worker per notebook, for each kernel's own peak; results as they come
    with multiprocessing.get_context("fork").Pool(args.jobs, maxtasksperchild=1) as pool:
        for path, text, seconds, peak_mb, error in pool.imap_unordered(
                _execute_one, [(str(p), timeout) for p in order], chunksize=1):
            name = Path(path).relative_to(root)
            if error is not None:
                pool.terminate()
                print(f"execute_notebooks: {name} failed:\n{error}", file=sys.stderr)
                shutil.rmtree(cache_dir, ignore_errors=True)
                return 1
            print(f"executed {name} in {seconds:.1f} s, kernel peak {peak_mb:,.0f} MiB", flush=True)
            executed[path] = (text, seconds, peak_mb)
    cache = get_cache(str(cache_dir))
    for path in map(str, notebooks):
        text, seconds, _ = executed[path]
        copy = root / EXECUTED / Path(path).relative_to(root)
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(text, encoding="utf-8")
        cache.add_nb_to_project(path)
        cache.cache_notebook_bundle(
            CacheBundleIn(nbformat.reads(text, as_version=4), path, data={"execution_seconds": seconds}),
            check_validity=False, overwrite=True)
    peaks = {Path(p).relative_to(root).as_posix(): round(executed[p][2], 1) for p in map(str, notebooks)}
    (root / PEAKS).write_text(json.dumps(peaks, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{len(notebooks)} notebooks executed on {args.jobs} processes in "
          f"{time.perf_counter() - start:.0f} s; largest kernel {max(peaks.values()):,.0f} MiB "
          f"({max(peaks, key=peaks.get)})", flush=True)
    if args.record:
        seconds = {Path(p).relative_to(root).as_posix(): round(executed[p][1], 1) for p in map(str, notebooks)}
        (root / SECONDS).write_text(json.dumps(seconds, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
