"""What ``python -m mwd simulate`` costs on top of the run itself, measured side by side, warm and cold.

For each filter asked for (``--filter ekf``, ``--filter ukf`` (the default) or
``--filter ekf,ukf``), after one untimed run of each (numba's cache warm):

* ``in-process``: :func:`mwd.scenarios.run` of Case 1 in this process (kernels
  loaded), and ``command``: ``python -m mwd simulate case1 --filter F --out
  DIR`` in a fresh interpreter, alternately, ``--pairs`` times (default 3 for
  the EKF, 2 for the UKFs), so that both meet the same load; printed: the best
  wall and CPU time of each, the difference of the bests and the median of the
  differences pair by pair (the goal: the command at most 1.5 s more than the
  in-process run);
* the parts of the command's extra work, in this process: the same run with
  ``smooth=True`` (the smoother behind ``survey.csv``), ``rms.csv`` and
  ``estimates.csv`` (:func:`mwd.files.csv_text`), ``survey.csv`` and the two
  figures (:func:`mwd.plots.save_result_figures`, matplotlib's import apart);
* the command's own timeline, one run through a wrapper that times its
  phases (imports, the run, what follows it, the wait for the figures'
  child process) and the CPU of its child processes;
* ``import``: what ``simulate`` imports in a fresh interpreter, best of 3, and
  ``python -m mwd --help`` (which imports none of it);
* ``--cold``: the command with ``NUMBA_CACHE_DIR`` pointing at an empty folder
  (numba compiles every kernel; goal: under 20 s), and whether stderr carried
  the "compiling once" line.

The machine's load average is printed beside the figures: other work slows
every wall time, the CPU times far less; compare figures of one run of the
script. The command runs the ``mwd`` this script imports (``PYTHONPATH``).

With ``--record`` the figures and their goals are also written to
``benchmarks/records/bench_cli.json`` (chapter 5 part 3 shows them; see
``benchmarks/record.py``).

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_cli.py [--filter ekf,ukf] [--pairs N] [--cold] [--record]``
"""

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the goals: the command at most this many seconds more than the in-process run; a cold first run under this
GOAL_OVER_S = 1.5
GOAL_COLD_S = 20.0
_LABEL = {"ekf": "EKF", "ukf": "full UKF", "ukf-reduced": "reduced UKF"}


def load():
    return f"load {os.getloadavg()[0]:.1f}"


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def wall(cmd, env=None, cwd=None):
    """Wall time of a command, its output, and the CPU time (user + system) it and its children used."""
    c0 = _children_cpu()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed: {p.stderr}")
    p.cpu = _children_cpu() - c0
    return time.perf_counter() - t0, p


def timed(fn):
    """``(wall s, CPU s of this process, value)`` of ``fn()``."""
    t0, c0 = time.perf_counter(), time.process_time()
    v = fn()
    return time.perf_counter() - t0, time.process_time() - c0, v


#: the command's timeline: the phases of mwd.cli.main, timed from inside (the names a version lacks are skipped)
_TIMELINE = r"""
import resource, sys, time
T0 = time.perf_counter(); last = [T0, time.process_time()]; log = []
def lap(what):
    t, c = time.perf_counter(), time.process_time()
    log.append((what, t - T0, t - last[0], c - last[1])); last[:] = [t, c]
from mwd import cli
cli._import_numerics()
lap("imports")
from mwd import files, scenarios
def wrap(owner, name, label):
    f = getattr(owner, name, None)
    if f is None:
        return
    def g(*a, **k):
        lap("(before " + label + ")")
        r = f(*a, **k)
        lap(label)
        return r
    setattr(owner, name, g)
wrap(scenarios, "run", "the run (scenarios.run)")
wrap(scenarios, "smooth_result", "the smoother")
wrap(getattr(cli, "_Child", None), "result", "waiting for the figures' child")
wrap(files.OutputFolder, "commit", "moving the outputs into place")
code = cli.main(sys.argv[1:])
lap("(to the end)")
r = resource.getrusage(resource.RUSAGE_CHILDREN)
for what, at, w, c in log:
    print(f"  |   {what:40s} wall {w:5.2f} s, CPU {c:5.2f} s   (at {at:5.2f} s)")
print(f"  |   {'child processes (the figures)':40s}              CPU {r.ru_utime + r.ru_stime:5.2f} s")
sys.exit(code)
"""


