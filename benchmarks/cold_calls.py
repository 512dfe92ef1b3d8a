"""Cold single calls, each in a fresh process with numba's cache warm, side by side with a bare
`python -c "import numpy, scipy.integrate"` in one run (issue 27's table).

    python benchmarks/cold_calls.py [--repeat N]

Each row: the best and the median wall time of N fresh processes, its ratio (best) to the bare
import: as installed (the default: `eulag solve` picks the numpy path where numba's load would
not repay itself), with numba forced (EULAG_COMPILED=1) and on the numpy path (EULAG_COMPILED=0).  The rows are interleaved, so a
slow moment of the machine falls on every row alike.
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

CALLS = {
    "plain":     ["solve", "--H", "0.3"],
    "loaded":    ["solve", "--H", "0.5", "--surcharge", "0.1"],
    "two-layer": ["solve", "--H", "0.5", "--layer", "0.25:2"],
    "Couette":   ["solve", "--H", "0.3", "--inner-radius", "0.5", "--wall-friction", "0.5"],
}
BARE = [sys.executable, "-c", "import numpy, scipy.integrate"]


def wall(cmd, env):
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="fresh processes per row (default 7)")
    args = parser.parse_args()
    default = {k: v for k, v in os.environ.items() if k != "EULAG_COMPILED"}
    compiled = dict(default, EULAG_COMPILED="1")
    numpy_path = dict(default, EULAG_COMPILED="0")
    rows = {"bare import": (BARE, default)}
    for name, argv in CALLS.items():
        cmd = [sys.executable, "-m", "eulag", *argv]
        subprocess.run(cmd, env=compiled, check=True, capture_output=True)   # numba's cache warm
        rows[f"{name} (default)"] = (cmd, default)
        rows[f"{name} (numba forced)"] = (cmd, compiled)
        rows[f"{name} (numpy path)"] = (cmd, numpy_path)
    times = {name: [] for name in rows}
    for _ in range(args.repeat):
        for name, (cmd, env) in rows.items():
            times[name].append(wall(cmd, env))
    bare = min(times["bare import"])
    print(f"{'call':24s} {'best s':>8s} {'median s':>9s} {'best / bare':>12s}")
    for name, t in times.items():
        print(f"{name:24s} {min(t):8.3f} {statistics.median(t):9.3f} {min(t) / bare:12.2f}")


if __name__ == "__main__":
    main()
