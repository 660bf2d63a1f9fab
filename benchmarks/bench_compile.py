"""What a cold first run compiles: each numba kernel, its signature and its compile time.

A fresh process with ``NUMBA_CACHE_DIR`` pointing at an empty folder (so that
numba finds no compiled copy and compiles every kernel the run calls) listens
to numba's ``numba:compile`` events and runs ``python -m mwd simulate case1
--filter F --out DIR`` in-process (:func:`mwd.cli.main`). Printed: every
compiled kernel with its argument types, the seconds (wall and CPU of the
process) spent compiling it, its own share (without the kernels it compiled
inside it, which numba does when one kernel calls another), and the totals:
the whole command, the compiling and the rest; last, the package's kernels
that were compiled for more than one signature (each signature is compiled
anew: the same kernel called with another array layout, or with a literal
where a variable is passed elsewhere, costs its whole compile again).

Goal: a cold first run under 20 s. Run (``PYTHONPATH=.`` for a working copy
that is not the installed one):
``.venv/bin/python benchmarks/bench_compile.py [--filter ukf|ekf|ukf-reduced]``
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _child(filter_name, out):
    from numba.core import event

    records, stack = [], []

    class Listener(event.Listener):
        def on_start(self, ev):
            d = ev.data["dispatcher"]
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
            stack.append([name, str(tuple(ev.data["args"])), time.perf_counter(), time.process_time(), 0.0])

        def on_end(self, ev):
            name, args, t0, c0, inner = stack.pop()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if stack:
                stack[-1][4] += cpu
            records.append({"kernel": name, "args": args, "wall": wall, "cpu": cpu, "own_cpu": cpu - inner,
                            "nested": bool(stack)})

    event.register("numba:compile", Listener())
    t0, c0 = time.perf_counter(), time.process_time()
    from mwd import cli

    getattr(cli, "_import_numerics", lambda: None)()  # what simulate imports (the command line imports it lazily)
    t_imp, c_imp = time.perf_counter() - t0, time.process_time() - c0
    rc = cli.main(["simulate", "case1", "--filter", filter_name, "--out", out])
    print(json.dumps({"records": records, "import_wall": t_imp, "import_cpu": c_imp, "rc": rc,
                      "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}))


def main():
    args = sys.argv[1:]
    if args[:1] == ["--child"]:
        _child(args[1], args[2])
        return
    name = args[args.index("--filter") + 1] if "--filter" in args else "ekf"
    print(f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"))
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, __file__, "--child", name, str(Path(tmp) / "out")], env=env,
                           capture_output=True, text=True, cwd=os.getcwd())
        wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    r = json.loads(p.stdout.strip().splitlines()[-1])
    recs = r["records"]
    top = [x for x in recs if not x["nested"]]
    print(f"cold python -m mwd simulate case1 --filter {name}: {wall:.1f} s wall of the process; "
          f"in it {r['wall']:.1f} s wall, {r['cpu']:.1f} s CPU (imports {r['import_cpu']:.1f} s CPU); "
          f"load average {os.getloadavg()[0]:.1f}")
    comp = sum(x["cpu"] for x in top)
    print(f"compiling: {len(recs)} kernel signatures ({len(top)} called from Python), {comp:.1f} s CPU; "
          f"the rest {r['cpu'] - comp:.1f} s CPU   (goal for the whole run: < 20 s)")
    print(f"{'kernel':58s} {'CPU s':>6s} {'own':>6s}  argument types")
    for x in sorted(recs, key=lambda x: -x["own_cpu"]):
        nest = "  (inside another)" if x["nested"] else ""
        args_ = x["args"] if len(x["args"]) < 90 else x["args"][:87] + "..."
        print(f"{x['kernel']:58s} {x['cpu']:6.2f} {x['own_cpu']:6.2f}  {args_}{nest}")
    # a kernel of the package compiled for more than one signature: each compile is paid again
    seen = {}
    for x in recs:
        if x["kernel"].startswith("mwd."):
            seen.setdefault(x["kernel"], []).append(x)
    twice = {k: v for k, v in seen.items() if len(v) > 1}
    print(f"kernels of the package compiled for more than one signature: {len(twice) or 'none'}")
    for k, v in twice.items():
        print(f"  {k}: " + "; ".join(f"{x['cpu']:.2f} s {x['args']}" for x in v))


if __name__ == "__main__":
    main()