def in_process_parts(scn, name):
    """The parts of the command's extra work, in this process (after a run of the same filter)."""
    from mwd import cli, files, metrics, plots, scenarios, survey_table

    smooth = name in ("ukf", "ekf")
    out = {}
    if smooth:
        w, c, res = timed(lambda: scenarios.run(scn, name, smooth=True))
        out["run with smooth=True"] = (w, c, f"smoother {res.timings.get('smoother', 0.0):.2f} s wall")
    else:
        res = scenarios.run(scn, name)
    csv_text = getattr(files, "csv_text", lambda f: f.to_csv(index=False, float_format="%.10g", lineterminator="\n"))
    with tempfile.TemporaryDirectory() as tmp:
        table = res.rms.to_frame(name="x").T.reset_index(drop=True)[list(metrics.RMS_COLUMNS)]

        def write_csv():
            Path(tmp, "rms.csv").write_text(csv_text(table))
            Path(tmp, "estimates.csv").write_text(csv_text(cli._estimates_frame(res)))

        out["rms.csv + estimates.csv"] = timed(write_csv)[:2] + ("",)
        out["survey.csv (survey_table.run_survey)"] = timed(lambda: survey_table.run_survey(res, None))[:2] + ("",)

        def import_matplotlib():
            import matplotlib

            matplotlib.use("Agg", force=False)
            import matplotlib.pyplot  # noqa: F401

        out["importing matplotlib"] = timed(import_matplotlib)[:2] + ("",)
        out["the two figures"] = timed(lambda: plots.save_result_figures(res, tmp))[:2] + ("",)
    return out


def side_by_side(name, pairs, py, cwd, env):
    from mwd import scenarios

    scn = scenarios.load_scenario("case1")
    runs, cmds = [], []
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [py, "-m", "mwd", "simulate", "case1", "--filter", name, "--out", str(Path(tmp) / "out")]
        scenarios.run(scn, name)  # warm: this process' kernels loaded, numba's cache written
        wall(cmd, env=env, cwd=cwd)
        for _ in range(pairs):
            w, c, res = timed(lambda: scenarios.run(scn, name))
            runs.append((w, c, res.timings))
            del res
            cmds.append(wall(cmd, env=env, cwd=cwd))
        timeline = subprocess.run([py, "-c", _TIMELINE] + cmd[3:], capture_output=True, text=True, env=env, cwd=cwd)
    best_run = min(runs, key=lambda r: r[0])
    best_cmd = min(cmds, key=lambda r: r[0])
    parts = ", ".join(f"{k} {v:.2f}" for k, v in best_run[2].items())
    diffs = [c[0] - r[0] for r, c in zip(runs, cmds)]
    cpu_diffs = [c[1].cpu - r[1] for r, c in zip(runs, cmds)]
    print(f"\nCase 1, {name.upper()}, {pairs} pairs side by side ({load()}):")
    print(f"  in-process scenarios.run, best          {best_run[0]:6.2f} s wall, CPU {best_run[1]:6.2f} s   ({parts})")
    print(f"  python -m mwd simulate case1 --filter {name} --out DIR, best   {best_cmd[0]:6.2f} s wall, "
          f"CPU {best_cmd[1].cpu:6.2f} s")
    print(f"  the command less the run: best - best   {best_cmd[0] - best_run[0]:6.2f} s wall, "
          f"CPU {best_cmd[1].cpu - best_run[1]:6.2f} s   (goal <= {GOAL_OVER_S:g} s)")
    print(f"                            pair by pair  {statistics.median(diffs):6.2f} s wall (median; "
          f"{', '.join(f'{d:.2f}' for d in diffs)}), CPU {statistics.median(cpu_diffs):.2f} s")
    print("  its parts, in this process:")
    for k, (w, c, note) in in_process_parts(scn, name).items():
        print(f"    {k:40s} wall {w:5.2f} s, CPU {c:5.2f} s" + (f"   ({note})" if note else ""))
    print(f"  the command's timeline (one more run, {load()}):")
    lines = ["  " + line[4:] for line in timeline.stdout.splitlines() if line.startswith("  | ")]  # not the command's
    print("\n".join(lines) if timeline.returncode == 0 else f"    failed: {timeline.stderr[-500:]}")
    return {"run_s": best_run[0], "run_cpu_s": best_run[1], "command_s": best_cmd[0], "command_cpu_s": best_cmd[1].cpu,
            "over_s": best_cmd[0] - best_run[0], "over_cpu_s": best_cmd[1].cpu - best_run[1]}


