"""Every band of eulag.extremals on many cells, the code of this checkout against an earlier commit:

    python benchmarks/compare_with_earlier.py REV [--cells N] [--seed S]
    (the last runs: benchmarks/compare_with_earlier_result.txt)

The earlier code is checked out into a temporary git worktree and run in a child process (its
own imports); so is this checkout's.  The cells are drawn at random (seeded): plain cells, loaded
cells (loads up to 5), two-layer cells of either contrast (refracted and deflected bands) and
three-layer cells, some loaded.  Bands are matched by kind, deflection and the nearest free-end
parameter; the report gives every band found by one and not the other, the largest differences
of R_c, h_top and D and of the Morse index, and, where the two differ by more than 1e-12, which is
nearer the mpmath reference of that cell (eulag.tools.reference, its own scans).
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, math
import eulag
cells = json.loads(sys.stdin.read())
out = []
for x, p, layers in cells:
    try:
        bands = eulag.extremals(x, surcharge=p, layers=tuple(tuple(l) for l in layers))
    except Exception as e:          # a failed cell is reported, not fatal
        out.append({"error": f"{type(e).__name__}: {e}"})
        continue
    out.append({"bands": [{"kind": b.kind, "deflected": bool(getattr(b, "deflected", False)),
                           "index": b.morse_index, "R_c": b.R_c, "h_top": b.h_top, "D": b.dissipation,
                           "crossings": len(getattr(b, "crossings", ()))} for b in bands]})
print(json.dumps({"bands": out, "file": eulag.__file__}))
"""


def random_cells(n, seed):
    """n cells, in five groups: plain, loaded, two-layer (contrast below and above 1), three-layer."""
    rng = np.random.default_rng(seed)
    cells = []
    groups = ("plain", "loaded", "two-weak-top", "two-strong-top", "three")
    for i in range(n):
        group = groups[i % len(groups)]
        x = float(np.round(rng.uniform(0.15, 1.4), 4))
        p = float(np.round(rng.uniform(0.0, 5.0) if group == "loaded" else
                           (rng.uniform(0.0, 0.6) if rng.random() < 0.4 else 0.0), 4)) if group != "plain" else 0.0
        if group == "loaded" and p == 0.0:
            p = 0.37
        layers = ()
        if group.startswith("two"):
            m = float(np.round(rng.uniform(0.3, 0.9) if group == "two-weak-top" else rng.uniform(1.2, 3.0), 4))
            layers = ((float(np.round(x * rng.uniform(0.15, 0.85), 4)), m),)
        elif group == "three":
            hs = np.sort(rng.uniform(0.1, 0.9, 3))
            layers = tuple((float(np.round(x * h, 4)), float(np.round(rng.uniform(0.5, 2.5), 4))) for h in hs)
        cells.append((x, p, layers))
    return cells


def run_code(path, cells):
    """The bands of every cell with the code at ``path`` (a child process)."""
    # (from another directory: python -c puts the current one first on the path)
    with tempfile.TemporaryDirectory() as elsewhere:
        out = subprocess.run([sys.executable, "-c", CHILD], input=json.dumps(cells), capture_output=True, text=True,
                             env={"PYTHONPATH": str(path), "PATH": "/usr/bin:/bin"}, cwd=elsewhere, check=True)
    got = json.loads(out.stdout)
    return got["bands"], got["file"]


def _param(b):
    return b["R_c"] if b["kind"] == "open" else b["h_top"]


