"""The measurement stage guarded as the search is: no input overwritten, a fit at a bound said to be
there, bounds checked before any work.  Each test fails on the code before these guards."""
import hashlib
import warnings
import json
import os

import numpy as np
import pytest
from test_cli import run

import eulag

TWO_ROWS = "H,h,r,sigma\n20,20,93.2,0.5\n30,30,89.9,0.5\n"


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("command, flag", [(["compare"], "--csv"), (["compare"], "--plot"),
                                           (["fit", "--free", "surcharge"], "--plot")])
def test_no_output_overwrites_the_measurement_table(tmp_path, command, flag):
    data = tmp_path / "data.csv"
    data.write_text(TWO_ROWS)
    before = _digest(data)
    for target in (str(data), str(tmp_path / "." / "data.csv")):
        out = run(command[0], str(data), "--Rs", "95", *command[1:], flag, target)
        assert out.returncode == 2, out.stderr
        assert "would overwrite the input" in out.stderr and "Traceback" not in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
    # a link to the table is the table
    link = tmp_path / "link.csv"
    os.symlink(data, link)
    out = run(command[0], str(data), "--Rs", "95", *command[1:], flag, str(link))
    assert out.returncode == 2 and "would overwrite the input" in out.stderr
    assert _digest(data) == before


def test_a_fit_on_its_bound_says_so_with_a_one_sided_interval(tmp_path):
    """R_c moves about 0.2 mm per mm of surcharge, so the surcharge is identified; its best value is
    the lower bound 0 (the radii are larger than the unloaded cell's)."""
    data = tmp_path / "two.csv"
    data.write_text(TWO_ROWS)
    result = eulag.fit(str(data), "surcharge", Rs=95)
    assert result.unidentified == []
    assert result.at_bound == {"surcharge": "lower"}
    assert result.params["surcharge"] == 0.0
    assert "surcharge" not in result.errors                       # no symmetric error on a bound
    lo, hi = result.profiles["surcharge"]["interval"]
    assert lo == 0.0 and result.profiles["surcharge"]["one_sided"]
    # the one-sided interval is where chi2 rises by 1 from the bound, found by independent solves
    chi2 = lambda h0: sum(((r - eulag.solve(H, Rs=95, surcharge=h0).R_c) / 0.5) ** 2
                          for H, r in ((20, 93.2), (30, 89.9)))
    assert chi2(0.0) == pytest.approx(result.chi2, rel=1e-9)
    assert chi2(hi * 0.97) < result.chi2 + 1 < chi2(hi * 1.03)
    out = run("fit", str(data), "--Rs", "95", "--free", "surcharge", "--quiet")
    assert out.returncode == 0
    assert "at its lower bound" in out.stdout and "not identified" not in out.stdout
    out = run("fit", str(data), "--Rs", "95", "--free", "surcharge", "--json")
    assert json.loads(out.stdout)["at_bound"] == {"surcharge": "lower"}


def test_unidentified_is_said_only_where_nothing_moves_over_the_bounds():
    """A cylinder far inside every band: the wall friction moves no modelled radius anywhere."""
    rows = [(H, H, float(eulag.solve(H, inner_radius=0.2, wall_friction=1.0).R_c), 1e-3) for H in (0.2, 0.3, 0.4)]
    result = eulag.fit({"H": [r[0] for r in rows], "h": [r[1] for r in rows], "r": [r[2] for r in rows],
                        "sigma": [r[3] for r in rows]}, "wall_friction", inner_radius=0.2)
    assert [u["name"] for u in result.unidentified] == ["wall_friction"]
    assert "no modelled radius changes" in result.unidentified[0]["reason"]


