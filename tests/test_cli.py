"""The eulag command line with good and bad input."""
import json
import subprocess
import sys

import pytest


def run_process(*args):
    """The entry point in a process of its own (an interpreter start costs about a second of CPU)."""
    return subprocess.run([sys.executable, "-m", "eulag", *args], capture_output=True, text=True)


def run(*args):
    """The command in this process, its stdout and stderr captured: ``cli.main`` is the entry point."""
    import contextlib
    import io

    from eulag.tools import cli
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(list(args))
        except SystemExit as exc:              # argparse's --help and --version
            code = exc.code
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def test_solve_summary():
    out = run("solve", "--H", "0.3")
    assert out.returncode == 0
    assert "open" in out.stdout and "R_c = 0.9527825251" in out.stdout


def test_solve_lists_every_extremal_in_the_coexistence_region():
    out = run("solve", "--H", "0.72")
    assert out.returncode == 0 and "all 3 extremals" in out.stdout and "closed" in out.stdout


def test_solve_json_csv_plot(tmp_path):
    csv_file, png = tmp_path / "band.csv", tmp_path / "band.svg"
    out = run("solve", "--H", "2.4", "--Rs", "2", "--json", "--csv", str(csv_file), "--plot", str(png))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["best"]["kind"] == "closed" and data["best"]["Rs"] == 2.0
    lines = csv_file.read_text().splitlines()
    assert lines[0] == "h,r" and len(lines) > 200
    assert png.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("args, word", [
    (["solve", "--H", "-1"], "H"), (["solve", "--H", "abc"], "--H"), (["solve", "--H", "nan"], "H"),
    (["solve", "--H", "1e6"], "H/Rs"), (["solve", "--H", "1", "--Rs", "0"], "Rs"),
    (["solve", "--H", "1", "--method", "foo"], "method"), (["solve", "--H", "1", "--rtol", "2"], "rtol"),
    (["solve", "--H", "1", "--plot", "x.txt"], "plot"), (["solve"], "--H"), ([], "give a command"),
])
def test_bad_input_is_one_line_and_status_2(args, word):
    out = run(*args)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0]


def test_layered_solve_reports_crossings_and_deflection():
    out = run("solve", "--H", "0.5", "--layer", "0.25:0.5")
    assert out.returncode == 0, out.stderr
    assert "mu = 0.5 from h = 0.25" in out.stdout and "crosses h = 0.25" in out.stdout
    assert "Snell residual" in out.stdout
    out = run("solve", "--H", "0.5", "--layer", "0.25:2", "--json")
    data = json.loads(out.stdout)
    assert data["best"]["deflected"] and data["best"]["segments"][0]["height"] == 0.25
    assert any(b["crossings"] for b in data["extremals"])
    out = run("solve", "--H", "0.6", "--layer", "0.2:0.7", "--layer", "0.4:1.3")
    assert out.returncode == 0 and out.stdout.count("crosses h =") == 2


@pytest.mark.parametrize("layer", ["0.3-0.5", "a:b", "0.3:0.5:1", "0.6:2", "-0.1:2", "0.3:0", "0.3:nan",
                                   "inf:1"])
def test_bad_layer_is_one_line_naming_layers(layer):
    out = run("solve", "--H", "0.5", "--layer", layer)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "layers" in lines[0], lines


def test_layers_out_of_order_are_rejected():
    out = run("solve", "--H", "0.5", "--layer", "0.3:2", "--layer", "0.2:1")
    assert out.returncode == 2 and "layers[1]" in out.stderr and "increase" in out.stderr