def compare(cells, old, new):
    """Lines of the report."""
    lost, gained, worst, index_changes, failures, far = [], [], {"R_c": 0.0, "h_top": 0.0, "D": 0.0}, [], [], []
    total_old = total_new = 0
    for cell, a, b in zip(cells, old, new):
        if "error" in a or "error" in b:
            failures.append((cell, a.get("error"), b.get("error")))
            continue
        A, B = list(a["bands"]), list(b["bands"])
        total_old, total_new = total_old + len(A), total_new + len(B)
        for band in A:
            same = [c for c in B if (c["kind"], c["deflected"]) == (band["kind"], band["deflected"])]
            if not same:
                lost.append((cell, band))
                continue
            match = min(same, key=lambda c: abs(_param(c) - _param(band)) + abs(c["D"] - band["D"]))
            if abs(_param(match) - _param(band)) > 1e-6 or abs(match["D"] - band["D"]) > 1e-6:
                lost.append((cell, band))
                continue
            B.remove(match)
            for name in worst:
                d = abs(match[name] - band[name])
                worst[name] = max(worst[name], d)
                if d > 1e-12:
                    far.append((cell, band, match, name, d))
            if match["index"] != band["index"]:
                index_changes.append((cell, band, match))
        gained += [(cell, band) for band in B]
    lines = [f"{len(cells)} cells; bands: earlier {total_old}, now {total_new}; cells where a solve failed: "
             f"{len(failures)}",
             f"bands of the earlier code not found now: {len(lost)}; bands found now only: {len(gained)}; "
             f"Morse index changed: {len(index_changes)}",
             "largest difference of a matched band: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())]
    for cell, x, y in failures:
        lines.append(f"  failed: {cell}: earlier {x}, now {y}")
    for cell, band in lost:
        lines.append(f"  lost: {cell}: {band}")
    for cell, band in gained:
        lines.append(f"  new: {cell}: {band}")
    for cell, band, match in index_changes:
        lines.append(f"  index: {cell}: {band['kind']} {band['index']} -> {match['index']}")
    lines += _nearer_the_reference(far)
    return lines


def _nearer_the_reference(far):
    """For each band whose two values differ by more than 1e-12: which is nearer mpmath's."""
    from eulag.tools import reference
    lines, seen = [], set()
    for cell, band, match, name, d in sorted(far, key=lambda t: -t[4])[:12]:
        x, p, layers = cell
        key = (cell, band["kind"], round(band["D"], 8))
        if key in seen or band["deflected"]:
            continue
        seen.add(key)
        try:
            if layers:
                rows = reference.layered_extremals(x, p, tuple(tuple(l) for l in layers), kinds=(band["kind"],))
                ref = min(rows, key=lambda r: abs(float(r[3]) - band["D"]))
                ref_values = {"R_c": float(ref[1]), "h_top": float(ref[2]), "D": float(ref[3])}
            elif p > 0:
                rows = reference.loaded_open(x, p) if band["kind"] == "open" else reference.loaded_closed(x, p)
                q, D = min(rows, key=lambda r: abs(float(r[1]) - band["D"]))
                ref_values = {"R_c" if band["kind"] == "open" else "h_top": float(q), "D": float(D)}
            else:
                R_c, h_top, D = min(reference.extremals(band["kind"], x), key=lambda r: abs(float(r[2]) - band["D"]))
                ref_values = {"R_c": float(R_c), "h_top": float(h_top), "D": float(D)}
        except Exception as e:     # the reference may not cover the cell: say so
            lines.append(f"  differs by {d:.1e} in {name}: {cell} {band['kind']}: no reference ({e})")
            continue
        if name not in ref_values:
            continue
        ea, eb = abs(band[name] - ref_values[name]), abs(match[name] - ref_values[name])
        lines.append(f"  differs by {d:.1e} in {name}: {cell} {band['kind']}: error earlier {ea:.1e}, now {eb:.1e}"
                     f" ({'now nearer' if eb <= ea else 'EARLIER NEARER'})")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev")
    parser.add_argument("--cells", type=int, default=150)
    parser.add_argument("--seed", type=int, default=16)
    args = parser.parse_args()
    cells = random_cells(args.cells, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        tree = pathlib.Path(tmp) / "earlier"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), args.rev],
                       check=True, capture_output=True)
        try:
            old, old_file = run_code(tree, cells)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)
    new, new_file = run_code(ROOT, cells)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    print(f"earlier: {args.rev} ({old_file}); now: {head} (with uncommitted changes, if any; {new_file}); "
          f"seed {args.seed}")
    print("\n".join(compare(cells, old, new)))


if __name__ == "__main__":
    main()