def test_bounds_that_cannot_reach_the_data_are_refused_before_any_solve(tmp_path, monkeypatch):
    data = tmp_path / "two.csv"
    data.write_text(TWO_ROWS)
    from eulag.methods import solvers
    monkeypatch.setattr(solvers, "solve", lambda *a, **k: pytest.fail("solved before the bounds were checked"))
    with pytest.raises(ValueError, match=r"bounds: split_radius up to 60 cannot reach the data.*row 1"):
        eulag.fit(str(data), "split_radius", Rs=95, bounds={"split_radius": (50, 60)})
    for bounds, message in (({"surcharge": (-5, 10)}, r"bounds: surcharge = -5 \.\. 10 reaches below"),
                            ({"surcharge": (0, 10, 20)}, r"bounds: surcharge needs two numbers"),
                            ({"surcharge": (3, 1)}, r"bounds: surcharge needs lo < hi"),
                            ({"split_radius": (90, 99)}, r"bounds: split_radius is not a free parameter")):
        with pytest.raises(ValueError, match=message):
            eulag.fit(str(data), "surcharge", Rs=95, bounds=bounds)
    with pytest.raises(ValueError, match=r"bounds: wall_friction = -1 \.\. 2 reaches below a wall friction"):
        eulag.fit(str(data), "wall_friction", Rs=95, inner_radius=50, bounds={"wall_friction": (-1, 2)})
    out = run("fit", str(data), "--Rs", "95", "--free", "surcharge", "--bounds", "surcharge:-5:10")
    assert out.returncode == 2 and "surcharge = -5 .. 10" in out.stderr and "-0.0015" not in out.stderr


def test_sensitivities_on_a_bound_are_one_sided_and_right():
    """At the lower bound the sensitivity is a one-sided Richardson difference into the box; it agrees
    with a plain central difference taken just inside."""
    from eulag.data import fit as fitting
    f = lambda t: np.array([np.exp(2.0 * t[0]), np.sin(t[0]) + t[0] ** 3])
    at_bound = fitting.sensitivities(f, np.array([0.0]), np.array([1.0]), [(0.0, 1.0)])[:, 0]
    np.testing.assert_allclose(at_bound, [2.0, 1.0], rtol=1e-7)
    inside = fitting.sensitivities(f, np.array([0.5]), np.array([1.0]), [(0.0, 1.0)])[:, 0]
    np.testing.assert_allclose(inside, [2 * np.exp(1.0), np.cos(0.5) + 0.75], rtol=1e-10)


def test_a_parameter_flat_at_its_optimum_but_moving_elsewhere_is_not_called_unidentified():
    """The check looks beyond the optimum: a model that does not move near theta = 0.1 but does near
    the middle of the bounds has a parameter the data can fix; one flat everywhere has not."""
    from eulag.data import fit as fitting
    from eulag.data.predict import CellSpec
    spec = CellSpec()
    box = [(0.0, 1.0)]
    moving = lambda t: np.array([max(0.0, t[0] - 0.3) ** 2, 1.0])
    flat = lambda t: np.array([0.5, 1.0])
    theta, scales = np.array([0.1]), np.array([1.0])
    assert not np.any(fitting.sensitivities(moving, theta, scales, box))        # flat at the optimum
    # _moves_elsewhere takes the model near each theta it looks at (the fit's follows the bands there)
    assert fitting._moves_elsewhere(lambda at: moving, theta, 0, scales, box, spec)
    assert not fitting._moves_elsewhere(lambda at: flat, theta, 0, scales, box, spec)


# ----------------------------------------------------------------- tables as spreadsheets write them

ROWS = "H,h,r,sigma\n0.3,0.3,0.95,0.01\n0.3,0.15,0.97,0.01\n0.5,0.5,0.88,0.01\n"


def _same_table(a, b):
    assert np.array_equal(a.H, b.H) and np.array_equal(a.h, b.h) and np.array_equal(a.r, b.r)
    assert np.array_equal(a.sigma, b.sigma)


@pytest.mark.parametrize("encoding, name", [("utf-8-sig", "Excel's CSV UTF-8 (a byte-order mark)"),
                                            ("utf-16", "UTF-16 with its mark")])
def test_a_table_in_a_spreadsheet_encoding_is_read(tmp_path, encoding, name):
    plain = tmp_path / "plain.csv"
    plain.write_text(ROWS)
    other = tmp_path / "other.csv"
    other.write_bytes(ROWS.encode(encoding))
    _same_table(eulag.read_measurements(other), eulag.read_measurements(plain))


def test_a_table_in_an_encoding_it_cannot_read_names_the_file(tmp_path):
    latin = tmp_path / "latin.csv"
    latin.write_bytes("H,h,r\n# r in µm\n0.3,0.3,0.95\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin\.csv: not UTF-8 text .* CSV UTF-8"):
        eulag.read_measurements(latin)


@pytest.mark.parametrize("text", [ROWS.replace(",", ";"), ROWS.replace(",", "\t"),
                                  ROWS.replace(",", ";").replace(".", ",")])
