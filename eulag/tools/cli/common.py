"""What every command shares: argument types and checks, the output paths checked before any
computing, the CSV and JSON writers, the progress bars and the process-wide switches."""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import pathlib
import sys

METHOD_NAMES = ("family", "reverse", "forward", "forward-RK45", "forward-LSODA", "forward-Radau", "bvp",
                "direct-gradient", "direct-random")
#: Options that take a number, which may be negative (argparse would read "-1e-8" as an option).
NUMERIC_OPTIONS = ("--H", "--Rs", "--rtol", "--surcharge", "--from", "--to", "--num", "--max-load", "--layer",
                   "--inner-radius", "--wall-friction", "--workers", "--num-mu", "--num-height", "--scan",
                   "--janssen-length")
SWEEP_MAX = 100000


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)        # `--h` is not `--H`
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(message)


#: Options that may be given more than once.
REPEATABLE = ("--layer", "--free", "--bounds")


def _reject_repeated(argv):
    """A flag given twice is an error (argparse would keep the last one silently)."""
    seen = set()
    for token in argv:
        if not token.startswith("--"):
            continue
        flag = token.split("=", 1)[0]
        if flag in seen and flag not in REPEATABLE:
            raise UsageError(f"{flag} given more than once")
        seen.add(flag)


def _distinct_outputs(derived=(), inputs=(), **paths):
    """No two outputs may go to the same file (the second would overwrite the first), counting the
    files a command derives from a flag's: ``derived`` holds (what, path) pairs, e.g.
    ("--plot's -profiles figure", path); and no output may go to an input (``inputs``: (what,
    path) pairs, e.g. ("the measurement table", path)): a user's data is never overwritten."""
    seen = {}
    for what, path in inputs:
        if path is not None and isinstance(path, (str, pathlib.Path)):
            seen[_file_key(path)] = what
    named = [(f"--{name}", path) for name, path in paths.items()] + list(derived)
    for what, path in named:
        if path is None:
            continue
        key = _file_key(path)
        if key in seen:
            if any(seen[key] == w for w, _ in inputs):
                raise ValueError(f"{what} {path} is {seen[key]}: writing it would overwrite the input "
                                 "(choose another file)")
            raise ValueError(f"{seen[key]} and {what} name the same file {path}")
        seen[key] = what


def _file_key(path):
    """What identifies a file: its device and inode where it exists (a hard link or a symbolic one is
    the same file), else its resolved path."""
    p = pathlib.Path(path)
    try:
        st = p.stat()
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", str(p.resolve()))


def _profiles_path(plot):
    """The second figure `phase --plot FILE` writes (Fig. 4): FILE with '-profiles' added to its stem."""
    p = pathlib.Path(plot)
    return p.with_name(p.stem + "-profiles" + p.suffix)