def test_loaded_solve_phase_and_phase_diagram(tmp_path):
    out = run("solve", "--H", "0.3", "--surcharge", "0.5")
    assert out.returncode == 0 and "surcharge h0 = 0.5" in out.stdout and "R_c = 0.91272847477" in out.stdout
    out = run("phase", "--surcharge", "1")
    assert out.returncode == 0 and "junction" in out.stdout
    f, png = tmp_path / "pd.csv", tmp_path / "pd.png"
    out = run("phase-diagram", "--num", "3", "--max-load", "0.4", "--csv", str(f), "--plot", str(png))
    assert out.returncode == 0, out.stderr
    rows = f.read_text().splitlines()
    assert rows[0] == "h0_over_Rs,H1,H1_kind,H_star,H2" and len(rows) == 4
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, word", [
    (["solve", "--H", "0.3", "--surcharge", "-1"], "surcharge"),
    (["solve", "--H", "0.3", "--surcharge", "nan"], "surcharge"),
    (["solve", "--H", "-inf"], "H"), (["solve", "--H", "0.3", "--rtol", "-1e-8"], "rtol"),
    (["solve", "--H", "0.3", "--rtol", "1e-14"], "rtol"),
    (["solve", "--H", "1e300", "--Rs", "1e300"], "Rs"), (["solve", "--H", "1e-300", "--Rs", "1e-300"], "Rs"),
    (["solve", "--H", "0.3", "--csv", ""], "csv"), (["solve", "--H", "0.3", "--plot", ""], "plot"),
    (["solve", "--H", "0.3", "--csv", "/nonexistent-dir/x.csv"], "csv"),
    (["solve", "--H", "0.3", "--csv", "/proc/x.csv"], "csv"), (["solve", "--H", "0.3", "--csv", "/tmp"], "csv"),
    (["solve", "--H", "0.3", "--plot", "/nonexistent-dir/x.png"], "plot"),
    (["sweep", "--from", "0.1", "--to", "1", "--csv", "/nonexistent-dir/s.csv"], "csv"),
    (["sweep", "--from", "0.1", "--to", "1", "--num", "10000000"], "num"),
    (["phase", "--plot", "/proc/p.png"], "plot"), (["figures", "--out", ""], "out"),
    (["figures", "--out", "/proc/eulag-figs"], "out"), (["bench", "--out", "/etc/hostname"], "out"),
])
def test_more_bad_input_is_one_line_and_status_2(args, word):
    out = run(*args)
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr
    lines = [line for line in out.stderr.strip().splitlines() if line.startswith("eulag: error")]
    assert len(lines) == 1 and word in lines[0]
    assert len(out.stderr.strip().splitlines()) == 1


def test_version():
    out = run("--version")
    assert out.returncode == 0 and out.stdout.startswith("eulag ")


def run_here(capsys, *args):
    """The command in this process: SymPy's derivations, cached, are not redone in a new one."""
    from eulag.tools import cli
    try:
        code = cli.main(list(args))
    except SystemExit as exc:                  # argparse's --help
        code = exc.code
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out.out, out.err)


def test_derive_and_help(capsys):
    out = run_here(capsys, "derive")
    assert out.returncode == 0 and "cos(phi)/w" in out.stdout and "sigma**2" in out.stdout
    assert "\\frac" in run_here(capsys, "derive", "--latex").stdout
    h = run_process("--help")                  # the entry point itself, in a process of its own
    assert h.returncode == 0 and "usage" in h.stdout
    for cmd in (["solve"], ["derive"]):
        h = run_here(capsys, *cmd, "--help")
        assert h.returncode == 0 and "usage" in h.stdout


def test_phase_prints_the_special_points_and_draws_both_figures(tmp_path):
    fig = tmp_path / "phase.pdf"
    out = run("phase", "--plot", str(fig))
    assert out.returncode == 0, out.stderr
    assert "H1 = 0.6968031116" in out.stdout and "H2 = 0.7426791858" in out.stdout
    assert "H* = 0.7256343535" in out.stdout
    assert fig.read_bytes().startswith(b"%PDF") and (tmp_path / "phase-profiles.pdf").exists()