def main():
    args = sys.argv[1:]
    names = (args[args.index("--filter") + 1] if "--filter" in args else "ukf").split(",")
    pairs = int(args[args.index("--pairs") + 1]) if "--pairs" in args else None
    py = sys.executable
    import mwd

    root = str(Path(mwd.__file__).resolve().parent.parent)  # the command imports this very mwd
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + [p for p in os.environ.get("PYTHONPATH", "").split(
        os.pathsep) if p]))
    print(f"mwd from {os.path.dirname(mwd.__file__)}; {os.cpu_count()} CPUs; {load()}")
    code = "from mwd import cli; getattr(cli, '_import_numerics', lambda: None)()"
    imp, p_imp = min((wall([py, "-c", code], env=env, cwd=root) for _ in range(3)), key=lambda r: r[0])
    print(f"simulate's imports in a fresh interpreter    {imp:6.2f} s, CPU {p_imp.cpu:6.2f} s   ({load()})")
    hlp, p = min((wall([py, "-m", "mwd", "--help"], env=env, cwd=root) for _ in range(3)), key=lambda r: r[0])
    print(f"python -m mwd --help                          {hlp:6.2f} s, CPU {p.cpu:6.2f} s   ({load()})")
    rec = None
    if "--record" in args:
        from record import Record

        rec = Record("bench_cli.py")
        rec.add("import_s", "what simulate imports, a fresh interpreter", imp, "s")
        rec.add("import_cpu_s", "what simulate imports, a fresh interpreter (CPU)", p_imp.cpu, "s")
    for name in names:
        f = side_by_side(name, pairs or (3 if name == "ekf" else 2), py, root, env)
        if rec is not None:
            label = _LABEL.get(name, name)
            rec.add(f"over_{name}_s", f"command over in-process run, {label}", f["over_s"], "s",
                    GOAL_OVER_S)
            rec.add(f"over_{name}_cpu_s", f"command over in-process run, {label} (CPU)",
                    f["over_cpu_s"], "s")
            for k, what in (("run_s", "in-process run"), ("run_cpu_s", "in-process run (CPU)"),
                            ("command_s", "the command"), ("command_cpu_s", "the command (CPU)")):
                rec.add(f"{k[:-2]}_{name}_s", f"Case 1, {label}: {what}", f[k], "s")
    if "--cold" in args:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [py, "-m", "mwd", "simulate", "case1", "--filter", names[0], "--out", str(Path(tmp) / "out")]
            t_cold, p = wall(cmd, env=dict(env, NUMBA_CACHE_DIR=str(Path(tmp) / "empty-numba-cache")), cwd=root)
            note = "compiling the numerical kernels once" in p.stderr
            print(f"\ncold (empty NUMBA_CACHE_DIR), {names[0]}          {t_cold:6.2f} s, CPU {p.cpu:6.2f} s   "
                  f"(goal < {GOAL_COLD_S:g} s; {load()}); note on stderr: {'yes' if note else 'NO'}")
        if rec is not None:
            rec.add(f"cold_{names[0]}_s", f"cold first run of the command, {_LABEL.get(names[0], names[0])}", t_cold, "s",
                    GOAL_COLD_S)
            rec.add(f"cold_{names[0]}_cpu_s", f"cold first run of the command, {_LABEL.get(names[0], names[0])} (CPU)",
                    p.cpu, "s")
            rec.meta["cold_note_on_stderr"] = note
    if rec is not None:
        rec.write()


if __name__ == "__main__":
    main()