def _number(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")


def _layer(text):
    """'height:mu' -> (height, mu); the Cell checks the values."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"layers: malformed layer {text!r}, expected height:mu "
                                         "(e.g. 0.3:0.5)") from None


def _progress(message):
    write_through(f"eulag: {message}")


def write_through(text):
    """A line on stderr that a progress bar on screen does not overwrite (tqdm.write where a bar may
    be drawn)."""
    if "tqdm" in sys.modules:
        from tqdm import tqdm
        tqdm.write(text, file=sys.stderr)
        sys.stderr.flush()
    else:
        print(text, file=sys.stderr, flush=True)


#: Set by --quiet: no progress bars.
QUIET = False


@contextlib.contextmanager
def progress_bar(what, total, unit, timed=True):
    """A tqdm bar on stderr (rate and time left), updated by the callback ``progress(i, n)`` it
    yields; silent when stderr is not a terminal or with --quiet.  ``timed`` False: steps of unequal
    length (a fit's stages), shown without a rate or a time left, which they would not predict."""
    from tqdm import tqdm
    fmt = None if timed else "{desc}: {n_fmt}/{total_fmt} " + unit + "s [{elapsed}]"
    bar = tqdm(total=total, desc=f"eulag: {what}", unit=unit, file=sys.stderr, leave=False,
               disable=True if QUIET else None, dynamic_ncols=True, bar_format=fmt)

    def progress(i, n):
        bar.total = n
        bar.update(i - bar.n)
    try:
        yield progress
    finally:
        bar.close()


def output_file(path, name):
    """Check before computing that ``path`` can be written as a file; ValueError naming ``name``."""
    if path is None:
        return None
    if not str(path).strip():
        raise ValueError(f"--{name} needs a file name, not an empty string")
    p = pathlib.Path(path)
    if p.is_dir():
        raise ValueError(f"--{name} {path}: is a directory, not a file")
    parent = p.parent if str(p.parent) else pathlib.Path(".")
    if not parent.exists():
        raise ValueError(f"--{name} {path}: the directory {parent} does not exist")
    if not parent.is_dir():
        raise ValueError(f"--{name} {path}: {parent} is not a directory")
    existed = p.exists()
    try:
        with open(p, "a"):
            pass
    except OSError as exc:
        raise ValueError(f"--{name} {path}: cannot be written ({exc.strerror or exc})") from None
    if not existed:
        try:
            p.unlink()
        except OSError:
            pass
    return p


def output_dir(path, name):
    """Check (and create) an output folder before computing; ValueError naming ``name``."""
    if not str(path).strip():
        raise ValueError(f"--{name} needs a folder name, not an empty string")
    p = pathlib.Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"--{name} {path}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".eulag-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--{name} {path}: cannot write there ({exc.strerror or exc})") from None
    return p


def _plot_path(path):
    if path is None:
        return None
    if not str(path).strip():
        raise ValueError("--plot needs a file name, not an empty string")
    from eulag.tools.figures import check_figure_path
    check_figure_path(path)
    return output_file(path, "plot")


def _add_wall_flags(p, unit="in the units of --Rs"):
    p.add_argument("--inner-radius", dest="inner_radius", type=_number, default=0.0, metavar="R",
                   help=f"radius R_i of a still inner cylinder, 0 < R_i <= 0.95 Rs, {unit} (a split-bottom "
                        "Couette cell; default 0: none)")
    p.add_argument("--wall-friction", dest="wall_friction", type=_number, default=None, metavar="MU",
                   help="friction mu_w > 0 of the grains on the cylinder, relative to the bottom layer's 1 "
                        "(required with --inner-radius)")


def add_janssen_flag(p, unit="in the unit of --Rs"):
    p.add_argument("--janssen-length", dest="janssen_length", type=_number, default=None, metavar="L",
                   help=f"Janssen's length lambda, {unit}: the pressure is rho g [lambda + (h0 - lambda) "
                        "exp(-(H - h)/lambda)] instead of the hydrostatic rho g (H + h0 - h); lambda = "
                        "R_w/(2 K mu_wall) for a container of radius R_w; 0.25 Rs <= lambda <= 1e4 Rs, inf "
                        "the hydrostatic default")


def _workers(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 256:
        raise argparse.ArgumentTypeError(f"must be a whole number in [1, 256], not {text!r}")
    return n


def _add_workers_flag(p):
    p.add_argument("--workers", type=_workers, default=1, metavar="N",
                   help="solve the cells in N processes (default 1: serial); the results are the same, in "
                        "the same order")


@contextlib.contextmanager
def _pool(args):
    """A process pool for --workers N > 1, shut down on leaving; None for a serial run."""
    from eulag.scenes.parallel import workers_executor
    executor = workers_executor(args.workers)
    try:
        yield executor
    finally:
        if executor is not None:
            executor.shutdown()


def _write_csv(path, header, rows):
    """A table as CSV (None is written as an empty field)."""
    if path:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)


def _print_json(header, rows):
    json.dump([dict(zip(header, row)) for row in rows], sys.stdout, indent=2)
    print()


def _wall(args, Rs=1.0):
    """(R_i, mu_w) from the wall flags, checked (ValueError naming the flag)."""
    from eulag.model import check_wall
    try:
        return check_wall(args.inner_radius, args.wall_friction, Rs)
    except ValueError as exc:
        raise ValueError(str(exc).replace("inner_radius", "--inner-radius")
                         .replace("wall_friction", "--wall-friction")) from None


def janssen(args):
    """--janssen-length checked against --Rs (None: hydrostatic); a ValueError naming the flag."""
    from eulag.model.cell import check_janssen
    try:
        return check_janssen(args.janssen_length, _positive_Rs(args.Rs))
    except ValueError as exc:
        raise ValueError(str(exc).replace("janssen_length", "--janssen-length")) from None


def _positive_Rs(Rs):
    from eulag.model import check_Rs
    return check_Rs(Rs)


def _add_layered_scan_flags(p):
    p.add_argument("--scan", type=int, default=None, metavar="N",
                   help="with --layer: the number of cells scanned before the changes are located, 3 to 2000 "
                        "(default 40)")
    p.add_argument("--from", dest="start", type=_number, default=None, help="with --layer: the lowest H scanned")
    p.add_argument("--to", dest="stop", type=_number, default=None, help="with --layer: the highest H scanned")


def _layered_scan(args):
    """(num, H_range) of a layered transition from --scan, --from and --to (checked)."""
    num = 40 if args.scan is None else args.scan
    if not 3 <= num <= 2000:
        raise ValueError(f"--scan must lie in [3, 2000], not {num}")
    H_range = None
    if args.start is not None or args.stop is not None:
        top = max(h for h, _ in args.layer)
        H_range = (top * (1 + 1e-3) if args.start is None else args.start,
                   max(1.5 * args.Rs, 2 * top) if args.stop is None else args.stop)
        if not top < H_range[0] < H_range[1]:
            raise ValueError(f"--from and --to must satisfy top interface {top:.12g} < from < to, "
                             f"not {H_range[0]:.12g}, {H_range[1]:.12g}")
    return num, H_range


def _reject_layered_scan_flags(args):
    for flag, value in (("--scan", args.scan), ("--from", args.start), ("--to", args.stop)):
        if value is not None:
            raise ValueError(f"{flag} is the scan of a layered cell: give --layer too")


def _exact(x):
    """x with 12 significant digits, or all of them where 12 would print another number."""
    text = f"{x:.12g}"
    return text if float(text) == x else repr(float(x))


def _dissipation(band):
    return "" if band is None else band.dissipation


def _join_negative_numbers(argv):
    """'--rtol -1e-8' -> '--rtol=-1e-8', so that argparse reads a negative number as the value."""
    out, it = [], iter(argv)
    for token in it:
        if token in NUMERIC_OPTIONS:
            value = next(it, None)
            if value is not None and value.startswith("-") and not value.startswith("--"):
                out.append(f"{token}={value}")
                continue
            out.append(token)
            if value is not None:
                out.append(value)
            continue
        out.append(token)
    return out


#: The command runs as its own process (the console script or `python -m eulag`, not a call of
#: main() with arguments from a program): a single-cell solve may then pick the numpy path.
OWN_PROCESS = False