def test_sweep_table_csv_and_bad_range(tmp_path):
    out = run("sweep", "--from", "0.69", "--to", "0.75", "--num", "7")
    assert out.returncode == 0
    lines = out.stdout.splitlines()
    assert len(lines) == 1 + 17 and "False" in out.stdout and "morse_index" in lines[0]
    f = tmp_path / "s.csv"
    assert run("sweep", "--from", "0.01", "--to", "10", "--num", "30", "--log", "--csv", str(f)).returncode == 0
    assert f.read_text().splitlines()[0].startswith("H_over_Rs,kind,R_c")
    for bad in (["--from", "0", "--to", "1"], ["--from", "0.1", "--to", "1", "--num", "0"]):
        r = run("sweep", *bad)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_a_closed_pipe_and_a_full_disk_give_no_traceback():
    p = subprocess.Popen([sys.executable, "-m", "eulag", "sweep", "--from", "0.1", "--to", "1", "--num", "2000"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.read(100)
    p.stdout.close()                       # the reader goes away, as `| head` does
    err = p.stderr.read().decode()
    p.wait()
    assert "Traceback" not in err and "Exception ignored" not in err
    full = run_process("solve", "--H", "0.3", "--csv", "/dev/full")
    assert full.returncode == 2 and "Traceback" not in full.stderr
    assert len(full.stderr.strip().splitlines()) == 1 and "cannot write" in full.stderr


@pytest.mark.parametrize("args, word", [
    (["solve", "--H", "0.5", "--inner-radius", "1.2", "--wall-friction", "0.5"], "--inner-radius"),
    (["solve", "--H", "0.5", "--inner-radius", "-0.1", "--wall-friction", "0.5"], "--inner-radius"),
    (["solve", "--H", "0.5", "--inner-radius", "0.5", "--wall-friction", "0"], "--wall-friction"),
    (["solve", "--H", "0.5", "--inner-radius", "0.5", "--wall-friction", "nan"], "--wall-friction"),
    (["solve", "--H", "0.5", "--wall-friction", "0.5"], "--inner-radius"),
    (["solve", "--H", "0.5", "--inner-radius", "0.5"], "--wall-friction"),
    (["sweep", "--from", "0.3", "--to", "0.5", "--inner-radius", "0.5"], "--wall-friction"),
    (["phase", "--inner-radius", "2", "--wall-friction", "0.5"], "--inner-radius"),
    (["phase-diagram", "--vary", "wall-friction"], "--inner-radius"),
    (["phase-diagram", "--vary", "inner-radius", "--inner-radius", "0.5", "--wall-friction", "0.6"], "inner-radius"),
    (["phase-diagram", "--inner-radius", "0.5"], "--wall-friction"),
    # the swept quantity given as well: refused, not silently overridden by the sweep
    (["phase-diagram", "--vary", "wall-friction", "--inner-radius", "0.5", "--wall-friction", "0.5"],
     "do not give --wall-friction"),
    (["solve", "--h", "0.3"], "--H"),                        # no abbreviations: --h is not --H
    (["solve", "--H", "0.3", "--H", "0.4"], "--H given more than once"),
    (["solve", "--H=0.3", "--H", "0.4"], "--H given more than once"),
    (["solve", "--H", "0.3", "--csv", "same.png", "--plot", "same.png"], "same file"),
    (["solve", "--H", "100.0001"], "100.0001"),              # enough digits to tell it from the limit
])
def test_wall_flags_and_grammar_errors_are_one_line_and_status_2(capsys, args, word):
    out = run_here(capsys, *args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("eulag: error") and word in lines[0], lines


def test_couette_solve_phase_sweep_and_diagram(capsys, tmp_path):
    out = run_here(capsys, "solve", "--H", "0.5", "--inner-radius", "0.7647", "--wall-friction", "0.6")
    assert out.returncode == 0
    lines = out.stdout.splitlines()
    assert "least dissipation: wall" in lines[1] and "contact angle -53.130102 deg" in lines[1]
    assert "all 3 extremals" in out.stdout and "saddle (index 1)" in out.stdout
    out = run_here(capsys, "phase", "--inner-radius", "0.7647", "--wall-friction", "0.3")
    assert out.returncode == 0 and "first order" in out.stdout and "H_fold  = 0.3627" in out.stdout
    out = run_here(capsys, "sweep", "--from", "0.4", "--to", "0.6", "--num", "2", "--inner-radius", "0.7647",
                   "--wall-friction", "0.6")
    assert out.returncode == 0 and " wall " in out.stdout and " open " in out.stdout
    csv_file = tmp_path / "d.csv"
    out = run_here(capsys, "phase-diagram", "--vary", "wall-friction", "--inner-radius", "0.7647", "--num", "2",
                   "--csv", str(csv_file))
    assert out.returncode == 0
    rows = csv_file.read_text().splitlines()
    assert rows[0] == "wall_friction,H_fold,H_star,H_open,H_touch,open_ends,order,fold_kind"
    assert rows[1].endswith("touch,first,fold") and rows[2].startswith("1.0,,") and rows[2].endswith("continuous,")
    out = run_here(capsys, "phase-diagram", "--inner-radius", "0.7647", "--wall-friction", "0.6", "--num", "2",
                   "--max-load", "0.3", "--json")
    loads = json.loads(out.stdout)
    assert [r["h0_over_Rs"] for r in loads] == [0.0, 0.3] and loads[0]["order"] == "first"


def test_lengths_print_with_significant_digits(capsys):
    out = run_here(capsys, "solve", "--H", "3e-76", "--Rs", "1e-75")
    assert out.returncode == 0 and "R_c = 9.52782525132e-76" in out.stdout.splitlines()[1]
    out = run_here(capsys, "solve", "--H", "3e74", "--Rs", "1e75")
    assert "R_c = 9.52782525132e+74" in out.stdout.splitlines()[1]


def test_layer_map_command_with_workers(tmp_path):
    csv_file = tmp_path / "map.csv"
    serial = run("layer-map", "--H", "0.6", "--num-mu", "2", "--num-height", "2", "--csv", str(csv_file))
    assert serial.returncode == 0, serial.stderr
    rows = csv_file.read_text().splitlines()
    assert rows[0] == "mu_ratio,height_fraction,behaviour,kind,R_c,h_top,dissipation" and len(rows) == 5
    pooled = run("layer-map", "--H", "0.6", "--num-mu", "2", "--num-height", "2", "--workers", "2", "--json")
    assert pooled.returncode == 0, pooled.stderr
    data = json.loads(pooled.stdout)
    assert [[str(v) for v in row.values()] for row in data] == [r.split(",") for r in rows[1:]]
    # each column against an independent serial call of the API, in the grid's order (contrast-major)
    import eulag.branches
    api = eulag.branches.layer_map(0.6, [0.25, 4.0], [0.1, 0.9])
    assert [(r["mu_ratio"], r["height_fraction"], r["behaviour"], r["kind"]) for r in data] == \
           [(m, f, what, b.kind) for m, f, what, b in api]
    assert [r["dissipation"] for r in data] == [b.dissipation for *_, b in api]


@pytest.mark.parametrize("args, word", [
    (["layer-map", "--H", "0.6", "--workers", "0"], "--workers"),
    (["layer-map", "--H", "0.6", "--num-mu", "0"], "--num-mu"),
    (["layer-map", "--H", "-1"], "H"),
    (["sweep", "--from", "0.3", "--to", "0.5", "--workers", "-2"], "--workers"),
])
def test_layer_map_and_workers_bad_input(args, word):
    out = run(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], lines


def test_every_table_command_takes_csv_and_json(tmp_path):
    f = tmp_path / "phase.csv"
    out = run("phase", "--json", "--csv", str(f))
    assert out.returncode == 0
    data = json.loads(out.stdout)
    assert data["H1_kind"] == "fold" and abs(data["H1"] - 0.696803111693) < 1e-11
    header, row = f.read_text().splitlines()
    assert header == "Rs,surcharge,janssen_length,H1,H1_kind,H_star,H2" and row.split(",")[4] == "fold"
    couette = json.loads(run("phase", "--inner-radius", "0.7", "--wall-friction", "0.5", "--json").stdout)
    assert couette["order"] == "first" and couette["H_fold"] < couette["H_star"] < couette["H_open"]
    sweep = run("sweep", "--from", "0.3", "--to", "0.72", "--num", "2", "--json", "--csv", str(tmp_path / "s.csv"))
    rows = json.loads(sweep.stdout)
    assert [(r["H_over_Rs"], r["kind"]) for r in rows] == [(0.3, "open"), (0.72, "open"), (0.72, "closed"), (0.72, "open")]
    table = run("sweep", "--from", "0.3", "--to", "0.72", "--num", "2", "--csv", str(tmp_path / "t.csv"))
    assert "H_over_Rs" in table.stdout                 # --csv does not silence the screen table
    diagram = json.loads(run("phase-diagram", "--num", "2", "--max-load", "0.1", "--json").stdout)
    assert [r["h0_over_Rs"] for r in diagram] == [0.0, 0.1]


def test_sweep_takes_layers(tmp_path):
    out = run("sweep", "--from", "0.5", "--to", "0.6", "--num", "2", "--layer", "0.2:1.3", "--layer", "0.35:0.8",
              "--json")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    import eulag
    best = eulag.solve(0.5, layers=((0.2, 1.3), (0.35, 0.8)))
    first = [r for r in rows if r["H_over_Rs"] == 0.5][0]
    assert first["kind"] == best.kind and first["dissipation"] == best.dissipation
    bad = run("sweep", "--from", "0.3", "--to", "0.6", "--layer", "0.35:0.8")
    assert bad.returncode == 2 and "layers" in bad.stderr


def test_loaded_phase_draws_that_loads_branches(tmp_path):
    fig = tmp_path / "phase.png"
    out = run("phase", "--surcharge", "0.3", "--plot", str(fig))
    assert out.returncode == 0, out.stderr
    assert "H2 = 0.5706917765" in out.stdout and fig.read_bytes()[:4] == b"\x89PNG"
    assert not (tmp_path / "phase-profiles.png").exists()       # Fig. 4 is the plain cell's


#: A bad-input battery over every command: (arguments, a word the one-line message must contain).
BATTERY = [
    ([], "give a command"), (["nonsense"], "unknown command"),
    (["solve"], "--H"), (["solve", "--H"], "--H"), (["solve", "--H", "abc"], "not a number"),
    (["solve", "--H", "0"], "H"), (["solve", "--H", "100.0001"], "100.0001"), (["solve", "--H", "nan"], "H"),
    (["solve", "--H", "0.3", "--Rs", "0"], "Rs"), (["solve", "--H", "0.3", "--Rs", "-1"], "Rs"),
    (["solve", "--H", "0.3", "--surcharge", "11"], "surcharge"), (["solve", "--H", "0.3", "--surcharge", "inf"], "surcharge"),
    (["solve", "--H", "0.3", "--method", "nope"], "--method"), (["solve", "--H", "0.3", "--rtol", "0"], "rtol"),
    (["solve", "--H", "0.3", "--layer", "0.5:2"], "layers"), (["solve", "--H", "0.3", "--layer", "0.1"], "--layer"),
    (["solve", "--H", "0.3", "--layer", "0.1:-2"], "layers"), (["solve", "--H", "0.3", "--layer", "x:2"], "--layer"),
    (["solve", "--H", "0.3", "--H", "0.4"], "--H"), (["solve", "--h", "0.3"], "--H"),
    (["solve", "--H", "0.3", "--bogus", "1"], "--bogus"),
    (["solve", "--H", "0.3", "--csv", "x.csv", "--plot", "x.csv"], "x.csv"),
    (["solve", "--H", "0.3", "--plot", "x.txt"], "plot"), (["solve", "--H", "0.3", "--plot", "/nonexistent/x.png"], "plot"),
    (["solve", "--H", "0.3", "--inner-radius", "1", "--wall-friction", "0.5"], "--inner-radius"),
    (["derive", "--latex", "3"], "3"), (["derive", "--latex", "--latex"], "--latex"),
    (["phase", "--num", "3"], "--num"), (["phase", "--Rs", "0"], "Rs"), (["phase", "--surcharge", "-0.1"], "surcharge"),
    (["phase", "--plot", "p.jpg"], "plot"), (["phase", "--csv", "/nonexistent/p.csv"], "csv"),
    (["phase", "--wall-friction", "0.5"], "--inner-radius"),
    (["phase-diagram", "--num", "0"], "--num"), (["phase-diagram", "--num", "401"], "--num"),
    (["phase-diagram", "--max-load", "-1"], "--max-load"), (["phase-diagram", "--max-load", "nan"], "--max-load"),
    (["phase-diagram", "--vary", "height"], "--vary"), (["phase-diagram", "--workers", "0"], "--workers"),
    (["phase-diagram", "--plot", "d.gif"], "plot"),
    (["sweep", "--from", "0.3"], "--to"), (["sweep", "--to", "0.3"], "--from"),
    (["sweep", "--from", "0", "--to", "0.5"], "--from"), (["sweep", "--from", "0.3", "--to", "0.5", "--num", "0"], "num"),
    (["sweep", "--from", "0.3", "--to", "0.5", "--log", "--log"], "--log"),
    (["sweep", "--from", "0.3", "--to", "0.5", "--layer", "0.4:2"], "layers"),
    (["sweep", "--from", "0.3", "--to", "0.5", "--surcharge", "20"], "surcharge"),
    (["layer-map"], "--H"), (["layer-map", "--H", "0.6", "--num-height", "0"], "--num-height"),
    (["layer-map", "--H", "0.6", "--surcharge", "-1"], "surcharge"), (["layer-map", "--H", "0.6", "--plot", "m.bmp"], "plot"),
    (["figures", "--out"], "--out"), (["figures", "--out", "/proc/x"], "out"), (["figures", "--out", ""], "out"),
    (["bench", "--quick", "--quick"], "--quick"), (["bench", "--out", "/etc/hostname"], "out"),
]


def test_bad_input_battery_over_every_command(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    commands = {args[0] for args, _ in BATTERY if args and not args[0].startswith("-")}
    assert commands >= {"solve", "derive", "phase", "phase-diagram", "sweep", "layer-map", "figures", "bench"}
    for args, word in BATTERY:
        out = run(*args)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and out.stdout == "", (args, out.returncode, out.stdout)
        assert len(lines) == 1 and lines[0].startswith("eulag") and word in lines[0], (args, lines)
    assert list(tmp_path.iterdir()) == []            # no file left behind by a refused command


def test_help_lists_what_figures_and_bench_write(capsys):
    import pathlib
    import re

    from eulag.tools import figures
    text = " ".join(run_here(capsys, "figures", "--help").stdout.split())
    assert all(name in text for name in figures.CAPTIONS) and f"{len(figures.CAPTIONS)} figures" in text
    text = " ".join(run_here(capsys, "bench", "--help").stdout.split())
    written = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "results"   # a committed bench run
    for path in written.iterdir():
        stem, suffix = path.stem, path.suffix
        assert re.search(rf"\b{re.escape(stem)}(\.\w+/)?(\.png/)?\.?{suffix[1:]}\b", text) or path.name in text, path.name


def test_solve_says_along_how_many_interfaces_a_band_runs():
    out = run("solve", "--H", "0.307", "--surcharge", "0.19", "--layer", "0.0426:1.1238", "--layer", "0.1564:2.5551")
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("deflected along 2 interfaces: a constrained saddle (index 1)") == 1
    assert "deflected along an interface: a constrained minimum" in out.stdout
    assert out.stdout.count("runs along h = 0.0426") == 1        # the least band: a lid on h_1 alone
