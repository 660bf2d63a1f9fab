"""What ``python -m mwd simulate`` costs on top of the run itself, warm and cold.

Measured, with the load average printed beside each figure (the machine's
other work slows every figure; compare the figures of one run of the script):

* ``import``: what ``simulate`` imports in a fresh interpreter (numpy,
  pandas, scipy, numba and the package's modules), best of 3, and
  ``python -m mwd --help`` (which imports none of them);
* ``in-process``: :func:`mwd.scenarios.run` of Case 1 in a process that has
  already run it once (kernels loaded), best of 2; once more with
  ``smooth=True``, the work the command does with ``--out`` for the UKF and the
  EKF (the Rauch-Tung-Striebel smoother for ``survey.csv``); and in the same
  process the outputs the command writes: ``rms.csv`` and ``estimates.csv``
  (:func:`mwd.files.csv_text`), ``survey.csv`` and the two figures
  (:func:`mwd.plots.save_result_figures`);
* ``command``: ``python -m mwd simulate case1 --filter F --out DIR`` wall
  time, best of 2, warm numba cache; the overhead is the command's time less
  the in-process run (goal: at most 1.5 s);
* ``cold`` (``--cold``): the command with ``NUMBA_CACHE_DIR`` pointing at an
  empty folder, so that numba compiles every kernel (goal: under 20 s), and
  whether stderr carried the "compiling once" line.

Run (``PYTHONPATH=.`` for a working copy that is not the installed one):
``.venv/bin/python benchmarks/bench_cli.py [--filter ukf|ekf] [--cold]``
"""

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def load():
    return f"load {os.getloadavg()[0]:.1f}"


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def wall(cmd, env=None, cwd=None):
    """Wall time of a command, its output, and the CPU time (user + system) it used."""
    c0 = _children_cpu()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed: {p.stderr}")
    p.cpu = _children_cpu() - c0
    return time.perf_counter() - t0, p


def in_process(filter_name):
    """Best of 2 of scenarios.run after a warm-up, then the outputs the command writes."""
    from mwd import cli, files, metrics, plots, scenarios, survey_table

    scn = scenarios.load_scenario("case1")
    scenarios.run(scn, filter_name)
    best = None
    for _ in range(2):
        t0, c0 = time.perf_counter(), time.process_time()
        res = scenarios.run(scn, filter_name)
        t, c = time.perf_counter() - t0, time.process_time() - c0
        if best is None or t < best[0]:
            best = (t, res.timings, c)
        if _ == 0:
            del res
    # the command writes the smoothed survey too (smooth=True for the UKF and the EKF): the same work in-process
    smooth = filter_name in ("ukf", "ekf")
    t_smooth = None
    if smooth:
        del res
        t0, c0 = time.perf_counter(), time.process_time()
        res = scenarios.run(scn, filter_name, smooth=True)
        t_smooth = (time.perf_counter() - t0, time.process_time() - c0, res.timings.get("smoother", 0.0))
    # (the package before csv_text: pandas' own writer, for a before/after comparison)
    csv_text = getattr(files, "csv_text", lambda f: f.to_csv(index=False, float_format="%.10g", lineterminator="\n"))
    with tempfile.TemporaryDirectory() as tmp:
        table = res.rms.to_frame(name="x").T.reset_index(drop=True)[list(metrics.RMS_COLUMNS)]
        t0 = time.perf_counter()
        Path(tmp, "rms.csv").write_text(csv_text(table))
        Path(tmp, "estimates.csv").write_text(csv_text(cli._estimates_frame(res)))
        t_csv = time.perf_counter() - t0
        t0 = time.perf_counter()
        survey_table.run_survey(res, None)
        t_survey = time.perf_counter() - t0
        t0 = time.perf_counter()
        plots.save_result_figures(res, tmp)
        t_fig = time.perf_counter() - t0
    return best, t_smooth, t_csv, t_survey, t_fig


def main():
    args = sys.argv[1:]
    name = args[args.index("--filter") + 1] if "--filter" in args else "ukf"
    py = sys.executable
    here = os.getcwd()
    import mwd

    print(f"mwd from {os.path.dirname(mwd.__file__)}; {os.cpu_count()} CPUs; {load()}")
    # what the simulate command imports (the command line imports the numerical modules only for a command)
    code = "from mwd import cli; getattr(cli, '_import_numerics', lambda: None)()"
    imp, p = min((wall([py, "-c", code], cwd=here) for _ in range(3)), key=lambda r: r[0])
    print(f"simulate's imports in a fresh interpreter    {imp:6.2f} s, CPU {p.cpu:6.2f} s   ({load()})")
    hlp, p = min((wall([py, "-m", "mwd", "--help"], cwd=here) for _ in range(3)), key=lambda r: r[0])
    print(f"python -m mwd --help                          {hlp:6.2f} s, CPU {p.cpu:6.2f} s   ({load()})")
    (t_run, timings, c_run), t_smooth, t_csv, t_survey, t_fig = in_process(name)
    parts = ", ".join(f"{k} {v:.2f}" for k, v in timings.items())
    print(f"in-process Case 1 {name.upper()} (best of 2)           {t_run:6.2f} s, CPU {c_run:6.2f} s   "
          f"({parts}; {load()})")
    if t_smooth is not None:
        print(f"  the same with smooth=True (as the command)  {t_smooth[0]:6.2f} s, CPU {t_smooth[1]:6.2f} s   "
              f"(smoother {t_smooth[2]:.2f} s)")
    print(f"  writing rms.csv + estimates.csv             {t_csv:6.2f} s")
    print(f"  survey.csv (mwd.survey_table.run_survey)    {t_survey:6.2f} s")
    print(f"  the two figures                             {t_fig:6.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [py, "-m", "mwd", "simulate", "case1", "--filter", name, "--out", str(Path(tmp) / "out")]
        t_cmd, p = min((wall(cmd, cwd=here) for _ in range(2)), key=lambda r: r[0])
        print(f"python -m mwd simulate case1 --filter {name} (warm, best of 2) {t_cmd:6.2f} s, CPU {p.cpu:6.2f} s   "
              f"({load()})")
        print(f"  overhead over the in-process run            {t_cmd - t_run:6.2f} s, CPU {p.cpu - c_run:6.2f} s   "
              "(goal <= 1.5 s)")
        if t_smooth is not None:
            print(f"  overhead over the in-process smooth=True run {t_cmd - t_smooth[0]:5.2f} s, "
                  f"CPU {p.cpu - t_smooth[1]:6.2f} s   (imports, kernel loading, CSV, survey, figures)")
        if "--cold" in args:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "empty-numba-cache"))
            t_cold, p = wall(cmd, env=env, cwd=here)
            note = "compiling the numerical kernels once" in p.stderr
            print(f"cold (empty NUMBA_CACHE_DIR)                  {t_cold:6.2f} s, CPU {p.cpu:6.2f} s   "
                  f"(goal < 20 s; {load()}); "
                  f"note on stderr: {'yes' if note else 'NO'}")


if __name__ == "__main__":
    main()
