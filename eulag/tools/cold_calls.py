"""Cold single calls: each `eulag solve` in a fresh process (numba's cache warm), side by side with
a bare ``python -c "import numpy, scipy.integrate"`` in one run.

Each row is run ``repeat`` times, the rows interleaved so that a slow moment of the machine falls on
every row alike; a row reports the best and the median wall time and the best's ratio to the bare
import's: as installed (the default: `eulag solve` in its own process takes the numpy path, since
loading numba would not repay itself in one cell), with numba forced (``EULAG_COMPILED=1``) and on
the numpy path (``EULAG_COMPILED=0``).
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

#: The cells timed, as `eulag solve` flags (lengths in units of R_s).
CALLS = {
    "plain": ["solve", "--H", "0.3"],
    "loaded": ["solve", "--H", "0.5", "--surcharge", "0.1"],
    "two-layer": ["solve", "--H", "0.5", "--layer", "0.25:2"],
    "Couette": ["solve", "--H", "0.3", "--inner-radius", "0.5", "--wall-friction", "0.5"],
}
#: Targets (a cold single call): the default's best over the bare import's best.
TARGETS = {"plain": 1.3, "loaded": 1.6, "two-layer": 1.6, "Couette": 1.6}
BARE = [sys.executable, "-c", "import numpy, scipy.integrate"]


def _wall(cmd, env):
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def measure(repeat=7):
    """{row: [seconds of each run]} for the bare import and each call in its three settings."""
    default = {k: v for k, v in os.environ.items() if k != "EULAG_COMPILED"}
    settings = {"default": default, "numba forced": dict(default, EULAG_COMPILED="1"),
                "numpy path": dict(default, EULAG_COMPILED="0")}
    rows = {"bare import": (BARE, default)}
    for name, argv in CALLS.items():
        cmd = [sys.executable, "-m", "eulag", *argv]
        subprocess.run(cmd, env=settings["numba forced"], check=True, capture_output=True)   # cache warm
        for setting, env in settings.items():
            rows[f"{name} ({setting})"] = (cmd, env)
    times = {name: [] for name in rows}
    for _ in range(repeat):
        for name, (cmd, env) in rows.items():
            times[name].append(_wall(cmd, env))
    return times


def table(times):
    """The rows as text lines, with each target judged on the default row."""
    bare = min(times["bare import"])
    lines = [f"{'call':26s} {'best s':>8s} {'median s':>9s} {'best / bare':>12s}"]
    for name, t in times.items():
        lines.append(f"{name:26s} {min(t):8.3f} {statistics.median(t):9.3f} {min(t) / bare:12.2f}")
    for name, target in TARGETS.items():
        ratio = min(times[f"{name} (default)"]) / bare
        # the default and the numpy path are the same code in a CLI solve: 10% is the machine's noise band
        slower = min(times[f"{name} (default)"]) > 1.10 * min(times[f"{name} (numpy path)"])
        lines.append(f"target {name}: {ratio:.2f}x <= {target}x {'met' if ratio <= target else 'NOT met'}"
                     f"{'; more than 10% slower than the numpy path' if slower else ''}")
    return lines
