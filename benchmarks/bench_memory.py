"""Peak memory of a Case 1 run, per IMU sample, each measurement in a fresh process.

The peak resident set (``VmHWM`` of ``/proc/self/status``) is read in a new
Python process for every measurement, so that nothing a previous run left
in the allocator counts. Three figures per filter:

* ``in-process``: :func:`mwd.scenarios.run` of Case 1; the growth of the
  peak over the resident set after the imports, divided by the IMU samples;
* ``slope``: the same run at twice the drilling speed (about half the
  samples); the difference of the two peaks over the difference of the
  sample counts is the marginal cost of a sample, free of the fixed costs
  (interpreter, libraries, compiled kernels);
* ``simulate``: the peak of ``python -m mwd simulate case1 --out ...``
  (the command line with its CSV files and figures).

Goal: at most 250 bytes per IMU sample. Run (``PYTHONPATH=.`` for a working copy that is not the
installed one):
``.venv/bin/python benchmarks/bench_memory.py [--filter ukf|ekf|both] [--stages]``
(``--stages``: also the peak while each stage of the run is inside and after it, in one more process).
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

GOAL_B_PER_SAMPLE = 250


def _status_kib(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"no {key} in /proc/self/status")


def _child(mode, filter_name, speed):
    if mode == "cli":
        from mwd import cli

        with tempfile.TemporaryDirectory() as tmp:
            base = _status_kib("VmRSS")
            rc = cli.main(["simulate", "case1", "--filter", filter_name, "--out", str(Path(tmp) / "out")])
            n = None
    else:
        from mwd import config, paths, scenarios

        d = config.read_yaml(paths.DATA_DIR / "scenarios" / "case1.yaml", "scenario")
        d["schedule"]["speed_mps"] = speed
        scn = scenarios.scenario_from_dict(d, source="case1")
        base = _status_kib("VmRSS")
        res = scenarios.run(scn, filter_name)
        n = len(res.measured.imu)
        rc = 0
    print(json.dumps({"base_kib": base, "peak_kib": _status_kib("VmHWM"), "n": n, "rc": rc}))


def _stages(filter_name):
    """Peak RSS (sampled every 3 ms) while each stage of a Case 1 run is inside, and after it, per IMU sample."""
    import threading
    import time

    from mwd import aiding, filters, imu, kinematics, metrics, scenarios, sensors

    stage, peaks = ["start"], {}

    def sample():
        while True:
            r = _status_kib("VmRSS")
            if r > peaks.get(stage[-1], 0):
                peaks[stage[-1]] = r
            time.sleep(0.003)

    def wrap(mod, name):
        f = getattr(mod, name)

        def g(*a, **k):
            stage.append(f"{name} in")
            try:
                return f(*a, **k)
            finally:
                stage.pop()
                stage.append(f"{name} after")
        setattr(mod, name, g)

    for mod, name in ((kinematics, "reference_trajectory"), (imu, "ideal_imu"), (imu, "ideal_magnetometer"),
                      (sensors, "corrupt"), (aiding, "make_measurements"), (filters, "run_filter"),
                      (metrics, "navigation_errors")):
        wrap(mod, name)
    scn = scenarios.load_scenario("case1")
    base = _status_kib("VmRSS")
    threading.Thread(target=sample, daemon=True).start()
    n = len(scenarios.run(scn, filter_name).measured.imu)
    time.sleep(0.05)
    print(json.dumps({"base_kib": base, "n": n, "stages": peaks}))


def measure(mode, filter_name, speed=0.1):
    out = subprocess.run([sys.executable, __file__, "--child", mode, filter_name, str(speed)], check=True,
                         capture_output=True, text=True, cwd=os.getcwd())
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    args = sys.argv[1:]
    if args[:1] == ["--child"]:
        if args[1] == "stages":
            _stages(args[2])
        else:
            _child(args[1], args[2], float(args[3]))
        return
    which = args[args.index("--filter") + 1] if "--filter" in args else "both"
    names = ("ukf", "ekf") if which == "both" else (which,)
    import mwd

    print(f"mwd from {os.path.dirname(mwd.__file__)}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for name in names:
        full = measure("run", name, 0.1)
        half = measure("run", name, 0.2)
        cli = measure("cli", name)
        grow = (full["peak_kib"] - full["base_kib"]) * 1024 / full["n"]
        slope = (full["peak_kib"] - half["peak_kib"]) * 1024 / (full["n"] - half["n"])
        print(f"{name.upper()}: {full['n']:,} IMU samples; peak RSS in-process {full['peak_kib'] / 1024:6.0f} MiB "
              f"(after imports {full['base_kib'] / 1024:4.0f} MiB): {grow:4.0f} B/sample; "
              f"slope against {half['n']:,} samples {slope:4.0f} B/sample; "
              f"python -m mwd simulate peak {cli['peak_kib'] / 1024:6.0f} MiB   (goal <= {GOAL_B_PER_SAMPLE} B/sample)")
    if "--stages" in args:
        for name in names:
            r = measure("stages", name)
            print(f"{name.upper()}: peak RSS growth per IMU sample while each stage of the run is inside / after it")
            for k, v in r["stages"].items():
                print(f"  {k:28s} {(v - r['base_kib']) * 1024 / r['n']:5.0f} B/sample")
    print(f"load average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