def test_semicolons_tabs_and_decimal_commas_are_read(tmp_path, text):
    plain, other = tmp_path / "plain.csv", tmp_path / "other.csv"
    plain.write_text(ROWS)
    other.write_text(text)
    _same_table(eulag.read_measurements(other), eulag.read_measurements(plain))


def test_a_table_separated_otherwise_is_refused_with_a_hint(tmp_path):
    path = tmp_path / "pipes.csv"
    path.write_text(ROWS.replace(",", "|"))
    with pytest.raises(ValueError, match="separated by something other than"):
        eulag.read_measurements(path)


def test_sigma_written_as_the_greek_letter_is_sigma(tmp_path):
    path = tmp_path / "greek.csv"
    path.write_text(ROWS.replace("sigma", "σ"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")                 # no column ignored
        table = eulag.read_measurements(path)
    assert table.sigma is not None and list(table.sigma) == [0.01, 0.01, 0.01]


def test_a_file_of_comments_only_is_one_line_no_header(tmp_path):
    path = tmp_path / "comments.csv"
    path.write_text("# H,h,r\n\n# nothing yet\n")
    out = run("compare", str(path))
    assert out.returncode == 2 and out.stderr.strip().splitlines() == [
        f"eulag: error: {path}: no header (the file holds only comments and blank lines)"]


def test_errors_name_the_file_line_not_the_data_row(tmp_path):
    path = tmp_path / "lines.csv"
    path.write_text("# measured 2026-12-01\n# by hand\nH,h,r\n0.3,0.3,0.95\n0.3,0.2,zero\n")
    with pytest.raises(ValueError, match=r"^line 5, column r: not a number"):
        eulag.read_measurements(path)


def test_repeated_rows_are_data_named_in_a_warning_and_same_H_h_other_r_is_two_rows(tmp_path):
    path = tmp_path / "repeat.csv"
    path.write_text("H,h,r\n0.3,0.2,0.9\n0.3,0.2,0.9\n0.3,0.2,0.91\n")
    with pytest.warns(UserWarning, match="line 3 repeats line 2"):
        table = eulag.read_measurements(path)
    assert len(table) == 3 and list(table.r) == [0.9, 0.9, 0.91]
    out = run("compare", str(path))
    assert out.returncode == 0
    warning = [line for line in out.stderr.splitlines() if "repeats" in line]
    assert warning == ["eulag: warning: rows repeated exactly, each kept as a measurement of its own: "
                       "line 3 repeats line 2"]


def test_the_extra_column_warning_is_one_line_in_the_cli(tmp_path):
    path = tmp_path / "extra.csv"
    path.write_text("H,h,r,note\n0.3,0.3,0.95,a\n0.4,0.4,0.9,b\n")
    out = run("compare", str(path))
    assert out.returncode == 0
    assert [line for line in out.stderr.splitlines() if "ignored" in line] == [
        "eulag: warning: columns ignored: note (eulag reads H, h, r, sigma, torque, sigma_torque; σ is read as sigma)"]
    assert "warnings.warn" not in out.stderr and ".py:" not in out.stderr


# ----------------------------------------------------------------- errors that blame the right thing

@pytest.mark.parametrize("Rs", ["-95", "0", "nan"])
def test_a_bad_Rs_is_blamed_on_Rs(Rs):
    path = str(__import__("pathlib").Path(__file__).resolve().parents[1] / "examples" / "fenistein_fig2_surface.csv")
    for command in (["compare"], ["fit", "--free", "surcharge"]):
        out = run(command[0], path, "--Rs", Rs, *command[1:])
        assert out.returncode == 2 and out.stderr.startswith("eulag: error: --Rs must be"), out.stderr
    with pytest.raises(ValueError, match=r"^Rs must be"):
        eulag.compare(path, Rs=float(Rs))


def test_a_branch_the_cell_cannot_have_is_bad_input():
    path = str(__import__("pathlib").Path(__file__).resolve().parents[1] / "examples" / "fenistein_fig2_surface.csv")
    out = run("compare", path, "--Rs", "95", "--branch", "wall")
    assert out.returncode == 2 and "has none" in out.stderr
    with pytest.raises(ValueError, match="branch: a Couette cell"):
        eulag.compare(path, Rs=95, inner_radius=50, wall_friction=0.5, branch="closed")


def test_rows_counted_in_good_english(tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("H,h,r\n0.3,0.3,0.95\n")
    out = run("compare", str(path))
    assert out.stdout.startswith("1 row against the global band")


# ----------------------------------------------------------------- the compile notice follows numba's cache

def test_the_compile_notice_follows_numbas_own_cache(tmp_path, monkeypatch):
    """numba keys its index by the source's content: a reinstall that only changes the file's time
    compiles nothing, so nothing is announced; an index for other content or another numba is stale."""
    import os
    import pickle
    from importlib import metadata

    from eulag.shots import compiled
    compiled.load()
    import eulag
    eulag.solve(0.5, layers=((0.25, 2.0),))          # every kernel in the cache, as `eulag warm` does
    eulag.solve(0.5, surcharge=0.1)
    assert compiled._cached()
    source = compiled.__file__
    before = os.stat(source)
    try:
        os.utime(source, (before.st_atime + 1000, before.st_mtime + 1000))      # as a reinstall does
        assert compiled._cached()
    finally:
        os.utime(source, (before.st_atime, before.st_mtime))
    # a folder of its own (NUMBA_CACHE_DIR): the only one numba then reads, so the kernels cached in
    # the package's folder do not count; judged by its index's stamp and version
    in_tree = compiled.cache_folder()
    assert in_tree == os.path.join(os.path.dirname(source), "__pycache__")
    folder = tmp_path / "cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(folder))
    own = compiled._cache_folders()[0]
    assert own.startswith(str(folder)) and compiled.cache_folder() == own
    assert not compiled._cached()                  # numba will compile there: it is announced
    os.makedirs(own)
    import hashlib
    stamp = hashlib.sha256(open(source, "rb").read()).digest()
    tag = f"py{__import__('sys').version_info[0]}{__import__('sys').version_info[1]}"
    for name, saved_stamp, version in (("_descend", stamp, metadata.version("numba")),
                                       ("_graph_integrate", b"other", metadata.version("numba"))):
        with open(os.path.join(own, f"compiled.{name}-1.{tag}.nbi"), "wb") as f:
            pickle.dump(version, f)
            f.write(pickle.dumps((saved_stamp, {"a kernel": "file"})))
    assert compiled._fresh_index(own, "_descend")
    assert not compiled._fresh_index(own, "_graph_integrate")
    with open(os.path.join(own, f"compiled._descend-1.{tag}.nbi"), "wb") as f:
        pickle.dump("0.1.0", f)
        f.write(pickle.dumps((stamp, {"a kernel": "file"})))
    assert not compiled._fresh_index(own, "_descend")


def _solve_twice(env):
    import subprocess
    import sys
    code = ("import eulag; from eulag.shots import compiled; b = eulag.solve(0.5, layers=((0.25, 0.5),)); "
            "print(b.kind, compiled._cached())")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
            for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0]
    return runs


def test_a_cache_that_lacks_a_kernel_is_completed_by_the_process_that_announces_it(tmp_path):
    """numba compiles a kernel on its first call: a process that needed only a layered cell's
    kernels left the loaded cell's graph kernel uncompiled, and every later process announced an
    18 s compilation that took 0.5 s.  A cache folder of its own holding every kernel but the graph
    one (copied from this process's): the first layered solve announces and completes it, the
    next announces nothing."""
    import glob
    import shutil
    from eulag.shots import compiled
    import hashlib
    compiled.compile_every_kernel()                     # every kernel in the package's cache folders
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), EULAG_COMPILED="1")
    # each stage folder's kernels where numba looks for them under NUMBA_CACHE_DIR (the folder's name
    # and the sha1 of its path): the shots' (the graph kernel left out), and the search's, the
    # equations' and the model's, which are not what this test is about (compiling them costs seconds)
    package = os.path.dirname(os.path.dirname(os.path.abspath(compiled.__file__)))
    for stage in ("shots", "search", "equations", "model"):
        folder = os.path.join(package, stage)
        theirs = os.path.join(str(tmp_path / "cache"), stage + "_" + hashlib.sha1(folder.encode()).hexdigest())
        os.makedirs(theirs)
        source = compiled.cache_folder() if stage == "shots" else os.path.join(folder, "__pycache__")
        # (with the kernels' stamp of their callees, compiled.callees.sha256: without it they are stale)
        for path in glob.glob(os.path.join(source, "*.nb[ic]")) + glob.glob(os.path.join(source, "*.sha256")):
            if "_graph_integrate" not in os.path.basename(path):
                shutil.copy(path, theirs)
    assert os.path.basename(compiled._cache_folders()[-1]) in os.listdir(str(tmp_path / "cache"))
    first, second = _solve_twice(env)
    assert "compiling the numba kernels" in first.stderr and first.stdout.split() == ["open", "True"]
    assert "compiling" not in second.stderr and second.stdout.split() == ["open", "True"]


@pytest.mark.slow
def test_after_one_announced_compilation_no_process_announces_another(tmp_path):
    """The same from an empty cache folder: the first layered solve announces the compilation and
    makes every kernel; the next process, a layered solve again, announces nothing."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), EULAG_COMPILED="1")
    first, second = _solve_twice(env)
    assert "compiling the numba kernels" in first.stderr and first.stdout.split() == ["open", "True"]
    assert "compiling" not in second.stderr and second.stdout.split() == ["open", "True"]


# ----------------------------------------------------------------- the CLI's words, bars and notices

def test_the_help_no_longer_says_only_H_over_Rs_matters():
    out = run("--help")
    text = " ".join(out.stdout.split())
    assert "only H/Rs matters" not in text and "a load, layers and a cylinder add lengths of their own" in text


def test_dir_of_eulag_shows_its_api_not_its_imports():
    names = [n for n in dir(eulag) if not n.startswith("_")]
    assert "importlib" not in names and {"solve", "extremals", "compare", "fit"} <= set(names)


def test_phase_says_which_figures_it_wrote(tmp_path):
    out = run("phase", "--plot", str(tmp_path / "fig5.png"))
    assert out.returncode == 0
    assert f"wrote {tmp_path / 'fig5.png'} (Fig. 5) and {tmp_path / 'fig5-profiles.png'} (Fig. 4" in out.stderr
    assert (tmp_path / "fig5-profiles.png").stat().st_size > 1000


def test_notices_go_through_the_progress_bar_and_the_fit_shows_no_time_left(monkeypatch):
    import sys

    from eulag.tools.cli import common
    import tqdm
    written = []
    monkeypatch.setattr(tqdm.tqdm, "write", classmethod(lambda cls, text, file=None, **kw: written.append(text)))
    common.write_through("eulag: compiling")
    assert written == ["eulag: compiling"] and "tqdm" in sys.modules
    seen = {}
    real = tqdm.tqdm.__init__

    def spy(self, *args, **kwargs):
        seen.update(kwargs)
        real(self, *args, **kwargs)
    monkeypatch.setattr(tqdm.tqdm, "__init__", spy)
    with common.progress_bar("fit", 5, "stage", timed=False):
        pass
    assert "remaining" not in seen["bar_format"] and "rate" not in seen["bar_format"]
    assert "{elapsed}" in seen["bar_format"]
    with common.progress_bar("figures", 14, "figure"):
        pass
    assert seen["bar_format"] is None and seen["total"] == 14


def test_the_figures_bar_counts_every_figure(monkeypatch, tmp_path):
    from eulag.tools import figures
    from eulag.tools.cli import common, many_cells
    totals = []
    real = common.progress_bar

    def spy(what, total, unit, timed=True):
        totals.append(total)
        return real(what, total, unit, timed)
    monkeypatch.setattr(many_cells, "progress_bar", spy)
    monkeypatch.setattr(figures, "write_all", lambda out, progress=None: [])
    assert run("figures", "--out", str(tmp_path / "f"), "--quiet").returncode == 0
    assert totals == [len(figures.CAPTIONS)]


def test_the_couette_marks_are_mathtext_and_say_touch():
    from eulag.data.predict import CellSpec
    from eulag.tools.cli.measured import _transition_marks
    marks = dict(_transition_marks(CellSpec(85.0, 0.0, (), 65.0, 0.6)))
    assert "$H_{touch}$" in marks or "$H_{open}$" in marks
    assert not any("_" in label and not label.startswith("$") for label in marks)


def test_the_docs_keep_two_hyphens():
    """Sphinx's smart quotes turned '--Rs' into an en dash 32 times in the CLI reference; off."""
    text = (ROOT_DOCS / "conf.py").read_text()
    assert "\nsmartquotes = False" in text


ROOT_DOCS = __import__("pathlib").Path(__file__).resolve().parents[1] / "docs"
